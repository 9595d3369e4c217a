#!/usr/bin/env python3
"""Benchmark: the torque node's CPU per control tick in one process (no DDS), two source trees
side by side (issue 13.6). The ticks of one in-process walk (archie_sweep.runner, the paper's
walk, 1980 ticks at 200 Hz) are recorded once, (reference, sensor readings) per tick, with the
base tree; then each tree replays all of them through a fresh `CommandCore`, in separate
processes alternating base/new/new/base round by round (so a change of machine load hits both
alike). Per tick (us, the fastest replay of a process, median over rounds): `compute` (what
torque_node and the runner call), its parts (estimator, the plan's soles, stabilizer, inverse
dynamics), the node's reading of the four measurements of a tick (as the tree's torque_node reads
them: rclpy message objects or the raw CDR; the bytes made with the simulator's templates) and its
per-tick outputs (command, foot wrench and ZMP templates, the admissibility diagnostics,
/control/balance_state as the tree's torque_node builds it). Each
replay hashes its commands (q, qd, tau, foot wrenches, ZMP, margins, balance-state fields), so
the table says whether both trees computed the same floats.

    python scripts/bench_control_tick.py [--base REV] [--rounds 4] [--reps 3] [--mode stabilized]

The base tree is `git archive REV ros2_ws/src` on PYTHONPATH (nothing checked out here).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PIECES = ("measurements", "compute", "estimator", "plan_soles", "stabilizer", "dynamics", "outputs", "balance_state",
          "diagnostics")

RECORD = r"""
import pickle, sys
from archie_dynamics import command
from archie_sweep.runner import RunSpec, run
ticks, orig = [], command.CommandCore.compute
def compute(self, ref, sensors=None):
    ticks.append((ref, sensors))
    return orig(self, ref, sensors)
command.CommandCore.compute = compute
run(RunSpec(torque={"mode": sys.argv[2]}))
pickle.dump(ticks, open(sys.argv[1], "wb"))
"""


def worker(inputs: str, mode: str, reps: int) -> dict:
    """Replay the recorded ticks `reps` times with this process's tree; per-tick us and a hash."""
    import hashlib
    import pickle
    import time

    from archie_description.model import load_model
    from archie_dynamics import balance_messages, torque_node
    from archie_dynamics.command import CommandCore
    from archie_dynamics.params import SPEC, validate
    from archie_interfaces import cdr_template as cdr
    from archie_interfaces.parameters import defaults
    from archie_interfaces.stamps import to_time_msg
    from std_msgs.msg import Header

    ticks = pickle.load(open(inputs, "rb"))
    model = load_model()
    cfg = validate({**defaults(SPEC), "mode": mode})
    names = list(model.joint_names)
    templates = torque_node._output_templates(names)
    if hasattr(balance_messages, "BalanceStateTemplates"):  # the node publishes template bytes
        encoder = balance_messages.BalanceStateTemplates()
        balance = encoder.encode
    else:  # the node publishes the message: rclpy converts and serializes it
        from rclpy.serialization import serialize_message

        def balance(stamp_ns, est, cor):
            return serialize_message(balance_messages.balance_state_msg(stamp_ns, est, cor))

    from archie_description.frames import quat_xyzw_from_matrix
    from archie_sim.sim_messages import MeasurementMessages

    from archie_interfaces import topics
    sim_cdr = MeasurementMessages(names)._cdr
    imu_rot_in_pelvis = CommandCore(model, validate({**defaults(SPEC), "mode": "stabilized"})).controller \
        .estimator.imu_rot_in_pelvis
    raw = []
    for _, s in ticks:  # the four messages of the tick (pelvis attitude back to the IMU's; no noise)
        quat = quat_xyzw_from_matrix(s.pelvis_rot_in_world @ imu_rot_in_pelvis).tolist()
        gyro = (imu_rot_in_pelvis.T @ s.gyro_in_pelvis_rad_s).tolist()
        raw.append({"joint_states": sim_cdr[topics.JOINT_STATES.name].encode(
                        s.time_ns, [*s.q_rad.tolist(), *s.qd_rad_s.tolist(), *([0.0] * len(names))]),
                    "imu": sim_cdr[topics.IMU.name].encode(s.time_ns, [*quat, *[0.0] * 9, *gyro, *[0.0] * 21]),
                    **{leg: sim_cdr[topics.SIM_ANKLE_WRENCH[leg].name].encode(s.time_ns, list(map(float, s.ankle_wrench[leg])))
                       for leg in ("left", "right")}})
    if hasattr(balance_messages, "parse_measurement_cdr"):  # raw subscriptions
        def read(part, data):
            return balance_messages.parse_measurement_cdr(part, data, names)
    else:  # rclpy takes a message object, the node parses it
        from geometry_msgs.msg import WrenchStamped
        from rclpy.serialization import deserialize_message
        from sensor_msgs.msg import Imu, JointState
        types = {"joint_states": JointState, "imu": Imu}
        parsers = {"joint_states": lambda m: balance_messages.parse_joint_states(m, names),
                   "imu": balance_messages.parse_imu}

        def read(part, data):
            return parsers.get(part, balance_messages.parse_ankle_wrench)(
                deserialize_message(data, types.get(part, WrenchStamped)))

    class Node:  # what the node's admissibility status reads of the node
        pass
    node = Node()
    node.cfg = cfg
    if hasattr(torque_node.TorqueNode, "_admissibility_status"):  # written as CDR (diagnostics_cdr)
        from archie_dynamics.diagnostics_cdr import diagnostic_array_cdr

        def diagnostics(stamp_ns, phase, res):
            return diagnostic_array_cdr(stamp_ns, "", [torque_node.TorqueNode._admissibility_status(node, phase, res)])
    else:  # the message, serialized by rosbags
        def diagnostics(stamp_ns, phase, res):
            header = Header(stamp=to_time_msg(stamp_ns))
            return cdr.serialize(torque_node.TorqueNode._diagnostics(node, header, phase, res))
    n = len(ticks)
    best = {k: float("inf") for k in PIECES}
    digest = None
    for _ in range(reps):
        core = CommandCore(model, cfg)
        t0 = time.perf_counter()
        cmds = [core.compute(ref, s) for ref, s in ticks]
        best["compute"] = min(best["compute"], time.perf_counter() - t0)
        h = hashlib.sha256()
        for c in cmds:
            r = c.dynamics
            for a in (c.q_rad, c.qd_rad_s, c.tau_nm, r.foot_wrench, r.zmp_m, r.zmp_margin_m, r.min_normal_force_n,
                      r.friction_ratio, r.root_share):
                h.update(a.tobytes())
            if c.estimate is not None:
                e, k = c.estimate, c.correction
                for a in (e.pelvis_pos_in_world_m, e.pelvis_rot_in_world, e.pelvis_vel_in_world_m_s, e.com_in_world_m,
                          e.com_vel_in_world_m_s, e.dcm_in_world_m, e.zmp_in_world_m, k.zmp_desired_in_world_m,
                          k.dcm_ref_in_world_m, k.dcm_error_m):
                    h.update(a.tobytes())
                h.update(repr((e.omega0_rad_s, e.contact, k.ankle_offset_rad, k.hip_offset_rad)).encode())
        digest = h.hexdigest()
        # the node's outputs of each command, its reading of the measurements
        acc = dict.fromkeys(("measurements", "outputs", "balance_state", "diagnostics"), 0.0)
        if mode == "stabilized":
            t0 = time.perf_counter()
            for parts in raw:
                for part, data in parts.items():
                    read(part, data)
            acc["measurements"] = time.perf_counter() - t0
        for (ref, _), c in zip(ticks, cmds):
            t0 = time.perf_counter()
            res = c.dynamics
            templates["command"].encode(c.stamp_ns, [*c.q_rad.tolist(), *c.qd_rad_s.tolist(), *c.tau_nm.tolist()])
            for i, leg in enumerate(("left", "right")):
                templates[leg].encode(c.stamp_ns, res.foot_wrench[0, i].tolist())
            templates["zmp"].encode(c.stamp_ns, res.zmp_m[0].tolist())
            t1 = time.perf_counter()
            diagnostics(c.stamp_ns, ref.phase, res)
            t2 = time.perf_counter()
            if c.estimate is not None:
                balance(c.stamp_ns, c.estimate, c.correction)
            t3 = time.perf_counter()
            acc["outputs"] += t1 - t0
            acc["diagnostics"] += t2 - t1
            acc["balance_state"] += t3 - t2
        # the parts of compute (stabilized), timed one by one
        core = CommandCore(model, cfg)
        ctl = core.controller
        acc.update(dict.fromkeys(("estimator", "plan_soles", "stabilizer", "dynamics"), 0.0))
        for ref, s in ticks:
            t0 = time.perf_counter()
            qdd = core.accelerations(ref)
            q, qd = ref.q, ref.qd
            t1 = t2 = t3 = t0
            if ctl is not None:
                if not ctl.started:
                    ctl.start(ref.q, ref.pelvis_in_world)
                t1 = time.perf_counter()
                est = ctl.estimator.update(s.time_ns, s.q_rad, s.qd_rad_s, s.pelvis_rot_in_world,
                                           s.gyro_in_pelvis_rad_s, s.ankle_wrench)
                t2 = time.perf_counter()
                soles = ctl.plan_soles(ref.q, ref.pelvis_in_world)
                t3 = time.perf_counter()
                cor = ctl.stabilizer.step(s.time_ns, ref, soles, est)
                q, qd = cor.q_rad, cor.qd_rad_s
            t4 = time.perf_counter()
            core.dyn.sample(q, qd, qdd, ref.phase, ref.pelvis_in_world)
            t5 = time.perf_counter()
            acc["estimator"] += t2 - t1
            acc["plan_soles"] += t3 - t2
            acc["stabilizer"] += t4 - t3
            acc["dynamics"] += t5 - t4
        for k, v in acc.items():
            best[k] = min(best[k], v)
    return {"us": {k: v / n * 1e6 for k, v in best.items()}, "hash": digest, "ticks": n,
            "load": os.getloadavg()[0]}


def _tree(rev: str, root: Path) -> str:
    """PYTHONPATH of the packages of `rev` (git archive, extracted under root)."""
    data = subprocess.run(["git", "-C", str(REPO), "archive", rev, "ros2_ws/src"], check=True,
                          capture_output=True).stdout
    (root / "src.tar").write_bytes(data)
    with tarfile.open(root / "src.tar") as t:
        t.extractall(root / "base", filter="data")
    return os.pathsep.join(str(p) for p in sorted((root / "base" / "ros2_ws" / "src").iterdir()) if p.is_dir())


def _env(pythonpath: str | None) -> dict:
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", default="e87d2f2", help="the base revision (default: before issue 13.6's tick work)")
    ap.add_argument("--rounds", type=int, default=4, help="rounds, each one base and one new process")
    ap.add_argument("--reps", type=int, default=3, help="replays per process (the fastest counts)")
    ap.add_argument("--mode", default="stabilized", choices=("stabilized", "feedforward"))
    ap.add_argument("--worker", nargs=2, metavar=("INPUTS", "REPS"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        print(json.dumps(worker(a.worker[0], a.mode, int(a.worker[1]))))
        return 0
    root = Path(tempfile.mkdtemp(prefix="archie-tick-"))
    base_path = _tree(a.base, root)
    inputs = root / "ticks.pkl"
    subprocess.run([sys.executable, "-c", RECORD, str(inputs), a.mode], env=_env(base_path), check=True,
                   capture_output=True)
    trees = {"base": base_path, "new": None}
    rows: dict[str, list[dict]] = {k: [] for k in trees}
    for i in range(a.rounds):
        for label in (("base", "new") if i % 2 == 0 else ("new", "base")):
            p = subprocess.run([sys.executable, __file__, "--mode", a.mode, "--worker", str(inputs), str(a.reps)],
                               env=_env(trees[label]), capture_output=True, text=True, check=True)
            r = json.loads(p.stdout.strip().splitlines()[-1])
            rows[label].append(r)
            print(f"round {i + 1} {label}: compute {r['us']['compute']:.0f} us/tick (load {r['load']:.1f})", flush=True)
    med = {label: {k: statistics.median(r["us"][k] for r in rs) for k in PIECES} for label, rs in rows.items()}
    low = {label: {k: min(r["us"][k] for r in rs) for k in PIECES} for label, rs in rows.items()}
    loads = [r["load"] for rs in rows.values() for r in rs]
    print(f"\nmode {a.mode}, {rows['base'][0]['ticks']} ticks, {a.rounds} rounds x {a.reps} replays, base {a.base}, "
          f"load {min(loads):.1f}-{max(loads):.1f}; per tick [us], the fastest replay of a process: median (min) "
          "over rounds")
    print("| part | base | new | new/base |\n|---|---|---|---|")
    node = ("measurements", "compute", "outputs", "balance_state", "diagnostics")  # the node's tick (parts: in compute)
    def value(d: dict, tree: str, k: str) -> float:
        return sum(d[tree][x] for x in node) if k == "node tick" else d[tree][k]
    for k in (*PIECES, "node tick"):
        b, n, bl, nl = value(med, "base", k), value(med, "new", k), value(low, "base", k), value(low, "new", k)
        print(f"| {k} | {b:.1f} ({bl:.1f}) | {n:.1f} ({nl:.1f}) | {n / b if b else float('nan'):.2f} "
              f"({nl / bl if bl else float('nan'):.2f}) |")
    hashes = {label: {r["hash"] for r in rs} for label, rs in rows.items()}
    same = len(hashes["base"]) == 1 and hashes["base"] == hashes["new"]
    print(f"\ncommands, estimates and corrections bit-identical between the trees: {'yes' if same else 'NO'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
