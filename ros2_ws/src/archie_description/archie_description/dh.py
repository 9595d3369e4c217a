"""Forward kinematics by the paper's method: Denavit-Hartenberg matrices A_i chained
from the stance foot to the swing foot (paper, Table 1 and the A_i matrix).

A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i), exactly the matrix printed in the paper.
Our Table 1 keeps the paper's row layout (link 1 = stance ankle ... link 10 = swing
ankle) with numbers from the parameter file; README "Kinematic structure" explains
where it differs from the paper's twists. theta_i = sign_i * q_joint + offset_i: the
stance leg is traversed foot-to-hip, against the URDF parent->child direction, so its
joint angles enter negated (sign -1).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import ArchieModel

HALF_PI = np.pi / 2


@dataclass(frozen=True)
class DHRow:
    """One row of the DH table (m, rad). joint: the model joint it moves."""

    a_m: float
    alpha_rad: float
    d_m: float
    theta_offset_rad: float
    joint: str
    sign: float


def dh_matrix(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """The paper's A_i (4x4 homogeneous transform from frame i-1 to frame i)."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def other_leg(stance: str) -> str:
    if stance not in ("left", "right"):
        raise ValueError(f"stance must be 'left' or 'right', got {stance!r}")
    return "right" if stance == "left" else "left"


def dh_table(model: ArchieModel, stance: str) -> list[DHRow]:
    """Ten DH rows from the `stance` ankle (frame 0) to the swing ankle (frame 10)."""
    swing = other_leg(stance)
    lt, ls, w = model.thigh_length_m, model.shank_length_m, model.hip_width_m
    turn = HALF_PI if stance == "left" else -HALF_PI  # towards the swing hip
    return [
        DHRow(0.0, HALF_PI, 0.0, 0.0, f"{stance}_ankle_roll", -1.0),
        DHRow(ls, 0.0, 0.0, 0.0, f"{stance}_ankle_pitch", -1.0),
        DHRow(lt, 0.0, 0.0, 0.0, f"{stance}_knee", -1.0),
        DHRow(0.0, -HALF_PI, 0.0, 0.0, f"{stance}_hip_pitch", -1.0),
        DHRow(w, 0.0, 0.0, turn, f"{stance}_hip_roll", -1.0),
        DHRow(0.0, -HALF_PI, 0.0, turn, f"{swing}_hip_roll", 1.0),
        DHRow(lt, 0.0, 0.0, 0.0, f"{swing}_hip_pitch", 1.0),
        DHRow(ls, 0.0, 0.0, 0.0, f"{swing}_knee", 1.0),
        DHRow(0.0, HALF_PI, 0.0, 0.0, f"{swing}_ankle_pitch", 1.0),
        DHRow(0.0, 0.0, 0.0, 0.0, f"{swing}_ankle_roll", 1.0),
    ]


def _transform(rotation_columns, translation) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = np.array(rotation_columns, dtype=float).T
    t[:3, 3] = translation
    return t


def base_transform(model: ArchieModel) -> np.ndarray:
    """Stance sole frame -> DH frame 0 (at the ankle: x0 up, z0 forward = ankle roll axis)."""
    return _transform([[0, 0, 1], [0, -1, 0], [1, 0, 0]], [0, 0, model.ankle_height_m])


def tool_transform(model: ArchieModel) -> np.ndarray:
    """DH frame 10 (swing ankle) -> swing sole frame."""
    return _transform([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], [model.ankle_height_m, 0, 0])


def pelvis_in_frame5(model: ArchieModel, stance: str) -> np.ndarray:
    """DH frame 5 (at the swing hip, fixed to the pelvis) -> pelvis frame."""
    y = [-1, 0, 0] if stance == "left" else [1, 0, 0]
    z = [0, -1, 0] if stance == "left" else [0, 1, 0]
    return _transform([[0, 0, 1], y, z], [-model.hip_width_m / 2, 0, 0])


def dh_angles(model: ArchieModel, q: np.ndarray, stance: str) -> np.ndarray:
    """theta_1..theta_10 of the DH chain for model-order joint positions q (rad)."""
    q = np.asarray(q, dtype=float)
    return np.array([r.sign * q[model.joint_index(r.joint)] + r.theta_offset_rad for r in dh_table(model, stance)])


def fk_frames(model: ArchieModel, q: np.ndarray, stance: str) -> list[np.ndarray]:
    """Poses of DH frames 0..10 in the stance sole frame (list of 11 4x4 matrices)."""
    rows = dh_table(model, stance)
    theta = dh_angles(model, q, stance)
    frames = [base_transform(model)]
    for row, th in zip(rows, theta):
        frames.append(frames[-1] @ dh_matrix(row.a_m, row.alpha_rad, row.d_m, th))
    return frames


def fk_dh(model: ArchieModel, q: np.ndarray, stance: str) -> dict[str, np.ndarray]:
    """Swing sole and pelvis poses in the stance sole frame (4x4), by the DH chain."""
    frames = fk_frames(model, q, stance)
    return {"swing_sole_in_stance_sole": frames[10] @ tool_transform(model),
            "pelvis_in_stance_sole": frames[5] @ pelvis_in_frame5(model, stance)}
