"""Gait parameters (`GaitParams`) and their validation.

Defaults reproduce the paper's example (two 30 cm steps, closing step, end 60 cm ahead).
Timing and swing height are our choice (the paper gives none); docs/gait.md justifies them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

LEG_NAMES = ("left", "right")


@dataclass(frozen=True)
class GaitParams:
    """Planner settings, SI units.

    step_lengths_m: forward distance of each landing from the previous landing (the first
    from the start line), one entry per step; a closing step then brings the trailing foot
    alongside. first_swing_leg: 'left' or 'right'.
    """

    step_lengths_m: tuple[float, ...] = (0.30, 0.30)
    first_swing_leg: str = "right"
    single_support_s: float = 0.8
    double_support_s: float = 0.3
    swing_height_m: float = 0.04
    zmp_heel_to_toe_m: float = 0.06
    walking_com_drop_m: float = 0.04
    crouch_s: float = 1.0
    initial_stand_s: float = 2.8
    final_stand_s: float = 2.5
    control_dt_s: float = 0.005
    preview_s: float = 1.6
    preview_qe: float = 1.0
    preview_r: float = 1e-6
    max_reach_ratio: float = 0.99

    @classmethod
    def forward(cls, n_steps: int, step_length_m: float = 0.30, **kw) -> "GaitParams":
        """n_steps equal steps of step_length_m."""
        if isinstance(n_steps, bool) or not isinstance(n_steps, int) or n_steps < 1:
            raise ValueError(f"n_steps: must be an integer >= 1, got {n_steps!r}")
        return cls(step_lengths_m=tuple([float(step_length_m)] * n_steps), **kw)

    def ticks(self, duration_s: float) -> int:
        """Duration rounded to whole control ticks."""
        return int(round(duration_s / self.control_dt_s))

    @property
    def n_steps(self) -> int:
        return len(self.step_lengths_m)

    def walk_ticks(self) -> int:
        """Control ticks of the walk's timeline (archie_gait.footsteps.build_timeline: the initial
        stand, a double and a single support per step and the closing step, a last double
        support, the final stand); the plan's duration_s is walk_ticks() * control_dt_s. Needs
        neither the model nor numpy (archie_walk gives the simulator its duration with it)."""
        per_step = self.ticks(self.double_support_s) + self.ticks(self.single_support_s)
        return (self.ticks(self.initial_stand_s) + (self.n_steps + 1) * per_step + self.ticks(self.double_support_s)
                + self.ticks(self.final_stand_s))


def _finite(name: str, x) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(float(x)):
        raise ValueError(f"{name}: must be a finite number, got {x!r}")
    return float(x)


def max_step_length_m(model, params: GaitParams) -> float:
    """Longest step the legs reach in double support with the pelvis midway between the
    feet at walking height: sqrt((L/2)^2 + h^2) <= max_reach_ratio * (thigh + shank). A
    necessary condition only; plan_walk checks the reach at every sample."""
    reach = params.max_reach_ratio * (model.thigh_length_m + model.shank_length_m)
    h = model.nominal_pelvis_height_m - model.ankle_height_m - params.walking_com_drop_m
    return 2.0 * math.sqrt(max(reach ** 2 - h ** 2, 0.0))


def validate(params: GaitParams, model) -> None:
    """Raise ValueError naming the first out-of-range parameter."""
    p = params
    for name in ("single_support_s", "double_support_s", "control_dt_s", "preview_s", "preview_qe", "crouch_s",
                 "preview_r", "initial_stand_s", "final_stand_s", "swing_height_m", "max_reach_ratio"):
        v = _finite(name, getattr(p, name))
        if v <= 0:
            raise ValueError(f"{name}: must be positive, got {v}")
    if p.control_dt_s > 0.05:
        raise ValueError(f"control_dt_s: {p.control_dt_s} s is too coarse for preview control (max 0.05)")
    for name in ("single_support_s", "double_support_s", "preview_s", "initial_stand_s", "final_stand_s", "crouch_s"):
        if p.ticks(getattr(p, name)) < 2:
            raise ValueError(f"{name}: must span at least 2 control ticks of {p.control_dt_s} s")
    drop = _finite("walking_com_drop_m", p.walking_com_drop_m)
    if not 0.0 <= drop <= 0.25 * (model.nominal_pelvis_height_m - model.ankle_height_m):
        raise ValueError(f"walking_com_drop_m: must be in [0, a quarter of the hip height], got {drop}")
    if p.ticks(p.initial_stand_s) < p.ticks(p.preview_s) + p.ticks(p.crouch_s):
        raise ValueError(f"initial_stand_s: must be at least preview_s + crouch_s ({p.preview_s} + {p.crouch_s}); "
                         "otherwise the CoM moves sideways at t=0 or during the crouch")
    if p.ticks(p.final_stand_s) <= p.ticks(p.crouch_s):
        raise ValueError(f"final_stand_s: must exceed crouch_s ({p.crouch_s}): the CoM settles before rising")
    if p.max_reach_ratio >= 1.0:
        raise ValueError(f"max_reach_ratio: must be below 1 (straight knee is singular), got {p.max_reach_ratio}")
    if p.first_swing_leg not in LEG_NAMES:
        raise ValueError(f"first_swing_leg: must be 'left' or 'right', got {p.first_swing_leg!r}")
    if not isinstance(p.step_lengths_m, (tuple, list)) or len(p.step_lengths_m) < 1:
        raise ValueError(f"step_lengths_m: need at least one step, got {p.step_lengths_m!r}")
    if p.swing_height_m > 0.5 * (model.nominal_pelvis_height_m - model.ankle_height_m):
        raise ValueError(f"swing_height_m: {p.swing_height_m} m is unreachable (more than half the hip height)")
    roll = _finite("zmp_heel_to_toe_m", p.zmp_heel_to_toe_m)
    if not 0.0 <= roll <= model.sole_length_m / 2:
        raise ValueError(f"zmp_heel_to_toe_m: must be in [0, {model.sole_length_m / 2}] (half the sole length), got {roll}")
    longest = max_step_length_m(model, p)
    for k, length in enumerate(p.step_lengths_m):
        v = _finite(f"step_lengths_m[{k}]", length)
        if v <= 0:
            raise ValueError(f"step_lengths_m[{k}]: must be positive (forward walking), got {v}")
        if v > longest:
            raise ValueError(f"step_lengths_m[{k}]: {v} m is unreachable, the legs reach at most {longest:.3f} m "
                             f"(max_reach_ratio {p.max_reach_ratio})")
