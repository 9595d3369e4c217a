"""Joint torques recomputed with Pinocchio from the measured states (the paper's Fig. 6-7
'computed' curve): RNEA on the free-flyer model, pelvis from the measured odometry, joint
q and qd measured, accelerations by differentiating (Savitzky-Golay derivative: savgol), the
measured ground wrenches /sim/*_foot_wrench as external forces on the ankle_roll joints."""
from __future__ import annotations

import numpy as np

from .kinematics import LEGS, PinocchioRobot
from .savgol import savgol_derivative

SAVGOL_WINDOW = 7      # samples (35 ms at 200 Hz)
SAVGOL_ORDER = 3


def derivative(x: np.ndarray, dt_s: float) -> np.ndarray:
    """d/dt along axis 0 of uniformly sampled data (Savitzky-Golay, edges by polynomial fit)."""
    n = len(x)
    if n < 3:
        return np.zeros_like(x)
    win = min(SAVGOL_WINDOW, n if n % 2 else n - 1)
    order = min(SAVGOL_ORDER, win - 1)
    return savgol_derivative(np.asarray(x, dtype=float), win, order, dt_s)


def base_tangent_velocity(robot: PinocchioRobot, qconf: np.ndarray, dt_s: float) -> np.ndarray:
    """(N, 6) pelvis twist in the pelvis frame by central differences on the configuration manifold."""
    n = len(qconf)
    v = np.zeros((n, 6))
    for k in range(n):
        a, b = max(k - 1, 0), min(k + 1, n - 1)
        if b > a:
            v[k] = robot.tangent_difference(qconf[a], qconf[b])[:6] / ((b - a) * dt_s)
    return v


def recompute_torques(robot: PinocchioRobot, dt_s: float, q: np.ndarray, qd: np.ndarray,
                      pelvis_pos: np.ndarray, pelvis_quat: np.ndarray,
                      sole_wrenches: dict[str, np.ndarray]):
    """Returns (tau_joints (N, 10) N m, base residual (N, 6), free-flyer configurations (N, nq));
    rows with missing inputs are NaN (configurations: rows without a pelvis orientation)."""
    n = len(q)
    qd = np.where(np.isfinite(qd), qd, derivative(q, dt_s))
    qdd = derivative(qd, dt_s)
    has_quat = np.all(np.isfinite(pelvis_quat), axis=1) & np.any(pelvis_quat != 0, axis=1)
    qconf = np.array([robot.configuration(pelvis_pos[k], pelvis_quat[k], q[k]) if has_quat[k] else
                      np.full(robot.pm.nq, np.nan) for k in range(n)]).reshape(n, robot.pm.nq)
    good = np.all(np.isfinite(qconf), axis=1)
    vb = np.full((n, 6), np.nan)
    if good.any():
        vb[good] = base_tangent_velocity(robot, qconf[good], dt_s)
    ab = np.full((n, 6), np.nan)
    if good.sum() >= 3:
        ab[good] = derivative(vb[good], dt_s)
    tau = np.full((n, q.shape[1]), np.nan)
    residual = np.full((n, 6), np.nan)
    wrench_ok = np.all([np.all(np.isfinite(sole_wrenches[leg]), axis=1) for leg in LEGS], axis=0)
    v_all = np.concatenate([vb, qd], axis=1)
    a_all = np.concatenate([ab, qdd], axis=1)
    run = good & wrench_ok & np.all(np.isfinite(v_all), axis=1) & np.all(np.isfinite(a_all), axis=1)
    for k in np.flatnonzero(run).tolist():
        w = {leg: sole_wrenches[leg][k] for leg in LEGS}
        full = robot.rnea(qconf[k], v_all[k], a_all[k], w)
        tau[k], residual[k] = full[6:], full[:6]
    return tau, residual, qconf
