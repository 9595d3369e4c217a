"""Pinocchio model of Archie built from the generated URDF (free-flyer root at the pelvis)."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from .model import ArchieModel
from .urdf import urdf_string


def build_pinocchio_model(model: ArchieModel, free_flyer: bool = True) -> pin.Model:
    """Pinocchio model; with free_flyer the configuration is [xyz, quat(xyzw), 10 joints]."""
    urdf = urdf_string(model)
    pm = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer()) if free_flyer else pin.buildModelFromXML(urdf)
    pm.gravity.linear = np.array([0.0, 0.0, -model.gravity_m_s2])
    names = [pm.names[i] for i in range(2 if free_flyer else 1, pm.njoints)]
    if tuple(names) != model.joint_names:
        raise RuntimeError(f"pinocchio joint order {names} differs from the model's {model.joint_names}")
    return pm


def configuration(pelvis_in_world: np.ndarray, q_joints: np.ndarray) -> np.ndarray:
    """Pinocchio free-flyer configuration from a 4x4 pelvis pose and model-order joints."""
    se3 = pin.SE3(pelvis_in_world[:3, :3], pelvis_in_world[:3, 3])
    return np.concatenate([pin.SE3ToXYZQUAT(se3), np.asarray(q_joints, dtype=float)])
