#!/usr/bin/env python3
"""Benchmark of the hardware stand-in, side by side in one run (timings are noisy: ratios matter).

1. SimCore standing under PD + gravity feedforward: the clamped PD + feedforward servo every
   physics step and all measurements (joints, contact and ankle wrenches, CoP/ZMP, pelvis,
   fall check) every control tick.
2. pybullet alone: the same world (SimCore's URDF, plane, solver settings) from the same reset,
   replaying the torques SimCore applied, open loop: setJointMotorControlArray + stepSimulation
   per step only. pybullet is deterministic, so it is the same motion at the bare physics cost.
3. (--node) sim_node in lockstep over DDS with a minimal in-process command publisher that
   answers each /clock tick at once: the pipeline cost of the node itself (the real pipeline
   with the gait and torque nodes is benchmarked by the main command's benchmark).

Prints steps/s and the real-time factor (sim time / wall time) of each, and the ratios.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
import pybullet as pb

from archie_description.model import load_model
from archie_sim import sim_core
from archie_sim.sim_config import SimConfig
from archie_sim.sim_core import SimCore
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # the shared test fixtures
from fixtures.sim_statics import standing_statics


class RecordingServo:
    """sim_core's servo law, keeping the torque it returns for every physics step."""

    def __init__(self, servo):
        self.servo, self.torques = servo, []

    def __call__(self, *args):
        tau = self.servo(*args)
        self.torques.append(tau)
        return tau


def bench_core(model, cfg: SimConfig, sim_s: float):
    """(total wall, wall in step_tick, wall in measure, torques of every physics step, final pelvis)."""
    core = SimCore(model, cfg)
    servo = sim_core.servo_torque_nm
    recorder = sim_core.servo_torque_nm = RecordingServo(servo)
    try:
        tau_ff, _ = standing_statics(model)
        core.set_command(core.q_nominal, np.zeros(core.n), tau_ff)
        ticks = int(sim_s * cfg.control_rate_hz)
        t_step = t_meas = 0.0
        t0 = time.perf_counter()
        for _ in range(ticks):
            a = time.perf_counter()
            core.step_tick()
            b = time.perf_counter()
            m = core.measure()
            t_meas += time.perf_counter() - b
            t_step += b - a
        wall = time.perf_counter() - t0
        assert not m.fallen
        return wall, t_step, t_meas, [t.tolist() for t in recorder.torques], core.pelvis_state()[0]
    finally:
        sim_core.servo_torque_nm = servo
        core.close()


def bench_pybullet_alone(model, cfg: SimConfig, torques, pelvis_expected) -> float:
    """The same world from the same reset, replaying the SimCore run's torques open loop: one
    setJointMotorControlArray + stepSimulation per physics step, nothing read back. pybullet is
    deterministic, so this is the very same motion (checked on the final pelvis position)."""
    core = SimCore(model, cfg)
    try:
        c, r, jidx, torque = core.client, core.robot, core.jidx, pb.TORQUE_CONTROL
        t0 = time.perf_counter()
        for tau in torques:
            pb.setJointMotorControlArray(r, jidx, torque, forces=tau, physicsClientId=c)
            pb.stepSimulation(physicsClientId=c)
        wall = time.perf_counter() - t0
        assert np.array_equal(core.pelvis_state()[0], pelvis_expected), "replay diverged from the SimCore run"
        return wall
    finally:
        core.close()


def bench_node(sim_s: float, domain_id: int) -> float | None:
    """Real-time factor that sim_node reports in its final /sim/status (lockstep, echo commander)."""
    import subprocess
    import tempfile
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    model = load_model()
    names, q = list(model.joint_names), model.nominal_joint_positions_rad().tolist()
    tau = standing_statics(model)[0].tolist()
    stream = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                        history=HistoryPolicy.KEEP_LAST, depth=100)
    clock_qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                           history=HistoryPolicy.KEEP_LAST, depth=10)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="archie-bench-"))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = rclpy.create_node("bench_commander", context=ctx)
    pub = node.create_publisher(JointState, "/archie/joint_command", stream)
    answered, final = set(), []

    def on_clock(msg):
        t = (msg.clock.sec, msg.clock.nanosec)
        if t in answered:
            return
        answered.add(t)
        cmd = JointState(name=names, position=q, velocity=[0.0] * len(names), effort=tau)
        cmd.header.stamp = msg.clock
        pub.publish(cmd)

    def on_status(msg):
        values = {kv.key: kv.value for kv in msg.status[0].values}
        if values.get("run_finished") == "true":
            final.append(values)

    node.create_subscription(Clock, "/clock", on_clock, clock_qos)
    node.create_subscription(DiagnosticArray, "/sim/status", on_status, stream)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    exe = os.path.join(os.path.dirname(sys.executable), "sim_node")
    proc = subprocess.Popen([exe, "--ros-args", "-p", f"duration_s:={sim_s}", "-p", "start_grace_s:=0.3"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120 + 10 * sim_s
        while not final and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(5)
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    return float(final[0]["real_time_factor"]) if final else None


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sim-seconds", type=float, default=5.0, help="simulated time per benchmark (s)")
    p.add_argument("--physics-rate", type=float, default=1000.0)
    p.add_argument("--control-rate", type=float, default=200.0)
    p.add_argument("--node", action="store_true", help="also run sim_node in lockstep over DDS")
    p.add_argument("--domain-id", type=int, default=77)
    p.add_argument("--repeat", type=int, default=3, help="alternate the two core cases this often, keep the best of each")
    a = p.parse_args(argv)
    model = load_model()
    cfg = SimConfig(physics_rate_hz=a.physics_rate, control_rate_hz=a.control_rate).validated()
    n_steps = int(a.sim_seconds * cfg.physics_rate_hz)
    best_core, alone = None, float("inf")
    for _ in range(max(1, a.repeat)):  # interleaved, best of each: the machine is shared and noisy
        run = bench_core(model, cfg, a.sim_seconds)
        if best_core is None or run[0] < best_core[0]:
            best_core = run
        alone = min(alone, bench_pybullet_alone(model, cfg, run[3], run[4]))
    core, t_step, t_meas = best_core[:3]
    rtf_alone, rtf_core = a.sim_seconds / alone, a.sim_seconds / core
    print(f"robot: Archie ({model.total_mass_kg:.3f} kg), physics {cfg.physics_rate_hz:g} Hz, control "
          f"{cfg.control_rate_hz:g} Hz, {a.sim_seconds:g} s simulated, best of {max(1, a.repeat)}")
    print(f"{'case':<44}{'physics steps/s':>16}{'real-time factor':>18}")
    print(f"{'pybullet alone (replayed torques, no reads)':<44}{n_steps / alone:>16.0f}{rtf_alone:>18.2f}")
    print(f"{'SimCore (servo every step + measurements)':<44}{n_steps / core:>16.0f}{rtf_core:>18.2f}")
    print(f"  SimCore time split: step_tick {100 * t_step / core:.0f} %, measure {100 * t_meas / core:.0f} %; "
          f"per tick {1e6 * core / (a.sim_seconds * cfg.control_rate_hz):.0f} us")
    print(f"ratio SimCore / pybullet alone (real-time factor): {rtf_core / rtf_alone:.2f}")
    if a.node:
        rtf_node = bench_node(a.sim_seconds, a.domain_id)
        if rtf_node is None:
            print("sim_node lockstep: no final /sim/status received")
            return 1
        print(f"{'sim_node lockstep, echo commander (DDS)':<44}{rtf_node * cfg.physics_rate_hz:>16.0f}{rtf_node:>18.2f}")
        print(f"ratio sim_node lockstep / pybullet alone (real-time factor): {rtf_node / rtf_alone:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
