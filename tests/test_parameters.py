"""archie_interfaces.parameters: the declarative parameter spec (ROS-free validate, defaults,
YAML, table) and its rclpy declare (descriptor, unknown overrides refused)."""
from __future__ import annotations

import pytest
import yaml

from archie_interfaces.parameters import Param, defaults, describe, to_yaml, validate

SPEC = (
    Param("lookahead_ticks", 0, "ticks ahead", bounds=(0, 10)),
    Param("gain", 1.5, "a gain", bounds=(0.0, 10.0), exclusive=(True, False)),
    Param("mode", "lockstep", "time mode", choices=("lockstep", "realtime")),
    Param("flag", False, "a bool"),
    Param("lengths", [0.3, 0.3], "step lengths", bounds=(0.0, None), exclusive=(True, False), length=(1, 3)),
    Param("names", [""], "topics", type="str[]"),
)


def test_defaults_and_types():
    assert defaults(SPEC) == {"lookahead_ticks": 0, "gain": 1.5, "mode": "lockstep", "flag": False,
                              "lengths": [0.3, 0.3], "names": [""]}
    assert [p.type for p in SPEC] == ["int", "float", "str", "bool", "float[]", "str[]"]
    assert validate(SPEC, {}) == defaults(SPEC)


def test_an_int_for_a_float_is_accepted_and_typed():
    v = validate(SPEC, {"gain": 2, "lengths": [1, 2]})
    assert v["gain"] == 2.0 and isinstance(v["gain"], float) and v["lengths"] == [1.0, 2.0]


@pytest.mark.parametrize("values, message", [
    ({"lookahead_ticks": 11}, "parameter lookahead_ticks=11: must be in [0, 10]"),
    ({"lookahead_ticks": -1}, "parameter lookahead_ticks=-1: must be in [0, 10]"),
    ({"lookahead_ticks": 1.0}, "parameter lookahead_ticks: expected an integer, got 1.0"),
    ({"lookahead_ticks": True}, "parameter lookahead_ticks: expected an integer, got True"),
    ({"gain": 0.0}, "parameter gain=0.0: must be in (0, 10]"),
    ({"gain": float("nan")}, "parameter gain=nan: must be a finite number"),
    ({"gain": "high"}, "parameter gain: expected a number, got 'high'"),
    ({"mode": "x"}, "parameter mode='x': must be one of lockstep, realtime"),
    ({"flag": 1}, "parameter flag: expected true/false, got 1"),
    ({"lengths": [0.3, -0.1]}, "parameter lengths[1]=-0.1: must be > 0"),
    ({"lengths": []}, "parameter lengths=[]: must have 1..3 items (got 0)"),
    ({"lengths": [0.1] * 4}, "parameter lengths=[0.1, 0.1, 0.1, 0.1]: must have 1..3 items (got 4)"),
    ({"lengths": 0.3}, "parameter lengths: expected a list of float, got 0.3"),
    ({"names": ["a", 1]}, "parameter names[1]: expected a string, got 1"),
    ({"no_such_param": 1}, "unknown parameter no_such_param"),
])
def test_validate_refuses_with_one_message(values, message):
    with pytest.raises(ValueError) as err:
        validate(SPEC, values)
    assert str(err.value) == message


def test_a_default_breaking_its_own_rule_is_a_spec_error():
    with pytest.raises(ValueError, match="parameter x=20: must be in"):
        Param("x", 20, "x", bounds=(0, 10))
    with pytest.raises(ValueError, match="cannot derive a parameter type"):
        Param("x", [], "x")


def test_yaml_is_a_ros_params_file_of_the_defaults():
    text = to_yaml(SPEC, "some_node", {"use_sim_time": True})
    assert yaml.safe_load(text) == {"some_node": {"ros__parameters": {**defaults(SPEC), "use_sim_time": True}}}
    assert "# ticks ahead [in [0, 10]]" in text


def test_describe_lists_every_parameter_with_its_rule():
    table = describe(SPEC).splitlines()
    assert table[0].split() == ["name", "type", "default", "rule", "description"]
    row = next(r for r in table if r.startswith("lookahead_ticks"))
    assert row.split()[:5] == ["lookahead_ticks", "int", "0", "in", "[0,"] and row.endswith("ticks ahead")


def test_node_specs_bound_the_memory_of_a_gait_plan():
    from archie_gait.gait_node import SPEC as GAIT
    with pytest.raises(ValueError, match="parameter n_steps=100000: must be in \\[0, 100\\]"):
        validate(GAIT, {"n_steps": 100000})
    with pytest.raises(ValueError, match="parameter step_lengths_m=.*must have 1..100 items"):
        validate(GAIT, {"step_lengths_m": [0.3] * 101})


def test_declare_sets_the_descriptor_and_refuses_unknown_overrides():
    import rclpy
    from rclpy.parameter import Parameter

    from archie_interfaces.parameters import declare
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        n = rclpy.create_node("parameters_test", context=ctx,
                              parameter_overrides=[Parameter("gain", value=2), Parameter("use_sim_time", value=True)])
        assert declare(n, SPEC)["gain"] == 2.0
        d = n.describe_parameter("lookahead_ticks")
        assert d.description == "ticks ahead" and d.additional_constraints == "in [0, 10]"
        assert (d.integer_range[0].from_value, d.integer_range[0].to_value) == (0, 10)
        assert n.describe_parameter("gain").floating_point_range[0].to_value == 10.0
        n.destroy_node()
        n = rclpy.create_node("parameters_bad", context=ctx, parameter_overrides=[Parameter("no_such_param", value=1)])
        with pytest.raises(ValueError, match="^unknown parameter no_such_param$"):
            declare(n, SPEC)
        n.destroy_node()
        n = rclpy.create_node("parameters_range", context=ctx, parameter_overrides=[Parameter("lookahead_ticks", value=11)])
        with pytest.raises(ValueError, match="^parameter lookahead_ticks=11: must be in \\[0, 10\\]$"):
            declare(n, SPEC)
        n.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
