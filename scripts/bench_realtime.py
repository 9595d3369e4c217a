#!/usr/bin/env python3
"""Benchmark: realtime control, `archie_walk --time-mode realtime --control-rate-hz RATE
--no-video --no-analysis` with the recorder running, over N runs per variant, side by side
(alternating run by run, so a change in machine load hits all alike): the share of ticks that
held the previous command (issue 13.6: goal <= 0.5 %), the simulator's measurement-to-command
latency (median, p99, max), success, distance, and CPU seconds per node during the walk.

    python scripts/bench_realtime.py [--runs 3] [--rate 200] [--variant LABEL="OPTIONS" ...]

A variant is a label and archie_walk options, e.g.
    --variant stabilized="--mode stabilized" feedforward="--mode feedforward"
(the default: those two). `--tree LABEL=REV[:PKG,PKG]` runs that variant with the packages of
git revision REV (all, or the named ones: `git archive`, put first on PYTHONPATH for archie_walk
and its nodes; nothing checked out here), e.g. the torque node's code before and after a change:
    --variant before="--mode stabilized" after="--mode stabilized" \
    --tree before=e87d2f2:archie_control,archie_dynamics
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path


REPO = Path(__file__).resolve().parents[1]


def tree_pythonpath(spec: str, root: Path) -> str:
    """PYTHONPATH of REV[:PKG,PKG]: the packages (all, or the named ones) of git revision REV."""
    rev, _, pkgs = spec.partition(":")
    dest = root / f"tree_{rev}"
    if not dest.exists():
        data = subprocess.run(["git", "-C", str(REPO), "archive", rev, "ros2_ws/src"], check=True,
                              capture_output=True).stdout
        (root / "src.tar").write_bytes(data)
        with tarfile.open(root / "src.tar") as t:
            t.extractall(dest, filter="data")
    src = dest / "ros2_ws" / "src"
    names = pkgs.split(",") if pkgs else sorted(p.name for p in src.iterdir() if p.is_dir())
    return os.pathsep.join(str(src / n) for n in names)


def one_walk(rate: float, options: list[str], domain: int, pythonpath: str | None = None) -> dict:
    out = Path(tempfile.mkdtemp(prefix="archie-rt-")) / "run"
    cmd = [str(Path(sys.executable).parent / "archie_walk"), "--out", str(out), "--time-mode", "realtime",
           "--control-rate-hz", f"{rate:g}", "--no-video", "--no-analysis", "--domain-id", str(domain), *options]
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.setdefault("ROS_LOG_DIR", str(out.parent / "ros_log"))
    load = os.getloadavg()[0]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    summary = out / "summary.json"
    if not summary.exists():
        raise SystemExit(f"archie_walk exit {r.returncode} without a summary ({out}):\n{r.stderr[-2000:]}")
    s = json.loads(summary.read_text())
    status = (s.get("live") or {}).get("status") or {}
    return {"exit": r.returncode, "success": bool(s.get("success")), "distance_m": s.get("distance_walked_m") or 0.0,
            "held": s.get("commands_held"), "ticks": int(status.get("ticks") or 0),
            "share": s.get("commands_held_share"), "median_ms": s.get("command_latency_median_ms"),
            "p99_ms": s.get("command_latency_p99_ms"), "max_ms": s.get("command_latency_max_ms"),
            "cpu": s.get("cpu_s_during_walk") or {}, "wall_s": s.get("wall_time_s") or 0.0, "load": load,
            "losses": status.get("command_stream_losses"),
            "torque_ms": (1e3 * s["cpu_s_during_walk"]["torque"] / int(status["ticks"])
                          if (s.get("cpu_s_during_walk") or {}).get("torque") and status.get("ticks") else None)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--rate", type=float, default=200.0, help="control rate in Hz")
    ap.add_argument("--variant", nargs="+", default=["stabilized=--mode stabilized", "feedforward=--mode feedforward"],
                    help='LABEL="ARCHIE_WALK OPTIONS"')
    ap.add_argument("--domain-id", type=int, default=92, help="ROS_DOMAIN_ID of the walks (one at a time)")
    ap.add_argument("--tree", nargs="+", default=[], help="LABEL=REV[:PKG,PKG]: that variant's packages from REV")
    a = ap.parse_args()
    variants = {label: shlex.split(opts) for label, opts in (v.split("=", 1) for v in a.variant)}
    root = Path(tempfile.mkdtemp(prefix="archie-rt-trees-"))
    paths = {label: tree_pythonpath(spec, root) for label, spec in (t.split("=", 1) for t in a.tree)}
    rows: dict[str, list[dict]] = {k: [] for k in variants}

    def f(v, fmt="{:.2f}"):
        return "n/a" if v is None else fmt.format(v)
    for i in range(a.runs):
        for label, options in variants.items():
            r = one_walk(a.rate, options, a.domain_id, paths.get(label))
            rows[label].append(r)
            cpu = ", ".join(f"{n} {v:.1f}" for n, v in sorted(r["cpu"].items(), key=lambda kv: -kv[1]))
            print(f"run {i + 1} {label}: exit {r['exit']}, {r['distance_m']:.3f} m, held {r['held']} of {r['ticks']} "
                  f"({f(r['share'], '{:.2%}')}), latency median {f(r['median_ms'])} / p99 {f(r['p99_ms'])} / max "
                  f"{f(r['max_ms'])} ms; CPU s {cpu} (wall {r['wall_s']:.1f} s, load {r['load']:.1f})", flush=True)
    print(f"\n{a.runs} runs each, realtime {a.rate:g} Hz, recorder running; median (min-max)")
    print("| variant | succeeded | held share | latency median [ms] | latency p99 [ms] | latency max [ms] | "
          "torque node CPU [ms/tick] | load |")
    print("|---|---|---|---|---|---|---|---|")
    for label, rs in rows.items():
        def m(key, fmt="{:.2f}"):
            v = [r[key] for r in rs if r[key] is not None]
            if not v:
                return "n/a"
            return f"{fmt.format(statistics.median(v))} ({fmt.format(min(v))}-{fmt.format(max(v))})"
        print(f"| {label} | {sum(r['success'] for r in rs)} of {len(rs)} | {m('share', '{:.2%}')} | {m('median_ms')} | "
              f"{m('p99_ms')} | {m('max_ms')} | {m('torque_ms')} | {m('load', '{:.1f}')} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
