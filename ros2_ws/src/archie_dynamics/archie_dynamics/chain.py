"""The paper's DH chain rooted at a stance sole, with the URDF bodies mapped onto its links.

Link i (1..10) of the DH chain is the body moved by DH joint i (paper, Table 1). The stance
leg is traversed foot -> hip, against the URDF parent -> child direction, so there link i is
the URDF *parent* of joint i; on the swing leg it is the *child*. Link 0 is the stance foot
(fixed to the ground), link 5 carries the pelvis and the trunk (fixed to the pelvis).
The body inertial data (archie_description.model: mass, CoM and inertia at the CoM in each
URDF link frame) are re-expressed in the DH frames by the constant transform DH frame i ->
URDF link frame, taken at the zero configuration, where every URDF link frame is parallel to
the pelvis. Several bodies on one link are merged (parallel-axis theorem).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from archie_description.dh import base_transform, dh_table, fk_frames, other_leg, pelvis_in_frame5, tool_transform
from archie_description.model import ArchieModel

STANCES = ("left", "right")


@dataclass(frozen=True)
class DHChain:
    """Constants of the chain rooted at `stance` (all arrays indexed by DH link 1..10 -> 0..9).

    a_m, alpha_rad, d_m, theta_offset_rad, sign: DH row parameters; joint_index: model index of
    the joint each DH joint moves. mass_kg (10,), com_in_frame_m (10,3): CoM of link i in DH
    frame i; inertia_at_com_kgm2 (10,3,3) in DH frame i axes. p_star_m (10,3): origin of frame
    i-1 -> origin of frame i, in frame i (a, d sin(alpha), d cos(alpha)). axis_in_frame (10,3):
    joint i axis z_{i-1} in frame i (0, sin(alpha), cos(alpha)).
    base_in_sole: stance sole -> DH frame 0 (4x4); tool_in_frame10: frame 10 -> swing sole;
    pelvis_in_frame5: frame 5 -> pelvis. foot0_mass_kg, foot0_com_in_sole_m: the stance foot.
    """

    stance: str
    swing: str
    a_m: np.ndarray
    alpha_rad: np.ndarray
    d_m: np.ndarray
    theta_offset_rad: np.ndarray
    sign: np.ndarray
    joint_index: np.ndarray
    mass_kg: np.ndarray
    com_in_frame_m: np.ndarray
    inertia_at_com_kgm2: np.ndarray
    p_star_m: np.ndarray
    axis_in_frame: np.ndarray
    base_in_sole: np.ndarray
    tool_in_frame10: np.ndarray
    pelvis_in_frame5: np.ndarray
    foot0_mass_kg: float
    foot0_com_in_sole_m: np.ndarray
    link_bodies: tuple[tuple[str, ...], ...]  # URDF bodies on links 0..10

    def dh_angles(self, q: np.ndarray) -> np.ndarray:
        """theta (N,10) from model-order joint values q (N,10): theta = sign q + offset."""
        return q[..., self.joint_index] * self.sign + self.theta_offset_rad

    def dh_rates(self, qd: np.ndarray) -> np.ndarray:
        """d theta/dt (or d2 theta/dt2) from model-order joint rates (N,10)."""
        return qd[..., self.joint_index] * self.sign

    def to_model_order(self, tau_dh: np.ndarray) -> np.ndarray:
        """DH joint torques (N,10) -> model-order joint torques: tau_q = sign * tau_theta."""
        out = np.empty_like(tau_dh)
        out[..., self.joint_index] = tau_dh * self.sign
        return out


def link_frames_at_zero_in_pelvis(model: ArchieModel) -> dict[str, np.ndarray]:
    """Origins (m) of every URDF link frame at q = 0, in the pelvis frame (all parallel to it)."""
    pos = {"pelvis": np.zeros(3), "trunk": np.zeros(3)}
    for joint in model.joints:  # model order lists each parent before its child
        pos[joint.child] = pos[joint.parent] + joint.origin_in_parent_m
    for leg in STANCES:
        pos[f"{leg}_sole"] = pos[f"{leg}_foot"] + np.array([0.0, 0.0, -model.ankle_height_m])
    return pos


def _bodies_on_links(model: ArchieModel, stance: str) -> list[tuple[str, ...]]:
    rows = dh_table(model, stance)
    by_name = {j.name: j for j in model.joints}
    links: list[tuple[str, ...]] = [(by_name[rows[0].joint].child,)]  # link 0: the stance foot
    for row in rows:
        joint = by_name[row.joint]
        body = joint.parent if row.sign < 0 else joint.child
        links.append(("pelvis", "trunk") if body == "pelvis" else (body,))
    return links


def _merge(model: ArchieModel, names, origins_in_frame: dict[str, np.ndarray], rot_frame_to_body: np.ndarray):
    """Mass, CoM and inertia at the CoM (frame axes) of rigidly joined bodies."""
    mass, first = 0.0, np.zeros(3)
    parts = []
    for name in names:
        body = model.bodies[name]
        com = origins_in_frame[name] + rot_frame_to_body @ body.com_in_body_m
        inertia = rot_frame_to_body @ body.inertia_at_com_kgm2 @ rot_frame_to_body.T
        parts.append((body.mass_kg, com, inertia))
        mass += body.mass_kg
        first += body.mass_kg * com
    com = first / mass if mass > 0 else np.zeros(3)
    inertia = np.zeros((3, 3))
    for m, c, i_c in parts:
        r = c - com
        inertia += i_c + m * (r @ r * np.eye(3) - np.outer(r, r))
    return mass, com, inertia


def build_chain(model: ArchieModel, stance: str) -> DHChain:
    """The chain rooted at the `stance` sole with its link inertias in DH frames."""
    if stance not in STANCES:
        raise ValueError(f"stance must be 'left' or 'right', got {stance!r}")
    rows = dh_table(model, stance)
    a = np.array([r.a_m for r in rows])
    alpha = np.array([r.alpha_rad for r in rows])
    d = np.array([r.d_m for r in rows])
    pos_in_pelvis = link_frames_at_zero_in_pelvis(model)
    sole = pos_in_pelvis[f"{stance}_sole"]
    frames0 = fk_frames(model, np.zeros(len(model.joints)), stance)  # DH frames at q = 0, stance sole frame
    links = _bodies_on_links(model, stance)
    mass, com, inertia = np.zeros(10), np.zeros((10, 3)), np.zeros((10, 3, 3))
    for i in range(1, 11):
        rot = frames0[i][:3, :3].T  # sole (= URDF link) axes -> DH frame i axes
        origins = {n: rot @ (pos_in_pelvis[n] - sole - frames0[i][:3, 3]) for n in links[i]}
        mass[i - 1], com[i - 1], inertia[i - 1] = _merge(model, links[i], origins, rot)
    foot0 = model.bodies[links[0][0]]
    foot0_com = pos_in_pelvis[links[0][0]] - sole + foot0.com_in_body_m
    return DHChain(
        stance=stance, swing=other_leg(stance), a_m=a, alpha_rad=alpha, d_m=d,
        theta_offset_rad=np.array([r.theta_offset_rad for r in rows]), sign=np.array([r.sign for r in rows]),
        joint_index=np.array([model.joint_index(r.joint) for r in rows]),
        mass_kg=mass, com_in_frame_m=com, inertia_at_com_kgm2=inertia,
        p_star_m=np.stack([a, d * np.sin(alpha), d * np.cos(alpha)], axis=1),
        axis_in_frame=np.stack([np.zeros(10), np.sin(alpha), np.cos(alpha)], axis=1),
        base_in_sole=base_transform(model), tool_in_frame10=tool_transform(model),
        pelvis_in_frame5=pelvis_in_frame5(model, stance),
        foot0_mass_kg=foot0.mass_kg, foot0_com_in_sole_m=foot0_com, link_bodies=tuple(links))
