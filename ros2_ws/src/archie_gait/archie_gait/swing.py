"""Sole trajectories in world: quintic horizontal travel and a lift profile, foot flat.

Horizontal: x(s) = x0 + (x1 - x0) (10 s^3 - 15 s^4 + 6 s^5); vertical:
z(s) = h 64 s^3 (1 - s)^3 (peak h at s = 1/2). Both have zero velocity and acceleration
at lift-off (s = 0) and touchdown (s = 1), s = (t - t_liftoff) / T_single_support.
"""
from __future__ import annotations

import numpy as np

from .footsteps import Segment, smoothstep5


def lift_profile(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """64 s^3 (1-s)^3 (peak 1 at s = 1/2) and its first two derivatives in s."""
    s = np.clip(s, 0.0, 1.0)
    u = s * (1 - s)
    du = 1 - 2 * s
    return 64 * u ** 3, 192 * u ** 2 * du, 64 * (6 * u * du ** 2 - 6 * u ** 2)


def sole_trajectories(model, segments: list[Segment], n: int, dt_s: float, swing_height_m: float):
    """{leg: (pos (n,3), vel (n,3), acc (n,3))} of the sole origins in world."""
    out = {}
    for leg, start in model.nominal_sole_positions_in_world_m().items():
        pos = np.tile(np.asarray(start, dtype=float), (n, 1))
        vel, acc = np.zeros((n, 3)), np.zeros((n, 3))
        for seg in segments:
            if seg.swing is None or seg.swing.leg != leg:
                continue
            dur = (seg.end_tick - seg.start_tick) * dt_s
            k = np.arange(seg.start_tick, seg.end_tick)
            s = (k - seg.start_tick) / (seg.end_tick - seg.start_tick)
            w, dw, ddw = smoothstep5(s)
            z, dz, ddz = lift_profile(s)
            delta = seg.swing.to_in_world_m - seg.swing.from_in_world_m
            pos[k] = seg.swing.from_in_world_m + w[:, None] * delta
            vel[k] = dw[:, None] * delta / dur
            acc[k] = ddw[:, None] * delta / dur ** 2
            pos[k, 2] += swing_height_m * z
            vel[k, 2] += swing_height_m * dz / dur
            acc[k, 2] += swing_height_m * ddz / dur ** 2
            pos[seg.end_tick:] = seg.swing.to_in_world_m
        out[leg] = (pos, vel, acc)
    return out
