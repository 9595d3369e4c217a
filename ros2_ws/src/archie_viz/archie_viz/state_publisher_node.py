"""`archie_state_publisher`: the robot state publisher (like robot_state_publisher).

Subscribes /joint_states and /sim/pelvis_odometry (the simulator's ground truth; REP-105
style an estimator's pose would come under its own frame), pairs them by stamp and
publishes /tf: world -> pelvis and parent -> child of every revolute joint, stamped with the
measurement; /tf_static once (transient local): every fixed joint. Frames as the URDF names
its links, plus `world`. Transforms from Pinocchio forward kinematics (archie_viz.tf_core).
"""
from __future__ import annotations

import sys

import numpy as np
from rclpy.node import Node

from archie_description import load_model
from archie_interfaces import topics
from archie_interfaces.parameters import Param, declare
from archie_interfaces.ros_common import publisher_for, reorder_joints, spin_node, subscription_for
from archie_interfaces.stamps import NS_PER_S, from_time_msg, to_time_msg

from .tf_core import RobotTree, matrix_quat_xyzw, pose_matrix

SPEC = (
    Param("publish_rate_hz", 0.0, f"publish {topics.TF.name} at most this often (sim time, Hz); 0 = every "
                                  f"{topics.JOINT_STATES.name} message (the control rate)", bounds=(0.0, 10000.0)),
    Param("params_file", "", "robot parameter file (default: the packaged archie.yaml)"),
)

# pairs waiting for their partner, per stamp; older ones are dropped
_PENDING_MAX = 50


def transform_msg(parent: str, child: str, T: np.ndarray, stamp):
    from geometry_msgs.msg import TransformStamped
    m = TransformStamped()
    m.header.stamp = stamp
    m.header.frame_id = parent
    m.child_frame_id = child
    t, r = m.transform.translation, m.transform.rotation
    t.x, t.y, t.z = (float(v) for v in T[:3, 3])
    r.x, r.y, r.z, r.w = (float(v) for v in matrix_quat_xyzw(T))
    return m


def tf_message(transforms, stamp):
    from tf2_msgs.msg import TFMessage
    return TFMessage(transforms=[transform_msg(p, c, T, stamp) for p, c, T in transforms])


class StatePublisher(Node):
    def __init__(self):
        super().__init__("archie_state_publisher")
        self.p = declare(self, SPEC)
        self.tree = RobotTree(load_model(self.p["params_file"] or None))
        self.joint_names = self.tree.model.joint_names
        rate = self.p["publish_rate_hz"]
        self.period_ns = int(round(NS_PER_S / rate)) if rate > 0 else 0
        self.next_ns: int | None = None
        self.js: dict[int, np.ndarray] = {}
        self.odom: dict[int, np.ndarray] = {}
        self.published = 0
        self.pub_tf = publisher_for(self, topics.TF)
        self.pub_static = publisher_for(self, topics.TF_STATIC)
        self.pub_static.publish(tf_message(self.tree.static_transforms(), self.get_clock().now().to_msg()))
        # the publisher's depth: in lockstep the simulator may run ahead for a moment, and no tick may be lost
        subscription_for(self, topics.JOINT_STATES, self._joint_states, qos=topics.JOINT_STATES.qos.to_rclpy())
        subscription_for(self, topics.SIM_PELVIS_ODOMETRY, self._odometry,
                         qos=topics.SIM_PELVIS_ODOMETRY.qos.to_rclpy())

    def _joint_states(self, msg) -> None:
        try:
            q = reorder_joints(msg.name, msg.position, self.joint_names)
        except ValueError as exc:
            self.get_logger().warning(f"{topics.JOINT_STATES.name} ignored: {exc}", throttle_duration_sec=1.0)
            return
        self._arrived(self.js, from_time_msg(msg.header.stamp), q)

    def _odometry(self, msg) -> None:
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        T = pose_matrix((p.x, p.y, p.z), (o.x, o.y, o.z, o.w))
        if not np.isfinite(T).all():
            self.get_logger().warning(f"{topics.SIM_PELVIS_ODOMETRY.name}: non-finite pose ignored",
                                      throttle_duration_sec=1.0)
            return
        self._arrived(self.odom, from_time_msg(msg.header.stamp), T)

    def _arrived(self, own: dict, ns: int, value) -> None:
        own[ns] = value
        if ns in self.js and ns in self.odom:
            self._publish(ns, self.odom.pop(ns), self.js.pop(ns))
            for d in (self.js, self.odom):  # the partner of an older stamp will not come now
                for old in [k for k in d if k < ns]:
                    del d[old]
        for d in (self.js, self.odom):
            while len(d) > _PENDING_MAX:
                del d[min(d)]

    def _publish(self, ns: int, pelvis: np.ndarray, q: np.ndarray) -> None:
        if self.period_ns:
            if self.next_ns is not None and ns < self.next_ns:
                return
            self.next_ns = (ns // self.period_ns + 1) * self.period_ns
        self.pub_tf.publish(tf_message(self.tree.transforms(pelvis, q), to_time_msg(ns)))
        self.published += 1


def main(argv=None) -> int:
    return spin_node(StatePublisher, args=argv)


if __name__ == "__main__":
    sys.exit(main())
