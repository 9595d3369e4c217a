"""Smooth synthetic motions for tests and benchmarks (independent of archie_gait).

Task space: pelvis position (upright), sole positions (flat, no yaw) in `world`. Joint
angles by the analytic leg IK (hip roll/pitch axes intersect, ankle pitch/roll axes
intersect), joint rates by 5-point central differences of the IK along the motion, so in
double support both soles stay fixed to O(h^4) and the closed chain is consistent.
Every task-space curve is a chain of C-infinity smooth steps, flat (all derivatives zero) at
its knots, so the whole motion is smooth, the difference stencils stay accurate across the
knots, and the torques are continuous unless the contact split is not.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from archie_description.model import LEGS, ArchieModel


def leg_ik(model: ArchieModel, ankle_from_hip_m: np.ndarray) -> np.ndarray:
    """(hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll) rad for an upright pelvis and a flat
    foot, from the ankle centre relative to the hip centre (pelvis axes), (..., 3) -> (..., 5)."""
    v = np.asarray(ankle_from_hip_m, dtype=float)
    lt, ls = model.thigh_length_m, model.shank_length_m
    hip_roll = np.arctan2(v[..., 1], -v[..., 2])
    down = np.hypot(v[..., 1], v[..., 2])
    dist2 = v[..., 0] ** 2 + down ** 2
    cos_knee = (dist2 - lt ** 2 - ls ** 2) / (2 * lt * ls)
    if np.any(cos_knee > 1.0) or np.any(cos_knee < -1.0):
        raise ValueError("leg_ik: target out of reach")
    knee = np.arccos(cos_knee)
    beta_u = np.arctan2(-v[..., 0], down)
    beta_w = np.arctan2(ls * np.sin(knee), lt + ls * np.cos(knee))
    hip_pitch = beta_u - beta_w
    return np.stack([hip_roll, hip_pitch, knee, -(hip_pitch + knee), -hip_roll], axis=-1)


def joints_from_task(model: ArchieModel, pelvis_m: np.ndarray, soles_m: dict[str, np.ndarray]) -> np.ndarray:
    """Model-order joint angles (..., 10) for pelvis positions (..., 3) and sole positions."""
    q = np.zeros(np.shape(pelvis_m)[:-1] + (10,))
    for leg, side in zip(LEGS, (1.0, -1.0)):
        hip = pelvis_m + np.array([0.0, side * model.hip_width_m / 2, 0.0])
        ankle = soles_m[leg] + np.array([0.0, 0.0, model.ankle_height_m])
        q[..., model.leg_joint_indices(leg)] = leg_ik(model, ankle - hip)
    return q


def smooth_step(tau) -> np.ndarray:
    """C-infinity step 0 -> 1 on [0, 1], every derivative zero at both ends:
    e(tau) / (e(tau) + e(1 - tau)), e(x) = exp(-1/x)."""
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    with np.errstate(divide="ignore"):
        a = np.where(tau > 0, np.exp(-1.0 / np.where(tau > 0, tau, 1.0)), 0.0)
        b = np.where(tau < 1, np.exp(-1.0 / np.where(tau < 1, 1.0 - tau, 1.0)), 0.0)
    return a / (a + b)


def smooth_path(knots_s, values) -> Callable[[np.ndarray], np.ndarray]:
    """x(t) through (t_k, x_k), a smooth step between knots, all derivatives zero at knots."""
    knots = np.asarray(knots_s, dtype=float)
    vals = np.asarray(values, dtype=float)

    def path(t):
        t = np.asarray(t, dtype=float)
        k = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
        tau = np.clip((t - knots[k]) / (knots[k + 1] - knots[k]), 0.0, 1.0)
        s = smooth_step(tau)
        return vals[k] + s[..., None] * (vals[k + 1] - vals[k])
    return path


def bump(t, t0: float, t1: float, height: float) -> np.ndarray:
    """Smooth rise to `height` at mid-interval and back to 0 at t1, zero outside [t0, t1]."""
    tau = np.clip((np.asarray(t, dtype=float) - t0) / (t1 - t0), 0.0, 1.0)
    return height * smooth_step(2 * np.minimum(tau, 1 - tau))


@dataclass
class Motion:
    """A sampled motion: t_s (N,), q/qd/qdd (N,10) model order, phase (N,) strings,
    pelvis_in_world (N,4,4), soles_in_world_m {leg: (N,3)}."""

    t_s: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    phase: np.ndarray
    pelvis_in_world: np.ndarray
    soles_in_world_m: dict


def sample_motion(model: ArchieModel, t_s: np.ndarray, pelvis: Callable, soles: dict[str, Callable],
                  phase: Callable, h_s: float = 1e-3) -> Motion:
    """Sample the task-space motion; qd, qdd by 5-point differences (step h_s) of the IK."""
    def q_at(t):
        return joints_from_task(model, pelvis(t), {leg: f(t) for leg, f in soles.items()})
    qs = [q_at(t_s + k * h_s) for k in (-2, -1, 0, 1, 2)]
    qd = (qs[0] - 8 * qs[1] + 8 * qs[3] - qs[4]) / (12 * h_s)
    qdd = (-qs[0] + 16 * qs[1] - 30 * qs[2] + 16 * qs[3] - qs[4]) / (12 * h_s ** 2)
    pose = np.broadcast_to(np.eye(4), (len(t_s), 4, 4)).copy()
    pose[:, :3, 3] = pelvis(t_s)
    return Motion(t_s, qs[2], qd, qdd, np.array([phase(t) for t in t_s], dtype=object), pose,
                  {leg: f(t_s) for leg, f in soles.items()})


def shift_and_step(model: ArchieModel, dt_s: float = 0.005, step_m: float = 0.10, lift_m: float = 0.03,
                   pelvis_drop_m: float = 0.02, shift_s: float = 1.5, swing_s: float = 0.8) -> Motion:
    """Double support -> left stance -> double support -> right stance -> double support.

    The pelvis shifts over the left sole, the right foot steps `step_m` forward, the pelvis
    shifts over the right sole, the left foot lifts and sets down in place. The pelvis
    targets put the static CoM over each sole centre, so the ZMP enters the next stance sole
    before the foot lifts; the pelvis shifts overlap the switches (the body is moving there).
    """
    sole0 = model.nominal_sole_positions_in_world_m()
    z = model.nominal_pelvis_height_m - pelvis_drop_m
    t1, t2 = shift_s, shift_s + swing_s
    t3, t4 = t2 + shift_s, t2 + shift_s + swing_s
    t_end = t4 + 0.5
    right_landing = sole0["right"] + np.array([step_m, 0.0, 0.0])
    com_offset = _static_com_offset(model, z)
    over_left = sole0["left"][:2] - com_offset
    over_right = right_landing[:2] - com_offset
    lead = 0.25 * swing_s  # the pelvis is still moving at every phase switch
    pelvis_xy = smooth_path([0.0, t1 + lead, t2 - lead, t3 + lead, t4 - lead, t_end + 0.5],
                            [[0.0, 0.0], over_left, over_left, over_right, over_right, (over_left + over_right) / 2])
    right_x = smooth_path([0.0, t1, t2, t_end], [[sole0["right"][0]], [sole0["right"][0]],
                                                  [right_landing[0]], [right_landing[0]]])

    def pelvis(t):
        xy = pelvis_xy(t)
        return np.concatenate([xy, np.full(xy.shape[:-1] + (1,), z)], axis=-1)

    def left(t):
        t = np.asarray(t, dtype=float)
        p = np.broadcast_to(sole0["left"], t.shape + (3,)).copy()
        p[..., 2] = bump(t, t3, t4, lift_m)
        return p

    def right(t):
        t = np.asarray(t, dtype=float)
        p = np.broadcast_to(sole0["right"], t.shape + (3,)).copy()
        p[..., 0] = right_x(t)[..., 0]
        p[..., 2] = bump(t, t1, t2, lift_m)
        return p

    def phase(t):
        if t1 < t < t2:
            return "left_stance"
        if t3 < t < t4:
            return "right_stance"
        return "double_support"

    t_s = np.arange(0.0, t_end + dt_s / 2, dt_s)
    return sample_motion(model, t_s, pelvis, {"left": left, "right": right}, phase)


def _static_com_offset(model: ArchieModel, pelvis_height_m: float) -> np.ndarray:
    """Horizontal CoM - pelvis offset (m) of the upright posture with feet under the hips."""
    from .solver import InverseDynamics
    sole0 = model.nominal_sole_positions_in_world_m()
    pelvis = np.array([0.0, 0.0, pelvis_height_m])
    q = joints_from_task(model, pelvis, sole0)
    res = InverseDynamics(model).sample(q, np.zeros(10), np.zeros(10), "left_stance")
    zmp_world = res.zmp_m[0, :2] + sole0["left"][:2]  # static ZMP = CoM ground projection
    return zmp_world - pelvis[:2]
