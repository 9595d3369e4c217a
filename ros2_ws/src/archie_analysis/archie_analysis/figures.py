"""The run's figures (matplotlib, Agg backend, PNG):

fig2_joint_angles_right.png / fig3_joint_angles_left.png  the paper's Fig. 2-3: hip, knee and
    ankle (pitch) angles of each leg over the walk, reference (/gait/reference position) vs
    measured (/joint_states), deg.
fig6_joint_torques_left.png / fig7_joint_torques_right.png  the paper's Fig. 6-7: the five
    joint torques of each leg: feedforward (/archie/joint_command effort, drawn at the tick it is
    applied in: the command stamped t - dt against the effort stamped t, the mean over the tick
    that ended at t; tick 0 left out), Pinocchio RNEA recomputed from the measured state, applied
    in simulation (/joint_states effort), N m.
zmp_top_view.png   planned, inverse-dynamics and measured ZMP over the footprints and support
    polygons (top view), plus CoM ground track.
zmp_margin.png     signed distance of each ZMP to the support polygon edge over time.
com_pelvis.png     CoM and pelvis trajectories (x, y, z over time; planned dashed).
tracking_error.png joint tracking error over time and RMS/max per joint.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from .kinematics import LEGS  # noqa: E402
from .series import absmax, rms  # noqa: E402
from .support import contact_intervals, sole_corners_xy  # noqa: E402

COLORS = {"planned": "tab:blue", "dynamics": "tab:orange", "measured": "tab:red"}


def _save(fig, path: Path) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def _angles(run, leg, path):
    joints = ("hip_pitch", "knee", "ankle_pitch")
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    for ax, jt in zip(axes, joints):
        j = run.joint_names.index(f"{leg}_{jt}")
        ax.plot(run.t_s, np.degrees(run.q_ref[:, j]), "--", color="tab:blue", label="reference")
        ax.plot(run.t_s, np.degrees(run.q[:, j]), color="tab:red", lw=1.0, label="measured")
        ax.set_ylabel(f"{jt.replace('_', ' ')} (deg)")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best")
    axes[0].set_title(f"Joint angles, {leg} leg: hip, knee, ankle (reference vs measured)")
    axes[-1].set_xlabel("time (s)")
    return _save(fig, path)


def _torques(run, leg, path):
    joints = ("hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
    fig, axes = plt.subplots(5, 1, figsize=(8, 10), sharex=True)
    for ax, jt in zip(axes, joints):
        j = run.joint_names.index(f"{leg}_{jt}")
        # the feedforward drawn at the tick it is applied in (the command of the previous tick)
        ax.plot(run.t_s, run.tau_ff_prev[:, j], color="tab:blue", lw=1.2,
                label="feedforward (torque node; previous tick's command, as applied)")
        ax.plot(run.t_s, run.tau_pin[:, j], "--", color="tab:green", lw=1.0, label="Pinocchio RNEA (measured state)")
        ax.plot(run.t_s, run.tau_applied[:, j], color="tab:red", lw=0.8, alpha=0.8, label="applied (simulation)")
        d = run.tau_ff_prev[:, j] - run.tau_applied[:, j]
        ax.set_ylabel(f"{jt.replace('_', ' ')}\n(N m)")
        ax.text(0.01, 0.95, f"ff-applied RMS {rms(d):.3f}, max {absmax(d):.3f} N m", transform=ax.transAxes,
                va="top", fontsize=8, bbox=dict(fc="white", alpha=0.7, lw=0))
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(f"Joint torques, {leg} leg")
    axes[-1].set_xlabel("time (s)")
    return _save(fig, path)


def _footprints(run, model):
    """Mean sole rectangle of each contact interval of each foot."""
    prints = []
    for leg in LEGS:
        R_all, p_all = run.sole_pose[leg]
        for a, b in contact_intervals(run.in_contact[leg]):
            k = (a + b) // 2
            if np.all(np.isfinite(p_all[k])):
                prints.append((leg, sole_corners_xy(R_all[k], p_all[k], model.sole_length_m, model.sole_width_m)))
    return prints


def _zmp_top(run, model, path):
    fig, ax = plt.subplots(figsize=(9, 5.5))
    for leg, corners in _footprints(run, model):
        ax.add_patch(Polygon(corners, closed=True, fc="0.85" if leg == "left" else "0.75", ec="k", lw=0.8))
    for i, (_, hull) in enumerate(run.polygons):
        if len(hull) >= 3:
            ax.add_patch(Polygon(hull, closed=True, fill=False, ec="tab:green", lw=0.6, alpha=0.5,
                                 label="support polygon" if i == 0 else None))
    for src, z in run.zmp.items():
        ax.plot(z[:, 0], z[:, 1], color=COLORS.get(src, "k"), lw=1.0, label=f"ZMP {src}")
    ax.plot(run.com_meas[:, 0], run.com_meas[:, 1], ":", color="k", lw=1.0, label="CoM (measured) ground track")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("ZMP over footprints and support polygon (top view, world)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.autoscale_view()
    return _save(fig, path)


def _margin(run, path, bound):
    fig, ax = plt.subplots(figsize=(9, 4))
    for src, m in run.margin.items():
        ax.plot(run.t_s, m * 1000, color=COLORS.get(src, "k"), lw=1.0, label=f"{src} ZMP")
    ax.axhline(bound * 1000, color="k", ls="--", lw=0.8, label=f"bound {bound * 1000:.0f} mm")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("margin to polygon edge (mm)")
    ax.set_title("ZMP margin (positive: inside the support polygon)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return _save(fig, path)


def _com_pelvis(run, path):
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    for ax, i, axis in zip(axes, range(3), "xyz"):
        ax.plot(run.t_s, run.com_meas[:, i], color="tab:red", label="CoM measured (FK)")
        ax.plot(run.t_s, run.com_ref[:, i], "--", color="tab:blue", label="CoM planned")
        ax.plot(run.t_s, run.pelvis_pos[:, i], color="tab:purple", label="pelvis measured")
        ax.plot(run.t_s, run.pelvis_ref_pos[:, i], "--", color="tab:cyan", label="pelvis planned")
        ax.set_ylabel(f"{axis} (m)")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[0].set_title("CoM and pelvis trajectories (world)")
    axes[-1].set_xlabel("time (s)")
    return _save(fig, path)


def _tracking(run, path):
    err = np.degrees(run.q - run.q_ref)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 7))
    for j, name in enumerate(run.joint_names):
        a1.plot(run.t_s, err[:, j], lw=0.8, label=name)
    a1.set_xlabel("time (s)")
    a1.set_ylabel("measured - reference (deg)")
    a1.set_title("Joint tracking error")
    a1.grid(alpha=0.3)
    a1.legend(ncol=5, fontsize=7)
    x = np.arange(len(run.joint_names))
    a2.bar(x - 0.2, rms(err), 0.4, label="RMS")
    a2.bar(x + 0.2, absmax(err), 0.4, label="max |error|")
    a2.set_xticks(x, run.joint_names, rotation=45, ha="right", fontsize=8)
    a2.set_ylabel("deg")
    a2.grid(alpha=0.3, axis="y")
    a2.legend()
    return _save(fig, path)


FIGURES = ("fig2_joint_angles_right", "fig3_joint_angles_left", "fig6_joint_torques_left", "fig7_joint_torques_right",
           "zmp_top_view", "zmp_margin", "com_pelvis", "tracking_error")
# two groups of about equal drawing time (analyze_bag draws one in a forked process)
SECOND_GROUP = ("zmp_margin", "com_pelvis", "tracking_error")


def make_figures(run, model, out_dir: Path, margin_bound_m: float, only=None) -> dict[str, str]:
    """Draw the figures (`only`: those keys) into out_dir; {key: file name} in FIGURES order."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    draw = {
        "fig2_joint_angles_right": lambda p: _angles(run, "right", p),
        "fig3_joint_angles_left": lambda p: _angles(run, "left", p),
        "fig6_joint_torques_left": lambda p: _torques(run, "left", p),
        "fig7_joint_torques_right": lambda p: _torques(run, "right", p),
        "zmp_top_view": lambda p: _zmp_top(run, model, p),
        "zmp_margin": lambda p: _margin(run, p, margin_bound_m),
        "com_pelvis": lambda p: _com_pelvis(run, p),
        "tracking_error": lambda p: _tracking(run, p),
    }
    with np.errstate(invalid="ignore"):
        return {key: draw[key](out_dir / f"{key}.png") for key in FIGURES if only is None or key in only}
