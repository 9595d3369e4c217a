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
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from archie_description.frames import quat_xyzw_from_matrix
from archie_interfaces import topics
from archie_interfaces.stamps import to_time_msg
from archie_interfaces.vocabulary import LEGS, PELVIS_FRAME, WORLD_FRAME, sole_frame


def clock_msg(time_ns: int) -> Clock:
    return Clock(clock=to_time_msg(time_ns))


class MeasurementMessages:
    """The measurement messages of one tick, serialized (`encode`: {topic name: CDR bytes})
    into templates (archie_interfaces.cdr_template: no Python -> C conversion per publish).
    Covariances stay zero (unknown)."""

    TOPICS = tuple(t.name for t in (
        topics.CLOCK, topics.JOINT_STATES,
        *(t[leg] for leg in LEGS for t in (topics.SIM_FOOT_WRENCH, topics.SIM_ANKLE_WRENCH)),
        topics.SIM_ZMP, topics.SIM_PELVIS_ODOMETRY))

    def __init__(self, joint_names):
        from archie_interfaces import cdr_template as cdr

        odometry = Odometry()
        odometry.header.frame_id = WORLD_FRAME
        odometry.child_frame_id = PELVIS_FRAME
        self._cdr = {
            topics.CLOCK.name: cdr.CdrTemplate(Clock(), [], stamp_field="clock"),
            topics.JOINT_STATES.name: cdr.joint_state_template(joint_names),
            **{t[leg].name: cdr.wrench_stamped_template(sole_frame(leg))
               for leg in LEGS for t in (topics.SIM_FOOT_WRENCH, topics.SIM_ANKLE_WRENCH)},
            topics.SIM_ZMP.name: cdr.point_stamped_template(WORLD_FRAME),
            topics.SIM_PELVIS_ODOMETRY.name: cdr.CdrTemplate(odometry, [
                *(f"pose.pose.position.{c}" for c in "xyz"), *(f"pose.pose.orientation.{c}" for c in "xyzw"),
                *(f"twist.twist.linear.{c}" for c in "xyz"), *(f"twist.twist.angular.{c}" for c in "xyz")]),
        }

    def encode(self, m) -> dict[str, bytes]:
        """{topic name: serialized message} of SimMeasurement `m`, /clock first (as TOPICS)."""
        t, cdr = m.time_ns, self._cdr
        out = {topics.CLOCK.name: cdr[topics.CLOCK.name].encode(t),
               topics.JOINT_STATES.name: cdr[topics.JOINT_STATES.name].encode(
                   t, np.concatenate([m.q_rad, m.qd_rad_s, m.tau_applied_nm]).tolist())}
        for leg in LEGS:
            for topic, w in ((topics.SIM_FOOT_WRENCH[leg], m.foot_wrench_contact[leg]),
                             (topics.SIM_ANKLE_WRENCH[leg], m.foot_wrench_ankle[leg])):
                out[topic.name] = cdr[topic.name].encode(t, np.asarray(w, dtype=float).tolist())
        out[topics.SIM_ZMP.name] = cdr[topics.SIM_ZMP.name].encode(t, np.asarray(m.zmp_in_world_m, dtype=float).tolist())
        out[topics.SIM_PELVIS_ODOMETRY.name] = cdr[topics.SIM_PELVIS_ODOMETRY.name].encode(t, _odometry_values(m))
        return out


def _odometry_values(m) -> list[float]:
    """Pelvis position (world, m), orientation (x, y, z, w), linear (m/s) and angular (rad/s)
    velocity expressed in the pelvis frame: the float fields of nav_msgs/Odometry in order."""
    r = m.pelvis_rot_in_world
    return np.concatenate([m.pelvis_pos_in_world_m, quat_xyzw_from_matrix(r), r.T @ m.pelvis_lin_vel_in_world_m_s,
                           r.T @ m.pelvis_ang_vel_in_world_rad_s]).tolist()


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


def applied_push_msg(t_ns: int, push, started: bool):
    """/sim/applied_push: the push's force (world axes) and its moment about the link origin
    (point_m taken in world axes: exact for the default point, the origin); zeros at its end."""
    from geometry_msgs.msg import WrenchStamped

    from archie_interfaces.stamps import to_time_msg
    msg = WrenchStamped()
    msg.header.stamp = to_time_msg(t_ns)
    msg.header.frame_id = push.link
    if started:
        f, r = push.force_n, push.point_m
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = f
        msg.wrench.torque.x = r[1] * f[2] - r[2] * f[1]
        msg.wrench.torque.y = r[2] * f[0] - r[0] * f[2]
        msg.wrench.torque.z = r[0] * f[1] - r[1] * f[0]
    return msg
