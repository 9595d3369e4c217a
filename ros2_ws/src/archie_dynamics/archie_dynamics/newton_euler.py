"""The paper's Newton-Euler recursion (eq. 1-8) over the DH chain, vectorised over N samples.

Every quantity of link i is expressed in DH frame i (standard DH: joint i turns about z_{i-1}).
R_i: the paper's rotation block of A_i (frame i -> frame i-1). Forward recursion, link 1 -> 10:
  (3) w_i   = R_i^T (w_{i-1} + z0 qd_i)
  (4) dw_i  = R_i^T (dw_{i-1} + z0 qdd_i + w_{i-1} x z0 qd_i)
  (5) dv_i  = dw_i x p*_i + w_i x (w_i x p*_i) + R_i^T dv_{i-1}        (end of link i)
  (6) da_i  = dw_i x s_i + w_i x (w_i x s_i) + dv_i                      (centre of mass)
with (1) z0 = [0 0 1], (2) w_0 = dw_0 = 0 and dv_0 = -gravity (gravity as base acceleration).
Backward recursion, link 10 -> 1:
  (7) F_i = m_i da_i,   (8) N_i = I_i dw_i + w_i x (I_i w_i)   (full 3x3 inertia at the CoM)
  f_i = R_{i+1} f_{i+1} + F_i
  n_i = R_{i+1} n_{i+1} + p*_i x R_{i+1} f_{i+1} + (p*_i + s_i) x F_i + N_i
  tau_i = n_i . (R_i^T z0)
f_i, n_i: force and moment (about origin i-1) exerted on link i by link i-1; f_11, n_11: the
wrench link 10 exerts on the environment (minus the external wrench on link 10).
Differences from the printed equations (typos there): eq. 5 has no z0*qdd term for a revolute
joint, eq. 4 and 5 use the previous link's quantities on the right, eq. 8 is I dw + w x (I w).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .chain import DHChain


def rotations(theta: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """R_i (N,10,3,3), the rotation block of the paper's A_i, for theta (N,10)."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.broadcast_to(np.cos(alpha), theta.shape), np.broadcast_to(np.sin(alpha), theta.shape)
    r = np.empty(theta.shape + (3, 3))
    r[..., 0, 0], r[..., 0, 1], r[..., 0, 2] = ct, -st * ca, st * sa
    r[..., 1, 0], r[..., 1, 1], r[..., 1, 2] = st, ct * ca, -ct * sa
    r[..., 2, 0], r[..., 2, 1], r[..., 2, 2] = 0.0, sa, ca
    return r


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for (N,3) stacks (np.cross is slow on small arrays)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _rt(r: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R^T v for stacks (N,3,3), (N,3)."""
    return np.einsum("nji,nj->ni", r, v)


def _r(r: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R v for stacks (N,3,3), (N,3)."""
    return np.einsum("nij,nj->ni", r, v)


@dataclass
class ForwardResult:
    """Forward recursion output (N samples). R: (N,10,3,3); w, dw, dv, F, Nm: (N,10,3) in frame i.
    rot_in_sole (N,11,3,3), origin_in_sole_m (N,11,3): DH frames 0..10 in the stance sole frame."""

    R: np.ndarray
    w: np.ndarray
    dw: np.ndarray
    dv: np.ndarray
    F: np.ndarray
    Nm: np.ndarray
    rot_in_sole: np.ndarray
    origin_in_sole_m: np.ndarray


def forward(chain: DHChain, theta: np.ndarray, dtheta: np.ndarray, ddtheta: np.ndarray,
            gravity_in_sole_m_s2: np.ndarray) -> ForwardResult:
    """Eq. (1)-(8): link velocities/accelerations and inertial forces, links 1 -> 10."""
    n = theta.shape[0]
    R = rotations(theta, chain.alpha_rad)
    w, dw, dv, F, Nm = (np.zeros((n, 10, 3)) for _ in range(5))
    base_rot = chain.base_in_sole[:3, :3]
    w_prev, dw_prev = np.zeros((n, 3)), np.zeros((n, 3))
    dv_prev = np.broadcast_to(-base_rot.T @ gravity_in_sole_m_s2, (n, 3))  # (2): dv_0 = -g in frame 0
    rot_in_sole = np.empty((n, 11, 3, 3))
    origin = np.empty((n, 11, 3))
    rot_in_sole[:, 0] = base_rot
    origin[:, 0] = chain.base_in_sole[:3, 3]
    for i in range(10):
        Ri = R[:, i]
        zq = np.zeros((n, 3))
        zq[:, 2] = dtheta[:, i]
        zqq = np.zeros((n, 3))
        zqq[:, 2] = ddtheta[:, i]
        w_i = _rt(Ri, w_prev + zq)                                            # (3)
        dw_i = _rt(Ri, dw_prev + zqq + cross(w_prev, zq))                  # (4)
        p = chain.p_star_m[i]
        dv_i = cross(dw_i, p) + cross(w_i, cross(w_i, p)) + _rt(Ri, dv_prev)  # (5)
        s = chain.com_in_frame_m[i]
        da_i = cross(dw_i, s) + cross(w_i, cross(w_i, s)) + dv_i    # (6)
        inertia = chain.inertia_at_com_kgm2[i]
        F[:, i] = chain.mass_kg[i] * da_i                                      # (7)
        Nm[:, i] = dw_i @ inertia.T + cross(w_i, w_i @ inertia.T)           # (8)
        w[:, i], dw[:, i], dv[:, i] = w_i, dw_i, dv_i
        rot_in_sole[:, i + 1] = rot_in_sole[:, i] @ Ri
        origin[:, i + 1] = origin[:, i] + _r(rot_in_sole[:, i + 1], np.broadcast_to(p, (n, 3)))
        w_prev, dw_prev, dv_prev = w_i, dw_i, dv_i
    return ForwardResult(R, w, dw, dv, F, Nm, rot_in_sole, origin)


def backward(chain: DHChain, fwd: ForwardResult, tip_force_in_frame10: np.ndarray | None = None,
             tip_moment_in_frame10: np.ndarray | None = None):
    """Backward recursion, links 10 -> 1. tip_*: external wrench ON link 10 (N,3), frame 10,
    moment about the origin of frame 10. Returns (tau_dh (N,10), f (N,10,3), n (N,10,3))."""
    n_samples = fwd.R.shape[0]
    f_next = np.zeros((n_samples, 3)) if tip_force_in_frame10 is None else -np.asarray(tip_force_in_frame10)
    n_next = np.zeros((n_samples, 3)) if tip_moment_in_frame10 is None else -np.asarray(tip_moment_in_frame10)
    R_next = np.broadcast_to(np.eye(3), (n_samples, 3, 3))
    tau = np.empty((n_samples, 10))
    f, nm = np.empty((n_samples, 10, 3)), np.empty((n_samples, 10, 3))
    for i in range(9, -1, -1):
        p, s = chain.p_star_m[i], chain.com_in_frame_m[i]
        rf = _r(R_next, f_next)
        f_i = rf + fwd.F[:, i]
        n_i = _r(R_next, n_next) + cross(p, rf) + cross(p + s, fwd.F[:, i]) + fwd.Nm[:, i]
        tau[:, i] = n_i @ chain.axis_in_frame[i]
        f[:, i], nm[:, i] = f_i, n_i
        f_next, n_next, R_next = f_i, n_i, fwd.R[:, i]
    return tau, f, nm


def ground_wrench_on_stance_sole(chain: DHChain, fwd: ForwardResult, f: np.ndarray, nm: np.ndarray,
                                 gravity_in_sole_m_s2: np.ndarray) -> np.ndarray:
    """Wrench (N,6: force, moment at the sole origin; sole frame) the ground exerts on the
    stance foot (link 0, at rest): what joint 1 transmits plus the foot's own weight."""
    rot = fwd.rot_in_sole[:, 1]                      # frame 1 -> sole
    force = _r(rot, f[:, 0])                         # link 0 pushes link 1 with f_1
    moment = _r(rot, nm[:, 0]) + cross(chain.base_in_sole[:3, 3], force)  # n_1 is about origin 0
    weight = -chain.foot0_mass_kg * np.asarray(gravity_in_sole_m_s2)
    force = force + weight
    moment = moment + cross(chain.foot0_com_in_sole_m, weight)
    return np.concatenate([force, moment], axis=1)
