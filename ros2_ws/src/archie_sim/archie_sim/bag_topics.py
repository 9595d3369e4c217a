"""The suite's topics, message types and QoS (docs/interfaces.md), ROS-free.

QoS is described by `TopicQos` (plain values) and converted to the rosbags `Qos`
that rosbag2 metadata stores (`offered_qos_profiles`, version 9 YAML form).
"""
from __future__ import annotations

from dataclasses import dataclass

from archie_description.ros_common import STREAM_DEPTH
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime


@dataclass(frozen=True)
class TopicQos:
    """reliability: 'reliable' | 'best_effort'; durability: 'volatile' | 'transient_local';
    history: 'keep_last' | 'keep_all'; depth: queue length (messages)."""

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 100


STREAM_QOS = TopicQos("reliable", "volatile", "keep_last", STREAM_DEPTH)
LATCHED_QOS = TopicQos("reliable", "transient_local", "keep_last", 1)
CLOCK_QOS = STREAM_QOS

# topic -> ROS 2 message type (interfaces.md, Topics table; services are not recorded).
SUITE_TOPICS: dict[str, str] = {
    "/gait/joint_trajectory": "trajectory_msgs/msg/JointTrajectory",
    "/gait/joint_reference": "sensor_msgs/msg/JointState",
    "/gait/support_phase": "std_msgs/msg/Header",
    "/gait/pelvis_reference": "geometry_msgs/msg/PoseStamped",
    "/gait/zmp_reference": "geometry_msgs/msg/PointStamped",
    "/gait/com_reference": "geometry_msgs/msg/PointStamped",
    "/gait/walk_state": "std_msgs/msg/String",
    "/archie/joint_command": "sensor_msgs/msg/JointState",
    "/dynamics/left_foot_wrench": "geometry_msgs/msg/WrenchStamped",
    "/dynamics/right_foot_wrench": "geometry_msgs/msg/WrenchStamped",
    "/dynamics/zmp": "geometry_msgs/msg/PointStamped",
    "/dynamics/admissibility": "diagnostic_msgs/msg/DiagnosticArray",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/sim/left_foot_wrench": "geometry_msgs/msg/WrenchStamped",
    "/sim/right_foot_wrench": "geometry_msgs/msg/WrenchStamped",
    "/sim/left_ankle_wrench": "geometry_msgs/msg/WrenchStamped",
    "/sim/right_ankle_wrench": "geometry_msgs/msg/WrenchStamped",
    "/sim/zmp": "geometry_msgs/msg/PointStamped",
    "/sim/pelvis_odometry": "nav_msgs/msg/Odometry",
    "/sim/status": "diagnostic_msgs/msg/DiagnosticArray",
    "/robot_description": "std_msgs/msg/String",
}

_LATCHED = {"/robot_description", "/gait/walk_state"}

# The gait's and torque node's per-tick topics: in lockstep every tick the simulator stepped
# (0..n-1) had its reference and command, so at least n of each (lookahead and retries add more).
COMMAND_PER_TICK_TOPICS = ("/gait/joint_trajectory", "/gait/joint_reference", "/gait/support_phase",
                           "/gait/pelvis_reference", "/gait/zmp_reference", "/gait/com_reference",
                           "/archie/joint_command", "/dynamics/left_foot_wrench", "/dynamics/right_foot_wrench",
                           "/dynamics/zmp", "/dynamics/admissibility")

# The simulator's measurement topics: one message per control tick, ticks 0..n.
SIM_PER_TICK_TOPICS = ("/joint_states", "/sim/left_foot_wrench", "/sim/right_foot_wrench",
                       "/sim/left_ankle_wrench", "/sim/right_ankle_wrench", "/sim/zmp", "/sim/pelvis_odometry")


def topic_qos(topic: str) -> TopicQos:
    """QoS of `topic` per interfaces.md (streams and /clock: reliable, volatile, keep_last STREAM_DEPTH)."""
    if topic in _LATCHED:
        return LATCHED_QOS
    if topic == "/clock":
        return CLOCK_QOS
    return STREAM_QOS


def parse_topic_spec(spec: str) -> tuple[str, str]:
    """'/name' (a suite topic) or '/name:pkg/msg/Type' -> (topic, msgtype); ValueError if unknown."""
    if ":" in spec:
        topic, msgtype = spec.split(":", 1)
        parts = msgtype.split("/")
        if len(parts) != 3 or parts[1] != "msg" or not all(parts):
            raise ValueError(f"topic spec {spec!r}: type must look like pkg/msg/Type")
    else:
        topic = spec
        if topic not in SUITE_TOPICS:
            raise ValueError(f"topic {topic!r} is not a suite topic (docs/interfaces.md); "
                             "give its type as '/name:pkg/msg/Type'")
        msgtype = SUITE_TOPICS[topic]
    if not topic.startswith("/") or len(topic) < 2 or " " in topic:
        raise ValueError(f"topic name {topic!r} must be absolute (start with '/')")
    return topic, msgtype


_ZERO = QosTime(0, 0)
# rmw's "infinite" duration as ros2 bag writes it for deadline/lifespan/lease defaults.
_INFINITE = QosTime(9223372036, 854775807)


def to_rosbags_qos(q: TopicQos) -> Qos:
    """rosbags Qos (what rosbag2 stores in offered_qos_profiles) for a TopicQos."""
    return Qos(
        history=QosHistory[q.history.upper()],
        depth=int(q.depth),
        reliability=QosReliability[q.reliability.upper()],
        durability=QosDurability[q.durability.upper()],
        deadline=_INFINITE,
        lifespan=_INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_INFINITE,
        avoid_ros_namespace_conventions=False,
    )


def from_rosbags_qos(qos: Qos, topic: str | None = None) -> TopicQos:
    """TopicQos from a recorded profile; unknown/system-default fields fall back to the
    interfaces.md QoS of `topic` (discovery reports history 'unknown', depth 0)."""
    base = topic_qos(topic) if topic else STREAM_QOS
    rel = qos.reliability.name.lower()
    dur = qos.durability.name.lower()
    hist = qos.history.name.lower()
    return TopicQos(
        reliability=rel if rel in ("reliable", "best_effort") else base.reliability,
        durability=dur if dur in ("volatile", "transient_local") else base.durability,
        history=hist if hist in ("keep_last", "keep_all") else base.history,
        depth=int(qos.depth) if qos.depth > 0 else base.depth,
    )
