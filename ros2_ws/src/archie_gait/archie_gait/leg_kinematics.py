"""Analytic leg kinematics on jets: IK of the 5-joint leg and the whole-body CoM.

Leg (model order): hip_roll (x), hip_pitch (y), knee (y), ankle_pitch (y), ankle_roll (x);
hip roll and pitch intersect at the hip joint centre H, ankle pitch and roll at the
ankle A. With the pelvis upright and the foot flat, for r = A - H (pelvis axes):
    hip_roll = atan2(r_y, -r_z),  ankle_roll = -hip_roll,
    sagittal 2-link (D^2 = r_x^2 + r_y^2 + r_z^2): cos knee = (D^2 - lt^2 - ls^2) / (2 lt ls),
    hip_pitch = atan2(-r_x, sqrt(r_y^2 + r_z^2)) - atan2(ls sin knee, lt + ls cos knee),
    ankle_pitch = -(hip_pitch + knee).
All formulas run on `Jet`s, so q, qd, qdd come out of the chain rule.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import jet as J
from .jet import Jet

LEG_JOINTS = ("hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
_EXPECTED_AXES = {"hip_roll": 0, "hip_pitch": 1, "knee": 1, "ankle_pitch": 1, "ankle_roll": 0}


class IKError(ValueError):
    """A requested pose is out of reach or violates a joint limit (message names it)."""


@dataclass(frozen=True)
class LegGeometry:
    """Geometry of one leg read from the model (pelvis frame, m)."""

    leg: str
    hip_in_pelvis_m: np.ndarray
    thigh_m: float
    shank_m: float
    ankle_height_m: float
    joint_indices: tuple[int, ...]
    joint_names: tuple[str, ...]
    lower_rad: np.ndarray
    upper_rad: np.ndarray


def leg_geometry(model, leg: str) -> LegGeometry:
    """Check the model has the structure the analytic IK assumes, return its numbers."""
    idx = model.leg_joint_indices(leg)
    joints = [model.joints[i] for i in idx]
    for jt, joint in zip(LEG_JOINTS, joints):
        axis = np.zeros(3)
        axis[_EXPECTED_AXES[jt]] = 1.0
        if not np.allclose(joint.axis, axis):
            raise ValueError(f"{joint.name}: axis {joint.axis.tolist()} not supported by the analytic IK")
    o = [j.origin_in_parent_m for j in joints]
    if not (np.allclose(o[1], 0) and np.allclose(o[4], 0) and np.allclose(o[2][:2], 0) and np.allclose(o[3][:2], 0)):
        raise ValueError(f"{leg} leg: joint origins not supported by the analytic IK (non-intersecting axes)")
    return LegGeometry(leg, o[0].copy(), float(-o[2][2]), float(-o[3][2]), model.ankle_height_m, tuple(idx),
                       tuple(j.name for j in joints), np.array([j.lower_rad for j in joints]),
                       np.array([j.upper_rad for j in joints]))


def leg_ik(geo: LegGeometry, r: list[Jet]) -> tuple[list[Jet], np.ndarray]:
    """Joint jets [hip_roll..ankle_roll] for the ankle at r = A - H (3 jets, pelvis axes).

    Returns (q jets, reach ratio D / (lt + ls) per sample); raises nothing, the caller checks.
    """
    rx, ry, rz = r
    lt, ls = geo.thigh_m, geo.shank_m
    hip_roll = J.atan2(ry, -rz)
    lyz = J.sqrt(ry * ry + rz * rz)
    d2 = rx * rx + lyz * lyz
    ratio = np.sqrt(d2.v) / (lt + ls)
    c = (d2 - (lt ** 2 + ls ** 2)) / (2 * lt * ls)
    c = Jet(np.clip(c.v, -1 + 1e-15, 1 - 1e-15), c.d, c.dd)
    knee = J.acos(c)
    beta = J.atan2(ls * J.sin(knee), lt + ls * J.cos(knee))
    hip_pitch = J.atan2(-rx, lyz) - beta
    ankle_pitch = -(hip_pitch + knee)
    return [hip_roll, hip_pitch, knee, ankle_pitch, -hip_roll], ratio


def _rot(axis: int, c: Jet, s: Jet, v: list) -> list:
    """Rotate the 3-vector v (jets or floats) about a coordinate axis by the angle whose cosine
    and sine are c and s."""
    x, y, z = (Jet.lift(e) for e in v)
    if axis == 0:
        return [x, c * y - s * z, s * y + c * z]
    if axis == 1:
        return [c * x + s * z, y, -s * x + c * z]
    return [c * x - s * y, s * x + c * y, z]


class CoMModel:
    """Whole-body CoM offset from the pelvis for an upright pelvis: c = P + g(q_left, q_right).

    g = (sum m_b p_b) / M with p_b the body CoMs in pelvis axes, found by chaining the
    model's joint origins and axes (same tree as the URDF / Pinocchio model).
    """

    def __init__(self, model):
        self.total_mass_kg = model.total_mass_kg
        fixed = np.zeros(3)
        for name in ("trunk", "pelvis"):
            b = model.bodies[name]
            fixed += b.mass_kg * b.com_in_body_m
        self.fixed_moment = fixed
        self.chains = {}
        for leg in ("left", "right"):
            chain = []
            for i in model.leg_joint_indices(leg):
                j = model.joints[i]
                b = model.bodies[j.child]
                chain.append((j.origin_in_parent_m.copy(), int(np.argmax(np.abs(j.axis))), b.mass_kg,
                              b.com_in_body_m.copy()))
            self.chains[leg] = chain

    def leg_moment(self, leg: str, q: list[Jet]) -> list[Jet]:
        """sum over the leg's bodies of m_b * p_b (pelvis axes, kg m) as 3 jets."""
        pos = [Jet.lift(0.0)] * 3
        rotations: list[tuple[int, Jet, Jet]] = []  # (axis, cos, sin) of each joint so far
        total = [Jet.lift(0.0)] * 3

        def apply(v):
            out = list(v)
            for axis, c, s in reversed(rotations):
                out = _rot(axis, c, s, out)
            return out

        for (origin, axis, mass, com), qj in zip(self.chains[leg], q):
            off = apply(origin)
            pos = [p + o for p, o in zip(pos, off)]
            # each joint's cosine and sine once: every later body is rotated by it again
            rotations.append((axis, J.cos(qj), J.sin(qj)))
            if mass > 0:
                cw = apply(com)
                total = [t + mass * (p + c) for t, p, c in zip(total, pos, cw)]
        return total

    def offset(self, q_left: list[Jet], q_right: list[Jet]) -> list[Jet]:
        """g = c - P (pelvis axes, m) as 3 jets."""
        ml, mr = self.leg_moment("left", q_left), self.leg_moment("right", q_right)
        return [(self.fixed_moment[i] + ml[i] + mr[i]) / self.total_mass_kg for i in range(3)]
