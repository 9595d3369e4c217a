"""Every node's config/<node>.yaml is generated from the node's parameter spec
(scripts/generate_node_configs.py) and holds exactly the defaults the node declares, so the
file a user edits and the node's own defaults cannot drift apart."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest
import yaml

from archie_interfaces.parameters import defaults, to_yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
from generate_node_configs import node_configs  # noqa: E402

SRC = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"


@pytest.mark.parametrize("rel", list(node_configs()))
def test_config_file_is_generated_from_the_spec(rel):
    spec, node, extra = node_configs()[rel]
    assert (SRC / rel).read_text() == to_yaml(spec, node, extra), \
        f"{rel} is stale: run scripts/generate_node_configs.py"


@pytest.mark.parametrize("rel", list(node_configs()))
def test_config_file_equals_declared_defaults(rel):
    spec, node, extra = node_configs()[rel]
    params = dict(yaml.safe_load((SRC / rel).read_text())[node]["ros__parameters"])
    for name in extra:  # rclpy's own parameters (use_sim_time)
        params.pop(name)
    assert params == defaults(spec)


def test_descriptions_do_not_narrate_history():
    for spec, _, _ in node_configs().values():
        for p in spec:
            assert "the walk:" not in p.description and "seen:" not in p.description, p.name
