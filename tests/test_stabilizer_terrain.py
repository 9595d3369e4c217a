"""The stabilizer's terrain and model-error laws (archie_control.stabilizer, eq. 5-9): the load
scale's reference weight against the simulator's F/T sensors, the sensed support phase, the load
scale's estimate, the force split from the desired CoPs, and in the closed loop (in process,
archie_sweep.runner) the model-error and terrain cases the stabilized walk must survive."""
from __future__ import annotations

import math

import numpy as np
import pytest

from archie_control.estimator import Estimate
from archie_control.stabilizer import LOAD_SCALE_BOUNDS, Stabilizer, StabilizerGains, sensed_weight_n
from archie_description.model import LEGS, load_model
from archie_sweep.axes import node_parameters
from archie_sweep.runner import RunSpec, run


def _estimate(fz_left: float, fz_right: float, contact=None, sole_y_m=0.07) -> Estimate:
    """A standing estimate with the given sensed normal forces (N); soles at y = +-sole_y_m."""
    contact = contact or {"left": fz_left > 8.0, "right": fz_right > 8.0}
    soles = {"left": np.array([0.0, sole_y_m, 0.0]), "right": np.array([0.0, -sole_y_m, 0.0])}
    zero3 = np.zeros(3)
    return Estimate(0, np.array([0.0, 0.0, 0.55]), np.eye(3), zero3, zero3, np.array([0.0, 0.0, 0.5]), zero3,
                    np.array([0.0, 0.0, 0.5]), math.sqrt(9.81 / 0.5), contact,
                    {"left": fz_left, "right": fz_right},
                    {"left": np.array([0, 0, fz_left, 0, 0, 0.0]), "right": np.array([0, 0, fz_right, 0, 0, 0.0])},
                    soles, {leg: np.eye(3) for leg in LEGS}, np.array([0.0, 0.0, 0.0]))


def test_sensed_weight_is_what_the_ankle_sensors_carry_standing():
    """The feet are below the F/T sensors: standing still, the sensed normal forces sum to the
    weight of the rest (the simulator's ankle wrenches, nominal robot, 1.0-2.0 s of the stand)."""
    model = load_model()
    feet_kg = model.bodies["left_foot"].mass_kg + model.bodies["right_foot"].mass_kg
    assert sensed_weight_n(model) == pytest.approx((model.total_mass_kg - feet_kg) * model.gravity_m_s2, rel=1e-12)
    trace = []
    run(RunSpec(gait={"initial_stand_s": 2.8}, torque={"mode": "stabilized"}, extra_s=-7.0), trace=trace)
    sums = [sum(m.foot_wrench_ankle[leg][2] for leg in LEGS) for m, _, _ in trace if 1.0 <= m.time_ns * 1e-9 <= 2.0]
    assert len(sums) > 150
    assert np.mean(sums) == pytest.approx(sensed_weight_n(model), rel=0.01)


def test_support_phase_follows_the_sensed_contacts():
    """The feedforward's phase: a foot the plan has on the ground counts once it touched down since
    its swing; a swing foot counts while it is loaded."""
    model = load_model()
    stab = Stabilizer(model, StabilizerGains(sensed_support_phase=True))
    stab.touched_down = {"left": False, "right": True}        # left swinging, touching down early
    assert stab._support_phase("right_stance", _estimate(20.0, 20.0)) == "double_support"
    stab.touched_down = {"left": True, "right": False}        # the right lands late (lower ground)
    assert stab._support_phase("double_support", _estimate(38.0, 0.0)) == "left_stance"
    stab.touched_down = {"left": True, "right": True}         # a landed foot bouncing off for a tick
    assert stab._support_phase("double_support", _estimate(38.0, 0.0)) == "double_support"
    stab.touched_down = {"left": False, "right": False}
    assert stab._support_phase("left_stance", _estimate(0.0, 0.0)) == "left_stance"  # nothing: the plan's
    assert stab._support_phase("double_support", _estimate(0.0, 38.0)) == "right_stance"
    off = Stabilizer(model, StabilizerGains(sensed_support_phase=False))
    assert off._support_phase("left_stance", _estimate(20.0, 20.0)) == "left_stance"


def test_load_scale_converges_to_the_sensed_ratio_and_is_bounded():
    model = load_model()
    w = sensed_weight_n(model)
    tau_s, dt = 0.5, 0.005
    stab = Stabilizer(model, StabilizerGains(load_scale_filter_s=tau_s))
    for _ in range(int(5 * tau_s / dt)):
        s = stab._load_scale(dt, _estimate(0.35 * w, 0.35 * w))
    assert s == pytest.approx(0.7, abs=0.7 * 0.01)  # within 1 % after 5 time constants
    for _ in range(400):
        s = stab._load_scale(dt, _estimate(0.0, 0.0))  # no contact: held
    assert s == pytest.approx(0.7, abs=0.7 * 0.01)
    for _ in range(int(8 * tau_s / dt)):
        s = stab._load_scale(dt, _estimate(2.0 * w, 2.0 * w))  # a landing impact's forces: bounded
    assert LOAD_SCALE_BOUNDS[1] - 0.01 < s <= LOAD_SCALE_BOUNDS[1]
    off = Stabilizer(model, StabilizerGains(load_scale_filter_s=0.0))
    assert off._load_scale(dt, _estimate(0.35 * w, 0.35 * w)) == 1.0


class _Ref:
    """The few fields of a DecodedReference the force difference control reads."""

    def __init__(self, model):
        self.phase = "double_support"
        self.pelvis_in_world = np.eye(4)
        self.pelvis_in_world[2, 3] = model.nominal_pelvis_height_m


@pytest.mark.parametrize("from_cop", [True, False])
def test_force_split_from_the_desired_cops(from_cop):
    """Equal sensed forces and a desired ZMP inside the left sole (shrunk by the margin): the leg
    length difference dz falls (left sole lowered, right raised) at the gain times the desired
    force difference, all the load on the left (38 N) from the desired CoPs, a partial split
    (21.7 N) from the sole origins."""
    model = load_model()
    stab = Stabilizer(model, StabilizerGains(force_diff_share_from_cop=from_cop, force_diff_return_s=1e3))
    plan_soles = {"left": np.array([0.0, 0.07, 0.0]), "right": np.array([0.0, -0.07, 0.0])}
    q = np.zeros(10)
    est = _estimate(19.0, 19.0)
    p_d = np.array([0.0, 0.04])  # left sole: y 0.02..0.12, shrunk by 0.01: 0.03..0.11
    stab._force_difference(0.005, _Ref(model), plan_soles, p_d, est, q)
    # desired F_L - F_R: from the CoPs (1 - 2*0) * 38 = 38 N; from the origins (1 - 2*0.214) * 38 = 21.7 N
    desired = 38.0 if from_cop else (1.0 - 2.0 * (0.07 - 0.04) / 0.14) * 38.0
    assert stab.dz == pytest.approx(-stab.gains.force_diff_gain_m_per_ns * desired * 0.005, rel=1e-6)


# Model errors and terrain of issue 13 that the stabilized walk (default gains) survives, with the
# distance goal; the feedforward mode falls in all of them but the delay, which it ignores
# (scripts/bench_stabilizer.py, README).
CASES = {
    "masses x0.7": {"mass_scale": 0.7},
    "2 cm step up": {"step_height_m": 0.02},
    "2 cm step down": {"step_height_m": -0.02},
    "slope +5 deg pitch": {"slope_pitch_rad": math.radians(5.0)},
    "slope -5 deg roll": {"slope_roll_rad": math.radians(-5.0)},
    "2 ticks extra delay": {"delay_ticks": 2},
}


@pytest.mark.parametrize("axes", list(CASES.values()), ids=list(CASES))
def test_stabilized_walk_survives(axes):
    gait, sim, opts = node_parameters({"steps": 2, **axes})
    r = run(RunSpec(gait=gait, sim=sim, delay_ticks=opts["delay_ticks"], torque={"mode": "stabilized"}))
    assert r.success and r.distance_m >= 0.55, r
