"""An in-process DDS client of torque_node for tests and the benchmark (own rclpy context).

Publishes reference ticks (trajectory, support phase, pelvis pose) and records every output
of the node keyed by stamp (ns) with its arrival time (time.perf_counter, s).
"""
from __future__ import annotations

import threading
import time

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, PoseStamped, WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from .torque_node import STREAM_QOS

OUTPUTS = {"/archie/joint_command": JointState, "/dynamics/left_foot_wrench": WrenchStamped,
           "/dynamics/right_foot_wrench": WrenchStamped, "/dynamics/zmp": PointStamped,
           "/dynamics/admissibility": DiagnosticArray}


def matrix_to_quaternion(rot: np.ndarray) -> np.ndarray:
    """3x3 rotation -> (x, y, z, w)."""
    w = np.sqrt(max(0.0, 1.0 + np.trace(rot))) / 2
    if w > 1e-6:
        return np.array([(rot[2, 1] - rot[1, 2]) / (4 * w), (rot[0, 2] - rot[2, 0]) / (4 * w),
                         (rot[1, 0] - rot[0, 1]) / (4 * w), w])
    i = int(np.argmax(np.diag(rot)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = np.sqrt(max(0.0, 1.0 + rot[i, i] - rot[j, j] - rot[k, k])) * 2
    q = np.zeros(4)
    q[i], q[j], q[k], q[3] = s / 4, (rot[j, i] + rot[i, j]) / s, (rot[k, i] + rot[i, k]) / s, (rot[k, j] - rot[j, k]) / s
    return q


class ReferenceClient:
    def __init__(self, domain_id: int, name: str = "dynamics_client"):
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.pub_traj = self.node.create_publisher(JointTrajectory, "/gait/joint_trajectory", STREAM_QOS)
        self.pub_phase = self.node.create_publisher(Header, "/gait/support_phase", STREAM_QOS)
        self.pub_pelvis = self.node.create_publisher(PoseStamped, "/gait/pelvis_reference", STREAM_QOS)
        self.lock = threading.Lock()
        self.received: dict[str, dict[int, tuple[float, object]]] = {t: {} for t in OUTPUTS}
        self.arrivals: dict[str, int] = {t: 0 for t in OUTPUTS}  # every message, repeats included
        for topic, cls in OUTPUTS.items():
            self.node.create_subscription(cls, topic, self._callback(topic), STREAM_QOS)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except Exception:  # context shut down while spinning
            pass

    def _callback(self, topic):
        def store(msg):
            stamp = msg.header.stamp
            with self.lock:
                self.received[topic][stamp.sec * 1_000_000_000 + stamp.nanosec] = (time.perf_counter(), msg)
                self.arrivals[topic] += 1
        return store

    def matched(self) -> bool:
        pubs = (self.pub_traj, self.pub_phase, self.pub_pelvis)
        subs = self.node.subscriptions
        return all(p.get_subscription_count() > 0 for p in pubs) and all(s.get_publisher_count() > 0 for s in subs)

    def count(self, topic: str = "/archie/joint_command") -> int:
        with self.lock:
            return len(self.received[topic])

    def get(self, topic: str, stamp_ns: int):
        with self.lock:
            return self.received[topic].get(stamp_ns)

    @staticmethod
    def header(stamp_ns: int, frame_id: str = "") -> Header:
        h = Header(frame_id=frame_id)
        h.stamp.sec, h.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
        return h

    def trajectory_msg(self, stamp_ns, names, q, qd, qdd) -> JointTrajectory:
        point = JointTrajectoryPoint(positions=[float(v) for v in q], velocities=[float(v) for v in qd],
                                     accelerations=[float(v) for v in qdd])
        return JointTrajectory(header=self.header(stamp_ns), joint_names=list(names), points=[point])

    def pelvis_msg(self, stamp_ns, pose: np.ndarray, frame_id: str = "world") -> PoseStamped:
        msg = PoseStamped(header=self.header(stamp_ns, frame_id))
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in pose[:3, 3])
        x, y, z, w = matrix_to_quaternion(pose[:3, :3])
        msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z, msg.pose.orientation.w = x, y, z, w
        return msg

    def publish_tick(self, stamp_ns, names, q, qd, qdd, phase, pelvis_pose) -> float:
        """Publish the three parts; returns perf_counter time after the last publish."""
        self.pub_traj.publish(self.trajectory_msg(stamp_ns, names, q, qd, qdd))
        self.pub_phase.publish(self.header(stamp_ns, phase))
        self.pub_pelvis.publish(self.pelvis_msg(stamp_ns, pelvis_pose))
        return time.perf_counter()

    def wait_answering(self, model, timeout_s: float = 30.0, stamp_ns: int = 0) -> None:
        """Publish a standing tick at `stamp_ns` (re-sent every 0.5 s) until its answer arrives on
        every output, then forget the answers. Matched on this side does not mean the node has
        matched this client's writers yet: a tick published in between is lost (volatile QoS).
        TimeoutError after `timeout_s`."""
        names = list(model.joint_names)
        q, z = model.nominal_joint_positions_rad(), np.zeros(len(names))
        pose = np.eye(4)
        pose[2, 3] = model.nominal_pelvis_height_m
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.publish_tick(stamp_ns, names, q, z, z, "double_support", pose)
            resend = time.monotonic() + 0.5
            while time.monotonic() < min(resend, deadline):
                with self.lock:
                    if all(stamp_ns in got for got in self.received.values()):
                        for topic in self.received:
                            self.received[topic].clear()
                            self.arrivals[topic] = 0
                        return
                time.sleep(0.02)
        raise TimeoutError(f"torque_node did not answer a standing tick within {timeout_s} s")

    def close(self):
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        if self.context.ok():
            rclpy.shutdown(context=self.context)
        self._thread.join(timeout=2.0)
