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


def joint_states_values(names, position, velocity, joint_names) -> tuple[np.ndarray, np.ndarray]:
    """(q, qd) in model order of a JointState's names, positions and velocities; ValueError on
    wrong names, counts or NaN."""
    return (reorder_joints(names, position, joint_names, "position"),
            reorder_joints(names, velocity, joint_names, "velocity"))


def imu_values(quat_xyzw, gyro) -> tuple[np.ndarray, np.ndarray]:
    """(imu_link rotation in world, angular velocity in imu_link axes) of an Imu's orientation
    (x, y, z, w) and angular velocity; ValueError on a quaternion off unit norm or NaN."""
    try:
        rot = matrix_from_quat_xyzw(list(quat_xyzw), tolerance=1e-3)
    except ValueError as exc:
        raise ValueError(f"orientation: {exc}") from None
    return rot, _finite("angular_velocity", list(gyro))


def wrench_values(values) -> np.ndarray:
    """(Fx, Fy, Fz, Mx, My, Mz) of a WrenchStamped, checked finite."""
    return _finite("wrench", list(values))


def parse_joint_states(msg, joint_names) -> tuple[np.ndarray, np.ndarray]:
    """joint_states_values of a sensor_msgs/JointState."""
    return joint_states_values(msg.name, msg.position, msg.velocity, joint_names)


def parse_imu(msg) -> tuple[np.ndarray, np.ndarray]:
    """imu_values of a sensor_msgs/Imu."""
    o, w = msg.orientation, msg.angular_velocity
    return imu_values((o.x, o.y, o.z, o.w), (w.x, w.y, w.z))


def parse_ankle_wrench(msg) -> np.ndarray:
    """wrench_values of a geometry_msgs/WrenchStamped."""
    f, t = msg.wrench.force, msg.wrench.torque
    return wrench_values((f.x, f.y, f.z, t.x, t.y, t.z))


def parse_measurement_cdr(part: str, data: bytes, joint_names) -> tuple[int, object]:
    """(stamp ns, checked value) of a serialized measurement of the torque node (`part`:
    joint_states, imu, left, right), read from its CDR (measurement_cdr), else from rclpy's
    deserialization. ValueError (from the checks) names the bad field."""
    from . import measurement_cdr as mc
    try:
        if part == "joint_states":
            stamp, names, position, velocity = mc.joint_state(data)
            return stamp, joint_states_values(names, position, velocity, joint_names)
        if part == "imu":
            stamp, quat, gyro = mc.imu(data)
            return stamp, imu_values(quat, gyro)
        stamp, values = mc.wrench_stamped(data)
        return stamp, wrench_values(values)
    except mc.CdrError:  # not the CDR layout measurement_cdr reads: what rclpy makes of it
        return _parse_message(part, data, joint_names)


def _parse_message(part: str, data: bytes, joint_names) -> tuple[int, object]:
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import Imu, JointState
    from archie_interfaces.stamps import from_time_msg
    msg = deserialize_message(data, {"joint_states": JointState, "imu": Imu}.get(part, WrenchStamped))
    stamp = from_time_msg(msg.header.stamp)
    if part == "joint_states":
        return stamp, parse_joint_states(msg, joint_names)
    return stamp, parse_imu(msg) if part == "imu" else parse_ankle_wrench(msg)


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
