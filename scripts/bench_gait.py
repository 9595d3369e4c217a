#!/usr/bin/env python3
"""Benchmark plan_walk: planning time of the 2-step and a 20-step walk against the walk's
own duration, measured side by side (best of --repeat runs; timings are noisy on 2 cores)."""
from __future__ import annotations

import argparse
import sys
import time

from archie_description.model import load_model
from archie_gait import GaitParams, plan_walk


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    model = load_model()
    cases = [("2 steps (paper)", GaitParams()), ("20 steps x 0.3 m", GaitParams.forward(20))]
    print(f"{'walk':<18}{'samples':>9}{'walk_s':>9}{'plan_s':>9}{'plan/walk':>11}")
    for name, params in cases:
        best = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            plan = plan_walk(model, params)
            best = min(best, time.perf_counter() - t0)
        print(f"{name:<18}{plan.n:>9}{plan.duration_s:>9.2f}{best:>9.3f}{best / plan.duration_s:>11.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
