"""archie_analyze / analyze_bag on synthetic runs whose truth is known: every figure and
summary field is produced and the numbers agree with the generator's arrays."""
from __future__ import annotations

import csv
import json
import subprocess

import numpy as np
import pytest
from matplotlib.path import Path as MplPath

from archie_analysis import analyze_bag
from archie_analysis.support import sole_corner_heights_m, sole_corners_xy
from archie_dynamics.admissibility import convex_hull, signed_distance_to_polygon
from fixtures.bag_synthetic import synthetic_walk, write_synthetic_bag
from archie_interfaces.topics import SUITE_TOPICS
from ros_helpers import VENV_BIN

pytestmark = pytest.mark.timeout(180)

FIGURES = ("fig2_joint_angles_right", "fig3_joint_angles_left", "fig6_joint_torques_left",
           "fig7_joint_torques_right", "zmp_top_view", "zmp_margin", "com_pelvis", "tracking_error")
SUMMARY_FIELDS = ("distance_walked_m", "fell", "worst_zmp_margin_m", "zmp_margin_bound_m", "share_margin_above_bound",
                  "peak_torque_nm", "feedforward_vs_applied", "pinocchio_vs_applied", "tracking", "real_time_factor",
                  "duration_s", "message_counts", "zmp_margin", "com_initial_m", "com_final_m", "missed_commands")


@pytest.fixture(scope="module")
def walk():
    return synthetic_walk(duration_s=3.0, distance_m=0.12)


@pytest.fixture(scope="module", params=["mcap", "sqlite3"])
def analysed(request, tmp_path_factory, walk):
    root = tmp_path_factory.mktemp(f"analysis_{request.param}")
    bag = root / "bag"
    counts = write_synthetic_bag(bag, walk, request.param)
    summary = analyze_bag(bag, root / "out")
    return bag, root / "out", summary, counts


def test_every_figure_and_field(analysed):
    _, out, s, _ = analysed
    for key in FIGURES:
        png = out / s["figures"][key]
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000, key
    for key in SUMMARY_FIELDS:
        assert key in s and s[key] is not None, key
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["distance_walked_m"] == s["distance_walked_m"]
    report = (out / "report.md").read_text()
    for key in FIGURES:
        assert f"]({s['figures'][key]})" in report
    assert "distance walked" in report and "worst measured ZMP margin" in report


def test_numbers_agree_with_the_truth(analysed, walk):
    _, _, s, counts = analysed
    names = walk.joint_names
    assert s["distance_walked_m"] == pytest.approx(walk.pelvis_pos_meas[-1, 0] - walk.pelvis_pos_meas[0, 0], abs=1e-9)
    assert s["fell"] is False
    assert s["real_time_factor"] == pytest.approx(walk.real_time_factor)
    assert s["duration_s"] == pytest.approx(3.0)
    assert s["message_counts"] == counts
    err = walk.q_meas - walk.q_ref
    for j, name in enumerate(names):
        assert s["tracking"]["rms_rad"][name] == pytest.approx(np.sqrt(np.mean(err[:, j] ** 2)), rel=1e-9)
        assert s["tracking"]["max_rad"][name] == pytest.approx(np.max(np.abs(err[:, j])), rel=1e-9)
        assert s["peak_torque_nm"][name] == pytest.approx(np.max(np.abs(walk.tau_applied[:, j])), rel=1e-9)
        d = walk.tau_ff[:-1, j] - walk.tau_applied[1:, j]   # command of tick k-1 vs effort of tick k, tick 0 out
        assert s["feedforward_vs_applied"]["rms_nm"][name] == pytest.approx(np.sqrt(np.mean(d ** 2)), rel=1e-9)
        assert s["feedforward_vs_applied"]["max_nm"][name] == pytest.approx(np.max(np.abs(d)), rel=1e-9)
    # Pinocchio from the measured state (numerical derivatives) reproduces the applied torques
    assert s["pinocchio_vs_applied"]["overall_max_nm"] < 1e-2     # largest at the first/last tick (one-sided derivative)
    assert s["pinocchio_vs_applied"]["overall_rms_nm"] < 5e-4
    assert s["base_residual_rms"]["force_n"] < 0.05
    assert s["feedforward_vs_applied"]["overall_rms_nm"] > 0.01     # the two differ: the comparison can fail


def test_zmp_margin_against_an_independent_polygon_check(analysed, walk):
    """Margin sign from matplotlib's point-in-polygon, magnitude from a dense boundary sampling."""
    from archie_analysis.kinematics import PinocchioRobot
    _, _, s, _ = analysed
    robot = PinocchioRobot()
    m = robot.model
    worst = np.inf
    for k in range(0, walk.n, 25):
        qc = robot.configuration(walk.pelvis_pos_meas[k], walk.pelvis_quat_meas[k], walk.q_meas[k])
        soles = robot.sole_poses(qc)
        corners = [sole_corners_xy(R, p, m.sole_length_m, m.sole_width_m) for leg, (R, p) in soles.items()
                   if walk.wrench_meas[leg][k][2] > 0.01 * m.total_mass_kg * m.gravity_m_s2
                   or np.max(np.abs(sole_corner_heights_m(R, p, m.sole_length_m, m.sole_width_m))) <= 0.001]
        hull = convex_hull(np.concatenate(corners))
        z = walk.zmp_meas[k, :2]
        inside = MplPath(np.vstack([hull, hull[:1]])).contains_point(z)
        edges = [hull[i] + t * (hull[(i + 1) % len(hull)] - hull[i]) for i in range(len(hull))
                 for t in np.linspace(0, 1, 2001)]
        dist = np.min(np.linalg.norm(np.array(edges) - z, axis=1))
        margin = signed_distance_to_polygon(z, hull)
        assert (margin > 0) == inside
        assert abs(margin) == pytest.approx(dist, abs=2e-4)
        worst = min(worst, margin)
    assert s["worst_zmp_margin_m"] <= worst + 1e-9
    share = s["share_margin_above_bound"]
    assert 0.0 < share < 1.0     # the synthetic single-stance phases put the ZMP off the stance foot


def test_csv_export_has_every_topic_and_numeric_field(analysed, walk):
    _, out, s, counts = analysed
    assert set(s["csv"]) == {t for t in SUITE_TOPICS if counts[t] > 0}
    with open(out / s["csv"]["/sim/zmp"]) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == counts["/sim/zmp"]
    assert [float(r["point.x"]) for r in rows] == pytest.approx(list(walk.zmp_meas[:, 0]))
    assert int(rows[3]["header.stamp_ns"]) == walk.stamps_ns[3]
    with open(out / s["csv"]["/joint_states"]) as f:
        header = next(csv.reader(f))
    for name in walk.joint_names:
        for field in ("position", "velocity", "effort"):
            assert f"{field}.{name}" in header
    with open(out / s["csv"]["/sim/status"]) as f:
        row = next(csv.DictReader(f))
    assert float(row["sim_node.real_time_factor"]) == pytest.approx(walk.real_time_factor)


def test_fall_is_reported(tmp_path):
    w = synthetic_walk(duration_s=1.0, fall_at_s=0.6)
    write_synthetic_bag(tmp_path / "bag", w)
    s = analyze_bag(tmp_path / "bag", tmp_path / "out", csv=False, figures=False)
    assert s["fell"] is True
    assert s["fall_time_s"] == pytest.approx(0.6)
    assert "fallen" in s["fall_message"]


def test_cli_missing_topics_and_allow_missing(tmp_path, walk):
    bag = tmp_path / "bag"
    short = synthetic_walk(duration_s=0.5)
    write_synthetic_bag(bag, short, exclude=("/sim/zmp", "/archie/joint_command"))
    exe = str(VENV_BIN / "archie_analyze")
    r = subprocess.run([exe, str(bag), "--out", str(tmp_path / "o1")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "missing topics" in r.stderr and "/archie/joint_command" in r.stderr and "/sim/zmp" in r.stderr
    r = subprocess.run([exe, str(bag), "--out", str(tmp_path / "o2"), "--allow-missing", "--no-csv", "--progress", "on"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "reading bag" in r.stderr         # the tqdm progress bar
    s = json.loads((tmp_path / "o2" / "summary.json").read_text())
    assert "/sim/zmp" in s["warnings"][0]
    assert s["worst_zmp_margin_m"] is None and s["distance_walked_m"] is not None


def test_cli_wrong_type_for_a_suite_topic(tmp_path):
    from archie_bags.writer import BagWriter
    bag = tmp_path / "bag"
    with BagWriter(bag) as w:
        w.add_topic("/joint_states", "std_msgs/msg/String")
        w.write_msg("/joint_states", 1, w.typestore.types["std_msgs/msg/String"](data="not joints"))
    r = subprocess.run([str(VENV_BIN / "archie_analyze"), str(bag)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "/joint_states has type std_msgs/msg/String, expected sensor_msgs/msg/JointState" in r.stderr


def test_a_flat_unloaded_foot_supports_a_lifted_one_does_not():
    """In simulation a foot standing flat beside a loaded one often carries exactly 0 N: it
    still belongs to the support polygon; a lifted or tilted foot without load does not."""
    from archie_analysis.support import supporting
    eye = np.eye(3)
    tilt = np.array([[np.cos(0.1), 0, np.sin(0.1)], [0, 1, 0], [-np.sin(0.1), 0, np.cos(0.1)]])
    R = np.stack([eye, eye, tilt, eye, eye])
    p = np.array([[0, 0.07, 0.0], [0, 0.07, 0.0004], [0, 0.07, 0.0], [0, 0.07, 0.02], [0, 0.07, 0.02]])
    fz = np.array([0.0, 0.0, 0.0, 0.0, 5.0])
    got = supporting(R, p, fz, 0.18, 0.10, force_n=0.4, height_m=0.001)
    assert got.tolist() == [True, True, False, False, True]
    # and the margin of a CoP between two flat feet is measured to the hull of both
    feet = [sole_corners_xy(eye, np.array([0, y, 0.0]), 0.18, 0.10) for y in (0.07, -0.07)]
    hull = convex_hull(np.concatenate(feet))
    assert signed_distance_to_polygon(np.array([0.014, 0.025]), hull) == pytest.approx(0.09 - 0.014)
    assert signed_distance_to_polygon(np.array([0.0, 0.13]), hull) == pytest.approx(-0.01)


def test_streams_are_keyed_by_their_own_stamp_not_the_receive_time():
    """A std_msgs/Header and a Clock carry their stamp in `stamp` / `clock`:
    the analysis must key them by it, not by the bag (receive) time, which for the gait's
    lookahead is ticks earlier; a re-sent tick counts once (core.stamp_counts)."""
    from rosbags.typesys import Stores, get_typestore

    from archie_analysis.core import stamp_counts
    from archie_analysis.tables import Table, flatten
    T = get_typestore(Stores.ROS2_JAZZY).types
    tab = Table("/test/header", "std_msgs/msg/Header")
    for stamp_ns, recv_ns in ((10, 1), (15, 1), (10, 2), (20, 3)):  # tick 10 re-sent
        nums, texts = {}, {}
        flatten(T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=stamp_ns),
                                         frame_id="double_support"), nums, texts)
        tab.add(recv_ns, nums, texts)
    assert tab.stamps_ns().tolist() == [10, 15, 10, 20]
    assert stamp_counts({"/test/header": tab}) == {"/test/header": 3}
