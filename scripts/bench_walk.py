#!/usr/bin/env python3
"""Benchmark: real-time factor of the lockstep walk with all nodes as processes,
against pybullet alone stepping the same robot at the same physics rate, in one run.

    python scripts/bench_walk.py [--steps 2] [--executors events single] [--scheds batch other] [--repeat 2]

Prints both real-time factors and their ratio (pipeline cost on top of the physics), and the CPU
seconds per node; with several --executors / --scheds one walk per combination, side by side,
the whole sequence --repeat times (walks alternate, so a change in machine load hits all alike).
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from archie_description import load_model
from archie_interfaces.parameters import defaults
from archie_sim.sim_config import CORE_SPEC, SimConfig


def pybullet_alone_rtf(sim_seconds: float) -> float:
    """pybullet alone on the same robot, world and physics rate as the simulator: the torques
    of a SimCore standing run replayed open loop, one stepSimulation per physics step
    (scripts/bench_sim.py's measurement, reused). Sim seconds per wall second."""
    spec = importlib.util.spec_from_file_location("bench_sim", Path(__file__).with_name("bench_sim.py"))
    bench_sim = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench_sim)
    model = load_model()
    cfg = SimConfig.from_params(defaults(CORE_SPEC))
    _, _, _, torques, pelvis = bench_sim.bench_core(model, cfg, sim_seconds)
    return sim_seconds / bench_sim.bench_pybullet_alone(model, cfg, torques, pelvis)


def run_walk(steps: int, lookahead_ticks: int | None, executor: str, sched: str) -> tuple[int, dict]:
    """One `archie_walk --no-analysis --sched sched` with ARCHIE_EXECUTOR=executor ('' = the
    default); returns its exit code and summary.json."""
    out = Path(tempfile.mkdtemp(prefix="archie-bench-")) / "run"
    exe = Path(sys.executable).parent / "archie_walk"
    extra = [] if lookahead_ticks is None else ["--lookahead-ticks", str(lookahead_ticks)]
    env = dict(os.environ, ARCHIE_EXECUTOR=executor)
    r = subprocess.run([str(exe), "--out", str(out), "--steps", str(steps), "--no-analysis", "--sched", sched, *extra],
                       capture_output=True, text=True, env=env)
    summary = out / "summary.json"
    if not summary.exists():
        raise SystemExit(f"archie_walk wrote no summary (exit {r.returncode}):\n{r.stderr[-2000:]}")
    return r.returncode, json.loads(summary.read_text())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=2)
    ap.add_argument("--lookahead-ticks", type=int, default=None, help="passed to archie_walk (default: its own)")
    ap.add_argument("--executors", nargs="+", default=[""], choices=["", "events", "single"],
                    help="ARCHIE_EXECUTOR of each walk, one walk each, side by side ('' = default); "
                         "e.g. --executors events single")
    ap.add_argument("--scheds", nargs="+", default=["auto"], choices=["auto", "batch", "other"],
                    help="archie_walk --sched of each walk (auto = batch in lockstep); e.g. --scheds batch other")
    ap.add_argument("--repeat", type=int, default=1, help="run the whole sequence of walks this many times")
    a = ap.parse_args()
    walks = [(f"{ex or 'default'} executor, sched {sc}", *run_walk(a.steps, a.lookahead_ticks, ex, sc))
             for _ in range(a.repeat) for ex in a.executors for sc in a.scheds]
    alone = pybullet_alone_rtf(walks[0][2]["duration_s"])
    print(f"{'real-time factor, pybullet alone (same robot, rate)':<52}{alone:>8.2f}")
    for name, code, s in walks:
        print(f"walk [{name}]: {a.steps} steps, exit {code}, sim {s['duration_s']:.2f} s, wall {s['wall_time_s']:.2f} s")
        print(f"{'  real-time factor, lockstep pipeline (4 processes)':<52}{s['real_time_factor']:>8.2f}")
        print(f"{'  pipeline / pybullet-alone':<52}{s['real_time_factor'] / alone:>8.3f}")
        cpu = s.get("cpu_s_during_walk") or {}
        if cpu:
            by_cpu = sorted(cpu.items(), key=lambda kv: -kv[1])
            print("  CPU seconds during the walk: " + ", ".join(f"{n} {v:.1f}" for n, v in by_cpu)
                  + f"  (total {sum(cpu.values()):.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
