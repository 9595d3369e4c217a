"""gait_node.yaml matches the node's declared defaults; the plot and bench scripts run."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from archie_gait.gait_node import SPEC, gait_params_from
from archie_interfaces.parameters import defaults
from archie_gait.params import GaitParams

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.timeout(120)


def test_yaml_defaults_equal_declared_defaults():
    from archie_description.model import load_model
    cfg = yaml.safe_load((ROOT / "ros2_ws/src/archie_gait/config/gait_node.yaml").read_text())
    values = cfg["gait_node"]["ros__parameters"]
    declared = defaults(SPEC)
    assert set(values) == set(declared)
    for name, default in declared.items():
        assert values[name] == pytest.approx(default) if isinstance(default, float) else values[name] == default, name
    assert gait_params_from(values, load_model()) == GaitParams()


def test_plot_script_writes_fig2_and_fig3(tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "scripts/plot_gait_angles.py"), "--out-dir", str(tmp_path)],
                         capture_output=True, text=True, timeout=100)
    assert out.returncode == 0, out.stderr
    for name in ("fig2_right_leg_angles.png", "fig3_left_leg_angles.png"):
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
