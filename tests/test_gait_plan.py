"""archie_gait core: footsteps, preview control, IK, derivatives, CoM, ZMP support (no DDS)."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import ConvexHull

from archie_description import dh
from archie_description.model import model_from_dict
from archie_description.pinocchio_model import build_pinocchio_model, configuration
from archie_gait.leg_kinematics import IKError
from archie_gait.params import GaitParams
from archie_gait.planner import plan_walk, standing_com_in_world_m

pytestmark = pytest.mark.timeout(120)

# Tracking bound of the cart-table ZMP (see docs/gait.md): the ZMP reference is C^1 with
# rates up to ~1.5 m/s in double support; a preview controller with R = 1e-6 lags such
# ramps by about 1 mm. 2 mm is twice the measured 0.9 mm and 4 % of the 50 mm foot margin.
ZMP_TRACKING_BOUND_M = 0.002


@pytest.fixture(scope="module")
def plan(model):
    return plan_walk(model)


@pytest.fixture(scope="module")
def pin_model(model):
    pm = build_pinocchio_model(model)
    return pm, pm.createData()


def _pin_q_v_a(plan, k):
    q = configuration(plan.pelvis_in_world[k], plan.q_rad[k])
    v = np.concatenate([plan.pelvis_vel_in_world_m_s[k], np.zeros(3), plan.qd_rad_s[k]])
    a = np.concatenate([plan.pelvis_acc_in_world_m_s2[k], np.zeros(3), plan.qdd_rad_s2[k]])
    return q, v, a  # pelvis upright: local and world linear velocities coincide


def test_default_footsteps_reproduce_the_paper(model, plan):
    steps = plan.footsteps
    assert [s.leg for s in steps] == ["right", "left", "right"]
    assert steps[0].to_in_world_m[0] == pytest.approx(0.30)
    assert steps[1].to_in_world_m[0] == pytest.approx(0.60)
    assert steps[2].to_in_world_m[0] == pytest.approx(0.60)  # closing step: alongside
    for s in steps:
        assert s.to_in_world_m[1] == pytest.approx(s.from_in_world_m[1])  # step width = hip width
        assert abs(s.to_in_world_m[1]) == pytest.approx(model.hip_width_m / 2)
    end = {leg: plan.sole_in_world(leg)[-1][:3, 3] for leg in ("left", "right")}
    assert end["left"][0] == pytest.approx(0.6) and end["right"][0] == pytest.approx(0.6)
    assert set(np.unique(plan.phase)) == {"double_support", "left_stance", "right_stance"}


def test_first_sample_is_the_standing_pose_at_rest(model, plan):
    """The plan starts in the balanced stand (the simulator's start posture): CoM over the middle of the soles."""
    pelvis0, q0 = model.standing_pose()
    np.testing.assert_allclose(plan.q_rad[0], q0, atol=1e-9)
    np.testing.assert_allclose(plan.pelvis_in_world[0], pelvis0, atol=1e-9)
    np.testing.assert_allclose(plan.pelvis_in_world[0][:3, :3], np.eye(3), atol=0)
    for leg, p in model.nominal_sole_positions_in_world_m().items():
        np.testing.assert_allclose(plan.sole_in_world(leg)[0][:3, 3], p, atol=1e-12)
    assert np.abs(plan.qd_rad_s[0]).max() < 1e-9 and np.abs(plan.qdd_rad_s2[0]).max() < 1e-9
    com0 = standing_com_in_world_m(model)
    np.testing.assert_allclose(com0[:2], [0.0, 0.0], atol=1e-9)  # the middle of the soles
    np.testing.assert_allclose(plan.zmp_ref_in_world_m[0, :2], com0[:2], atol=1e-12)
    # No ZMP jump at the start (the standing phase is longer than the preview horizon).
    assert np.abs(plan.zmp_cart_table_in_world_m[:20, :2] - com0[:2]).max() < 1e-9
    assert plan.phase[0] == "double_support"


def test_ends_standing_settled(model, plan):
    assert plan.phase[-1] == "double_support"
    pelvis0, q0 = model.standing_pose()  # the balanced stand again, 0.6 m ahead
    np.testing.assert_allclose(plan.q_rad[-1], q0, atol=1e-4)
    np.testing.assert_allclose(plan.pelvis_in_world[-1][:3, 3], pelvis0[:3, 3] + [0.6, 0.0, 0.0], atol=1e-4)
    assert np.abs(plan.com_vel_ref_in_world_m_s[-1]).max() < 1e-4


def test_preview_is_stable_and_tracks_within_bound(plan):
    rho = plan.gains.spectral_radius
    err = np.abs(plan.zmp_cart_table_in_world_m[:, :2] - plan.zmp_ref_in_world_m[:, :2]).max()
    print(f"\nclosed-loop spectral radius {rho:.6f}; ZMP tracking error max {err * 1e3:.3f} mm "
          f"(bound {ZMP_TRACKING_BOUND_M * 1e3} mm)")
    assert rho < 1.0
    assert err < ZMP_TRACKING_BOUND_M


def test_fk_of_ik_matches_poses_pinocchio_and_dh(model, plan, pin_model):
    pm, pd = pin_model
    fid = {leg: pm.getFrameId(f"{leg}_sole") for leg in ("left", "right")}
    worst_pin = worst_dh = 0.0
    for k in range(plan.n):
        q = configuration(plan.pelvis_in_world[k], plan.q_rad[k])
        pin.framesForwardKinematics(pm, pd, q)
        for leg in ("left", "right"):
            worst_pin = max(worst_pin, np.abs(pd.oMf[fid[leg]].homogeneous - plan.sole_in_world(leg)[k]).max())
        fk = dh.fk_dh(model, plan.q_rad[k], "left")
        left = plan.left_sole_in_world[k]
        worst_dh = max(worst_dh,
                       np.abs(left @ fk["swing_sole_in_stance_sole"] - plan.right_sole_in_world[k]).max(),
                       np.abs(left @ fk["pelvis_in_stance_sole"] - plan.pelvis_in_world[k]).max())
    print(f"\nFK(IK) max pose error: Pinocchio {worst_pin:.2e}, DH {worst_dh:.2e}")
    assert worst_pin < 1e-9 and worst_dh < 1e-9


def test_joint_limits_respected(model, plan):
    lower = np.array([j.lower_rad for j in model.joints])
    upper = np.array([j.upper_rad for j in model.joints])
    assert np.all(plan.q_rad >= lower) and np.all(plan.q_rad <= upper)
    vmax = np.array([j.velocity_rad_s for j in model.joints])
    assert np.all(np.abs(plan.qd_rad_s) <= vmax)


def test_whole_body_com_follows_the_plan(plan, pin_model):
    """Pinocchio CoM, CoM velocity and acceleration from (q, qd, qdd) equal the plan."""
    pm, pd = pin_model
    worst = np.zeros(3)
    for k in range(0, plan.n):
        q, v, a = _pin_q_v_a(plan, k)
        pin.centerOfMass(pm, pd, q, v, a)
        worst = np.maximum(worst, [np.abs(pd.com[0] - plan.com_ref_in_world_m[k]).max(),
                                   np.abs(pd.vcom[0] - plan.com_vel_ref_in_world_m_s[k]).max(),
                                   np.abs(pd.acom[0] - plan.com_acc_ref_in_world_m_s2[k]).max()])
    print(f"\nwhole-body CoM vs plan: pos {worst[0]:.1e} m, vel {worst[1]:.1e} m/s, acc {worst[2]:.1e} m/s^2")
    assert worst[0] < 1e-9 and worst[1] < 1e-9 and worst[2] < 1e-7


def test_sole_velocities_from_qd_match_and_swing_lands_at_rest(plan, pin_model):
    """J(q) v of each sole (Pinocchio) equals the planned sole velocity; zero at touchdown."""
    pm, pd = pin_model
    fid = {leg: pm.getFrameId(f"{leg}_sole") for leg in ("left", "right")}
    worst = 0.0
    for k in range(plan.n):
        q, v, a = _pin_q_v_a(plan, k)
        pin.forwardKinematics(pm, pd, q, v)
        for leg in ("left", "right"):
            vel = pin.getFrameVelocity(pm, pd, fid[leg], pin.LOCAL_WORLD_ALIGNED)
            worst = max(worst, np.abs(vel.linear - plan.sole_vel_in_world_m_s(leg)[k]).max(), np.abs(vel.angular).max())
    assert worst < 1e-9
    for seg in plan.segments:
        if seg.swing is None:
            continue
        k = seg.end_tick  # touchdown
        q, v, a = _pin_q_v_a(plan, k)
        pin.forwardKinematics(pm, pd, q, v, a)
        leg = seg.swing.leg
        vel = pin.getFrameVelocity(pm, pd, fid[leg], pin.LOCAL_WORLD_ALIGNED)
        acc = pin.getFrameClassicalAcceleration(pm, pd, fid[leg], pin.LOCAL_WORLD_ALIGNED)
        assert np.abs(vel.vector).max() < 1e-9, f"step {seg.swing.index}: swing foot moving at touchdown"
        assert np.abs(acc.linear).max() < 1e-7
        np.testing.assert_allclose(plan.sole_in_world(leg)[k][:3, 3], seg.swing.to_in_world_m, atol=1e-12)


def _derivative_errors(plan):
    dt = plan.dt_s
    qd_cd = (plan.q_rad[2:] - plan.q_rad[:-2]) / (2 * dt)
    qdd_cd = (plan.qd_rad_s[2:] - plan.qd_rad_s[:-2]) / (2 * dt)
    return np.abs(qd_cd - plan.qd_rad_s[1:-1]).max(), np.abs(qdd_cd - plan.qdd_rad_s2[1:-1]).max()


def test_derivatives_agree_with_central_differences(model, plan):
    e_qd, e_qdd = _derivative_errors(plan)
    fine = plan_walk(model, GaitParams(control_dt_s=plan.dt_s / 2))
    f_qd, f_qdd = _derivative_errors(fine)
    print(f"\ncentral differences vs analytic at {plan.dt_s * 1e3} ms: qd {e_qd:.2e} rad/s "
          f"(max |qd| {np.abs(plan.qd_rad_s).max():.2f}), qdd {e_qdd:.2e} rad/s^2 "
          f"(max |qdd| {np.abs(plan.qdd_rad_s2).max():.1f}); at half dt: {f_qd:.2e}, {f_qdd:.2e}")
    assert e_qd < 1e-3 * np.abs(plan.qd_rad_s).max()
    assert e_qdd < 3e-2 * np.abs(plan.qdd_rad_s2).max()
    # Truncation error only: it shrinks at least like dt (dt^2 where the plan is smooth).
    assert f_qd < e_qd / 3 and f_qdd < e_qdd / 1.8


def test_derivative_check_detects_inconsistent_rates(plan):
    """The comparison above can fail: a 1 % rate error or a missing pelvis term is caught."""
    import copy
    bad = copy.copy(plan)
    bad.qd_rad_s = plan.qd_rad_s * 1.01
    e_qd, _ = _derivative_errors(bad)
    assert not e_qd < 1e-3 * np.abs(plan.qd_rad_s).max()
    bad = copy.copy(plan)
    bad.qdd_rad_s2 = plan.qdd_rad_s2.copy()
    bad.qdd_rad_s2[:, 2] += 0.05 * np.abs(plan.qdd_rad_s2).max() * np.sin(plan.t_s)
    _, e_qdd = _derivative_errors(bad)
    assert not e_qdd < 3e-2 * np.abs(plan.qdd_rad_s2).max()


def support_margin_m(model, plan, zmp):
    """Signed distance (m, > 0 inside) of each ZMP sample to the support polygon."""
    hx, hy = model.sole_length_m / 2, model.sole_width_m / 2
    corners = np.array([[hx, hy], [hx, -hy], [-hx, -hy], [-hx, hy]])
    out = np.empty(plan.n)
    for k in range(plan.n):
        feet = {"left_stance": ["left"], "right_stance": ["right"]}.get(plan.phase[k], ["left", "right"])
        pts = np.vstack([plan.sole_in_world(leg)[k][:2, 3] + corners for leg in feet])
        eq = ConvexHull(pts).equations  # n . x + c <= 0 inside, |n| = 1
        out[k] = -np.max(eq[:, :2] @ zmp[k, :2] + eq[:, 2])
    return out


def test_zmp_inside_support_polygon(model, plan):
    for name, zmp in (("reference", plan.zmp_ref_in_world_m), ("cart-table", plan.zmp_cart_table_in_world_m)):
        m = support_margin_m(model, plan, zmp)
        print(f"\nplanned ZMP ({name}) support margin: min {m.min() * 1e3:.1f} mm at t = {plan.t_s[m.argmin()]:.3f} s")
        assert m.min() > 0.03


def test_ten_steps_and_variable_lengths(model):
    ten = plan_walk(model, GaitParams.forward(10))
    assert len(ten.footsteps) == 11
    assert ten.left_sole_in_world[-1][0, 3] == pytest.approx(3.0)
    assert ten.right_sole_in_world[-1][0, 3] == pytest.approx(3.0)
    assert support_margin_m(model, ten, ten.zmp_cart_table_in_world_m).min() > 0.03
    var = plan_walk(model, GaitParams(step_lengths_m=(0.2, 0.3, 0.25), first_swing_leg="left"))
    xs = [s.to_in_world_m[0] for s in var.footsteps]
    np.testing.assert_allclose(xs, [0.2, 0.5, 0.75, 0.75])
    assert [s.leg for s in var.footsteps] == ["left", "right", "left", "right"]


def test_walk_ticks_are_the_timelines(model):
    """GaitParams.walk_ticks (no model, no numpy) counts the ticks build_timeline lays out."""
    from archie_gait.footsteps import build_timeline
    for params in (GaitParams(), GaitParams.forward(10, control_dt_s=0.01), GaitParams(
            step_lengths_m=(0.2, 0.3, 0.25), single_support_s=0.63, double_support_s=0.21, control_dt_s=0.004,
            initial_stand_s=3.1, final_stand_s=2.2)):
        segments, _ = build_timeline(model, params, np.zeros(2))
        assert params.walk_ticks() == segments[-1].end_tick


@pytest.mark.parametrize("kw, name", [
    (dict(single_support_s=-0.5), "single_support_s"),
    (dict(double_support_s=0.0), "double_support_s"),
    (dict(step_lengths_m=(0.3, 0.9)), "step_lengths_m[1]"),
    (dict(step_lengths_m=(0.3, -0.1)), "step_lengths_m[1]"),
    (dict(step_lengths_m=()), "step_lengths_m"),
    (dict(initial_stand_s=1.0), "initial_stand_s"),
    (dict(first_swing_leg="middle"), "first_swing_leg"),
    (dict(swing_height_m=float("nan")), "swing_height_m"),
    (dict(preview_r=-1e-6), "preview_r"),
    (dict(zmp_heel_to_toe_m=0.5), "zmp_heel_to_toe_m"),
])
def test_bad_parameters_raise_naming_the_parameter(model, kw, name):
    with pytest.raises(ValueError) as exc:
        plan_walk(model, GaitParams(**kw))
    assert str(exc.value).startswith(name)


def test_unreachable_pose_and_joint_limit_name_sample_and_joint(model):
    with pytest.raises(IKError, match=r"^step_lengths_m: unreachable at sample \d+ \(t = [0-9.]+ s, .*leg out of reach"):
        plan_walk(model, GaitParams(step_lengths_m=(0.28, 0.28), max_reach_ratio=0.9))
    raw = dict(model.raw)
    raw["joint_limits"] = {**raw["joint_limits"], "hip_pitch": {**raw["joint_limits"]["hip_pitch"], "lower_rad": -0.7}}
    with pytest.raises(IKError, match=r"sample \d+ .*step \d .*hip_pitch = .* outside"):
        plan_walk(model_from_dict(raw))
