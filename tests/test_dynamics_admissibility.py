"""Admissibility monitor, support-polygon geometry and parameter checks."""
import numpy as np
import pytest
from archie_dynamics import admissibility as adm
from archie_dynamics.params import SPEC, validate
from archie_interfaces.parameters import defaults as spec_defaults
from archie_dynamics.solver import InverseDynamics
from fixtures.synthetic import joints_from_task

pytestmark = pytest.mark.timeout(60)


def test_polygon_signed_distance():
    square = adm.convex_hull(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]], dtype=float))
    assert len(square) == 4
    assert adm.signed_distance_to_polygon(np.array([0.5, 0.5]), square) == pytest.approx(0.5)
    assert adm.signed_distance_to_polygon(np.array([0.9, 0.5]), square) == pytest.approx(0.1)
    assert adm.signed_distance_to_polygon(np.array([2.0, 0.5]), square) == pytest.approx(-1.0)
    assert adm.signed_distance_to_polygon(np.array([2.0, 2.0]), square) == pytest.approx(-np.sqrt(2))
    m = adm.rectangle_margin(np.array([[0, 0, 0], [0.08, 0, 0], [0.1, 0, 0], [0.1, 0.06, 0]]), 0.18, 0.10)
    np.testing.assert_allclose(m, [0.05, 0.01, -0.01, -np.sqrt(2) * 0.01], atol=1e-15)
    np.testing.assert_allclose(adm.friction_ratio(np.array([[3.0, 4.0, 10.0, 0, 0, 0], [1.0, 0, -1.0, 0, 0, 0]])),
                               [0.5, np.inf])


def test_margin_nan_rule():
    """A NaN point has no margin (NaN); an infinite one is infinitely outside (-inf)."""
    square = adm.convex_hull(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float))
    assert np.isnan(adm.signed_distance_to_polygon(np.array([np.nan, 0.5]), square))
    assert np.isnan(adm.signed_distance_to_polygon(np.array([0.5, 0.5]), square[:2]))
    assert adm.signed_distance_to_polygon(np.array([np.inf, 0.5]), square) == -np.inf
    m = adm.rectangle_margin(np.array([[np.nan, 0, 0], [np.inf, 0, 0], [0, -np.inf, 0]]), 0.18, 0.10)
    assert np.isnan(m[0]) and m[1] == m[2] == -np.inf
    assert np.isnan(adm.rectangle_margin_one(0.0, np.nan, 0.18, 0.10))
    assert adm.rectangle_margin_one(-np.inf, 0.0, 0.18, 0.10) == -np.inf


def standing(model, pelvis_xy, soles=None):
    soles = soles or model.nominal_sole_positions_in_world_m()
    pelvis = np.array([pelvis_xy[0], pelvis_xy[1], model.nominal_pelvis_height_m - 0.02])
    return joints_from_task(model, pelvis, soles)


def test_static_double_support_polygon_margin(model):
    """Feet side by side: the hull spans both soles; a CoM in the gap is admissible, its margin
    the distance to the nearest hull edge."""
    dyn = InverseDynamics(model)
    q = standing(model, [0.0, -0.025])
    res = dyn.sample(q, np.zeros(10), np.zeros(10), "double_support")
    zmp = res.zmp_m[0]  # left sole frame; hull x in [-0.09, 0.09], y in [-0.19, 0.05]
    expected = min(0.09 - abs(zmp[0]), 0.05 - zmp[1], zmp[1] + 0.19)
    assert res.zmp_margin_m[0] == pytest.approx(expected, abs=1e-12)
    assert res.admissible[0] and 0 < res.root_share[0] < 1
    assert res.min_normal_force_n[0] == pytest.approx(min(res.foot_wrench[0, :, 2]))
    # the same posture in single support on the left foot: the ZMP is outside the left sole
    single = dyn.sample(q, np.zeros(10), np.zeros(10), "left_stance")
    assert single.zmp_margin_m[0] < 0 and not single.admissible[0]


def test_violations_are_reported(model):
    dyn = InverseDynamics(model, friction_coefficient=0.3)
    q = standing(model, [0.0, 0.045])  # CoM near the left sole centre
    z = np.zeros(10)
    ok = dyn.sample(q, z, z, "left_stance")
    assert ok.admissible[0] and ok.zmp_margin_m[0] > 0.03
    # knees extending fast upward and the hips/ankles pitching: lateral/forward push
    hard = np.zeros(10)
    hard[model.leg_joint_indices("left")] = [0, -60.0, 0, 60.0, 0]
    slip = dyn.sample(q, z, hard, "left_stance")
    assert slip.friction_ratio[0] > 0.3 and not slip.admissible[0]
    # the pelvis falling faster than gravity: the ground would have to pull
    fall = np.zeros(10)
    fall[model.leg_joint_indices("left")] = [0, -200.0, 400.0, -200.0, 0]
    lift = dyn.sample(q, z, fall, "left_stance")
    assert lift.min_normal_force_n[0] < 0 and not lift.admissible[0]
    assert np.isnan(lift.zmp_m[0]).all() and lift.zmp_margin_m[0] == -np.inf
    batch = dyn.batch(np.stack([q] * 3), np.zeros((3, 10)), np.stack([z, hard, fall]), "left_stance")
    assert batch.worst_zmp_margin_m == -np.inf
    np.testing.assert_array_equal(batch.admissible, [True, False, False])


def test_parameter_validation():
    defaults = spec_defaults(SPEC)
    cfg = validate(defaults)
    assert cfg.friction_coefficient == 0.6 and cfg.double_support_root == "left"
    for name, bad in (("friction_coefficient", 0.0), ("friction_coefficient", float("nan")),
                      ("double_support_root", "both"), ("buffer_size", 0), ("buffer_size", 1001)):
        with pytest.raises(ValueError, match=f"parameter {name}"):
            validate(defaults | {name: bad})


def test_config_file_holds_the_declared_defaults():
    from pathlib import Path
    import yaml
    path = Path(__file__).parents[1] / "ros2_ws/src/archie_dynamics/config/torque_node.yaml"
    values = yaml.safe_load(path.read_text())["torque_node"]["ros__parameters"]
    assert values == spec_defaults(SPEC)
