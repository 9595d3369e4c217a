#!/usr/bin/env python3
"""Benchmark: time to analyse a synthetic run bag of DURATION seconds at the real topic
rates (every interfaces.md topic, the 200 Hz streams at 200 Hz), for each storage format.

    python scripts/bench_analysis.py [--duration 60] [--storage mcap sqlite3]

Prints the bag size and message count, the wall time of archie_analyze's steps (read +
decode + tabulate, Pinocchio/FK/margins, figures, CSV) and the total. Not a test: timings
on a shared 2-core machine are noisy.
"""
from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=60.0, help="bag length in s (default 60)")
    p.add_argument("--storage", nargs="+", default=["mcap", "sqlite3"], choices=("mcap", "sqlite3"))
    p.add_argument("--keep", type=Path, default=None, help="keep bags and outputs in this directory")
    a = p.parse_args()

    from archie_analysis.core import analyze_bag
    from fixtures.bag_synthetic import synthetic_walk, write_synthetic_bag

    root = a.keep or Path(tempfile.mkdtemp(prefix="archie-bench-analysis-"))
    root.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    walk = synthetic_walk(duration_s=a.duration, distance_m=0.6)
    print(f"synthetic run: {walk.n} ticks ({a.duration:.0f} s at 200 Hz) generated in {time.perf_counter() - t:.1f} s")
    rows = []
    for storage in a.storage:
        bag = root / f"bag_{storage}"
        if bag.exists():
            shutil.rmtree(bag)
        t = time.perf_counter()
        counts = write_synthetic_bag(bag, walk, storage)
        write_s = time.perf_counter() - t
        size = sum(f.stat().st_size for f in bag.iterdir())
        timings = {}
        t = time.perf_counter()
        analyze_bag(bag, root / f"analysis_{storage}", progress=False, timings=timings)
        total = time.perf_counter() - t
        n = sum(counts.values())
        rows.append((storage, n, size, write_s, timings, total))
        print(f"{storage}: {n} messages, {size / 2**20:.1f} MiB, written in {write_s:.1f} s; analysis {total:.1f} s "
              f"({n / total:.0f} msg/s): " + ", ".join(f"{k} {v:.1f} s" for k, v in timings.items()))
    print()
    print("| storage | messages | bag size | analysis total | " + " | ".join(rows[0][4]) + " |")
    print("|---|---|---|---|" + "---|" * len(rows[0][4]))
    for storage, n, size, _, timings, total in rows:
        print(f"| {storage} | {n} | {size / 2**20:.1f} MiB | {total:.1f} s | "
              + " | ".join(f"{v:.1f} s" for v in timings.values()) + " |")
    if a.keep is None:
        shutil.rmtree(root)


if __name__ == "__main__":
    main()
