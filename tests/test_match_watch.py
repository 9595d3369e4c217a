"""MatchWatch: nodes run their per-tick endpoints without rclpy's QoS-event handlers, so an
incompatible peer must still be reported: a best-effort publisher on a topic the recorder reads
reliably is discovered but never matched, and the recorder's log names the topic."""
from __future__ import annotations

import os

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import rclpy  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from ros_helpers import NodeProcess, next_domain_id, ros_env, wait_for  # noqa: E402

pytestmark = pytest.mark.timeout(120)


def test_incompatible_publisher_is_reported(tmp_path):
    domain = next_domain_id()
    args = ["--ros-args", "-p", f"output_dir:={tmp_path / 'bag'}", "-p", "topics:=['/probe:std_msgs/msg/String']"]
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node("incompatible_probe", context=ctx)
        node.create_publisher(String, "/probe", QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        with NodeProcess("recorder_node", args, env=ros_env(domain), log_dir=tmp_path) as rec:
            wait_for(lambda: "/probe: 1 peer endpoint(s) discovered, 0 matched" in rec.log(), 30.0,
                     f"the unmatched-endpoint warning\n{rec.log()}")
            assert rec.proc.poll() is None
    finally:
        rclpy.shutdown(context=ctx)
