#!/usr/bin/env python3
"""Benchmark: analysis time of a synthetic run bag of DURATION seconds at the real topic rates
(the 200 Hz streams at 200 Hz), before and after side by side in one run, as ratios.

    python scripts/bench_analysis.py [--duration 60] [--storage mcap sqlite3] [--before REV]
                                     [--base REV] [--variants before after ...] [--repeat 3]

The bag is synthesised (tests/fixtures/bag_synthetic.py: every topic the fixture fills, 21 of
them with messages; 180 621 messages, 56 MiB for 60 s) and each variant analyses it completely
(figures, CSVs, summary, report) in its own fresh process, the variants interleaved round by
round (so a change of the machine's load hits all of them alike):
- `before`: the analysis of git revision REV (default 4b9befd: the suite before the figure
  work of issue 14.6; `git archive` of its ros2_ws/src on PYTHONPATH, nothing checked out here),
  as its archie_analyze ran it;
- `after`: this tree as archie_analyze runs it (figure worker forked before the bag is read,
  CSVs and figures written by forked processes);
- `sequential`: this tree in one process (`parallel=False`): its CPU time is the work itself;
- `objects`: this tree with every message deserialised, in one process (`decode="objects"`);
- `base`: the analysis of git revision --base REV (e.g. the tree before a change), run as `before`.
Per variant: the best (shortest) round's wall time of analyze_bag and of its steps (read + decode
+ tabulate, Pinocchio/FK/margins, figures, what was left of the CSVs), the CPU time (the
process and its forks), the median over the rounds and the best wall time of the whole process
(`process`: interpreter start, imports, analysis: what `archie_analyze` costs); then each
variant's ratio to `before` (wall, CPU, process) and whether its outputs equal `before`'s (the
summary fields and report.md sections both have, every CSV byte for byte; what is new since
REV, e.g. `pushes`, is named; the PNGs differ by design: lines thinned for drawing, one draw
per file). Not a test: wall times on a shared 2-core machine are noisy (the load average is
printed); the ratios of one run are the result.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CHILD = """
import json, resource, sys, time
from archie_analysis.core import analyze_bag
kw = json.loads(sys.argv[3])
tm = {}
def cpu():
    return sum(r.ru_utime + r.ru_stime for r in (resource.getrusage(resource.RUSAGE_SELF),
                                                  resource.getrusage(resource.RUSAGE_CHILDREN)))
cpu0 = cpu()
t = time.perf_counter()
analyze_bag(sys.argv[1], sys.argv[2], progress=False, timings=tm, **kw)
tm["total"] = time.perf_counter() - t
tm["cpu"] = cpu() - cpu0
print(json.dumps(tm))
"""
VARIANTS = {"before": {}, "base": {}, "after": {}, "sequential": {"parallel": False},
            "objects": {"decode": "objects", "parallel": False}}
STEPS = ("read", "dynamics", "figures", "csv")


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


def _run(variant: str, bag: Path, out: Path, old_paths: dict[str, str]) -> dict:
    env = dict(os.environ)
    if variant in old_paths:
        env["PYTHONPATH"] = old_paths[variant] + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    if out.exists():
        shutil.rmtree(out)
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", CHILD, str(bag), str(out), json.dumps(VARIANTS[variant])],
                       env=env, capture_output=True, text=True)
    process = time.perf_counter() - t
    if p.returncode:
        raise SystemExit(f"{variant}: analysis failed:\n{p.stderr[-2000:]}")
    tm = json.loads(p.stdout.strip().splitlines()[-1])
    tm["process"] = process
    return tm


def _sections(report: str) -> dict[str, str]:
    """report.md by '## ' section (the text before the first: '')."""
    out, name = {"": []}, ""
    for line in report.splitlines():
        if line.startswith("## "):
            name = line
            out[name] = []
        out[name].append(line)
    return {k: "\n".join(v) for k, v in out.items()}


def _compare(ref: Path, other: Path) -> str:
    """Outputs of `other` against `ref` (the before revision): summary fields and report sections
    that both have (what is new since is named), every CSV byte for byte, the same PNG files."""
    sa, sb = json.loads((ref / "summary.json").read_text()), json.loads((other / "summary.json").read_text())
    common = set(sa) & set(sb)
    same = set(sa) <= set(sb) and all(sa[k] == sb[k] for k in common)
    csvs = sorted(p.name for p in (ref / "csv").iterdir())
    same_csv = csvs == sorted(p.name for p in (other / "csv").iterdir()) and all(
        (ref / "csv" / n).read_bytes() == (other / "csv" / n).read_bytes() for n in csvs)
    ra, rb = _sections((ref / "report.md").read_text()), _sections((other / "report.md").read_text())
    same_report = set(ra) <= set(rb) and all(ra[k] == rb[k] for k in ra)
    pngs = set(p.name for p in ref.glob("*.png")) <= set(p.name for p in other.glob("*.png"))
    new = sorted(set(sb) - set(sa)) + [k[3:] for k in rb if k not in ra]
    return (f"summary {'equal' if same else 'DIFFERENT'}, {len(csvs)} CSVs {'equal' if same_csv else 'DIFFERENT'}, "
            f"report {'equal' if same_report else 'DIFFERENT'}, PNGs {'the same files' if pngs else 'DIFFERENT files'}"
            + (f" (new since: {', '.join(new)})" if new else ""))


def _synthetic_bag(path: Path, walk, storage: str) -> dict:
    """The fixture's bag without the topics it leaves empty (the `before` code may refuse them)."""
    from fixtures.bag_synthetic import synthetic_walk, write_synthetic_bag
    probe = path.with_name(path.name + "_probe")
    counts = write_synthetic_bag(probe, synthetic_walk(duration_s=0.05), storage)
    shutil.rmtree(probe)
    return write_synthetic_bag(path, walk, storage, exclude=tuple(t for t, n in counts.items() if n == 0))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=60.0, help="bag length in s (default 60)")
    p.add_argument("--storage", nargs="+", default=["mcap"], choices=("mcap", "sqlite3"))
    p.add_argument("--before", default="4b9befd", help="git revision of the 'before' analysis (default 4b9befd)")
    p.add_argument("--base", default=None, help="git revision of the 'base' variant (with --variants ... base)")
    p.add_argument("--variants", nargs="+", default=["before", "after", "sequential"], choices=list(VARIANTS))
    p.add_argument("--repeat", type=int, default=3, help="rounds of all variants, interleaved (default 3)")
    p.add_argument("--keep", type=Path, default=None, help="keep bags and outputs in this directory")
    a = p.parse_args()

    sys.path.insert(0, str(REPO / "tests"))
    from fixtures.bag_synthetic import synthetic_walk

    root = a.keep or Path(tempfile.mkdtemp(prefix="archie-bench-analysis-"))
    root.mkdir(parents=True, exist_ok=True)
    revs = {"before": a.before, "base": a.base}
    if "base" in a.variants and not a.base:
        raise SystemExit("variant base needs --base REV")
    old_paths = {v: _old_tree(revs[v], root) for v in revs if v in a.variants}
    t = time.perf_counter()
    walk = synthetic_walk(duration_s=a.duration, distance_m=0.6)
    print(f"synthetic run: {walk.n} ticks ({a.duration:.0f} s at 200 Hz) generated in {time.perf_counter() - t:.1f} s")
    rows = []
    for storage in a.storage:
        bag = root / f"bag_{storage}"
        if bag.exists():
            shutil.rmtree(bag)
        t = time.perf_counter()
        counts = _synthetic_bag(bag, walk, storage)
        size = sum(f.stat().st_size for f in bag.iterdir())
        n = sum(counts.values())
        print(f"{storage}: {n} messages on {len(counts)} topics, {size / 2**20:.1f} MiB, written in "
              f"{time.perf_counter() - t:.1f} s")
        runs: dict[str, list[dict]] = {v: [] for v in a.variants}
        for r in range(a.repeat):
            for variant in a.variants:
                load = os.getloadavg()[0]
                tm = _run(variant, bag, root / f"out_{storage}_{variant}", old_paths)
                tm["load"] = load
                runs[variant].append(tm)
                print(f"  round {r + 1} {variant}: {tm['total']:.2f} s (load {load:.2f}): "
                      + ", ".join(f"{k} {tm[k]:.2f} s" for k in STEPS if k in tm)
                      + f"; CPU {tm['cpu']:.2f} s; process {tm['process']:.2f} s")
        for variant, tms in runs.items():
            best = min(tms, key=lambda tm: tm["total"])
            same = "" if variant == "before" or "before" not in runs else _compare(
                root / f"out_{storage}_before", root / f"out_{storage}_{variant}")
            rows.append((storage, variant, n, size, best, statistics.median(tm["total"] for tm in tms),
                         min(tm["cpu"] for tm in tms), same, min(tm["process"] for tm in tms)))
    print(f"\nload average now: {' / '.join(f'{x:.2f}' for x in os.getloadavg())} ({os.cpu_count()} cores)\n")
    print("| storage | variant | analysis (best of rounds) | median | CPU (best) | process (best) | "
          + " | ".join(STEPS) + " | load | vs before: wall, CPU, process | outputs vs before |")
    print("|---|---|---|---|---|---|" + "---|" * len(STEPS) + "---|---|---|")
    for storage, variant, _n, _size, tm, med, cpu, same, proc in rows:
        ref = next((r for r in rows if r[0] == storage and r[1] == "before"), None)
        ratio = f"{tm['total'] / ref[4]['total']:.2f}x, {cpu / ref[6]:.2f}x, {proc / ref[8]:.2f}x" if ref else "-"
        print(f"| {storage} | {variant} | {tm['total']:.2f} s | {med:.2f} s | {cpu:.2f} s | {proc:.2f} s | "
              + " | ".join(f"{tm.get(k, float('nan')):.2f} s" for k in STEPS)
              + f" | {tm['load']:.2f} | {ratio} | {same} |")
    if a.keep is None:
        shutil.rmtree(root)


if __name__ == "__main__":
    main()
