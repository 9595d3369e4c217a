#!/usr/bin/env python3
"""Benchmark: sweep throughput on a local Ray with 2 workers vs 1 (the same small inprocess
sweep), and in-process vs pipeline (archie_walk --no-analysis) runs per minute, side by side
in one run; prints a table. Optionally (--push-map) the push-recovery map of the current
controller: directions x moments x a bisection of the impulse, figure + table.

    python scripts/bench_sweep.py [--runs 8] [--pipeline-runs 2] [--push-map docs/img/push_recovery_map.png]

Not a test: timings on a shared 2-core machine are noisy (the load average is printed).
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import tempfile
import time
from pathlib import Path


def _load() -> str:
    return " / ".join(f"{x:.2f}" for x in os.getloadavg())


def _sweep(spec: dict, out: Path, workers: int) -> tuple[dict, float]:
    from archie_sweep.sweep import run_sweep
    t = time.perf_counter()
    s = run_sweep(spec, out, workers=workers, figures=False)
    return s, time.perf_counter() - t


def _run_walls(s: dict) -> list[float]:
    return [float(r["wall_time_s"]) for r in s["rows"] if r.get("wall_time_s") not in (None, "")]


def throughput(runs: int, root: Path) -> list[tuple]:
    """The same inprocess sweep (`runs` nominal walks of different step lengths) with 1 and 2 workers."""
    lengths = [round(0.26 + 0.01 * i, 3) for i in range(runs)]
    spec = {"name": "bench", "backend": "inprocess", "base": {"steps": 2}, "grid": {"step_length_m": lengths}}
    rows = []
    for workers in (1, 2):
        load = _load()
        s, wall = _sweep(spec, root / f"w{workers}", workers)
        ok = sum(1 for r in s["rows"] if r.get("status") == "ok")
        per = _run_walls(s)
        rows.append((f"inprocess sweep, {workers} Ray worker{'s' if workers > 1 else ''}", len(s["rows"]), ok, wall,
                     60 * len(s["rows"]) / wall, sum(per) / len(per) if per else math.nan, load))
    return rows


def pipeline_vs_inprocess(n: int, root: Path) -> list[tuple]:
    """n runs each, one after the other, no Ray: the runner core vs archie_walk --no-analysis."""
    from archie_sweep.backends import run_inprocess, run_pipeline
    out = []
    for name, fn in (("in-process (runner core), serial", lambda i: run_inprocess({"steps": 2})),
                     ("pipeline (archie_walk --no-analysis), serial",
                      lambda i: run_pipeline({"steps": 2}, domain_id=180 + i))):
        load = _load()
        walls, ok = [], 0
        t = time.perf_counter()
        for i in range(n):
            r = fn(i)
            ok += bool(r.get("success"))
            walls.append(r["wall_time_s"])
        wall = time.perf_counter() - t
        out.append((name, n, ok, wall, 60 * n / wall, sum(walls) / n, load))
    return out


def push_map(path: Path, root: Path, workers: int, directions, moments, hi: float, iterations: int) -> None:
    from archie_sweep.figures import critical_values, push_map as draw
    spec = {"name": "push_map", "backend": "inprocess", "base": {"steps": 2},
            "grid": {"push_direction_deg": list(directions), "push_time_s": list(moments)},
            "bisect": {"axis": "push_impulse_ns", "lo": 0.0, "hi": hi, "iterations": iterations}}
    load = _load()
    s, wall = _sweep(spec, root / "push_map", workers)
    path.parent.mkdir(parents=True, exist_ok=True)
    draw(s["rows"], path)
    n_err = sum(1 for r in s["rows"] if r.get("status") != "ok")
    print(f"\npush-recovery map: {len(s['rows'])} runs ({n_err} errors) in {wall:.0f} s on {workers} workers "
          f"(load {load} at start) -> {path}")
    print(f"max survived impulse (N s) per direction and moment; bisection of [0, {hi:g}] N s, "
          f"{iterations} steps (resolution {hi / 2 ** iterations:g} N s); push 0.1 s on the pelvis:\n")
    crit = {(float(p["push_direction_deg"]), float(p["push_time_s"])): (lo, hi_)
            for lo, hi_, p in critical_values(s["rows"], "push_impulse_ns").values()}
    print("| direction | " + " | ".join(f"t = {t:g} s" for t in moments) + " |")
    print("|---|" + "---|" * len(moments))
    for d in directions:
        cells = []
        for t in moments:
            lo, hi_ = crit.get((float(d), float(t)), (-math.inf, math.inf))
            if not math.isfinite(hi_):
                cells.append(f">= {lo:g}" if math.isfinite(lo) else "n/a")
            else:
                cells.append(f"{max(lo, 0.0):g} (falls at {hi_:g})")
        name = {0: "0 (forward)", 90: "90 (left)", 180: "180 (backward)", 270: "270 (right)"}.get(int(d), str(d))
        print(f"| {name} | " + " | ".join(cells) + " |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=8, help="runs of the throughput sweep (default 8)")
    p.add_argument("--pipeline-runs", type=int, default=2, help="serial runs per backend (default 2)")
    p.add_argument("--push-map", type=Path, default=None, help="also sweep the push-recovery map, save the figure here")
    p.add_argument("--directions", type=float, nargs="+", default=[0, 90, 180, 270])
    p.add_argument("--moments", type=float, nargs="+", default=[2.0, 3.0, 4.0], help="push times (sim s)")
    p.add_argument("--impulse-hi", type=float, default=8.0, help="bisection upper bound, N s (default 8)")
    p.add_argument("--iterations", type=int, default=4)
    p.add_argument("--skip-bench", action="store_true", help="only the push map")
    a = p.parse_args()
    root = Path(tempfile.mkdtemp(prefix="archie-bench-sweep-"))
    print(f"{os.cpu_count()} cores; load average (1/5/15 min) at start: {_load()}")
    try:
        if not a.skip_bench:
            rows = throughput(a.runs, root) + pipeline_vs_inprocess(a.pipeline_runs, root)
            print("\n| what | runs | succeeded | wall (s) | runs/min | mean run wall (s) | load at start |")
            print("|---|---|---|---|---|---|---|")
            for name, n, ok, wall, rpm, mean, load in rows:
                print(f"| {name} | {n} | {ok} | {wall:.1f} | {rpm:.1f} | {mean:.2f} | {load} |")
            speedup = rows[0][3] / rows[1][3]
            print(f"\n2 workers vs 1: {speedup:.2f}x (goal >= 1.7x on 2 cores); in-process vs pipeline: "
                  f"{rows[2][4] / rows[3][4]:.1f}x the runs per minute")
        if a.push_map is not None:
            push_map(a.push_map, root, 2, a.directions, a.moments, a.impulse_hi, a.iterations)
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
