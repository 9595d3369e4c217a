"""The balance controller of one run (ROS-free): the estimator and the stabilizer together.

`BalanceController.correct(tick of the plan, sensor readings of the same tick)` returns the
corrected joint reference, the estimate and the stabilizer's correction. The torque node and
the in-process runner (archie_sweep.runner) call exactly this, so both compute the same floats.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from archie_description.model import LEGS, ArchieModel

from .estimator import Estimate, EstimatorConfig, StateEstimator
from .stabilizer import Correction, Stabilizer, StabilizerGains


@dataclass(frozen=True)
class SensorReadings:
    """One tick of the robot's own sensors (no ground truth).

    pelvis_rot_in_world: the pelvis attitude (the IMU orientation composed with its mount);
    gyro_in_pelvis_rad_s: the pelvis angular velocity in pelvis axes; ankle_wrench: leg -> (6,)
    ground wrench on the foot at the sole origin, sole frame."""

    time_ns: int
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    pelvis_rot_in_world: np.ndarray
    gyro_in_pelvis_rad_s: np.ndarray
    ankle_wrench: dict


def pelvis_attitude_from_imu(imu_rot_in_world, imu_gyro_in_imu_rad_s, imu_rot_in_pelvis):
    """(pelvis rotation in world, pelvis angular velocity in pelvis axes) of an IMU mounted with
    rotation imu_rot_in_pelvis on the pelvis: R_pelvis = R_imu R_mount^T, w_pelvis = R_mount w_imu."""
    mount = np.asarray(imu_rot_in_pelvis, dtype=float)
    return np.asarray(imu_rot_in_world, float) @ mount.T, mount @ np.asarray(imu_gyro_in_imu_rad_s, float)


class BalanceController:
    """Estimator + stabilizer; `start` once with the plan's first tick, then `correct` per tick."""

    def __init__(self, model: ArchieModel, gains: StabilizerGains | None = None,
                 estimator_config: EstimatorConfig | None = None):
        self.model = model
        self.estimator = StateEstimator(model, estimator_config)
        self.stabilizer = Stabilizer(model, gains)
        self.started = False

    def start(self, q_ref_rad, pelvis_in_world) -> None:
        """Anchor the estimator at the plan's soles of this tick (the robot starts where the plan does)."""
        self.estimator.reset(self.plan_soles(q_ref_rad, pelvis_in_world))
        self.stabilizer.reset()
        self.started = True

    def plan_soles(self, q_ref_rad, pelvis_in_world) -> dict:
        """leg -> the plan's sole origin in world (forward kinematics of the reference)."""
        soles = self.estimator.sole_positions(q_ref_rad)
        pelvis = np.asarray(pelvis_in_world, dtype=float)
        return {leg: pelvis[:3, :3] @ soles[leg] + pelvis[:3, 3] for leg in LEGS}

    def correct(self, ref, sensors: SensorReadings) -> tuple[np.ndarray, np.ndarray, Estimate, Correction]:
        """(q, qd) corrected for the plan's tick `ref` (a DecodedReference), the estimate and the
        correction."""
        if not self.started:
            self.start(ref.q, ref.pelvis_in_world)
        est = self.estimator.update(sensors.time_ns, sensors.q_rad, sensors.qd_rad_s, sensors.pelvis_rot_in_world,
                                    sensors.gyro_in_pelvis_rad_s, sensors.ankle_wrench)
        cor = self.stabilizer.step(sensors.time_ns, ref, self.plan_soles(ref.q, ref.pelvis_in_world), est)
        return cor.q_rad, cor.qd_rad_s, est, cor
