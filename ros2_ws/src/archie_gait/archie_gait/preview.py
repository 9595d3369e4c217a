"""ZMP preview control on the cart-table model (Kajita et al. 2003, eq. 8-13).

State x = [c, c', c''] per horizontal axis, input u = CoM jerk, output the cart-table
ZMP p = c - (z_c / g) c''. The augmented (integral-of-error) system of Katayama et al.
gives the optimal gains from the discrete algebraic Riccati equation:

    u_k = -G_i sum_{i<=k} (p_i - p_ref_i) - G_x x_k - sum_{j=1}^{N_L} G_p(j) p_ref_{k+j}
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PreviewGains:
    """Gains and matrices of the preview controller (one axis; x and y share them)."""

    dt_s: float
    com_height_m: float
    A: np.ndarray  # (3, 3)
    B: np.ndarray  # (3,)
    C: np.ndarray  # (3,)
    gi: float
    gx: np.ndarray  # (3,)
    gp: np.ndarray  # (N_L,) preview gains for p_ref(k+1) .. p_ref(k+N_L)
    closed_loop: np.ndarray  # (4, 4) augmented closed-loop matrix

    @property
    def spectral_radius(self) -> float:
        return float(np.max(np.abs(np.linalg.eigvals(self.closed_loop))))


def cart_table(dt_s: float, com_height_m: float, gravity_m_s2: float):
    """Discrete cart-table model (Kajita 2003, eq. 7): x_{k+1} = A x_k + B u_k, p_k = C x_k."""
    A = np.array([[1.0, dt_s, dt_s ** 2 / 2], [0.0, 1.0, dt_s], [0.0, 0.0, 1.0]])
    B = np.array([dt_s ** 3 / 6, dt_s ** 2 / 2, dt_s])
    C = np.array([1.0, 0.0, -com_height_m / gravity_m_s2])
    return A, B, C


def preview_gains(dt_s: float, com_height_m: float, gravity_m_s2: float, preview_s: float,
                  qe: float, r: float) -> PreviewGains:
    """Optimal preview gains from the DARE of the augmented system [e; dx]."""
    A, B, C = cart_table(dt_s, com_height_m, gravity_m_s2)
    n_l = int(round(preview_s / dt_s))
    At = np.zeros((4, 4))
    At[0, 0] = 1.0
    At[0, 1:] = C @ A
    At[1:, 1:] = A
    Bt = np.concatenate([[C @ B], B])[:, None]
    It = np.array([[1.0], [0.0], [0.0], [0.0]])
    Qt = qe * (It @ It.T)
    from scipy.linalg import solve_discrete_are  # here: the plan's classes unpickle without scipy (plan_worker)
    P = solve_discrete_are(At, Bt, Qt, np.array([[r]]))
    S = 1.0 / (r + (Bt.T @ P @ Bt).item())
    K = S * (Bt.T @ P @ At)  # (1, 4) = [G_i, G_x]
    Ac = At - Bt @ K
    gp = np.empty(n_l)
    X = -Ac.T @ P @ It
    gp[0] = -K[0, 0]
    for j in range(1, n_l):
        gp[j] = S * (Bt.T @ X).item()
        X = Ac.T @ X
    return PreviewGains(dt_s, com_height_m, A, B, C, float(K[0, 0]), K[0, 1:].copy(), gp, Ac)


def run_preview(gains: PreviewGains, zmp_ref: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """CoM states (n, 3, m) for a ZMP reference (n, m) (m axes), starting at x0 (3, m).

    The reference is held at its last value beyond its end for the preview window. The
    problem is solved relative to the first reference point, so that a start at rest on
    a constant reference stays exactly at rest (the truncated preview sum is not exactly
    -G_x[0], so absolute coordinates would drift).
    """
    origin = np.asarray(zmp_ref, dtype=float)[0].copy()
    zmp_ref = np.asarray(zmp_ref, dtype=float) - origin
    n, m = zmp_ref.shape
    n_l = gains.gp.size
    padded = np.concatenate([zmp_ref, np.repeat(zmp_ref[-1:], n_l + 1, axis=0)])
    windows = np.lib.stride_tricks.sliding_window_view(padded[1:], n_l, axis=0)  # (n+1, m, n_l)
    preview_term = windows[:n] @ gains.gp  # (n, m)
    x = np.array(x0, dtype=float).reshape(3, m).copy()
    x[0] -= origin
    states = np.empty((n, 3, m))
    err_sum = np.zeros(m)
    A, B, C, gx, gi = gains.A, gains.B, gains.C, gains.gx, gains.gi
    for k in range(n):
        states[k] = x
        err_sum += C @ x - zmp_ref[k]
        u = -gi * err_sum - gx @ x - preview_term[k]
        x = A @ x + np.outer(B, u)
    states[:, 0, :] += origin
    return states
