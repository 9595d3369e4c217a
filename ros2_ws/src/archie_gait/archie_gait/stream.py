"""Tick bookkeeping of the gait node (ROS-free): which plan sample to publish at tick k.

States: standing (before the start; sample 0 = nominal posture) -> walking (sample
k - start_tick) -> done (last sample, zero rates). Each tick is emitted at most once.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STANDING, WALKING, DONE = "standing", "walking", "done"
# A clock more than this ahead of the last emitted tick restarts the stream at the reached tick.
MAX_CATCHUP_S = 1.0


@dataclass(frozen=True)
class Reference:
    """One tick of the reference stream (model joint order, SI units, world frame)."""

    tick: int
    stamp_ns: int
    sample: int
    state: str
    phase: str
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    qdd_rad_s2: np.ndarray
    pelvis_in_world: np.ndarray
    zmp_in_world_m: np.ndarray
    com_in_world_m: np.ndarray
    pelvis_vel_in_world_m_s: np.ndarray    # (3,) linear; angular zero (the plan's pelvis is upright)
    pelvis_acc_in_world_m_s2: np.ndarray   # (3,)


class ReferenceStream:
    """Maps ROS time to plan samples; start() makes the next emitted tick sample 0."""

    def __init__(self, plan, dt_ns: int):
        self.plan = plan
        self.dt_ns = int(dt_ns)
        self.start_tick: int | None = None
        self.start_requested = False
        self.last_tick: int | None = None
        self.max_catchup_ticks = max(1, int(MAX_CATCHUP_S * 1e9) // self.dt_ns)
        self.skipped_ticks = 0  # ticks never emitted because the clock jumped past them

    def tick_of(self, now_ns: int) -> int:
        """Latest tick reached at ROS time now_ns (tick k is reached at k * dt)."""
        return int(now_ns) // self.dt_ns

    def request_start(self) -> tuple[bool, str]:
        if self.start_requested:
            state = STANDING if self.start_tick is None else self.state_at(self.last_tick)
            return False, f"walk already requested (state {state}); one walk per node run"
        self.start_requested = True
        return True, "walk starts at the next control tick"

    def state_at(self, tick: int) -> str:
        if self.start_tick is None or tick < self.start_tick:
            return STANDING
        return WALKING if tick - self.start_tick < self.plan.n - 1 else DONE

    def on_time(self, now_ns: int) -> Reference | None:
        """The reference of the tick reached at now_ns, or None if already emitted."""
        tick = self.tick_of(now_ns)
        if self.last_tick is not None and tick <= self.last_tick:
            if tick < self.last_tick:  # time went backwards (simulation reset): follow it
                self.last_tick = tick - 1
            else:
                return None
        self.last_tick = tick
        if self.start_requested and self.start_tick is None:
            self.start_tick = tick
        return self.reference(tick)

    def on_time_ahead(self, now_ns: int, lookahead_ticks: int) -> list[Reference]:
        """References of every tick up to `lookahead_ticks` past the one reached at now_ns that
        were not emitted yet (in order). With lookahead 0 this is on_time. Publishing ahead of
        the clock takes the gait -> torque -> simulator round trip off the lockstep critical
        path: the command of tick k+1 is computed while the simulator steps tick k. A clock that
        falls back by more than the lookahead (simulation reset) restarts from the reached tick."""
        if lookahead_ticks == 0:
            ref = self.on_time(now_ns)
            return [] if ref is None else [ref]
        tick = self.tick_of(now_ns)
        if self.last_tick is not None and tick < self.last_tick - lookahead_ticks:
            self.last_tick = tick - 1
        if self.last_tick is not None and tick - self.last_tick > self.max_catchup_ticks:
            # a clock far ahead of the last tick (a jump, or a bad /clock): start from the reached
            # tick instead of emitting every tick in between (bounded work per clock message)
            self.skipped_ticks += tick - self.last_tick - 1
            self.last_tick = tick - 1
        first = tick if self.last_tick is None else self.last_tick + 1
        out = []
        for t in range(first, tick + lookahead_ticks + 1):
            self.last_tick = t
            if self.start_requested and self.start_tick is None:
                self.start_tick = t
            out.append(self.reference(t))
        return out

    def resend(self, now_ns: int, lookahead_ticks: int) -> list[Reference]:
        """The already emitted references of the tick reached at now_ns and up to
        `lookahead_ticks` past it (in order), for a lockstep retry: a simulator that re-publishes
        the same /clock is still waiting for that tick, so a message of the gait -> torque ->
        simulator chain was lost (typically the first one, sent before DDS matched the
        endpoints). The references are recomputed, identical to the first emission."""
        tick = self.tick_of(now_ns)
        if self.last_tick is None or tick > self.last_tick:
            return []
        return [self.reference(t) for t in range(tick, min(tick + lookahead_ticks, self.last_tick) + 1)]

    def reference(self, tick: int) -> Reference:
        p = self.plan
        state = self.state_at(tick)
        if state == STANDING:
            i = 0
        elif state == WALKING:
            i = tick - self.start_tick
        else:
            i = p.n - 1
        hold = state != WALKING
        zero, zero3 = np.zeros_like(p.qd_rad_s[i]), np.zeros(3)
        return Reference(tick, tick * self.dt_ns, i, state, str(p.phase[i]), p.q_rad[i].copy(),
                         zero if hold else p.qd_rad_s[i].copy(), zero if hold else p.qdd_rad_s2[i].copy(),
                         p.pelvis_in_world[i].copy(), p.zmp_ref_in_world_m[i].copy(), p.com_ref_in_world_m[i].copy(),
                         zero3 if hold else p.pelvis_vel_in_world_m_s[i].copy(),
                         zero3 if hold else p.pelvis_acc_in_world_m_s2[i].copy())
