"""Frame helpers for the simulator (rotations: archie_description.frames).

Quaternions are (x, y, z, w) as pybullet and ROS use them. Poses are (position_m, R 3x3).
pybullet reports a body's base at its *inertial* (CoM) frame; `link_pose_from_inertial` and
`link_twist_from_inertial` convert to the URDF link frame (the `pelvis` frame of the contract).
"""
from __future__ import annotations

import numpy as np

from archie_description.frames import matrix_from_quat_xyzw, quat_xyzw_from_matrix


def cross3(a, b) -> np.ndarray:
    """a x b for two 3-vectors (np.cross costs ~50 us per call on small arrays; this ~2 us)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def sum_cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """sum_i a_i x b_i for (N, 3) arrays."""
    return np.array([(a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]).sum(), (a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]).sum(),
                     (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum()])


def link_pose_from_inertial(com_pos_m, com_quat_xyzw, local_inertial_pos_m, local_inertial_quat_xyzw):
    """URDF link frame (position, R) from the inertial frame pose and the link's inertial offset.

    T_world_com = T_world_link * T_link_com  =>  T_world_link = T_world_com * inv(T_link_com).
    """
    r_world_com = matrix_from_quat_xyzw(com_quat_xyzw)
    if tuple(local_inertial_quat_xyzw) == (0.0, 0.0, 0.0, 1.0):
        r_world_link = r_world_com
    else:
        r_world_link = r_world_com @ matrix_from_quat_xyzw(local_inertial_quat_xyzw).T
    p_world_link = np.asarray(com_pos_m, dtype=float) - r_world_link @ np.asarray(local_inertial_pos_m, dtype=float)
    return p_world_link, r_world_link


def inertial_pose_from_link(link_pos_m, r_world_link, local_inertial_pos_m, local_inertial_quat_xyzw):
    """Inertial frame (position, quaternion xyzw) from the URDF link frame pose."""
    r_link_com = matrix_from_quat_xyzw(local_inertial_quat_xyzw)
    p = np.asarray(link_pos_m, dtype=float) + r_world_link @ np.asarray(local_inertial_pos_m, dtype=float)
    return p, quat_xyzw_from_matrix(r_world_link @ r_link_com)


def link_twist_from_inertial(com_lin_vel_m_s, ang_vel_rad_s, com_pos_m, link_pos_m):
    """Linear velocity of the link origin (world): v_link = v_com + w x (p_link - p_com)."""
    w = np.asarray(ang_vel_rad_s, dtype=float)
    return np.asarray(com_lin_vel_m_s, dtype=float) + cross3(w, np.asarray(link_pos_m) - np.asarray(com_pos_m)), w


def tilt_rad(r_world_link: np.ndarray) -> float:
    """Angle between the link's z axis and the world z axis (rad)."""
    return float(np.arccos(np.clip(r_world_link[2, 2], -1.0, 1.0)))
