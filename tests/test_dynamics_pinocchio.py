"""archie_dynamics core against Pinocchio on the URDF (single support, static)."""
import numpy as np
import pytest
from archie_dynamics.solver import InverseDynamics

pytestmark = pytest.mark.timeout(120)
N_RANDOM = 1000


@pytest.fixture(scope="module")
def dyn(model):
    return InverseDynamics(model)


def random_motion(model, n, seed):
    rng = np.random.default_rng(seed)
    lo = np.array([j.lower_rad for j in model.joints])
    hi = np.array([j.upper_rad for j in model.joints])
    vmax = np.array([j.velocity_rad_s for j in model.joints])
    return rng.uniform(lo, hi, (n, 10)), rng.uniform(-vmax, vmax, (n, 10)), rng.uniform(-50, 50, (n, 10))


def test_every_body_is_on_one_link(model, dyn):
    for chain in dyn.chains.values():
        names = [b for link in chain.link_bodies for b in link]
        assert sorted(names) == sorted(model.bodies)
        assert chain.mass_kg.sum() + chain.foot0_mass_kg == pytest.approx(model.total_mass_kg, abs=1e-12)
        assert chain.link_bodies[5] == ("pelvis", "trunk")


@pytest.mark.parametrize("stance", ["left", "right"])
def test_random_single_support_matches_pinocchio(model, dyn, pin_dyn, stance):
    q, qd, qdd = random_motion(model, N_RANDOM, seed=1 if stance == "left" else 2)
    res = dyn.batch(q, qd, qdd, f"{stance}_stance")
    leg = 0 if stance == "left" else 1
    worst_tau = worst_wrench = 0.0
    for k in range(N_RANDOM):
        tau, wrench, base_residual = pin_dyn.single_support(q[k], qd[k], qdd[k], stance)
        assert np.abs(base_residual).max() < 1e-9  # fext balances the free flyer
        worst_tau = max(worst_tau, np.abs(res.tau_nm[k] - tau).max())
        worst_wrench = max(worst_wrench, np.abs(res.foot_wrench[k, leg] - wrench).max())
    assert worst_tau < 1e-8, worst_tau
    assert worst_wrench < 1e-8, worst_wrench
    assert np.all(res.foot_wrench[:, 1 - leg] == 0.0)
    assert np.all(res.root == stance)
    # torques are large enough here for the tolerance to mean something
    assert np.abs(res.tau_nm).max() > 1.0


@pytest.mark.parametrize("phase", ["left_stance", "right_stance", "double_support"])
def test_per_sample_equals_batch(model, dyn, phase):
    """sample() runs the plain-float recursion, batch() the vectorised one."""
    q, qd, qdd = random_motion(model, 20, seed=3)
    rng = np.random.default_rng(5)
    pelvis = np.broadcast_to(np.eye(4), (20, 4, 4)).copy()
    pelvis[:, :3, 3] = rng.uniform(-1, 1, (20, 3))
    for poses in (None, pelvis):
        res = dyn.batch(q, qd, qdd, phase, poses)
        for k in range(20):
            one = dyn.sample(q[k], qd[k], qdd[k], phase, None if poses is None else poses[k])
            assert one.zmp_frame == res.zmp_frame and one.root[0] == res.root[k]
            for field in ("tau_nm", "foot_wrench", "zmp_m", "root_share", "cop_in_sole_m", "root_sole_in_world",
                          "other_sole_in_root", "zmp_margin_m", "min_normal_force_n", "friction_ratio", "admissible"):
                np.testing.assert_allclose(getattr(one, field)[0], getattr(res, field)[k], rtol=0, atol=1e-12,
                                           err_msg=field)


@pytest.mark.parametrize("stance", ["left", "right"])
def test_static_weight_and_generalized_gravity(model, dyn, pin_dyn, stance):
    q, _, _ = random_motion(model, 50, seed=4)
    q[0] = model.nominal_joint_positions_rad()
    zero = np.zeros_like(q)
    res = dyn.batch(q, zero, zero, f"{stance}_stance")
    leg = 0 if stance == "left" else 1
    weight = model.total_mass_kg * model.gravity_m_s2
    np.testing.assert_allclose(res.foot_wrench[:, leg, 2], weight, rtol=0, atol=1e-10)
    np.testing.assert_allclose(res.foot_wrench[:, leg, :2], 0.0, atol=1e-10)
    np.testing.assert_allclose(res.foot_wrench[:, leg, 5], 0.0, atol=1e-10)
    for k in range(len(q)):
        np.testing.assert_allclose(res.tau_nm[k], pin_dyn.static_torques(q[k], stance), rtol=0, atol=1e-9)
    # the static ZMP is the ground projection of the whole-body CoM
    _, com, _ = pin_dyn.centroidal_wrench(q[0], zero[0], zero[0], stance)
    np.testing.assert_allclose(res.zmp_m[0, :2], com[:2], atol=1e-12)


def test_bad_input_is_rejected(dyn):
    z = np.zeros(10)
    with pytest.raises(ValueError, match="unknown support phase"):
        dyn.sample(z, z, z, "flying")
    with pytest.raises(ValueError, match=r"\(N,10\)"):
        dyn.batch(np.zeros((3, 9)), np.zeros((3, 9)), np.zeros((3, 9)), "left_stance")
    with pytest.raises(ValueError, match="friction_coefficient"):
        InverseDynamics(dyn.model, friction_coefficient=0.0)
    with pytest.raises(ValueError, match="double_support_root"):
        InverseDynamics(dyn.model, double_support_root="middle")


@pytest.mark.parametrize("bad", [("fz", 2), ("fx", 0), ("fy_inf", 1)])
def test_one_sample_finish_equals_batch_finish_on_non_finite_wrenches(dyn, bad):
    """The plain-float finish propagates NaN like numpy (min/max of NaN), in double support."""
    name, col = bad
    wrench = np.zeros((1, 2, 6))
    wrench[0, :, 2] = 20.0
    wrench[0, :, 0] = 0.5
    wrench[0, 1, col] = np.inf if name.endswith("inf") else np.nan
    other = np.eye(4)[None].copy()
    other[0, 1, 3] = -0.1
    for share in (0.0, 0.5, 1.0):
        out = dict(tau=np.zeros((1, 10)), wrench=wrench.copy(), zmp=np.array([[0.01, -0.05, 0.0]]),
                   share=np.array([share]), other=other.copy(), pelvis=np.eye(4)[None].copy())
        roots = np.array(["left"], dtype=object)
        one = dyn._finish_one(roots, True, {k: v.copy() for k, v in out.items()}, None)
        ref = dyn._finish(np.zeros((1, 10)), roots, np.array([True]), out, None)
        for field in ("zmp_margin_m", "min_normal_force_n", "friction_ratio", "admissible", "cop_in_sole_m"):
            np.testing.assert_array_equal(getattr(one, field), getattr(ref, field), err_msg=f"{field}, share {share}")
