"""Double support: split, centroidal momentum, CoP in soles, torque continuity at phase switches."""
import numpy as np
import pinocchio as pin
import pytest
from archie_dynamics.admissibility import rectangle_margin
from archie_dynamics.solver import InverseDynamics
from fixtures.synthetic import sample_motion, shift_and_step

pytestmark = pytest.mark.timeout(120)
LEG = {"left": 0, "right": 1}


@pytest.fixture(scope="module")
def walk(model):
    return shift_and_step(model)


def random_double_support(model, n, seed):
    """n closed-chain samples: both soles fixed (random placement, parallel), pelvis oscillating."""
    rng = np.random.default_rng(seed)
    q, qd, qdd = [], [], []
    while len(q) < n:
        right = np.array([rng.uniform(-0.15, 0.15), rng.uniform(-0.26, -0.12), 0.0])
        mid = right / 2
        p0 = np.array([mid[0] + rng.uniform(-0.06, 0.06), mid[1] + rng.uniform(-0.06, 0.06), rng.uniform(0.48, 0.56)])
        amp, w, phi = rng.uniform(-0.04, 0.04, 3), rng.uniform(2, 12, 3), rng.uniform(0, 2 * np.pi, 3)

        def pelvis(t, p0=p0, amp=amp, w=w, phi=phi):
            return p0 + amp * np.sin(w * np.asarray(t)[..., None] + phi)
        soles = {"left": lambda t: np.broadcast_to(np.zeros(3), np.shape(t) + (3,)),
                 "right": lambda t, r=right: np.broadcast_to(r, np.shape(t) + (3,))}
        try:
            m = sample_motion(model, np.array([rng.uniform(0, 2)]), pelvis, soles, lambda t: "double_support")
        except ValueError:  # out of reach
            continue
        q.append(m.q[0]), qd.append(m.qd[0]), qdd.append(m.qdd[0])
    return np.array(q), np.array(qd), np.array(qdd)


def sum_at_com(res, k, com):
    """Sum of both foot wrenches at the CoM, root sole (= world) axes."""
    other = res.other_sole_in_root[k]
    root_leg = LEG[res.root[k]]
    w_root, w_other = res.foot_wrench[k, root_leg], res.foot_wrench[k, 1 - root_leg]
    f_o = other[:3, :3] @ w_other[:3]
    n_o = other[:3, :3] @ w_other[3:] + np.cross(other[:3, 3], f_o)
    force = w_root[:3] + f_o
    moment = w_root[3:] + n_o - np.cross(com, force)
    return np.concatenate([force, moment])


@pytest.mark.parametrize("root", ["left", "right"])
def test_sum_of_foot_wrenches_is_centroidal_momentum_rate_plus_gravity(model, pin_dyn, root):
    q, qd, qdd = random_double_support(model, 200, seed=10)
    dyn = InverseDynamics(model, double_support_root=root)
    res = dyn.batch(q, qd, qdd, "double_support")
    shares = res.root_share
    assert np.any((shares > 0.05) & (shares < 0.95)), "no sample splits the load"
    worst = 0.0
    for k in range(len(q)):
        dhg, com, mass = pin_dyn.centroidal_wrench(q[k], qd[k], qdd[k], root)
        expected = dhg + np.array([0, 0, mass * model.gravity_m_s2, 0, 0, 0])
        worst = max(worst, np.abs(sum_at_com(res, k, com) - expected).max())
        other = "right" if root == "left" else "left"
        np.testing.assert_allclose(res.other_sole_in_root[k], pin_dyn.sole_pose(q[k], root, other), atol=1e-12)
    assert worst < 1e-8, worst


@pytest.mark.parametrize("root", ["left", "right"])
def test_torques_consistent_with_the_split(model, pin_dyn, root):
    """Pinocchio rnea with both foot wrenches as external forces: zero free-flyer residual and
    the same joint torques."""
    q, qd, qdd = random_double_support(model, 100, seed=11)
    res = InverseDynamics(model, double_support_root=root).batch(q, qd, qdd, "double_support")
    pm, data = pin_dyn.pm, pin_dyn.data
    for k in range(len(q)):
        q_full, v_full, a_full = pin_dyn.base_motion(q[k], qd[k], qdd[k], root)
        pin.framesForwardKinematics(pm, data, q_full)
        fext = [pin.Force.Zero() for _ in range(pm.njoints)]
        for leg, i in LEG.items():
            sole = data.oMf[pin_dyn.sole_frame[leg]]
            w = pin.Force(res.foot_wrench[k, i, :3], res.foot_wrench[k, i, 3:])
            fext[pin_dyn.ankle_joint[leg]] = data.oMi[pin_dyn.ankle_joint[leg]].actInv(sole.act(w))
        tau = pin.rnea(pm, data, q_full, v_full, a_full, fext)
        assert np.abs(tau[:6]).max() < 1e-8
        np.testing.assert_allclose(res.tau_nm[k], tau[6:], rtol=0, atol=1e-8)


def test_result_does_not_depend_on_the_root(model):
    q, qd, qdd = random_double_support(model, 100, seed=12)
    a = InverseDynamics(model, double_support_root="left").batch(q, qd, qdd, "double_support")
    b = InverseDynamics(model, double_support_root="right").batch(q, qd, qdd, "double_support")
    np.testing.assert_allclose(a.tau_nm, b.tau_nm, atol=1e-9)
    np.testing.assert_allclose(a.foot_wrench, b.foot_wrench, atol=1e-9)


def test_cop_inside_each_sole_when_zmp_inside_support_polygon(model):
    q, qd, qdd = random_double_support(model, 400, seed=13)
    res = InverseDynamics(model).batch(q, qd, qdd, "double_support")
    inside = res.zmp_margin_m >= 0
    assert inside.sum() > 100 and (~inside).sum() > 5  # both cases occur
    gap = inside & (res.root_share > 0.01) & (res.root_share < 0.99)
    assert gap.sum() > 20
    for leg in (0, 1):
        share = res.root_share if leg == 0 else 1 - res.root_share  # root is left
        loaded = inside & (share > 0)
        margin = rectangle_margin(res.cop_in_sole_m[loaded, leg], model.sole_length_m, model.sole_width_m)
        assert margin.min() >= -1e-12, margin.min()
    # a ZMP inside one sole puts the whole load on that foot
    assert np.all(res.foot_wrench[res.root_share == 1.0, 1] == 0.0)


def test_torques_continuous_across_phase_switches(model, walk):
    """shift_and_step crosses DS -> left SS -> DS -> right SS -> DS. At every switch the
    torque step is no larger than the steps the motion itself makes next to it, and the DS
    split has reached the single-support wrench there."""
    res = InverseDynamics(model).batch(walk.q, walk.qd, walk.qdd, walk.phase, walk.pelvis_in_world)
    assert res.admissible.all() and res.worst_zmp_margin_m > 0.01
    ph = walk.phase
    switches = [i for i in range(1, len(ph)) if ph[i] != ph[i - 1]]
    assert [ph[i] for i in switches] == ["left_stance", "double_support", "right_stance", "double_support"]
    steps = np.abs(np.diff(res.tau_nm, axis=0)).max(axis=1)  # steps[i] = |tau[i+1] - tau[i]|
    for i in switches:
        jump = steps[i - 1]
        neighbours = np.concatenate([steps[i - 11:i - 1], steps[i:i + 10]])
        assert jump <= 1.5 * neighbours.max() + 1e-9, (i, jump, neighbours.max())
        ss = i if ph[i] != "double_support" else i - 1
        stance = "left" if ph[ss] == "left_stance" else "right"
        ds = i - 1 if ph[i - 1] == "double_support" else i
        share_stance = res.root_share[ds] if stance == "left" else 1 - res.root_share[ds]
        assert share_stance == 1.0
        # the double-support samples next to the switch, taken as single support on the next /
        # last stance foot (the other foot free): identical torques and wrenches
        away = -1 if ds < ss else 1
        for k in (ds, ds + away, ds + 2 * away):
            assert ph[k] == "double_support"
            as_ss = InverseDynamics(model).sample(walk.q[k], walk.qd[k], walk.qdd[k], f"{stance}_stance")
            np.testing.assert_allclose(as_ss.tau_nm[0], res.tau_nm[k], atol=1e-9)
            np.testing.assert_allclose(as_ss.foot_wrench[0], res.foot_wrench[k], atol=1e-9)
    # torques are the size of the walk's (the comparison above is not vacuous)
    assert np.abs(res.tau_nm).max() > 1.0


def test_one_sample_split_equals_the_vectorised_split():
    """contact.split_double_support_one (the torque node's per-tick path) gives the vectorised
    split's results: random total wrenches (some unloaded), other-sole poses around a step."""
    from scipy.spatial.transform import Rotation
    from archie_dynamics.contact import split_double_support, split_double_support_one
    rng = np.random.default_rng(11)
    n = 400
    total = np.column_stack([rng.normal(0, 3, n), rng.normal(0, 3, n), rng.uniform(-5, 60, n),
                             rng.normal(0, 2, (n, 3))])
    rot = Rotation.from_euler("z", rng.uniform(-0.4, 0.4, (n, 1))).as_matrix()
    pos = np.column_stack([rng.uniform(-0.35, 0.35, n), rng.uniform(-0.2, 0.2, n), np.zeros(n)])
    pos[::7, 1] = 0.0  # side by side and straight ahead (a slab with b = 0)
    length, width = 0.16, 0.09
    ref = split_double_support(total, rot, pos, length, width)
    for k in range(n):
        one = split_double_support_one(total[k], rot[k], pos[k], length, width)
        for got, want in zip(one, ref):
            np.testing.assert_allclose(np.asarray(got, float), want[k], rtol=0, atol=1e-12, equal_nan=True)
    assert np.any(total[:, 2] <= 0) and np.any((ref[2] > 0) & (ref[2] < 1))
