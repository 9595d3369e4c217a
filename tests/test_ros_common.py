"""Shared node plumbing (archie_interfaces.ros_common): parameter typing, refusal of wrong
types, rejection of runtime changes, joint-vector validation."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter

from archie_interfaces.parameters import Param, declare
from archie_interfaces.ros_common import reorder_joints
from ros_helpers import ros_env

SPEC = [Param("gain", 1.5, "a float"), Param("count", 3, "an int"), Param("name", "x", "a string"),
        Param("flag", False, "a bool"), Param("lengths", [0.3, 0.3], "floats")]


@pytest.fixture
def node():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    n = rclpy.create_node("ros_common_test", context=ctx,
                          parameter_overrides=[Parameter("gain", value=2), Parameter("lengths", value=[1, 2, 3])])
    yield n
    n.destroy_node()
    rclpy.shutdown(context=ctx)


def test_values_are_typed_like_the_defaults_and_read_once(node):
    v = declare(node, SPEC)
    assert v == {"gain": 2.0, "count": 3, "name": "x", "flag": False, "lengths": [1.0, 2.0, 3.0]}
    assert isinstance(v["gain"], float)
    result = node.set_parameters([Parameter("gain", value=5.0)])[0]
    assert not result.successful and "read at start only" in result.reason
    assert node.get_parameter("gain").value == 2


def test_wrong_type_is_refused_naming_the_parameter():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    n = rclpy.create_node("ros_common_bad", context=ctx, parameter_overrides=[Parameter("count", value="many")])
    try:
        with pytest.raises(ValueError, match="parameter count: expected an integer"):
            declare(n, SPEC)
    finally:
        n.destroy_node()
        rclpy.shutdown(context=ctx)


@pytest.mark.timeout(60)
def test_node_refuses_to_start_on_a_wrong_parameter_type():
    exe = Path(sys.executable).parent / "torque_node"
    r = subprocess.run([str(exe), "--ros-args", "-p", "friction_coefficient:=slippery"], env=ros_env(),
                       capture_output=True, text=True, timeout=50)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "friction_coefficient" in r.stderr and "Traceback" not in r.stderr


def test_reorder_joints_validates():
    names = ["b", "a"]
    assert np.array_equal(reorder_joints(names, [2.0, 1.0], ["a", "b"]), [1.0, 2.0])
    with pytest.raises(ValueError, match="2 values for 1"):
        reorder_joints(["a"], [1.0, 2.0], ["a"])
    with pytest.raises(ValueError, match="unknown \\['c'\\]"):
        reorder_joints(["a", "c"], [1.0, 2.0], ["a", "b"])
    with pytest.raises(ValueError, match="non-finite"):
        reorder_joints(["a", "b"], [1.0, float("nan")], ["a", "b"])
    with pytest.raises(ValueError, match="duplicate"):
        reorder_joints(["a", "a"], [1.0, 1.0], ["a", "b"])
    # names already in model order (the fast path) are checked the same way
    import array
    assert reorder_joints(["a", "b"], array.array("d", [1.0, 2.0]), ["a", "b"]).tolist() == [1.0, 2.0]
    with pytest.raises(ValueError, match="non-finite value for \\['b'\\]"):
        reorder_joints(["a", "b"], [1.0, float("inf")], ["a", "b"])
    with pytest.raises(ValueError, match="1 values for 2"):
        reorder_joints(["a", "b"], [1.0], ["a", "b"])


_EXIT_NODE = """
import sys, time
from rclpy.node import Node
from archie_interfaces.ros_common import end_spin, make_executor, spin_node

class Ender(Node):
    def __init__(self):
        super().__init__("ender")
        self.calls = 0
        self.executor_kind = type(make_executor()).__name__
        self.create_timer(0.01, self.tick)

    def tick(self):
        self.calls += 1
        if self.calls == 3:
            end_spin(self, 7)
        elif self.calls == 4:
            raise RuntimeError("callback ran after exit_code was set")

    def on_shutdown(self):
        print(f"calls={self.calls} executor={self.executor_kind}", flush=True)

sys.exit(spin_node(Ender))
"""


@pytest.mark.parametrize("executor", ["", "events", "single"])
def test_spin_node_ends_with_the_exit_code_a_callback_sets(executor):
    """A node ends its process with end_spin (the EventsExecutor swallows exceptions raised
    in callbacks, so SystemExit there would not end it); no callback runs after it."""
    env = ros_env()
    env["ARCHIE_EXECUTOR"] = executor
    r = subprocess.run([sys.executable, "-c", _EXIT_NODE], env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 7, r.stderr
    kind = "SingleThreadedExecutor" if executor == "single" else "EventsExecutor"
    assert f"calls=3 executor={kind}" in r.stdout, r.stdout + r.stderr


def test_an_unknown_executor_choice_is_refused():
    env = ros_env()
    env["ARCHIE_EXECUTOR"] = "multi"
    r = subprocess.run([sys.executable, "-c", _EXIT_NODE], env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "ARCHIE_EXECUTOR='multi'" in r.stderr, r.stderr
