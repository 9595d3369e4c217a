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


def joint_state_msg(m, joint_names, t: Time) -> JointState:
    msg = JointState()
    msg.header.stamp = t
    msg.name = list(joint_names)
    msg.position = m.q_rad.tolist()
    msg.velocity = m.qd_rad_s.tolist()
    msg.effort = m.tau_applied_nm.tolist()
    return msg


def wrench_msg(w: np.ndarray, frame_id: str, t: Time) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp = t
    msg.header.frame_id = frame_id
    f, tq = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, tq.x, tq.y, tq.z = (float(v) for v in w)
    return msg


def foot_wrench_msgs(m, t: Time) -> dict:
    """{topic: WrenchStamped} for /sim/<leg>_foot_wrench and /sim/<leg>_ankle_wrench."""
    out = {}
    for leg in LEGS:
        out[f"/sim/{leg}_foot_wrench"] = wrench_msg(m.foot_wrench_contact[leg], f"{leg}_sole", t)
        out[f"/sim/{leg}_ankle_wrench"] = wrench_msg(m.foot_wrench_ankle[leg], f"{leg}_sole", t)
    return out


def zmp_msg(m, t: Time) -> PointStamped:
    msg = PointStamped()
    msg.header.stamp = t
    msg.header.frame_id = "world"
    msg.point.x, msg.point.y, msg.point.z = (float(v) for v in m.zmp_in_world_m)
    return msg


def odometry_msg(m, t: Time) -> Odometry:
    msg = Odometry()
    msg.header.stamp = t
    msg.header.frame_id = "world"
    msg.child_frame_id = "pelvis"
    p, r = m.pelvis_pos_in_world_m, m.pelvis_rot_in_world
    msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = (float(v) for v in p)
    q = quat_xyzw_from_rot(r)
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in q)
    v = r.T @ m.pelvis_lin_vel_in_world_m_s
    w = r.T @ m.pelvis_ang_vel_in_world_rad_s
    tl, ta = msg.twist.twist.linear, msg.twist.twist.angular
    tl.x, tl.y, tl.z = (float(c) for c in v)
    ta.x, ta.y, ta.z = (float(c) for c in w)
    return msg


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
