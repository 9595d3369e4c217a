#!/usr/bin/env python3
"""Benchmark: what the walk's messages alone cost, against pybullet alone.

    python scripts/bench_messages.py [--ticks 1980] [--repeat 1] [--sched batch|other] [--busy-us 0]

Runs a *hollow* lockstep pipeline: four processes with the walk's nodes' endpoints (same
topics, types, QoS, serialized sizes, `use_sim_time` subscriptions, transport and scheduling
policy as `archie_walk`) and no application work: no planning, no inverse dynamics, no bag
writing, no measurement; the simulator role either steps nothing ("messages only") or steps
the robot's physics and servo (`SimCore.step_tick`, standing) before each tick ("messages +
physics"). Per tick: 14 publications and 20 deliveries, as in the walk (docs/interfaces.md):

- sim role: waits for /archie/joint_command of tick k, then publishes /clock and the seven
  measurement topics of tick k+1;
- gait role: on /clock (its own subscription and rclpy's time source, as gait_node) publishes
  the one reference message /gait/reference (archie_msgs/GaitReference) `lookahead` ticks ahead;
- torque role: on each reference (a typed subscription, as torque_node) publishes the command,
  two foot wrenches, ZMP and admissibility;
- recorder role: a raw keep-all subscription per suite topic, as recorder_node, counting.

Both hollow runs and pybullet alone (scripts/bench_walk.py's measurement) are measured side by
side. The hollow runs bound what any rclpy implementation of these interfaces can reach on
this machine: the walk itself does all of this plus the application work.
Role processes: `bench_messages.py --role sim|gait|torque|recorder ...` (started by the main).
"""
from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import os
import random
import sys
import tempfile
import time
from pathlib import Path

from archie_interfaces.stamps import from_time_msg

LOOKAHEAD_TICKS = 3  # archie_walk's lockstep default


def _templates():
    """CdrTemplates of every per-tick message, from the nodes' own template builders."""
    from archie_interfaces import cdr_template as cdr
    from archie_description import load_model
    from archie_dynamics.torque_node import _output_templates
    from archie_gait.gait_node import _reference_templates
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    names = list(load_model().joint_names)
    status = DiagnosticStatus(name="torque_node: admissibility", hardware_id="archie", message="admissible",
                              values=[KeyValue(key=k, value="0.0123456789") for k in (
                                  "zmp_margin_m", "min_normal_force_n", "friction_ratio", "friction_coefficient",
                                  "phase", "root", "root_share", "admissible")])
    diag = cdr.CdrTemplate(DiagnosticArray(status=[status]), [])
    return names, _reference_templates(names), {**_output_templates(names), "diag": diag}


def _msg_class(typename: str):
    from archie_interfaces.topics import message_class
    return message_class(typename)


def _node(name: str, sim_time: bool):
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    return Node(name, parameter_overrides=[Parameter("use_sim_time", value=sim_time)])


def role_sim(a) -> object:
    import rclpy
    from archie_description import load_model
    from archie_interfaces.ros_common import end_spin, lean_publisher, lean_subscription
    from archie_interfaces.qos import READER_DEPTH, STREAM
    from archie_interfaces.parameters import defaults
    from archie_sim.sim_config import CORE_SPEC, SimConfig
    from archie_sim.sim_core import SimCore
    from archie_sim.sim_messages import MeasurementMessages
    from archie_interfaces.topics import SUITE_TOPICS
    from sensor_msgs.msg import JointState

    model = load_model()
    cfg = SimConfig.from_params(defaults(CORE_SPEC))
    core = SimCore(model, cfg)
    m0 = core.measure()
    out = MeasurementMessages(list(model.joint_names))
    node = _node("bench_sim", False)
    pubs = {t: lean_publisher(node, _msg_class(SUITE_TOPICS[t]), t, STREAM.to_rclpy())
            for t in MeasurementMessages.TOPICS}
    state = {"tick": 0, "t0": None}
    dt_ns = core.control_dt_ns

    def publish(tick: int):
        for topic, data in out.encode(dataclasses.replace(m0, tick=tick, time_ns=tick * dt_ns)).items():
            pubs[topic].publish(data)

    def on_command(data: JointState):
        if from_time_msg(data.header.stamp) != state["tick"] * dt_ns:
            return
        if a.physics:
            core.step_tick()
        if a.busy_us:  # experiment: the simulator's tick made slower by a busy wait
            end = time.perf_counter() + a.busy_us * 1e-6
            while time.perf_counter() < end:
                pass
        state["tick"] += 1
        if state["tick"] >= a.ticks:
            wall = time.monotonic() - state["t0"]
            print(json.dumps({"ticks": a.ticks, "wall_s": wall, "sim_s": a.ticks * dt_ns * 1e-9}), flush=True)
            for p in pubs.values():
                p.wait_for_all_acked(rclpy.duration.Duration(seconds=2.0))
            end_spin(node, 0)
            return
        publish(state["tick"])

    cmd_sub = lean_subscription(node, JointState, "/archie/joint_command", on_command, STREAM.with_depth(READER_DEPTH).to_rclpy())

    def start():
        # as sim_node in the walk: every reader matched (/clock 5: gait x2, torque, recorder x2;
        # measurements 1) and the command publisher
        ready = (pubs["/clock"].get_subscription_count() >= 5 and cmd_sub.get_publisher_count() >= 1
                 and all(p.get_subscription_count() >= 1 for p in pubs.values()))
        if ready and state["t0"] is None:
            timer.cancel()
            time.sleep(1.0)  # let the last matches settle on the other side too
            print("START", flush=True)
            state["t0"] = time.monotonic()
            publish(0)

    timer = node.create_timer(0.1, start)
    return node


def role_gait(a) -> object:
    from archie_interfaces.ros_common import lean_publisher, lean_subscription
    from archie_interfaces.qos import CLOCK_READER_DEPTH, STREAM
    from rosgraph_msgs.msg import Clock

    from archie_interfaces.topics import SUITE_TOPICS
    names, ref, _ = _templates()
    node = _node("bench_gait", True)
    topic = "/gait/reference"
    pub = lean_publisher(node, _msg_class(SUITE_TOPICS[topic]), topic, STREAM.to_rclpy())
    zn, z3 = [0.0] * len(names), [0.0] * 3
    dt_ns = 5_000_000
    sent = {"next": 0}

    def on_clock(msg: Clock):
        tick = from_time_msg(msg.clock) // dt_ns
        while sent["next"] <= tick + LOOKAHEAD_TICKS:
            t = sent["next"] * dt_ns
            pub.publish(ref.encode(t, "double_support", q=zn, qd=zn, qdd=zn, pelvis_xyz=[0.0, 0.0, 0.6],
                                   pelvis_vel=z3, pelvis_acc=z3, com=z3, zmp=z3))
            sent["next"] += 1

    lean_subscription(node, Clock, "/clock", on_clock, STREAM.with_depth(CLOCK_READER_DEPTH).to_rclpy())
    return node


def role_torque(a) -> object:
    from archie_interfaces.ros_common import lean_publisher, lean_subscription
    from archie_interfaces.qos import READER_DEPTH, STREAM
    from diagnostic_msgs.msg import DiagnosticArray
    from archie_msgs.msg import GaitReference
    from geometry_msgs.msg import PointStamped, WrenchStamped
    from sensor_msgs.msg import JointState

    names, _, out = _templates()
    node = _node("bench_torque", True)
    pub = {"command": lean_publisher(node, JointState, "/archie/joint_command", STREAM.to_rclpy()),
           "left": lean_publisher(node, WrenchStamped, "/dynamics/left_foot_wrench", STREAM.to_rclpy()),
           "right": lean_publisher(node, WrenchStamped, "/dynamics/right_foot_wrench", STREAM.to_rclpy()),
           "zmp": lean_publisher(node, PointStamped, "/dynamics/zmp", STREAM.to_rclpy()),
           "diag": lean_publisher(node, DiagnosticArray, "/dynamics/admissibility", STREAM.to_rclpy())}
    zeros6, zeros3, zeros10 = [0.0] * 6, [0.0] * 3, [0.0] * len(names)

    def on_reference(m):
        t = from_time_msg(m.header.stamp)
        pub["command"].publish(out["command"].encode(t, [*m.position, *m.velocity, *zeros10]))
        pub["left"].publish(out["left"].encode(t, zeros6))
        pub["right"].publish(out["right"].encode(t, zeros6))
        pub["zmp"].publish(out["zmp"].encode(t, zeros3))
        pub["diag"].publish(out["diag"].encode(t))

    qos = STREAM.with_depth(READER_DEPTH).to_rclpy()
    lean_subscription(node, GaitReference, "/gait/reference", on_reference, qos)
    return node


def role_recorder(a) -> object:
    from archie_interfaces.ros_common import lean_subscription
    from archie_interfaces.topics import SUITE_TOPICS, topic_qos

    node = _node("bench_recorder", True)
    count = {"n": 0}

    def record(_data):
        count["n"] += 1

    node.subs = [lean_subscription(node, _msg_class(m), t, record, topic_qos(t).to_rclpy(keep_all=True), raw=True)
                 for t, m in SUITE_TOPICS.items()]
    return node


ROLES = {"sim": role_sim, "gait": role_gait, "torque": role_torque, "recorder": role_recorder}


def run_role(a) -> int:
    from archie_interfaces.ros_common import spin_node
    return spin_node(lambda: ROLES[a.role](a))


def hollow_run(ticks: int, physics: bool, sched: str, log_dir: Path, busy_us: float = 0.0) -> dict:
    """One hollow pipeline; returns real-time factor and CPU seconds per role between tick 0 and the end."""
    from archie_bringup.walk_run import Processes, sched_policy

    env = dict(os.environ, ROS_DOMAIN_ID=str(random.randint(101, 200)), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    env.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")  # as archie_walk
    env.setdefault("ROS_LOG_DIR", str(log_dir / "ros"))
    procs = Processes(env, log_dir, sched_policy(sched))
    me = [sys.executable, str(Path(__file__).resolve()), "--ticks", str(ticks), "--busy-us", str(busy_us)] + (
        ["--physics"] if physics else [])
    try:
        for role in ("recorder", "torque", "gait", "sim"):
            procs.start_cmd(role, me + ["--role", role])
        sim_log = log_dir / "sim.log"
        deadline = time.monotonic() + 120.0 + ticks * 0.01
        cpu0 = None
        while time.monotonic() < deadline:
            text = sim_log.read_text() if sim_log.exists() else ""
            if cpu0 is None and "START" in text:
                cpu0 = procs.cpu_seconds()
            if text.rstrip().endswith("}"):
                cpu1 = procs.cpu_seconds()
                result = json.loads(text.rstrip().splitlines()[-1])
                break
            if procs.procs["sim"][0].poll() is not None:
                raise SystemExit(f"sim role ended early:\n{text[-2000:]}")
            time.sleep(0.05)
        else:
            raise SystemExit(f"hollow pipeline did not finish; logs in {log_dir}")
    finally:
        procs.stop_all()
    cpu = {n: round(cpu1[n] - cpu0[n], 2) for n in cpu1 if n in cpu0}
    return {"rtf": result["sim_s"] / result["wall_s"], "cpu_s": cpu, "sim_s": result["sim_s"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ticks", type=int, default=1980, help="control ticks per run (1980 = the paper's walk)")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--sched", default="batch", choices=["batch", "other"], help="as archie_walk --sched")
    ap.add_argument("--role", choices=sorted(ROLES), help=argparse.SUPPRESS)
    ap.add_argument("--physics", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--busy-us", type=float, default=0.0,
                    help="make each simulator tick this much longer by a busy wait (the walk's pace; the "
                         "other roles' CPU per message then rises, see README)")
    a = ap.parse_args()
    if a.role:
        return run_role(a)
    spec = importlib.util.spec_from_file_location("bench_walk", Path(__file__).with_name("bench_walk.py"))
    bench_walk = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench_walk)
    per_tick_ops = 14 + 20  # publications + deliveries per tick (docs/interfaces.md)
    for _ in range(a.repeat):
        alone = bench_walk.pybullet_alone_rtf(a.ticks * 0.005)
        print(f"real-time factor, pybullet alone (same robot, rate)          {alone:7.2f}")
        for physics in (False, True):
            r = hollow_run(a.ticks, physics, a.sched, Path(tempfile.mkdtemp(prefix="archie-hollow-")), a.busy_us)
            total = sum(r["cpu_s"].values())
            label = "messages + physics" if physics else "messages only     "
            print(f"hollow pipeline, {label} (4 processes)      {r['rtf']:7.2f}   / pybullet alone {r['rtf'] / alone:.3f}")
            print("  CPU s: " + ", ".join(f"{k} {v}" for k, v in r["cpu_s"].items()) +
                  f"  (total {total:.2f}; {1e6 * total / a.ticks:.0f} us per tick, "
                  f"{1e6 * total / a.ticks / per_tick_ops:.0f} us per publication or delivery"
                  f"{' incl. physics' if physics else ''})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
