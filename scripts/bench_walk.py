#!/usr/bin/env python3
"""Benchmark (issue 5): real-time factor of the lockstep walk with all nodes as processes,
against pybullet alone stepping the same robot at the same physics rate, in one run.

    python scripts/bench_walk.py [--steps 2]

Prints both real-time factors and their ratio (pipeline cost on top of the physics).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pybullet as p

from archie_description import load_model
from archie_description.urdf import default_urdf_path


def pybullet_alone_rtf(sim_seconds: float, physics_rate_hz: float = 1000.0) -> float:
    """Step the robot standing under pybullet's own position hold; sim s per wall s."""
    model = load_model()
    cid = p.connect(p.DIRECT)
    try:
        p.setGravity(0, 0, -model.gravity_m_s2, physicsClientId=cid)
        p.setTimeStep(1.0 / physics_rate_hz, physicsClientId=cid)
        p.createMultiBody(0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid), physicsClientId=cid)
        rid = p.loadURDF(str(default_urdf_path()), [0, 0, model.nominal_pelvis_height_m],
                         flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        by_child = {p.getJointInfo(rid, i, physicsClientId=cid)[12].decode(): i
                    for i in range(p.getNumJoints(rid, physicsClientId=cid))}
        idx = [by_child[j.child] for j in model.joints]
        q0 = model.nominal_joint_positions_rad()
        for i, q in zip(idx, q0):
            p.resetJointState(rid, i, q, physicsClientId=cid)
        p.setJointMotorControlArray(rid, idx, p.POSITION_CONTROL, targetPositions=q0, physicsClientId=cid)
        n = int(sim_seconds * physics_rate_hz)
        t0 = time.perf_counter()
        for _ in range(n):
            p.stepSimulation(physicsClientId=cid)
        return sim_seconds / (time.perf_counter() - t0)
    finally:
        p.disconnect(cid)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=2)
    a = ap.parse_args()
    out = Path(tempfile.mkdtemp(prefix="archie-bench-")) / "run"
    exe = Path(sys.executable).parent / "archie_walk"
    r = subprocess.run([str(exe), "--out", str(out), "--steps", str(a.steps), "--no-analysis"],
                       capture_output=True, text=True)
    s = json.loads((out / "summary.json").read_text())
    alone = pybullet_alone_rtf(s["duration_s"])
    print(f"walk: {a.steps} steps, exit {r.returncode}, sim {s['duration_s']:.2f} s, wall {s['wall_time_s']:.2f} s")
    print(f"{'real-time factor, lockstep pipeline (4 processes)':<52}{s['real_time_factor']:>8.2f}")
    print(f"{'real-time factor, pybullet alone (same robot, rate)':<52}{alone:>8.2f}")
    print(f"{'pipeline / pybullet-alone':<52}{s['real_time_factor'] / alone:>8.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
