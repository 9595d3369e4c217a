"""ROS messages of the hardware stand-in from a SimMeasurement (conversion only, no logic).

Frames (docs/interfaces.md): foot and ankle wrenches in `<leg>_sole`, ZMP in `world`,
odometry `world` -> `pelvis` (pose of the pelvis link frame in world; twist of the pelvis
origin expressed in the child frame `pelvis`, as nav_msgs/Odometry defines it).
"""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from archie_description.model import LEGS

from .sim_frames import quat_xyzw_from_rot


def stamp(time_ns: int) -> Time:
    return Time(sec=int(time_ns // 1_000_000_000), nanosec=int(time_ns % 1_000_000_000))


def clock_msg(time_ns: int) -> Clock:
    return Clock(clock=stamp(time_ns))


class MeasurementMessages:
    """Pre-built messages of one tick, refilled in place by `fill` (building an Odometry with
    its covariance arrays costs more than publishing it; rclpy serializes at publish)."""

    def __init__(self, joint_names):
        self.joint_states = JointState()
        self.joint_states.name = list(joint_names)
        self.wrenches = {}
        for leg in LEGS:
            for kind in ("foot", "ankle"):
                w = WrenchStamped()
                w.header.frame_id = f"{leg}_sole"
                self.wrenches[f"/sim/{leg}_{kind}_wrench"] = w
        self.zmp = PointStamped()
        self.zmp.header.frame_id = "world"
        self.odometry = Odometry()
        self.odometry.header.frame_id = "world"
        self.odometry.child_frame_id = "pelvis"
        self.clock = Clock()

    def fill(self, m) -> None:
        t = stamp(m.time_ns)
        self.clock.clock = t
        js = self.joint_states
        js.header.stamp = t
        js.position = m.q_rad.tolist()
        js.velocity = m.qd_rad_s.tolist()
        js.effort = m.tau_applied_nm.tolist()
        for leg in LEGS:
            _fill_wrench(self.wrenches[f"/sim/{leg}_foot_wrench"], m.foot_wrench_contact[leg], t)
            _fill_wrench(self.wrenches[f"/sim/{leg}_ankle_wrench"], m.foot_wrench_ankle[leg], t)
        self.zmp.header.stamp = t
        p = self.zmp.point
        p.x, p.y, p.z = (float(v) for v in m.zmp_in_world_m)
        _fill_odometry(self.odometry, m, t)


def _fill_wrench(msg: WrenchStamped, w: np.ndarray, t: Time) -> None:
    msg.header.stamp = t
    f, tq = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, tq.x, tq.y, tq.z = (float(v) for v in w)


def _fill_odometry(msg: Odometry, m, t: Time) -> None:
    msg.header.stamp = t
    p, r = m.pelvis_pos_in_world_m, m.pelvis_rot_in_world
    pos = msg.pose.pose.position
    pos.x, pos.y, pos.z = (float(v) for v in p)
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in quat_xyzw_from_rot(r))
    v = r.T @ m.pelvis_lin_vel_in_world_m_s
    w = r.T @ m.pelvis_ang_vel_in_world_rad_s
    tl, ta = msg.twist.twist.linear, msg.twist.twist.angular
    tl.x, tl.y, tl.z = (float(c) for c in v)
    ta.x, ta.y, ta.z = (float(c) for c in w)


def status_msg(t: Time, level: int, message: str, values: dict) -> DiagnosticArray:
    """One DiagnosticStatus `archie_sim/sim_node`; values are written as strings."""
    st = DiagnosticStatus(level=bytes([level]), name="archie_sim/sim_node", hardware_id="archie_pybullet",
                          message=message)
    st.values = [KeyValue(key=k, value=_fmt(v)) for k, v in values.items()]
    arr = DiagnosticArray()
    arr.header.stamp = t
    arr.status = [st]
    return arr


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.6g}"
    return str(v)
