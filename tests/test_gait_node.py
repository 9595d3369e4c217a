"""gait_node over DDS: lockstep on a fake /clock, one reference per tick, content = plan_walk."""
from __future__ import annotations

import time

import numpy as np
import pytest

from archie_interfaces.stamps import split_ns
from ros_helpers import NodeProcess, next_domain_id, ros_env, wait_for

pytestmark = pytest.mark.timeout(180)

DT_NS = 5_000_000
SHORT = {"step_lengths_m": [0.2], "initial_stand_s": 1.7, "crouch_s": 0.1, "final_stand_s": 0.3}


def _args(params: dict) -> list[str]:
    out = ["--ros-args", "-p", "use_sim_time:=true"]
    for k, v in params.items():
        out += ["-p", f"{k}:={v}"]
    return out


def _short_plan():
    from archie_description.model import load_model
    from archie_gait import GaitParams, plan_walk
    kw = dict(SHORT)
    kw["step_lengths_m"] = tuple(kw["step_lengths_m"])
    return plan_walk(load_model(), GaitParams(**kw))


class Harness:
    """Test-side node: publishes /clock, records every gait topic by stamp."""

    def __init__(self, domain_id: int):
        import rclpy
        from archie_msgs.msg import GaitReference
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import String
        from archie_interfaces.stamps import from_time_msg as stamp_to_ns
        self.rclpy = rclpy
        self.ctx = rclpy.context.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = rclpy.create_node("gait_test_harness", context=self.ctx)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.clock_pub = self.node.create_publisher(Clock, "/clock", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.Clock = Clock
        self.got = {}
        topics = {"ref": (GaitReference, "/gait/reference")}  # the one per-tick topic
        self.subs = []
        for key, (typ, name) in topics.items():
            self.got[key] = []
            self.subs.append(self.node.create_subscription(
                typ, name, lambda m, key=key: self.got[key].append((stamp_to_ns(m.header.stamp), m)), qos))
        self.states = []
        self.node.create_subscription(String, "/gait/walk_state", lambda m: self.states.append(m.data),
                                      QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                                 durability=DurabilityPolicy.TRANSIENT_LOCAL))

    def spin_until(self, pred, timeout: float, what: str):
        deadline = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.01)

    def connected(self):
        return self.clock_pub.get_subscription_count() > 0 and all(s.get_publisher_count() > 0 for s in self.subs)

    def tick(self, k: int, republish: bool = False):
        """Publish /clock = k dt and wait for the complete reference of tick k, re-publishing
        the same clock every 0.5 s while waiting, as the lockstep simulator does."""
        msg = self.Clock()
        msg.clock.sec, msg.clock.nanosec = split_ns(k * DT_NS)
        self.clock_pub.publish(msg)
        if republish:
            self.clock_pub.publish(msg)
        done = lambda: all(v and v[-1][0] == k * DT_NS for v in self.got.values())  # noqa: E731
        deadline = time.monotonic() + 10.0
        while not done():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after 10 s waiting for the reference of tick {k}")
            resend = time.monotonic() + 0.5
            while not done() and time.monotonic() < resend:
                self.executor.spin_once(timeout_sec=0.01)
            if not done():
                self.clock_pub.publish(msg)

    def close(self):
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.ctx)


@pytest.fixture
def domain(monkeypatch):
    d = next_domain_id()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(d))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return d


def _check_tick(h, k, plan, i, hold=False):
    from archie_interfaces.vocabulary import PHASES
    ref = h.got["ref"][k][1]
    assert h.got["ref"][k][0] == k * DT_NS
    assert list(ref.joint_names) == list(plan.joint_names)
    np.testing.assert_array_equal(ref.position, plan.q_rad[i])
    tw, ac = ref.pelvis_twist, ref.pelvis_accel
    vel, acc = [tw.linear.x, tw.linear.y, tw.linear.z], [ac.linear.x, ac.linear.y, ac.linear.z]
    if hold:
        assert not np.any(ref.velocity) and not np.any(ref.acceleration) and not np.any(vel) and not np.any(acc)
    else:
        np.testing.assert_array_equal(ref.velocity, plan.qd_rad_s[i])
        np.testing.assert_array_equal(ref.acceleration, plan.qdd_rad_s2[i])
        np.testing.assert_array_equal(vel, plan.pelvis_vel_in_world_m_s[i])
        np.testing.assert_array_equal(acc, plan.pelvis_acc_in_world_m_s2[i])
    assert [tw.angular.x, tw.angular.y, tw.angular.z, ac.angular.x, ac.angular.y, ac.angular.z] == [0.0] * 6
    assert PHASES[ref.support_phase] == plan.phase[i]
    p = ref.pelvis_pose
    np.testing.assert_array_equal([p.position.x, p.position.y, p.position.z], plan.pelvis_in_world[i][:3, 3])
    assert (p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w) == (0, 0, 0, 1)
    z, c = ref.zmp, ref.com
    np.testing.assert_array_equal([z.x, z.y, z.z], plan.zmp_ref_in_world_m[i])
    np.testing.assert_array_equal([c.x, c.y, c.z], plan.com_ref_in_world_m[i])
    assert ref.header.frame_id == "world"


def test_lockstep_one_reference_per_tick_equal_to_plan(domain):
    plan = _short_plan()
    extra = 20
    with NodeProcess("gait_node", _args(SHORT), env=ros_env(domain)) as proc:
        h = Harness(domain)
        try:
            h.spin_until(h.connected, 30.0, f"gait_node connections (log: {proc.log()[-2000:]})")
            total = plan.n + extra
            for k in range(total):
                h.tick(k, republish=(k % 7 == 0))
            t_end = time.monotonic() + 0.5
            h.spin_until(lambda: time.monotonic() > t_end, 2.0, "late messages")
            for key, msgs in h.got.items():
                # a re-published /clock is a lockstep retry: that tick is sent again, unchanged
                stamps = [s for s, _ in msgs]
                assert sorted(set(stamps)) == [k * DT_NS for k in range(total)], f"{key}: not every tick"
                assert stamps == sorted(stamps), f"{key}: out of order"
                for k in range(7, total, 7):  # (tick 0: the harness may publish before every /clock reader matched)
                    assert stamps.count(k * DT_NS) >= 2, f"{key}: retried tick {k} not re-sent"
                first = {}
                for s, m in msgs:
                    if s in first:
                        assert m == first[s], f"{key}: re-sent tick {s} ns differs"
                    first.setdefault(s, m)
                h.got[key] = sorted(first.items())
            assert "lockstep retry" in proc.log()
            for k in range(plan.n):
                _check_tick(h, k, plan, k, hold=(k == plan.n - 1))
            for k in range(plan.n, total):
                _check_tick(h, k, plan, plan.n - 1, hold=True)
            assert h.states == ["standing", "walking", "done"][-len(h.states):] and h.states[-1] == "done"
        finally:
            h.close()


def test_first_reference_waits_for_matched_subscribers(domain):
    """start_subscribers=2: with one subscriber per topic the gait sends nothing, whatever
    /clock says; once a second one matched, the next /clock (the lockstep simulator re-publishes
    it) gets tick 0 and its lookahead."""
    plan = _short_plan()
    with NodeProcess("gait_node", _args(SHORT | {"start_subscribers": 2, "lookahead_ticks": 1}),
                     env=ros_env(domain)) as proc:
        h = Harness(domain)
        second = None
        try:
            h.spin_until(h.connected, 30.0, f"gait_node connections (log: {proc.log()[-2000:]})")
            msg = h.Clock()
            for _ in range(4):
                h.clock_pub.publish(msg)
                t_end = time.monotonic() + 0.5
                h.spin_until(lambda: time.monotonic() > t_end, 2.0, "0.5 s")
            assert all(not v for v in h.got.values()), {k: len(v) for k, v in h.got.items()}
            assert "waiting for 2 matched subscriber(s)" in proc.log()
            second = Harness(domain)
            h.spin_until(second.connected, 30.0, "the second subscriber")
            deadline = time.monotonic() + 10.0  # re-published every 0.5 s, as the lockstep simulator does
            while not all(len(v) >= 2 for v in h.got.values()):
                assert time.monotonic() < deadline, f"no tick 0 after the second subscriber: {proc.log()[-2000:]}"
                h.clock_pub.publish(msg)
                t_end = time.monotonic() + 0.5
                h.spin_until(lambda: time.monotonic() > t_end or all(len(v) >= 2 for v in h.got.values()), 2.0, "0.5 s")
            assert {s for s, _ in h.got["ref"]} == {0, DT_NS}
            _check_tick(h, 0, plan, 0)
        finally:
            h.close()
            if second is not None:
                second.close()


def test_trigger_start_and_standing_before(domain):
    from std_srvs.srv import Trigger
    plan = _short_plan()
    with NodeProcess("gait_node", _args({**SHORT, "autostart": False}), env=ros_env(domain)) as proc:
        h = Harness(domain)
        try:
            h.spin_until(h.connected, 30.0, f"gait_node connections (log: {proc.log()[-2000:]})")
            for k in range(10):
                h.tick(k)
                _check_tick(h, k, plan, 0, hold=True)
            h.spin_until(lambda: h.states == ["standing"], 5.0, "walk_state standing")
            cli = h.node.create_client(Trigger, "/gait/start")
            assert cli.wait_for_service(timeout_sec=10.0)
            fut = cli.call_async(Trigger.Request())
            h.spin_until(fut.done, 10.0, "/gait/start response")
            assert fut.result().success
            for k in range(10, 20):
                h.tick(k)
                _check_tick(h, k, plan, k - 10)
            h.spin_until(lambda: h.states[-1:] == ["walking"], 5.0, "walk_state walking")
            fut = cli.call_async(Trigger.Request())
            h.spin_until(fut.done, 10.0, "second /gait/start response")
            assert not fut.result().success
        finally:
            h.close()


@pytest.mark.parametrize("params, name", [
    ({"single_support_s": -0.5}, "parameter single_support_s=-0.5: must be in (0, 5]"),
    ({"n_steps": 3, "step_length_m": 0.9}, "step_length_m"),
    ({"step_lengths_m": [0.3, 0.8]}, "step_lengths_m[1]"),
    ({"step_lengths_m": [0.3, 0.5]}, "step_lengths_m: unreachable at sample"),  # found by the per-sample reach check
    ({"n_steps": 2, "step_length_m": 0.5}, "step_length_m (via n_steps): step_lengths_m: unreachable"),
    ({"control_rate_hz": 0.0}, "parameter control_rate_hz=0.0: must be in [1, 2000]"),
    ({"start_subscribers": -1}, "parameter start_subscribers=-1: must be in [0, 100]"),
    ({"n_steps": 100000}, "parameter n_steps=100000: must be in [0, 100]"),
    ({"lookahead_ticks": 11}, "parameter lookahead_ticks=11: must be in [0, 10]"),
    ({"no_such_param": 1}, "unknown parameter no_such_param"),
])
def test_out_of_range_parameters_refused_at_start(domain, params, name):
    proc = NodeProcess("gait_node", _args(params), env=ros_env(domain))
    try:
        wait_for(lambda: proc.proc.poll() is not None, 30.0, "gait_node to refuse and exit")
    finally:
        code = proc.stop()
    assert code != 0
    assert f"refusing to start: {name}" in proc.log_path.read_text(errors="replace")
