"""Foot wrenches, centres of pressure and the ZMP from the simulator's measurements (numpy only).

Convention (docs/interfaces.md): a foot wrench is the wrench the ground exerts on the foot,
reduced to the sole origin and expressed in the sole frame: (force_n[3], moment_nm[3]).

- Contact points: each point c at p_c (world) carries f_c = f_n n + f_t1 t1 + f_t2 t2 (normal
  force along the ground normal plus both lateral friction forces). Reduced to the sole origin o:
  F = R^T sum f_c,  M = R^T sum (p_c - o) x f_c.
- Ankle F/T sensor on the ankle_roll joint: pybullet gives the wrench the parent (ankle link)
  exerts on the child (foot) at the joint frame, in that frame. We publish its opposite (the
  wrench the foot puts on the leg), moved to the sole origin and expressed in the sole frame,
  so that for a foot at rest: ankle wrench = contact wrench + foot weight wrench
  (Newton-Euler of the foot; `foot_weight_wrench_in_sole` gives the last term).
- CoP of one foot (sole frame, on the sole plane): x = -M_y / F_z, y = M_x / F_z.
- ZMP (world, ground plane z = 0): sum the foot wrenches at the world origin, then
  x = -M_y / F_z, y = M_x / F_z (for a flat ground the ZMP is the total CoP).
"""
from __future__ import annotations

import numpy as np

from .sim_frames import cross3, sum_cross3


def contact_points_to_world_forces(points) -> tuple[np.ndarray, np.ndarray]:
    """(positions_on_ground_m (N,3), forces_on_robot_n (N,3)) from pybullet getContactPoints tuples.

    Tuple fields used: 6 positionOnB, 7 contactNormalOnB (from B to A), 9 normalForce,
    10 lateralFriction1, 11 lateralFrictionDir1, 12 lateralFriction2, 13 lateralFrictionDir2.
    With bodyA = robot and bodyB = ground, the force on the robot is
    f_n n + f_1 d_1 + f_2 d_2.
    """
    if not points:
        return np.zeros((0, 3)), np.zeros((0, 3))
    arr = np.array([(c[6], c[7], c[11], c[13]) for c in points], dtype=float)  # (N, 4, 3)
    mags = np.array([(c[9], c[10], c[12]) for c in points], dtype=float)  # (N, 3)
    forces = arr[:, 1] * mags[:, 0:1] + arr[:, 2] * mags[:, 1:2] + arr[:, 3] * mags[:, 2:3]
    return arr[:, 0], forces


def contact_wrench_in_frame(points, origin_m, r_world_frame: np.ndarray) -> np.ndarray:
    """The wrench of pybullet contact points (bodyA = robot, bodyB = ground) on the robot, at
    `origin_m`, in the frame with rotation R: same result as contact_points_to_world_forces +
    wrench_at_point_in_frame, in plain floats (a control tick has few points; numpy per point
    would cost more than the physics)."""
    fx = fy = fz = mx = my = mz = 0.0
    ox, oy, oz = float(origin_m[0]), float(origin_m[1]), float(origin_m[2])
    for c in points:
        n, d1, d2 = c[7], c[11], c[13]
        fn, f1, f2 = c[9], c[10], c[12]
        px, py, pz = c[6][0] - ox, c[6][1] - oy, c[6][2] - oz
        cx = fn * n[0] + f1 * d1[0] + f2 * d2[0]
        cy = fn * n[1] + f1 * d1[1] + f2 * d2[1]
        cz = fn * n[2] + f1 * d1[2] + f2 * d2[2]
        fx, fy, fz = fx + cx, fy + cy, fz + cz
        mx, my, mz = mx + py * cz - pz * cy, my + pz * cx - px * cz, mz + px * cy - py * cx
    rt = r_world_frame.T
    return np.concatenate([rt @ np.array([fx, fy, fz]), rt @ np.array([mx, my, mz])])


def wrench_at_point_in_frame(positions_m: np.ndarray, forces_n: np.ndarray, origin_m: np.ndarray,
                             r_world_frame: np.ndarray) -> np.ndarray:
    """Sum of point forces (world) as a 6-vector (F, M) at `origin_m`, in the frame with rotation R."""
    if len(forces_n) == 0:
        return np.zeros(6)
    f = forces_n.sum(axis=0)
    m = sum_cross3(positions_m - origin_m, forces_n)
    return np.concatenate([r_world_frame.T @ f, r_world_frame.T @ m])


def transform_wrench(wrench_in_a: np.ndarray, p_a_in_b_m: np.ndarray, r_b_a: np.ndarray) -> np.ndarray:
    """Wrench (F, M) at the origin of frame a, in a -> the same wrench at the origin of b, in b.

    p_a_in_b_m: origin of a in b; r_b_a: rotation from a to b. M_b = R M_a + p x (R F_a).
    """
    f = r_b_a @ wrench_in_a[:3]
    m = r_b_a @ wrench_in_a[3:] + cross3(p_a_in_b_m, f)
    return np.concatenate([f, m])


def ankle_sensor_to_sole(reaction_in_joint: np.ndarray, joint_pos_m: np.ndarray, r_world_joint: np.ndarray,
                         sole_pos_m: np.ndarray, r_world_sole: np.ndarray) -> np.ndarray:
    """Wrench the foot exerts on the leg at the ankle, reduced to the sole origin, in the sole frame.

    reaction_in_joint: pybullet jointReactionForces (force on the child from the parent, at the
    joint frame, in the joint frame; JOINT_FEEDBACK_IN_JOINT_FRAME).
    """
    r_sole_joint = r_world_sole.T @ r_world_joint
    p_joint_in_sole = r_world_sole.T @ (np.asarray(joint_pos_m) - np.asarray(sole_pos_m))
    return -transform_wrench(np.asarray(reaction_in_joint, dtype=float), p_joint_in_sole, r_sole_joint)


def foot_weight_wrench_in_sole(mass_kg: float, com_in_sole_m: np.ndarray, r_world_sole: np.ndarray,
                               gravity_m_s2: float) -> np.ndarray:
    """Wrench of the foot's own weight at the sole origin, in the sole frame."""
    f = r_world_sole.T @ np.array([0.0, 0.0, -mass_kg * gravity_m_s2])
    return np.concatenate([f, cross3(com_in_sole_m, f)])


def cop_in_sole_m(wrench: np.ndarray, min_normal_force_n: float) -> np.ndarray:
    """Centre of pressure on the sole plane (sole frame, z = 0); NaN if F_z < min_normal_force_n."""
    fz = wrench[2]
    if fz < min_normal_force_n:
        return np.full(3, np.nan)
    return np.array([-wrench[4] / fz, wrench[3] / fz, 0.0])


def zmp_in_world_m(sole_wrenches, sole_poses, min_normal_force_n: float) -> np.ndarray:
    """ZMP on the ground plane z = 0 from the foot wrenches (sole frame) and sole poses (p, R)."""
    total = np.zeros(6)
    for w, (p, r) in zip(sole_wrenches, sole_poses):
        total += transform_wrench(w, np.asarray(p), r)  # at world origin, world axes
    fz = total[2]
    if fz < min_normal_force_n:
        return np.full(3, np.nan)
    return np.array([-total[4] / fz, total[3] / fz, 0.0])


def point_in_sole(cop_in_sole: np.ndarray, half_length_m: float, half_width_m: float) -> bool:
    """True if a CoP (sole frame) lies inside the sole rectangle."""
    return bool(abs(cop_in_sole[0]) <= half_length_m and abs(cop_in_sole[1]) <= half_width_m)
