"""torque_node's messages of mode stabilized: the measurements it reads (to plain values, checked)
and the archie_msgs/BalanceState it publishes (`balance_state_msg`: the message;
`BalanceStateTemplates`: the same message as serialized CDR, what the node publishes per tick)."""
from __future__ import annotations

import numpy as np
from archie_control.controller import SensorReadings, pelvis_attitude_from_imu
from archie_description.frames import matrix_from_quat_xyzw, quat_xyzw_from_matrix
from archie_interfaces import cdr_template as cdr
from archie_interfaces.ros_common import reorder_joints
from archie_interfaces.stamps import to_time_msg
from archie_interfaces.vocabulary import WORLD_FRAME
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from std_msgs.msg import Header


def _finite(field: str, values) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{field}: non-finite value {a.tolist()}")
    return a


def parse_joint_states(msg, joint_names) -> tuple[np.ndarray, np.ndarray]:
    """(q, qd) in model order from a sensor_msgs/JointState; ValueError on wrong names, counts or NaN."""
    return (reorder_joints(msg.name, msg.position, joint_names, "position"),
            reorder_joints(msg.name, msg.velocity, joint_names, "velocity"))


def parse_imu(msg) -> tuple[np.ndarray, np.ndarray]:
    """(imu_link rotation in world, angular velocity in imu_link axes) of a sensor_msgs/Imu."""
    o, w = msg.orientation, msg.angular_velocity
    try:
        rot = matrix_from_quat_xyzw([o.x, o.y, o.z, o.w], tolerance=1e-3)
    except ValueError as exc:
        raise ValueError(f"orientation: {exc}") from None
    return rot, _finite("angular_velocity", [w.x, w.y, w.z])


def parse_ankle_wrench(msg) -> np.ndarray:
    """(Fx, Fy, Fz, Mx, My, Mz) of a geometry_msgs/WrenchStamped."""
    f, t = msg.wrench.force, msg.wrench.torque
    return _finite("wrench", [f.x, f.y, f.z, t.x, t.y, t.z])


def sensor_readings(stamp_ns: int, parts: dict, imu_rot_in_pelvis) -> SensorReadings:
    """The controller's input from the parsed parts of one tick (joint_states, imu, left, right)."""
    (q, qd), (imu_rot, gyro) = parts["joint_states"], parts["imu"]
    rot, omega = pelvis_attitude_from_imu(imu_rot, gyro, imu_rot_in_pelvis)
    return SensorReadings(stamp_ns, q, qd, rot, omega, {"left": parts["left"], "right": parts["right"]})


def _point(v) -> Point:
    return Point(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _vector(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def balance_state_msg(stamp_ns: int, est, cor):
    """archie_msgs/BalanceState of one tick (estimate, correction); nothing non-finite in it."""
    from archie_msgs.msg import BalanceState
    qx, qy, qz, qw = quat_xyzw_from_matrix(est.pelvis_rot_in_world)
    zmp = est.zmp_in_world_m
    valid = bool(np.all(np.isfinite(zmp)))
    return BalanceState(
        header=Header(stamp=to_time_msg(stamp_ns), frame_id=WORLD_FRAME),
        pelvis_pose=Pose(position=_point(est.pelvis_pos_in_world_m), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)),
        pelvis_velocity=_vector(est.pelvis_vel_in_world_m_s), com=_point(est.com_in_world_m),
        com_velocity=_vector(est.com_vel_in_world_m_s),
        dcm=_point(est.dcm_in_world_m), dcm_reference=_point(cor.dcm_ref_in_world_m), omega0=float(est.omega0_rad_s),
        zmp_measured_valid=valid, zmp_measured=_point(zmp if valid else np.zeros(3)),
        zmp_desired=_point(cor.zmp_desired_in_world_m), left_contact=bool(est.contact["left"]),
        right_contact=bool(est.contact["right"]), left_normal_force=float(est.normal_force_n["left"]),
        right_normal_force=float(est.normal_force_n["right"]),
        ankle_offset=[float(x) for x in (*cor.ankle_offset_rad["left"], *cor.ankle_offset_rad["right"])],
        hip_offset=[float(x) for x in cor.hip_offset_rad])


# the float fields of BalanceState in the order BalanceStateTemplates.encode writes them
_BALANCE_FLOATS = (*(f"pelvis_pose.position.{c}" for c in "xyz"), *(f"pelvis_pose.orientation.{c}" for c in "xyzw"),
                   *(f"{v}.{c}" for v in ("pelvis_velocity", "com", "com_velocity", "dcm", "dcm_reference")
                     for c in "xyz"),
                   "omega0", *(f"{v}.{c}" for v in ("zmp_measured", "zmp_desired") for c in "xyz"),
                   "left_normal_force", "right_normal_force", ("ankle_offset", 4), ("hip_offset", 2))


class BalanceStateTemplates:
    """archie_msgs/BalanceState as serialized CDR (archie_interfaces.cdr_template): one template
    per value of the three bools (zmp_measured_valid, left_contact, right_contact), the stamp and
    the floats written in place. The bytes decode to `balance_state_msg`'s message."""

    def __init__(self):
        from itertools import product

        from archie_msgs.msg import BalanceState
        self.templates = {}
        for valid, left, right in product((False, True), repeat=3):
            msg = BalanceState(header=Header(frame_id=WORLD_FRAME), zmp_measured_valid=valid, left_contact=left,
                               right_contact=right, ankle_offset=[0.0] * 4, hip_offset=[0.0] * 2)
            self.templates[valid, left, right] = cdr.CdrTemplate(msg, _BALANCE_FLOATS)

    def encode(self, stamp_ns: int, est, cor) -> bytes:
        """The serialized BalanceState of one tick (estimate, correction); nothing non-finite in it."""
        zmp = est.zmp_in_world_m.tolist()
        valid = all(v == v and abs(v) != float("inf") for v in zmp)
        values = [*est.pelvis_pos_in_world_m.tolist(), *quat_xyzw_from_matrix(est.pelvis_rot_in_world).tolist(),
                  *est.pelvis_vel_in_world_m_s.tolist(), *est.com_in_world_m.tolist(),
                  *est.com_vel_in_world_m_s.tolist(), *est.dcm_in_world_m.tolist(),
                  *cor.dcm_ref_in_world_m.tolist(), float(est.omega0_rad_s), *(zmp if valid else (0.0, 0.0, 0.0)),
                  *cor.zmp_desired_in_world_m.tolist(), float(est.normal_force_n["left"]),
                  float(est.normal_force_n["right"]), *cor.ankle_offset_rad["left"], *cor.ankle_offset_rad["right"],
                  *cor.hip_offset_rad]
        key = (valid, bool(est.contact["left"]), bool(est.contact["right"]))
        return self.templates[key].encode(stamp_ns, values)
