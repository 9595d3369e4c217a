"""Issue 15 item 1: the bad-input corpus. torque_node (GaitReference from the test's client) and
sim_node (commands from the test's Commander): every case is dropped with one warning naming
the field, nothing non-finite comes out, the process stays alive and good input afterwards is
served. Also the issue's reproductions: velocity 1e300 in a reference, a command with position
1e308 and velocity -1e308, efforts 100 and 1e300 N m."""
from __future__ import annotations

import math
import re
import time

import numpy as np
import pytest

from ros_helpers import NodeProcess, next_domain_id, ros_env, wait_for

pytestmark = pytest.mark.timeout(180)
DT_NS = 5_000_000


def _finite_outputs(client) -> bool:
    with client.lock:
        for topic, got in client.received.items():
            for _, msg in got.values():
                if topic.endswith("joint_command"):
                    vals = [*msg.position, *msg.velocity, *msg.effort]
                elif topic.endswith("wrench"):
                    w = msg.wrench
                    vals = [w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z]
                elif topic.endswith("zmp"):
                    vals = [msg.point.x, msg.point.y, msg.point.z]
                else:
                    vals = [float(kv.value) for kv in msg.status[0].values
                            if kv.key in ("zmp_margin_m", "min_normal_force_n", "friction_ratio")]
                if not all(math.isfinite(v) for v in vals):
                    return False
    return True


def test_torque_node_bad_input_corpus(model, monkeypatch):
    from fixtures.reference_client import ReferenceClient
    domain = next_domain_id()
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    node = NodeProcess("torque_node", env=ros_env(domain))
    client = None
    try:
        client = ReferenceClient(domain)
        wait_for(client.matched, 30.0, "torque_node's topics to match")
        client.wait_answering(model, 30.0)
        names = list(model.joint_names)
        q, z = model.nominal_joint_positions_rad(), np.zeros(10)
        pose = np.eye(4)
        pose[2, 3] = model.nominal_pelvis_height_m

        def with_item(v, i, x):
            v = v.copy()
            v[i] = x
            return v
        # case: (overrides, the field the warning must name)
        cases = [
            (dict(qd=with_item(z, 2, 1e300)), "velocity[left_knee]=1e+300"),  # the case
            (dict(qdd=with_item(z, 2, 1e300)), "acceleration[left_knee]=1e+300"),
            (dict(q=with_item(q, 7, 1e300)), "position[right_knee]=1e+300"),
            (dict(q=with_item(q, 0, math.nan)), "non-finite value for ['left_hip_roll']"),
            (dict(qd=with_item(z, 1, math.inf)), "velocity: non-finite value for ['left_hip_pitch']"),
            (dict(qdd=with_item(z, 1, -math.inf)), "acceleration: non-finite"),
            (dict(q=with_item(q, 2, 1e308), qd=with_item(z, 2, -1e308)), "position[left_knee]=1e+308"),
            (dict(q=with_item(q, 4, 4.0)), "position[left_ankle_roll]=4 rad: outside"),
            (dict(qd=with_item(z, 3, 11.0)), "velocity[left_ankle_pitch]=11 rad/s: outside"),
            (dict(names=names[:-1] + ["left_elbow"]), "unknown ['left_elbow']"),
            (dict(names=names[:-1] + [names[0]]), "duplicate joint names"),
            (dict(q=q[:9]), "9 values for 10 joint names"),
            (dict(names=[], q=[], qd=[], qdd=[]), "unknown [], missing"),
            (dict(phase=7), "unknown support_phase 7"),
        ]
        stamp = 100 * DT_NS
        for override, _ in cases:
            args = dict(names=names, q=q, qd=z, qdd=z, phase="double_support") | override
            stamp += DT_NS
            client.publish_tick(stamp, args["names"], args["q"], args["qd"], args["qdd"], args["phase"], pose)
        zero_quat = client.reference_msg(stamp + DT_NS, names, q, z, z, "double_support", pose)
        zero_quat.pelvis_pose.orientation.w = 0.0
        client.pub_ref.publish(zero_quat)
        huge_twist = client.reference_msg(stamp + 2 * DT_NS, names, q, z, z, "double_support", pose)
        huge_twist.pelvis_twist.linear.x = 1e300
        client.pub_ref.publish(huge_twist)
        good = stamp + 3 * DT_NS
        client.publish_tick(good, names, q, z, z, "double_support", pose)
        wait_for(lambda: client.get("/archie/joint_command", good) is not None, 30.0, f"the good command\n{node.log()}")
        time.sleep(0.2)
        assert client.count() == 1, f"a bad tick got a command: {sorted(client.received['/archie/joint_command'])}"
        assert _finite_outputs(client)
        assert node.proc.poll() is None
        log = node.log()
        for _, needle in cases + [(None, "quaternion"), (None, "pelvis_twist[0]=1e+300")]:
            assert log.count(needle) >= 1, f"{needle!r} not in\n{log}"
        # rate limit: 30 more of one bad field in 0.3 s give at most one more line
        before = log.count("velocity[left_knee]=1e+300")
        for k in range(30):
            client.publish_tick(good + (k + 1) * DT_NS, names, q, with_item(z, 2, 1e300), z, "double_support", pose)
            time.sleep(0.01)
        time.sleep(0.3)
        assert node.log().count("velocity[left_knee]=1e+300") <= before + 1
        assert node.proc.poll() is None
    finally:
        if client is not None:
            client.close()
        node.stop()


def test_sim_node_bad_command_corpus():
    """Lockstep: each bad command for the waiting tick is dropped (the clock waits); the good one
    for it afterwards advances the run; nothing non-finite on /joint_states."""
    from test_sim_node import NAMES, Commander, sim_args
    domain = next_domain_id()
    cmd = Commander(domain, answer=False)
    try:
        with NodeProcess("sim_node", sim_args(duration_s=0.01, start_grace_s=0.2, clock_republish_period_s=5.0),
                         env=ros_env(domain)) as sim:
            wait_for(lambda: 0 in cmd.clock_ns, 30.0, f"tick 0\n{sim.log()}")

            def c(**kw):
                m = cmd.command(0)
                for k, v in kw.items():
                    setattr(m, k, v)
                return m
            q = list(cmd.q)
            i = NAMES.index("left_knee")

            def item(vals, x):
                vals = list(vals)
                vals[i] = x
                return vals
            cases = [
                (c(position=item(q, 1e308), velocity=item([0.0] * 10, -1e308)), "position[left_knee]=1e+308"),
                (c(effort=item(cmd.tau_ff, 100.0)), "effort[left_knee]=100 N m: outside"),
                (c(effort=[*cmd.tau_ff[:9], 1e300]), "effort[right_ankle_roll]=1e+300"),
                (c(position=item(q, math.nan)), "position: non-finite"),
                (c(velocity=item([0.0] * 10, math.inf)), "velocity: non-finite"),
                (c(effort=item(cmd.tau_ff, -math.inf)), "effort: non-finite"),
                (c(position=[*q[:9], 3.5]), "position[right_ankle_roll]=3.5 rad: outside"),
                (c(velocity=item([0.0] * 10, 12.0)), "velocity[left_knee]=12 rad/s: outside"),
                (c(name=NAMES[:-1] + ["left_elbow"]), "unknown ['left_elbow']"),
                (c(name=NAMES[:-1] + [NAMES[0]]), "duplicate joint names"),
                (c(position=q[:9]), "9 values for 10 joint names"),
                (c(name=[], position=[], velocity=[], effort=[]), "unknown [], missing"),
                (cmd.command(3600 * 10**9), "from the simulator's time"),
            ]
            for msg, _ in cases:
                cmd.pub.publish(msg)
            time.sleep(1.0)
            assert cmd.clock_ns == [0], f"a bad command advanced the clock\n{sim.log()}"
            cmd.answer = True  # the good command for tick 0, then every tick answered
            cmd.pub.publish(cmd.command(0))
            wait_for(lambda: sim.proc.poll() is not None, 30.0, f"the run to end\n{sim.log()}")
            assert sim.proc.returncode == 0, sim.log()
            log = sim.log()
            for _, needle in cases:
                assert log.count(needle) == 1, f"{needle!r} {log.count(needle)} times in\n{log}"
            wait_for(lambda: cmd.final_status() is not None, 5.0, "final status")
            assert int(cmd.final_status()["dropped_commands"]) == len(cases)
            with cmd.lock:
                assert all(np.isfinite([*m.position, *m.velocity, *m.effort]).all() for m in cmd.joint_states)
    finally:
        cmd.close()


def test_sim_node_rate_limits_bad_command_warnings():
    from test_sim_node import Commander, sim_args
    domain = next_domain_id()
    cmd = Commander(domain, answer=False)
    try:
        with NodeProcess("sim_node", sim_args(duration_s=0.01, start_grace_s=0.2, clock_republish_period_s=5.0),
                         env=ros_env(domain)) as sim:
            wait_for(lambda: 0 in cmd.clock_ns, 30.0, f"tick 0\n{sim.log()}")
            for _ in range(40):
                m = cmd.command(0)
                m.effort = [100.0] * 10
                cmd.pub.publish(m)
                time.sleep(0.01)
            time.sleep(1.2)
            m = cmd.command(0)
            m.effort = [100.0] * 10
            cmd.pub.publish(m)
            time.sleep(0.3)
            lines = [ln for ln in sim.log().splitlines() if "effort[left_hip_roll]=100" in ln]
            assert len(lines) == 2, lines  # one, then one with the count of the suppressed
            assert re.search(r"\((\d+) more like it suppressed", lines[1]), lines[1]
            assert sim.proc.poll() is None
    finally:
        cmd.close()
