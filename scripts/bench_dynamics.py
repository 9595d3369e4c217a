#!/usr/bin/env python3
"""Benchmark of archie_dynamics (a script, not a test; timings on a shared 2-core machine are noisy).

Prints side by side: us/sample of the Newton-Euler recursion called once per sample, of the
batch API, and of Pinocchio rnea from Python (same samples, single support); the torque steps
at the phase switches of the synthetic walk; and torque_node's reference-to-command latency
over DDS (node as a process, references published at --rate Hz).
Usage: .venv/bin/python scripts/bench_dynamics.py [--samples 2000] [--ticks 400] [--rate 100]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # the shared test fixtures

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def best_of(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_core(model, n: int, repeats: int) -> None:
    from fixtures.pinocchio_dynamics import PinocchioDynamics
    from archie_dynamics.solver import InverseDynamics
    rng = np.random.default_rng(0)
    lo = np.array([j.lower_rad for j in model.joints])
    hi = np.array([j.upper_rad for j in model.joints])
    q, qd, qdd = rng.uniform(lo, hi, (n, 10)), rng.uniform(-5, 5, (n, 10)), rng.uniform(-50, 50, (n, 10))
    dyn = InverseDynamics(model)
    ref = PinocchioDynamics(model)
    motion = [ref.base_motion(q[k], qd[k], qdd[k], "left") for k in range(n)]
    pm, data = ref.pm, ref.data

    def per_sample():
        for k in range(n):
            dyn.sample(q[k], qd[k], qdd[k], "left_stance")

    chain, scalar = dyn.chains["left"], dyn.scalar_chains["left"]
    g = tuple(dyn.gravity_in_sole.tolist())
    angles = [(chain.dh_angles(q[k]).tolist(), chain.dh_rates(qd[k]).tolist(), chain.dh_rates(qdd[k]).tolist())
              for k in range(n)]

    def recursion_only():
        for th, dth, ddth in angles:
            scalar.backward(scalar.forward(th, dth, ddth, g), g)

    def rnea():
        for qf, vf, af in motion:
            pin.rnea(pm, data, qf, vf, af)

    rows = [("recursion only (eq. 1-8), per sample", best_of(recursion_only, repeats)),
            ("sample() API (+ZMP, margins)", best_of(per_sample, repeats)),
            ("batch API, single support", best_of(lambda: dyn.batch(q, qd, qdd, "left_stance"), repeats)),
            ("batch API, double support", best_of(lambda: dyn.batch(q, qd, qdd, "double_support"), repeats)),
            ("pinocchio rnea from Python", best_of(rnea, repeats))]
    base = rows[-1][1]
    print(f"core, {n} random samples (best of {repeats}):")
    print(f"  {'method':38s} {'us/sample':>10s} {'x rnea':>8s}")
    for name, t in rows:
        print(f"  {name:38s} {1e6 * t / n:10.2f} {t / base:8.2f}")


def bench_transitions(model) -> None:
    from archie_dynamics.solver import InverseDynamics
    from fixtures.synthetic import shift_and_step
    walk = shift_and_step(model)
    res = InverseDynamics(model).batch(walk.q, walk.qd, walk.qdd, walk.phase, walk.pelvis_in_world)
    steps = np.abs(np.diff(res.tau_nm, axis=0)).max(axis=1)
    print(f"phase switches of synthetic.shift_and_step (dt 5 ms, |tau| max {np.abs(res.tau_nm).max():.3f} N m, "
          f"worst ZMP margin {res.worst_zmp_margin_m * 1000:.1f} mm):")
    print(f"  {'t (s)':>6s} {'switch':34s} {'step at switch':>15s} {'max step +-10':>14s}")
    for i in range(1, len(walk.phase)):
        if walk.phase[i] != walk.phase[i - 1]:
            near = np.concatenate([steps[i - 11:i - 1], steps[i:i + 10]])
            print(f"  {walk.t_s[i]:6.3f} {walk.phase[i - 1] + ' -> ' + walk.phase[i]:34s} "
                  f"{steps[i - 1]:12.5f} Nm {near.max():11.5f} Nm")


def bench_node(model, ticks: int, rate_hz: float) -> None:
    from fixtures.reference_client import ReferenceClient
    from fixtures.synthetic import shift_and_step
    from ros_helpers import NodeProcess, next_domain_id, ros_env, wait_for
    import os
    domain = next_domain_id()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    walk = shift_and_step(model)
    names = list(model.joint_names)
    sent = {}
    with NodeProcess("torque_node", env=ros_env(domain)) as node:
        client = ReferenceClient(domain, "dynamics_bench_client")
        try:
            wait_for(client.matched, 30.0, "torque_node's topics to match")
            client.wait_answering(model, 30.0)
            period = 1.0 / rate_hz
            next_time = time.perf_counter()
            for k in range(ticks):
                i = k % len(walk.t_s)
                stamp = (k + 1) * 5_000_000
                sent[stamp] = client.publish_tick(stamp, names, walk.q[i], walk.qd[i], walk.qdd[i],
                                                  walk.phase[i], walk.pelvis_in_world[i])
                next_time += period
                time.sleep(max(0.0, next_time - time.perf_counter()))
            wait_for(lambda: client.count() == ticks, 30.0, f"{ticks} commands\n{node.log()}")
            lat = np.array([client.get("/archie/joint_command", s)[0] - t for s, t in sent.items()]) * 1e3
        finally:
            client.close()
    print(f"torque_node over DDS, {ticks} ticks at {rate_hz:g} Hz: reference-to-command latency "
          f"median {np.median(lat):.3f} ms, p99 {np.percentile(lat, 99):.3f} ms, max {lat.max():.3f} ms")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--ticks", type=int, default=400)
    p.add_argument("--rate", type=float, default=100.0)
    a = p.parse_args()
    from archie_description.model import load_model
    model = load_model()
    bench_core(model, a.samples, a.repeats)
    bench_transitions(model)
    bench_node(model, a.ticks, a.rate)
    return 0


if __name__ == "__main__":
    sys.exit(main())
