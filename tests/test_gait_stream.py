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
