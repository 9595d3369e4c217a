"""Independent reference by Pinocchio (free-flyer model at the pelvis), for tests and benchmarks.

With the root sole fixed at the world origin (world = root sole frame), the pelvis pose,
velocity and acceleration follow from the joint motion through the sole-frame constraint
J_sole [v_base; qd] = 0 and J_sole [a_base; qdd] + drift = 0 (Pinocchio kinematics only).
`rnea` with zero external forces then returns, in its free-flyer part, the total wrench the
environment must supply (pelvis frame); the ground wrench is that wrench moved to the sole.
The joint torques with contact are rnea(q, v, a, fext) with fext on the stance ankle_roll joint
(local joint frame) such that the free-flyer part is zero.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
from archie_description.model import ArchieModel
from archie_description.pinocchio_model import build_pinocchio_model, configuration


class PinocchioReference:
    def __init__(self, model: ArchieModel):
        self.model = model
        self.pm = build_pinocchio_model(model)
        self.data = self.pm.createData()
        self.sole_frame = {leg: self.pm.getFrameId(f"{leg}_sole") for leg in ("left", "right")}
        self.ankle_joint = {leg: self.pm.getJointId(f"{leg}_ankle_roll") for leg in ("left", "right")}

    def base_motion(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, root: str):
        """(q_full, v_full, a_full) with the `root` sole fixed at the world origin."""
        pm, data, fid = self.pm, self.data, self.sole_frame[root]
        q0 = configuration(np.eye(4), q)
        pin.framesForwardKinematics(pm, data, q0)
        sole_in_pelvis = data.oMf[fid].homogeneous
        q_full = configuration(np.linalg.inv(sole_in_pelvis), q)
        jac = pin.computeFrameJacobian(pm, data, q_full, fid, pin.LOCAL)
        jb, jj = jac[:, :6], jac[:, 6:]
        v_full = np.concatenate([-np.linalg.solve(jb, jj @ qd), qd])
        pin.forwardKinematics(pm, data, q_full, v_full, np.zeros(pm.nv))
        drift = pin.getFrameAcceleration(pm, data, fid, pin.LOCAL).vector
        a_full = np.concatenate([-np.linalg.solve(jb, jj @ qdd + drift), qdd])
        return q_full, v_full, a_full

    def single_support(self, q, qd, qdd, stance: str):
        """(joint torques (10,), ground wrench on the stance sole (6,), sole frame and origin)."""
        pm, data = self.pm, self.data
        q_full, v_full, a_full = self.base_motion(q, qd, qdd, stance)
        tau0 = pin.rnea(pm, data, q_full, v_full, a_full)
        pelvis = data.oMi[1]  # pelvis in world = stance sole frame
        need = pin.Force(tau0[:3], tau0[3:6])  # wrench the environment supplies, pelvis frame
        ground = pelvis.act(need)            # -> world (= sole) frame at the sole origin
        jid = self.ankle_joint[stance]
        fext = [pin.Force.Zero() for _ in range(pm.njoints)]
        fext[jid] = data.oMi[jid].actInv(ground)  # same wrench in the ankle_roll joint frame
        tau = pin.rnea(pm, data, q_full, v_full, a_full, fext)
        return tau[6:].copy(), np.concatenate([ground.linear, ground.angular]), tau[:6].copy()

    def static_torques(self, q, stance: str) -> np.ndarray:
        """Joint torques at rest from Pinocchio's generalized gravity g(q) of the free-flyer model,
        with the stance sole fixed: tau = g_j - J_j^T J_b^{-T} g_b (the contact balances g_b)."""
        pm, data, fid = self.pm, self.data, self.sole_frame[stance]
        q_full, _, _ = self.base_motion(q, np.zeros(10), np.zeros(10), stance)
        grav = pin.computeGeneralizedGravity(pm, data, q_full)
        jac = pin.computeFrameJacobian(pm, data, q_full, fid, pin.LOCAL)
        lam = np.linalg.solve(jac[:, :6].T, grav[:6])
        return grav[6:] - jac[:, 6:].T @ lam

    def centroidal_wrench(self, q, qd, qdd, root: str):
        """(d h_G/dt (6,) [linear, angular] at the CoM in world axes, CoM (3,), total mass) of the
        motion with the `root` sole fixed at the world origin (Pinocchio centroidal functions)."""
        pm, data = self.pm, self.data
        q_full, v_full, a_full = self.base_motion(q, qd, qdd, root)
        dhg = pin.computeCentroidalMomentumTimeVariation(pm, data, q_full, v_full, a_full)
        return np.concatenate([dhg.linear, dhg.angular]), data.com[0].copy(), pin.computeTotalMass(pm)

    def sole_pose(self, q, root: str, leg: str) -> np.ndarray:
        """Pose (4x4) of `leg`'s sole in the root sole frame."""
        q_full, _, _ = self.base_motion(q, np.zeros(10), np.zeros(10), root)
        pin.framesForwardKinematics(self.pm, self.data, q_full)
        return self.data.oMf[self.sole_frame[leg]].homogeneous.copy()
