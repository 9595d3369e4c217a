#!/usr/bin/env python3
"""Write every node's ros2_ws/src/<pkg>/config/<node>.yaml from its parameter spec
(archie_interfaces.parameters.to_yaml); --check only reports stale files (exit 1).
tests/test_node_configs.py keeps the committed files equal to the specs."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

from archie_interfaces.parameters import Param, to_yaml

SRC = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"


def node_configs() -> dict[str, tuple[Sequence[Param], str, Mapping[str, Any]]]:
    """{path of config/<node>.yaml relative to ros2_ws/src: (spec, node name, extra settings)}."""
    from archie_bags import recorder_node, replay_node
    from archie_dynamics import params as dynamics_params
    from archie_gait import gait_node
    from archie_sim import sim_node
    from archie_viz import foxglove_bridge, state_publisher_node
    return {
        "archie_gait/config/gait_node.yaml": (gait_node.SPEC, "gait_node", {}),
        "archie_dynamics/config/torque_node.yaml": (dynamics_params.SPEC, "torque_node", {}),
        "archie_sim/config/sim_node.yaml": (sim_node.SPEC, "sim_node", {}),
        "archie_bags/config/recorder_node.yaml": (recorder_node.SPEC, "recorder_node", {"use_sim_time": True}),
        "archie_bags/config/replay_node.yaml": (replay_node.SPEC, "replay_node", {}),
        "archie_viz/config/archie_state_publisher.yaml": (state_publisher_node.SPEC, "archie_state_publisher", {}),
        "archie_viz/config/archie_foxglove_bridge.yaml": (foxglove_bridge.SPEC, "archie_foxglove_bridge", {}),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Write every node's config/<node>.yaml from its parameter spec")
    ap.add_argument("--src", default=str(SRC), help="ros2_ws/src directory")
    ap.add_argument("--check", action="store_true", help="only report files that differ (exit 1)")
    a = ap.parse_args(argv)
    stale = []
    for rel, (spec, node, extra) in node_configs().items():
        path = Path(a.src) / rel
        text = to_yaml(spec, node, extra)
        if not path.exists() or path.read_text() != text:
            stale.append(rel)
            if not a.check:
                path.write_text(text)
        print(f"{'stale' if a.check and rel in stale else 'wrote' if rel in stale else 'unchanged'}: {path}")
    return 1 if a.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
