"""Servo model of the hardware stand-in: a clamped PD with feedforward, per physics step.

tau = clamp(Kp (q_ref - q) + Kd (qd_ref - qd) + tau_ff, -tau_max, +tau_max)   [N m]

Within a control tick the position reference moves with the commanded velocity
(q_ref(t_k + s) = q_ref + qd_ref s), so the servo tracks a moving reference between commands.
Gains are given per joint type (hip_roll .. ankle_roll) and expanded to the model joint order.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np


def per_joint(joint_names: Sequence[str], by_type: Mapping[str, float]) -> np.ndarray:
    """Values per joint (model order) from a mapping joint type -> value ('left_knee' -> 'knee')."""
    out = []
    for name in joint_names:
        jtype = name.split("_", 1)[1]
        if jtype not in by_type:
            raise ValueError(f"no value for joint type {jtype!r} (joint {name})")
        out.append(float(by_type[jtype]))
    return np.array(out)


def servo_torque_nm(q_ref_rad: np.ndarray, qd_ref_rad_s: np.ndarray, tau_ff_nm: np.ndarray,
                    q_rad: np.ndarray, qd_rad_s: np.ndarray, kp_nm_per_rad: np.ndarray,
                    kd_nms_per_rad: np.ndarray, tau_max_nm: np.ndarray) -> np.ndarray:
    """The clamped PD + feedforward torque (N m), all arrays in model joint order. NaN-safe: a
    joint whose torque is not finite (a NaN in its reference or state; inf - inf) gets 0 N m,
    never a NaN into the physics (the simulator ends such a run: a non-finite state is a fault)."""
    with np.errstate(invalid="ignore", over="ignore"):
        tau = kp_nm_per_rad * (q_ref_rad - q_rad) + kd_nms_per_rad * (qd_ref_rad_s - qd_rad_s) + tau_ff_nm
        tau = np.minimum(np.maximum(tau, -tau_max_nm), tau_max_nm)  # +-inf -> the limit
    return np.where(np.isnan(tau), 0.0, tau)
