"""Every node's config/<node>.yaml holds exactly the defaults the node declares, so the
file a user edits and the node's own defaults cannot drift apart."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

SRC = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"


def _specs():
    from archie_dynamics.params import PARAMETERS
    from archie_gait.gait_node import PARAMS as GAIT
    from archie_bags.recorder_node import PARAMS as RECORDER
    from archie_bags.replay_node import PARAMS as REPLAY
    from archie_sim.sim_config import param_spec
    from archie_sim.sim_node import NODE_SPEC
    return {("archie_dynamics", "torque_node"): list(PARAMETERS), ("archie_gait", "gait_node"): list(GAIT),
            ("archie_sim", "sim_node"): param_spec() + list(NODE_SPEC),
            ("archie_bags", "recorder_node"): list(RECORDER), ("archie_bags", "replay_node"): list(REPLAY)}


@pytest.mark.parametrize("pkg, node", list(_specs()))
def test_config_file_equals_declared_defaults(pkg, node):
    spec = {name: default for name, default, _ in _specs()[(pkg, node)]}
    cfg = yaml.safe_load((SRC / pkg / "config" / f"{node}.yaml").read_text())
    params = dict(cfg[node]["ros__parameters"])
    params.pop("use_sim_time", None)  # rclpy's own parameter
    params.pop("topics", None) if node == "replay_node" else None  # declared separately (string array)
    assert set(params) == set(spec), (sorted(set(params) ^ set(spec)))
    for name, default in spec.items():
        assert params[name] == default, (name, params[name], default)
