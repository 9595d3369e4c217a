#!/usr/bin/env python3
"""Write every node's ros2_ws/src/<pkg>/config/<node>.yaml from its parameter spec
(archie_interfaces.parameters.node_configs); --check only reports stale files (exit 1).
tests/test_node_configs.py keeps the committed files equal to the specs."""
from __future__ import annotations

import sys
from pathlib import Path

from archie_interfaces.parameters import main

if __name__ == "__main__":
    sys.exit(main(["--src", str(Path(__file__).resolve().parents[1] / "ros2_ws" / "src"), *sys.argv[1:]]))
