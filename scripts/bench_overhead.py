#!/usr/bin/env python3
"""Benchmark: the run overhead of `archie_walk --no-analysis --no-video` (process wall time up
to exit minus the simulator's stepping time, summary `wall_time_s`), over N runs, min/median/max;
also the summary's own start-up (`wall_time_with_startup_s - wall_time_s`: archie_walk's node
start to the simulator's end, minus stepping) and the lockstep retries.

    python scripts/bench_overhead.py [--runs 3] [--steps 2] [--venv LABEL=PATH ...]

Several --venv (e.g. `before=/tmp/venv-oh after=.venv`: a venv with an older checkout installed)
run side by side, alternating run by run, so a change in machine load hits all alike.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def one_walk(venv: Path, steps: int, domain: int) -> dict:
    out = Path(tempfile.mkdtemp(prefix="archie-oh-")) / "run"
    cmd = [str(venv / "bin" / "archie_walk"), "--out", str(out), "--steps", str(steps), "--no-analysis",
           "--no-video", "--domain-id", str(domain)]
    t = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True)
    process_s = time.monotonic() - t
    summary = out / "summary.json"
    if r.returncode != 0 or not summary.exists():
        raise SystemExit(f"archie_walk exit {r.returncode} ({out}):\n{r.stderr[-2000:]}")
    s = json.loads(summary.read_text())
    return {"process_s": process_s, "stepping_s": s["wall_time_s"], "overhead_s": process_s - s["wall_time_s"],
            "startup_s": s["wall_time_with_startup_s"] - s["wall_time_s"], "retries": s.get("lockstep_retries")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--steps", type=int, default=2)
    ap.add_argument("--venv", nargs="+", default=[f"current={Path(sys.executable).parent.parent}"],
                    help="LABEL=PATH of a venv whose archie_walk to run (default: this one)")
    ap.add_argument("--domain-id", type=int, default=91, help="ROS_DOMAIN_ID of the walks (one at a time)")
    a = ap.parse_args()
    venvs = dict(v.split("=", 1) for v in a.venv)
    rows: dict[str, list[dict]] = {k: [] for k in venvs}
    for i in range(a.runs):
        for label, path in venvs.items():
            r = one_walk(Path(path), a.steps, a.domain_id)
            rows[label].append(r)
            print(f"run {i + 1} {label}: process {r['process_s']:.2f} s, stepping {r['stepping_s']:.2f} s, "
                  f"overhead {r['overhead_s']:.2f} s, summary start-up {r['startup_s']:.2f} s, "
                  f"retries {r['retries']}", flush=True)
    print(f"\n{a.runs} runs each, {a.steps} steps, --no-analysis --no-video; s (min / median / max)")
    print("| venv | process wall | stepping | overhead (process - stepping) | summary start-up | retries |")
    print("|---|---|---|---|---|---|")
    for label, rs in rows.items():
        def f(key):
            v = [r[key] for r in rs]
            return f"{min(v):.2f} / {statistics.median(v):.2f} / {max(v):.2f}"
        print(f"| {label} | {f('process_s')} | {f('stepping_s')} | {f('overhead_s')} | {f('startup_s')} | "
              f"{max(r['retries'] or 0 for r in rs)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
