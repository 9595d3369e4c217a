"""What torque_node computes for one tick, ROS-free; the in-process runner (archie_sweep.runner)
calls the same code, so both give the same floats.

mode feedforward: the command of a tick is the plan's (q, qd) and the Newton-Euler torques of the
plan (paper eq. 1-8); it needs no measurement and may be sent ahead of its tick.
mode stabilized: the command of tick k is computed when the measurements stamped k (encoders,
IMU, ankle F/T) are in: the balance controller (archie_control) corrects (q, qd) and the
Newton-Euler torques are those of the corrected reference (accelerations: the plan's), for the
Correction's support phase and times its load scale (archie_control.stabilizer, eq. 8-9).
A reference without accelerations gets them by backward difference of the velocities of the
previous reference (zero for the first).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from archie_control.controller import BalanceController, SensorReadings
from archie_control.estimator import Estimate
from archie_control.stabilizer import Correction

from .solver import DynamicsResult, InverseDynamics

from .params import MODES, TorqueNodeConfig


class CommandError(ValueError):
    """A tick that cannot be answered; `field` names what was wrong (for rate-limited logs)."""

    def __init__(self, field: str, message: str):
        super().__init__(message)
        self.field = field


@dataclass(frozen=True)
class Command:
    stamp_ns: int
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    tau_nm: np.ndarray          # (10,) model order
    dynamics: DynamicsResult
    estimate: Estimate | None = None
    correction: Correction | None = None


class CommandCore:
    """Per-tick commands of one run; keeps the previous velocities and the controller's state."""

    def __init__(self, model, cfg: TorqueNodeConfig, bounds=None):
        """cfg: the torque node's validated parameters (params.validate); bounds: an
        archie_interfaces JointBounds to check differenced accelerations (None: no check)."""
        if cfg.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {cfg.mode!r}")
        self.model = model
        self.mode = cfg.mode
        self.dyn = InverseDynamics(model, cfg.friction_coefficient, cfg.double_support_root)
        self.controller = BalanceController(model, cfg.gains, cfg.estimator) if cfg.mode == "stabilized" else None
        self.bounds = bounds
        self.prev_velocity: tuple[int, np.ndarray] | None = None

    def accelerations(self, ref) -> np.ndarray:
        """The reference's accelerations, or the backward difference of its velocities."""
        qdd = ref.qdd
        if qdd is None:
            if self.prev_velocity is not None and self.prev_velocity[0] < ref.stamp_ns:
                qdd = (ref.qd - self.prev_velocity[1]) / ((ref.stamp_ns - self.prev_velocity[0]) * 1e-9)
            else:
                qdd = np.zeros_like(ref.qd)
            if self.bounds is not None:
                try:
                    self.bounds.acceleration(qdd, "acceleration (from the velocities)")
                except ValueError as exc:
                    raise CommandError(getattr(exc, "field", "acceleration"), str(exc)) from None
        self.prev_velocity = (ref.stamp_ns, ref.qd)
        return qdd

    def compute(self, ref, sensors: SensorReadings | None = None) -> Command:
        """The command for `ref` (an archie_interfaces DecodedReference); sensors of the same
        tick in mode stabilized. CommandError when nothing finite can be sent."""
        qdd = self.accelerations(ref)
        q, qd, est, cor = ref.q, ref.qd, None, None
        if self.controller is not None:
            if sensors is None:
                raise CommandError("measurements", f"mode stabilized: no measurements for tick {ref.stamp_ns} ns")
            q, qd, est, cor = self.controller.correct(ref, sensors)
        try:
            res = self.dyn.sample(q, qd, qdd, ref.phase if cor is None else cor.support_phase, ref.pelvis_in_world)
        except Exception as exc:  # keep running whatever the reference holds
            raise CommandError("inverse dynamics", f"inverse dynamics failed for tick {ref.stamp_ns} ns: {exc}") from None
        tau = res.tau_nm[0] if cor is None or cor.load_scale == 1.0 else res.tau_nm[0] * cor.load_scale
        bad = [name for name, v in (("position", q), ("velocity", qd), ("effort", tau),
                                    ("foot wrench", res.foot_wrench[0])) if not np.isfinite(v).all()]
        if bad:  # never publish a non-finite command (the ZMP is NaN where the ground would have to pull)
            raise CommandError("inverse dynamics", f"dropping tick {ref.stamp_ns} ns: non-finite {', '.join(bad)}")
        return Command(ref.stamp_ns, np.asarray(q, dtype=float), np.asarray(qd, dtype=float), tau, res,
                       est, cor)
