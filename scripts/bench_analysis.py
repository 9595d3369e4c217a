#!/usr/bin/env python3
"""Benchmark: time to analyse a synthetic run bag of DURATION seconds at the real topic
rates (every interfaces.md topic, the 200 Hz streams at 200 Hz), for each storage format,
before and after side by side in one run.

    python scripts/bench_analysis.py [--duration 60] [--storage mcap sqlite3] [--before REV] [--repeat 1]

Each variant analyses the same bag in its own fresh process, one after the other:
- `before`: the analysis code of git revision REV (default 459fd6a, the suite before the numpy
  decoding; `git archive` of its ros2_ws/src on PYTHONPATH, nothing checked out here);
- `objects`: this tree with every message deserialised and the outputs written one after the
  other (`decode="objects", parallel=False`);
- `numpy`: this tree as archie_analyze runs it (fixed-layout topics decoded by offsets, CSVs
  and half the figures written by forked processes).
Prints the bag size and message count, the wall time of archie_analyze's steps (read +
decode + tabulate, Pinocchio/FK/margins, figures, CSV), the total and the CPU time (the
analysing process and its forks: less dependent on the machine's load than wall time), and whether the
outputs are equal (summary fields, CSVs byte for byte; the feedforward-vs-applied numbers,
Fig. 6/7 and report.md differ from `before` by design since issue 14.7). Not a test:
timings on a shared 2-core machine are noisy (the load average is printed).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CHILD = """
import json, sys, time
from archie_analysis.core import analyze_bag
kw = json.loads(sys.argv[3])
tm = {}
import resource
cpu0 = sum(r.ru_utime + r.ru_stime for r in (resource.getrusage(resource.RUSAGE_SELF),))
t = time.perf_counter()
analyze_bag(sys.argv[1], sys.argv[2], progress=False, timings=tm, **kw)
tm["total"] = time.perf_counter() - t
import resource
ru = [resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
tm["cpu"] = sum(r.ru_utime + r.ru_stime for r in ru) - cpu0
print(json.dumps(tm))
"""
VARIANTS = {"before": {}, "objects": {"decode": "objects", "parallel": False}, "numpy": {}}


def _old_tree(rev: str, root: Path) -> str:
    """PYTHONPATH of the packages of `rev` (extracted with git archive)."""
    dest = root / f"src_{rev}"
    data = subprocess.run(["git", "-C", str(REPO), "archive", rev, "ros2_ws/src"], check=True,
                          capture_output=True).stdout
    tar = root / "src.tar"
    tar.write_bytes(data)
    with tarfile.open(tar) as t:
        t.extractall(dest, filter="data")
    return os.pathsep.join(str(p) for p in sorted((dest / "ros2_ws" / "src").iterdir()) if p.is_dir())


def _run(variant: str, bag: Path, out: Path, old_path: str | None) -> dict:
    env = dict(os.environ)
    if variant == "before":
        env["PYTHONPATH"] = old_path + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    if out.exists():
        shutil.rmtree(out)
    p = subprocess.run([sys.executable, "-c", CHILD, str(bag), str(out), json.dumps(VARIANTS[variant])],
                       env=env, capture_output=True, text=True)
    if p.returncode:
        raise SystemExit(f"{variant}: analysis failed:\n{p.stderr[-2000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def _compare(a: Path, b: Path, by_design: bool) -> str:
    sa, sb = json.loads((a / "summary.json").read_text()), json.loads((b / "summary.json").read_text())
    skip = {"feedforward_vs_applied"} if by_design else set()
    fields = [k for k in sa if k not in skip]
    same = set(sa) == set(sb) and all(sa[k] == sb[k] for k in fields)
    csvs = sorted(p.name for p in (a / "csv").iterdir())
    same_csv = csvs == sorted(p.name for p in (b / "csv").iterdir()) and all(
        (a / "csv" / n).read_bytes() == (b / "csv" / n).read_bytes() for n in csvs)
    pngs = sorted(p.name for p in a.glob("*.png") if not (by_design and p.name.startswith(("fig6", "fig7"))))
    same_png = all((a / n).read_bytes() == (b / n).read_bytes() for n in pngs)
    return (f"summary {'equal' if same else 'DIFFERENT'}{' (but feedforward_vs_applied)' if skip else ''}, "
            f"{len(csvs)} CSVs {'equal' if same_csv else 'DIFFERENT'}, {len(pngs)} PNGs "
            f"{'equal' if same_png else 'DIFFERENT'}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=60.0, help="bag length in s (default 60)")
    p.add_argument("--storage", nargs="+", default=["mcap", "sqlite3"], choices=("mcap", "sqlite3"))
    p.add_argument("--before", default="459fd6a", help="git revision of the 'before' analysis (default 459fd6a)")
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    p.add_argument("--repeat", type=int, default=1, help="rounds of all variants (the table shows the best)")
    p.add_argument("--keep", type=Path, default=None, help="keep bags and outputs in this directory")
    a = p.parse_args()

    sys.path.insert(0, str(REPO / "tests"))
    from fixtures.bag_synthetic import synthetic_walk, write_synthetic_bag

    root = a.keep or Path(tempfile.mkdtemp(prefix="archie-bench-analysis-"))
    root.mkdir(parents=True, exist_ok=True)
    old_path = _old_tree(a.before, root) if "before" in a.variants else None
    t = time.perf_counter()
    walk = synthetic_walk(duration_s=a.duration, distance_m=0.6)
    print(f"synthetic run: {walk.n} ticks ({a.duration:.0f} s at 200 Hz) generated in {time.perf_counter() - t:.1f} s")
    rows = []
    for storage in a.storage:
        bag = root / f"bag_{storage}"
        if bag.exists():
            shutil.rmtree(bag)
        t = time.perf_counter()
        # no empty topics (/sim/push, /sim/applied_push: a run without pushes): the 'before' code refuses them
        counts = write_synthetic_bag(bag, walk, storage, exclude=("/sim/push", "/sim/applied_push"))
        write_s = time.perf_counter() - t
        size = sum(f.stat().st_size for f in bag.iterdir())
        n = sum(counts.values())
        print(f"{storage}: {n} messages, {size / 2**20:.1f} MiB, written in {write_s:.1f} s")
        best: dict[str, dict] = {}
        for _ in range(a.repeat):
            for variant in a.variants:
                load = os.getloadavg()[0]
                tm = _run(variant, bag, root / f"out_{storage}_{variant}", old_path)
                tm["load"] = load
                print(f"  {variant}: {tm['total']:.2f} s (load {load:.2f}): "
                      + ", ".join(f"{k} {v:.2f} s" for k, v in tm.items() if k not in ("total", "load", "cpu"))
                      + f"; CPU {tm['cpu']:.2f} s (this process and its forks)")
                if variant not in best or tm["total"] < best[variant]["total"]:
                    best[variant] = tm
        ref = "objects" if "objects" in best else None
        for variant, tm in best.items():
            same = "" if variant == ref or ref is None else _compare(
                root / f"out_{storage}_{ref}", root / f"out_{storage}_{variant}", by_design=(variant == "before"))
            rows.append((storage, variant, n, size, tm, same))
    steps = ("read", "dynamics", "figures", "csv")
    print(f"\nload average now: {' / '.join(f'{x:.2f}' for x in os.getloadavg())} ({os.cpu_count()} cores)\n")
    print("| storage | variant | messages | bag size | analysis total | CPU | " + " | ".join(steps)
          + " | load | outputs vs objects |")
    print("|---|---|---|---|---|---|" + "---|" * len(steps) + "---|---|")
    for storage, variant, n, size, tm, same in rows:
        print(f"| {storage} | {variant} | {n} | {size / 2**20:.1f} MiB | {tm['total']:.2f} s | {tm['cpu']:.2f} s | "
              + " | ".join(f"{tm.get(k, float('nan')):.2f} s" for k in steps) + f" | {tm['load']:.2f} | {same} |")
    if a.keep is None:
        shutil.rmtree(root)


if __name__ == "__main__":
    main()
