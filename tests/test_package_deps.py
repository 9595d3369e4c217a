"""Each package's package.xml declares what its Python code imports (real
dependencies), so rosdep/colcon on a ROS install resolves them."""
from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"
PACKAGES = sorted(p.parent.name for p in SRC.glob("*/setup.py"))
# Python module -> rosdep key (ROS packages have their own name).
ROSDEP = {"numpy": "python3-numpy", "yaml": "python3-yaml", "scipy": "python3-scipy",
          "matplotlib": "python3-matplotlib", "tqdm": "python3-tqdm", "pybullet": "python3-pybullet",
          "rosbags": "python3-rosbags", "pinocchio": "pinocchio", "mcap": "python3-mcap",
          "ruamel": "python3-ruamel.yaml"}


def imported_modules(pkg: str) -> set[str]:
    mods = set()
    for f in (SRC / pkg / pkg).rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                mods |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                mods.add(node.module.split(".")[0])
    return {m for m in mods if m not in sys.stdlib_module_names and m != pkg}


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_xml_declares_every_import(pkg):
    declared = set(re.findall(r"<(?:exec_)?depend>([^<]+)</", (SRC / pkg / "package.xml").read_text()))
    needed = {ROSDEP.get(m, m) for m in imported_modules(pkg)}
    assert needed - declared == set(), f"{pkg}/package.xml misses {sorted(needed - declared)}"
    unused = {d for d in declared - needed if d.startswith("python3-") or d in ROSDEP.values()}
    assert unused == set(), f"{pkg}/package.xml declares unused {sorted(unused)}"
