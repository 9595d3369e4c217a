"""Physical plausibility of node inputs (ROS-free): bounds derived from the robot model.

Every node input is checked before use; a value that is non-finite or outside its bound
raises `InputError` naming the field and the value, and the node drops the message (logs it
rate-limited, keeps its last good state). Bounds (docs/interfaces.md "Input checks"):

- joint position: the model's [lower_rad, upper_rad] widened by `position_margin_rad`;
- joint velocity: |qd| <= velocity_rad_s of the model (10 rad/s) times `velocity_scale`;
- joint acceleration: |qdd| <= `acceleration_rad_s2` (the model has none: an assumption,
  default 2000 rad/s^2, about 50x the paper walk's peak of 37 rad/s^2);
- joint effort: |tau| <= effort_nm of the model (15 N m) times `effort_scale`;
- pelvis linear/angular velocity <= 20 m/s, rad/s; accelerations <= 1000; positions <= 1000 m.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

DEFAULT_POSITION_MARGIN_RAD = 0.1
DEFAULT_ACCELERATION_RAD_S2 = 2000.0
PELVIS_MAX_VELOCITY = 20.0
PELVIS_MAX_ACCELERATION = 1000.0
MAX_POSITION_M = 1000.0


class InputError(ValueError):
    """A rejected input; `field` names it, down to the item ('position[left_knee]'; the key of
    the rate-limited log)."""

    def __init__(self, field: str, text: str):
        super().__init__(text)
        self.field = field


def reject_key(exc: Exception) -> str:
    """The rate-limit key of a rejected input: its field and the kind of problem (count,
    non-finite, range, else the message itself), so different problems of one field are each
    reported while a flood of one problem is not."""
    text = str(exc)
    kind = ("count" if "values for" in text else "non-finite" if "finite" in text
            else "range" if "outside" in text or "more than" in text else text)
    return f"{getattr(exc, 'field', 'input')}:{kind}"


def _show(v: float) -> str:
    return f"{v:.6g}"


def check_range(field: str, values, lo, hi, names: Sequence[str] | None = None, unit: str = "") -> np.ndarray:
    """`values` as a float array, or InputError naming the first non-finite or out-of-range
    item (lo/hi: scalars or per-item arrays, inclusive)."""
    arr = np.asarray(values, dtype=float)
    lo_a = np.broadcast_to(np.asarray(lo, dtype=float), arr.shape)
    hi_a = np.broadcast_to(np.asarray(hi, dtype=float), arr.shape)
    ok = np.isfinite(arr) & (arr >= lo_a) & (arr <= hi_a)
    if ok.all():
        return arr
    i = int(np.flatnonzero(~ok)[0])
    item = f"{field}[{names[i]}]" if names is not None else (f"{field}[{i}]" if arr.ndim else field)
    v = float(arr.flat[i])
    if not math.isfinite(v):
        raise InputError(item, f"{item}={v}: not finite")
    raise InputError(item, f"{item}={_show(v)}{unit}: outside [{_show(lo_a.flat[i])}, {_show(hi_a.flat[i])}]{unit}")


@dataclass(frozen=True)
class JointBounds:
    """Per-joint bounds in model joint order."""

    names: tuple
    lower_rad: np.ndarray
    upper_rad: np.ndarray
    velocity_rad_s: np.ndarray
    acceleration_rad_s2: np.ndarray
    effort_nm: np.ndarray

    @classmethod
    def from_model(cls, model, position_margin_rad: float = DEFAULT_POSITION_MARGIN_RAD,
                   velocity_scale: float = 1.0, acceleration_rad_s2: float = DEFAULT_ACCELERATION_RAD_S2,
                   effort_scale: float = 1.0) -> "JointBounds":
        j = model.joints
        return cls(tuple(model.joint_names),
                   np.array([x.lower_rad for x in j]) - position_margin_rad,
                   np.array([x.upper_rad for x in j]) + position_margin_rad,
                   np.array([x.velocity_rad_s for x in j]) * velocity_scale,
                   np.full(len(j), float(acceleration_rad_s2)),
                   np.array([x.effort_nm for x in j]) * effort_scale)

    def position(self, q, field: str = "position") -> np.ndarray:
        return check_range(field, q, self.lower_rad, self.upper_rad, self.names, " rad")

    def velocity(self, qd, field: str = "velocity") -> np.ndarray:
        return check_range(field, qd, -self.velocity_rad_s, self.velocity_rad_s, self.names, " rad/s")

    def acceleration(self, qdd, field: str = "acceleration") -> np.ndarray:
        return check_range(field, qdd, -self.acceleration_rad_s2, self.acceleration_rad_s2, self.names, " rad/s^2")

    def effort(self, tau, field: str = "effort") -> np.ndarray:
        return check_range(field, tau, -self.effort_nm, self.effort_nm, self.names, " N m")


def check_stamp(field: str, stamp_ns: int, now_ns: int, max_offset_s: float) -> None:
    """InputError if `stamp_ns` is more than max_offset_s from `now_ns` (either way); no check
    while the node has no clock yet (now_ns <= 0)."""
    if now_ns <= 0 or max_offset_s <= 0:
        return
    off = (stamp_ns - now_ns) * 1e-9
    if abs(off) > max_offset_s:
        raise InputError(field, f"{field}={stamp_ns * 1e-9:.3f} s is {off:+.3f} s from the node's clock "
                                f"({now_ns * 1e-9:.3f} s): more than {max_offset_s:g} s")
