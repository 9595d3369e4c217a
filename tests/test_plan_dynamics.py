"""Cross-package check: the gait's plan, fed to the inverse-dynamics core, is
physically admissible at every sample (positive normal forces, ZMP inside the support
polygon, friction inside the cone) and its dynamics ZMP follows the planned ZMP."""
from __future__ import annotations

import numpy as np
import pytest

from archie_description import load_model
from archie_dynamics.solver import InverseDynamics
from archie_gait import GaitParams, plan_walk

MODEL = load_model()
MIN_MARGIN_M = 0.03      # single support holds the ZMP near the sole centre (half width 50 mm)
# The cart-table model ignores the swing leg's dynamics (17 % of the mass): the whole-body ZMP
# departs from the plan by up to ~2 cm while a leg swings (measured: median 0.5 mm for 2 steps,
# 5 mm for 10, max 19 mm for both).
ZMP_MEDIAN_DEV_M = 0.010
ZMP_MAX_DEV_M = 0.025


@pytest.mark.parametrize("steps", [2, 10])
@pytest.mark.timeout(300)
def test_plan_is_admissible(steps):
    plan = plan_walk(MODEL, GaitParams.forward(steps, 0.30))
    res = InverseDynamics(MODEL).batch(plan.q_rad, plan.qd_rad_s, plan.qdd_rad_s2, plan.phase,
                                       pelvis_in_world=plan.pelvis_in_world)
    assert res.zmp_frame == "world"
    assert bool(np.all(res.admissible)), f"{int((~res.admissible).sum())} inadmissible samples"
    assert res.worst_zmp_margin_m >= MIN_MARGIN_M, res.worst_zmp_margin_m
    assert np.all(res.min_normal_force_n > 0)
    dev = np.linalg.norm(res.zmp_m[:, :2] - plan.zmp_ref_in_world_m[:, :2], axis=1)
    assert np.median(dev) < ZMP_MEDIAN_DEV_M, np.median(dev)
    assert dev.max() < ZMP_MAX_DEV_M, dev.max()
    # Torques stay inside the model's limits over the whole plan.
    limits = np.array([j.effort_nm for j in MODEL.joints])
    assert np.all(np.abs(res.tau_nm) < limits), np.abs(res.tau_nm).max(axis=0)
