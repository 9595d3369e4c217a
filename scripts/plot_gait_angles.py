#!/usr/bin/env python3
"""Draw the paper's Fig. 2 (right leg) and Fig. 3 (left leg): hip, knee and ankle pitch
angles over the two-step walk, from archie_gait.plan_walk, to PNG (matplotlib Agg).

usage: plot_gait_angles.py [--out-dir DIR] [--steps 0.3 0.3]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from archie_description.model import load_model  # noqa: E402
from archie_gait import GaitParams, plan_walk  # noqa: E402

JOINTS = (("hip_pitch", "hip"), ("knee", "knee"), ("ankle_pitch", "ankle"))
SHADE = {"left_stance": "#dde8f7", "right_stance": "#f7e3dd"}


def draw(plan, model, leg: str, fig_no: int, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(8, 4.5))
    t = plan.t_s
    for seg in plan.segments:  # single-support phases shaded
        if seg.phase in SHADE:
            ax.axvspan(t[seg.start_tick], t[min(seg.end_tick, plan.n - 1)], color=SHADE[seg.phase], lw=0)
    for joint, label in JOINTS:
        ax.plot(t, np.degrees(plan.q_rad[:, model.joint_index(f"{leg}_{joint}")]), label=f"{leg} {label}")
    x = {s.index: s.to_in_world_m[0] for s in plan.footsteps}
    for seg in plan.segments:
        if seg.swing is not None:
            mid = 0.5 * (t[seg.start_tick] + t[min(seg.end_tick, plan.n - 1)])
            ax.annotate(f"{seg.swing.leg[0].upper()} -> {x[seg.swing.index] * 100:.0f} cm",
                        (mid, ax.get_ylim()[1]), fontsize=7, va="top", ha="center")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("joint angle (deg)")
    ax.set_title(f"Fig. {fig_no}: joint angles, hip-knee-ankle {leg}, "
                 f"steps {', '.join(f'{v * 100:.0f}' for v in plan.params.step_lengths_m)} cm + closing step\n"
                 "(shaded: single support, blue = left stance, red = right stance)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out-dir", default=".", help="directory for the PNGs (default: current directory)")
    ap.add_argument("--steps", type=float, nargs="+", default=None, help="step lengths (m), default the paper's 0.3 0.3")
    args = ap.parse_args(argv)
    model = load_model()
    params = GaitParams(step_lengths_m=tuple(args.steps)) if args.steps else GaitParams()
    plan = plan_walk(model, params)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for leg, no in (("right", 2), ("left", 3)):
        path = out / f"fig{no}_{leg}_leg_angles.png"
        draw(plan, model, leg, no, path)
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
