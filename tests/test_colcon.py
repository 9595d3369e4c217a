"""The workspace builds the ROS way: colcon build into a temporary folder,
every node executable lands at install/<pkg>/lib/<pkg>/<exe> (so `ros2 run <pkg> <exe>` finds
it), every package is in the ament index, and the installed URDF is found through
ament_index_python."""
from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "ros2_ws" / "src"
PACKAGES = sorted(p.parent.name for p in SRC.glob("*/setup.py"))


def console_scripts(pkg: str) -> list[str]:
    """Executable names declared in the package's setup.py entry points."""
    tree = ast.parse((SRC / pkg / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for k, v in zip(node.keys, node.values):
                if isinstance(k, ast.Constant) and k.value == "console_scripts":
                    return [e.value.split("=")[0].strip() for e in v.elts]
    return []


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory):
    base = tmp_path_factory.mktemp("colcon")
    colcon = Path(sys.executable).parent / "colcon"
    # ament_cmake packages (archie_msgs) build against the venv's ROS wheels: the venv is the
    # underlay prefix, and the wheels' missing include dirs are dropped (scripts/build_interfaces.sh).
    venv = Path(sys.prefix)
    env = dict(os.environ, PATH=f"{venv / 'bin'}:{os.environ['PATH']}",
               AMENT_PREFIX_PATH=str(venv), CMAKE_PREFIX_PATH=str(venv))
    r = subprocess.run([str(colcon), "--log-base", str(base / "log"), "build", "--base-paths", str(SRC),
                        "--build-base", str(base / "build"), "--install-base", str(base / "install"),
                        "--cmake-args", "-DBUILD_TESTING=OFF", f"-DPython3_EXECUTABLE={sys.executable}",
                        f"-DCMAKE_PROJECT_INCLUDE={ROOT / 'scripts' / 'cmake' / 'drop_missing_includes.cmake'}"],
                       cwd=base, capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return base / "install"


def test_every_package_declares_its_nodes():
    assert "torque_node" in console_scripts("archie_dynamics")
    assert "gait_node" in console_scripts("archie_gait")
    assert "sim_node" in console_scripts("archie_sim")
    assert {"recorder_node", "replay_node", "archie_bag_info"} <= set(console_scripts("archie_bags"))
    assert "archie_analyze" in console_scripts("archie_analysis")
    assert "archie_walk" in console_scripts("archie_bringup")


@pytest.mark.timeout(900)
def test_colcon_build_layout(colcon_install):
    for pkg in PACKAGES:
        assert (colcon_install / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg).is_file(), pkg
        assert (colcon_install / pkg / "share" / pkg / "package.xml").is_file(), pkg
        for exe in console_scripts(pkg):
            path = colcon_install / pkg / "lib" / pkg / exe
            assert path.is_file() and os.access(path, os.X_OK), path
    share = colcon_install / "archie_description" / "share" / "archie_description"
    assert (share / "urdf" / "archie.urdf").is_file() and (share / "config" / "archie.yaml").is_file()
    # the ament_cmake interface package is built and registered too
    index = colcon_install / "archie_msgs" / "share" / "ament_index" / "resource_index"
    assert (index / "packages" / "archie_msgs").is_file()
    assert "msg/GaitReference.msg" in (index / "rosidl_interfaces" / "archie_msgs").read_text()


@pytest.mark.timeout(900)
def test_installed_workspace_is_usable(colcon_install):
    """Source setup.bash like a user, find the share directory, run an installed node exe."""
    script = (
        f"source {colcon_install}/setup.bash && "
        "python -c \"from ament_index_python.packages import get_package_share_directory as g; "
        "import archie_description, os; d = g('archie_description'); "
        "print(d); print(os.path.isfile(os.path.join(d, 'urdf', 'archie.urdf'))); print(archie_description.__file__)\" && "
        f"{colcon_install}/archie_description/lib/archie_description/archie_model_summary"
    )
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}:{os.environ['PATH']}")
    r = subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == str(colcon_install / "archie_description" / "share" / "archie_description")
    assert lines[1] == "True"
    assert lines[2].startswith(str(colcon_install)), "python imported the package from outside the install"
    assert "total mass_kg        4.0060" in r.stdout
