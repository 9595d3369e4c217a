"""Static feedforward for standing (Pinocchio): the torques that hold a double-support posture.

Floating-base statics (Newton-Euler, paper eq. 1-8 at zero velocity and acceleration):
    g(q) = sum_i J_i(q)^T w_i + [0_6; tau]
with g the generalized gravity (pin.computeGeneralizedGravity), J_i the LOCAL Jacobian of sole i
and w_i the ground wrench on sole i (sole frame, at the sole origin, docs/interfaces.md). The six
base rows fix sum_i J_i,base^T w_i = g_base; the foot wrenches are their minimum-norm solution
and tau = g_joints - sum_i J_i,joints^T w_i. Used by the tests, the benchmark and as a standing
feedforward for a command publisher; the closed loop gets its feedforward from the torque node.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from archie_description.model import LEGS, ArchieModel
from archie_description.pinocchio_model import build_pinocchio_model, configuration


def standing_statics(model: ArchieModel, q_rad: np.ndarray | None = None, pelvis_in_world: np.ndarray | None = None):
    """(tau_nm (model order), {leg: ground wrench 6-vector in the sole frame}) for double support."""
    pm = build_pinocchio_model(model)
    data = pm.createData()
    q = model.nominal_joint_positions_rad() if q_rad is None else np.asarray(q_rad, dtype=float)
    if pelvis_in_world is None:
        pelvis_in_world = np.eye(4)
        pelvis_in_world[2, 3] = model.nominal_pelvis_height_m
    qf = configuration(pelvis_in_world, q)
    g = pin.computeGeneralizedGravity(pm, data, qf)
    pin.computeJointJacobians(pm, data, qf)
    pin.updateFramePlacements(pm, data)
    jac = [pin.getFrameJacobian(pm, data, pm.getFrameId(f"{leg}_sole"), pin.LOCAL) for leg in LEGS]
    jt = np.hstack([j.T for j in jac])  # (nv, 12)
    w = np.linalg.lstsq(jt[:6], g[:6], rcond=None)[0]
    tau = g[6:] - jt[6:] @ w
    return tau, {leg: w[6 * k:6 * k + 6] for k, leg in enumerate(LEGS)}
