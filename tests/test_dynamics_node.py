"""torque_node over DDS: commands equal the core's batch result; bad input dropped; bad params."""
from __future__ import annotations

import math
import subprocess

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus

from ros_helpers import VENV_BIN, NodeProcess, next_domain_id, ros_env, wait_for

pytestmark = pytest.mark.timeout(120)
DT_NS = 5_000_000


@pytest.fixture
def running(monkeypatch, model):
    """(torque_node process, client) on a fresh domain; both stopped in teardown."""
    from fixtures.reference_client import ReferenceClient
    domain = next_domain_id()
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    node = NodeProcess("torque_node", env=ros_env(domain))
    client = None
    try:
        client = ReferenceClient(domain)
        wait_for(client.matched, 30.0, "torque_node's topics to match")
        client.wait_answering(model, 30.0)  # the node has matched our writers too
        yield node, client
    finally:
        if client is not None:
            client.close()
        node.stop()


def test_commands_equal_the_batch_result(model, running):
    from archie_dynamics.solver import InverseDynamics
    from fixtures.synthetic import shift_and_step
    node, client = running
    walk = shift_and_step(model)
    idx = np.arange(275, 325)  # 50 ticks across the double -> left-stance switch
    ref = InverseDynamics(model).batch(walk.q[idx], walk.qd[idx], walk.qdd[idx], walk.phase[idx],
                                       walk.pelvis_in_world[idx])
    names = list(model.joint_names)
    order = np.random.default_rng(0).permutation(10)  # the node must reorder by name
    stamps = [(1000 + int(i)) * DT_NS for i in idx]
    for s, i in zip(stamps, idx):
        client.publish_tick(s, [names[j] for j in order], walk.q[i][order], walk.qd[i][order],
                            walk.qdd[i][order], walk.phase[i], walk.pelvis_in_world[i])
    wait_for(lambda: all(client.count(t) == len(idx) for t in client.received), 30.0,
             f"{len(idx)} answers on every output\n{node.log()}")
    for k, s in enumerate(stamps):
        cmd = client.get("/archie/joint_command", s)[1]
        assert list(cmd.name) == names
        np.testing.assert_allclose(cmd.effort, ref.tau_nm[k], rtol=0, atol=1e-9)
        np.testing.assert_array_equal(cmd.position, walk.q[idx[k]])
        np.testing.assert_array_equal(cmd.velocity, walk.qd[idx[k]])
        for leg_i, leg in enumerate(("left", "right")):
            w = client.get(f"/dynamics/{leg}_foot_wrench", s)[1]
            assert w.header.frame_id == f"{leg}_sole"
            got = [w.wrench.force.x, w.wrench.force.y, w.wrench.force.z,
                   w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z]
            np.testing.assert_allclose(got, ref.foot_wrench[k, leg_i], rtol=0, atol=1e-9)
        zmp = client.get("/dynamics/zmp", s)[1]
        assert zmp.header.frame_id == "world"
        np.testing.assert_allclose([zmp.point.x, zmp.point.y, zmp.point.z], ref.zmp_m[k], rtol=0, atol=1e-9)
        diag = client.get("/dynamics/admissibility", s)[1]
        values = {kv.key: kv.value for kv in diag.status[0].values}
        assert float(values["zmp_margin_m"]) == pytest.approx(ref.zmp_margin_m[k], abs=1e-12)
        assert values["admissible"] == "true" and diag.status[0].level == DiagnosticStatus.OK
    assert np.abs(ref.tau_nm).max() > 1.0
    assert set(walk.phase[idx]) == {"double_support", "left_stance"}


def test_bad_input_is_dropped_and_the_node_keeps_running(model, running):
    node, client = running
    names = list(model.joint_names)
    q = model.nominal_joint_positions_rad()
    z = np.zeros(10)
    pose = np.eye(4)
    pose[2, 3] = model.nominal_pelvis_height_m
    nan_q = q.copy()
    nan_q[3] = math.nan
    bad = {
        1 * DT_NS: dict(q=nan_q),
        2 * DT_NS: dict(names=names[:-1] + ["left_elbow"]),
        3 * DT_NS: dict(phase=7),
        4 * DT_NS: dict(q=q[:9]),
    }
    for stamp, override in bad.items():
        args = dict(names=names, q=q, qd=z, qdd=z, phase="double_support") | override
        client.publish_tick(stamp, args["names"], args["q"], args["qd"], args["qdd"], args["phase"], pose)
    bad_pose = client.reference_msg(5 * DT_NS, names, q, z, z, "double_support", pose)
    bad_pose.pelvis_pose.orientation.w = 0.0
    client.pub_ref.publish(bad_pose)
    good = 6 * DT_NS
    client.publish_tick(good, names, q, z, z, "double_support", pose)
    wait_for(lambda: client.get("/archie/joint_command", good) is not None, 30.0, f"the good command\n{node.log()}")
    assert client.count() == 1, "a bad tick got a command"
    cmd = client.get("/archie/joint_command", good)[1]
    assert np.all(np.isfinite(cmd.effort)) and np.abs(cmd.effort).max() > 0.1
    assert node.proc.poll() is None
    log = node.log()
    for needle in ("non-finite value for ['left_ankle_pitch']", "unknown ['left_elbow']", "unknown support_phase 7",
                   "9 values for 10 joint names", "quaternion is not unit"):
        assert needle in log, needle


def test_out_of_order_ticks_are_answered_and_missing_accelerations_differenced(model, running):
    node, client = running
    names = list(model.joint_names)
    q, z = model.nominal_joint_positions_rad(), np.zeros(10)
    pose = np.eye(4)
    pose[2, 3] = model.nominal_pelvis_height_m
    # one message per tick: a tick arriving after a newer one is answered all the same
    client.publish_tick(2 * DT_NS, names, q, z, z, "left_stance", pose)
    wait_for(lambda: client.get("/archie/joint_command", 2 * DT_NS) is not None, 30.0, "tick 2's command")
    client.publish_tick(DT_NS, names, q, z, z, "left_stance", pose)
    wait_for(lambda: client.get("/archie/joint_command", DT_NS) is not None, 30.0, "tick 1's late command")
    # no accelerations (empty array): backward difference of the velocities, (0.1 - 0) / dt
    qd = np.full(10, 0.1)
    client.publish_tick(30 * DT_NS, names, q, z, z, "double_support", pose)
    client.publish_tick(31 * DT_NS, names, q, qd, [], "double_support", pose)
    client.publish_tick(32 * DT_NS, names, q, qd, qd * 0 + 0.1 / (DT_NS * 1e-9), "double_support", pose)
    wait_for(lambda: all(client.get("/archie/joint_command", k * DT_NS) is not None for k in (31, 32)), 30.0,
             f"ticks 31, 32\n{node.log()}")
    np.testing.assert_allclose(client.get("/archie/joint_command", 31 * DT_NS)[1].effort,
                               client.get("/archie/joint_command", 32 * DT_NS)[1].effort, rtol=0, atol=1e-9)


def test_a_retried_tick_gets_its_command_again(model, running):
    """Lockstep retry: the gait re-sends a tick when the simulator re-publishes its clock (a
    message was lost before DDS matching); the node re-sends the same command, nothing else."""
    import time
    node, client = running
    names = list(model.joint_names)
    q, z = model.nominal_joint_positions_rad(), np.zeros(10)
    pose = np.eye(4)
    pose[2, 3] = model.nominal_pelvis_height_m
    stamp = 7 * DT_NS
    client.publish_tick(stamp, names, q, z, z, "double_support", pose)
    wait_for(lambda: client.get("/archie/joint_command", stamp) is not None, 30.0, f"the command\n{node.log()}")
    first = client.get("/archie/joint_command", stamp)[1]
    before = dict(client.arrivals)
    client.publish_tick(stamp, names, q, z, z, "double_support", pose)
    wait_for(lambda: client.arrivals["/archie/joint_command"] == before["/archie/joint_command"] + 1, 30.0,
             f"the re-sent command\n{node.log()}")
    again = client.get("/archie/joint_command", stamp)[1]
    assert list(again.effort) == list(first.effort) and list(again.position) == list(first.position)
    time.sleep(0.5)
    assert {t: n for t, n in client.arrivals.items() if t != "/archie/joint_command"} == \
        {t: n for t, n in before.items() if t != "/archie/joint_command"}
    log = node.log()
    assert "lockstep retry" in log and "stale" not in log


@pytest.mark.parametrize("param", ["friction_coefficient:=-0.5", "double_support_root:=middle",
                                   "distribution_method:=magic", "buffer_size:=0"])
def test_out_of_range_parameter_refuses_to_start(param):
    proc = subprocess.run([str(VENV_BIN / "torque_node"), "--ros-args", "-p", param], env=ros_env(),
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0
    assert param.split(":=")[0] in proc.stdout + proc.stderr
