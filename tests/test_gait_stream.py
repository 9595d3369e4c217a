"""ReferenceStream (ROS-free tick bookkeeping of gait_node)."""
from __future__ import annotations

import numpy as np
import pytest

from archie_description.model import load_model
from archie_gait import GaitParams, plan_walk
from archie_gait.stream import DONE, STANDING, WALKING, ReferenceStream

pytestmark = pytest.mark.timeout(60)
DT = 5_000_000


@pytest.fixture(scope="module")
def plan():
    return plan_walk(load_model(), GaitParams(step_lengths_m=(0.2,), initial_stand_s=1.7, crouch_s=0.1,
                                              final_stand_s=0.3))


def test_each_tick_once_and_samples_follow_start(plan):
    s = ReferenceStream(plan, DT)
    first = s.on_time(3 * DT)
    assert (first.tick, first.state, first.sample) == (3, STANDING, 0)
    assert s.on_time(3 * DT) is None and s.on_time(3 * DT + DT - 1) is None  # re-published clock / same tick
    assert s.request_start()[0] and not s.request_start()[0]
    r = s.on_time(5 * DT)  # tick 4 skipped: only the reached tick is emitted
    assert (r.tick, r.stamp_ns, r.state, r.sample) == (5, 5 * DT, WALKING, 0)
    r = s.on_time(6 * DT)
    assert r.sample == 1
    np.testing.assert_array_equal(r.qd_rad_s, plan.qd_rad_s[1])
    end = s.on_time((5 + plan.n - 1) * DT)
    assert end.state == DONE and end.sample == plan.n - 1 and not end.qd_rad_s.any()
    later = s.on_time((5 + plan.n + 100) * DT)
    assert later.state == DONE and later.sample == plan.n - 1


def test_time_going_backwards_is_followed(plan):
    s = ReferenceStream(plan, DT)
    assert s.on_time(10 * DT).tick == 10
    assert s.on_time(2 * DT).tick == 2
    assert s.on_time(2 * DT) is None


def test_lookahead_emits_each_tick_once_ahead_of_the_clock(plan):
    s = ReferenceStream(plan, DT)
    s.request_start()
    refs = s.on_time_ahead(0, 1)
    assert [r.tick for r in refs] == [0, 1] and refs[0].sample == 0 and refs[1].sample == 1
    assert s.on_time_ahead(0, 1) == []            # the simulator re-publishes /clock while waiting
    assert [r.tick for r in s.on_time_ahead(DT, 1)] == [2]
    assert [r.tick for r in s.on_time_ahead(DT + DT // 2, 1)] == []
    assert [r.tick for r in s.on_time_ahead(4 * DT, 1)] == [3, 4, 5]  # a skipped clock: nothing is lost
    assert s.on_time_ahead(4 * DT, 1) == []
    # the samples are the plan's, by tick, whatever the lookahead
    ahead = ReferenceStream(plan, DT)
    ahead.request_start()
    plain = ReferenceStream(plan, DT)
    plain.request_start()
    got = [r for k in range(50) for r in ahead.on_time_ahead(k * DT, 2)]
    want = [plain.on_time(k * DT) for k in range(52)]
    assert [r.tick for r in got] == list(range(52))
    for a, b in zip(got, want):
        assert a.sample == b.sample and np.array_equal(a.q_rad, b.q_rad)
    # a simulation reset (clock back by more than the lookahead) restarts from the reached tick
    assert [r.tick for r in ahead.on_time_ahead(10 * DT, 2)] == [10, 11, 12]


def test_resend_repeats_the_emitted_ticks_of_a_retried_clock(plan):
    s = ReferenceStream(plan, DT)
    assert s.resend(0, 1) == []  # nothing emitted yet
    s.request_start()
    sent = s.on_time_ahead(10 * DT, 2)
    assert [r.tick for r in sent] == [10, 11, 12]
    again = s.resend(10 * DT, 2)
    assert [r.tick for r in again] == [10, 11, 12]
    for a, b in zip(sent, again):
        assert (a.stamp_ns, a.sample, a.state, a.phase) == (b.stamp_ns, b.sample, b.state, b.phase)
        np.testing.assert_array_equal(a.q_rad, b.q_rad)
        np.testing.assert_array_equal(a.qdd_rad_s2, b.qdd_rad_s2)
    assert [r.tick for r in s.resend(12 * DT, 2)] == [12]  # never beyond what was emitted
    assert s.resend(13 * DT, 2) == []
    assert [r.tick for r in s.on_time_ahead(11 * DT, 2)] == [13]  # resend did not move the stream


def test_a_clock_far_ahead_restarts_at_the_reached_tick_with_bounded_work(plan):
    """A /clock 1e6 s ahead (a bad message) must not make the gait emit every tick in between."""
    from archie_gait.stream import ReferenceStream
    dt = 5_000_000
    s = ReferenceStream(plan, dt)
    s.request_start()
    assert [r.tick for r in s.on_time_ahead(0, 3)] == [0, 1, 2, 3]
    refs = s.on_time_ahead(10**15, 3)
    assert [r.tick for r in refs] == [10**15 // dt + i for i in range(4)]
    assert s.skipped_ticks == 10**15 // dt - 4
    # ordinary catch-up below the bound still emits every tick
    s2 = ReferenceStream(plan, dt)
    s2.on_time_ahead(0, 3)
    assert [r.tick for r in s2.on_time_ahead(100 * dt, 3)] == list(range(4, 104)) and s2.skipped_ticks == 0
