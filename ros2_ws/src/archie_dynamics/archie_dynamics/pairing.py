"""Pairs the parts of one reference tick by exact stamp (ROS-free).

A tick is complete when its trajectory, support phase and pelvis pose (equal stamps, integer
nanoseconds) have all arrived. The three topics are separate DDS streams, so the parts of
neighbouring ticks may arrive interleaved (a replay at a high rate, or a gait node publishing
ahead of the clock): a newer tick completing first does not make an older one stale. A tick
is stale once `capacity` newer ticks have completed: its waiting parts are dropped (reported)
and later parts of it are dropped on arrival, as are parts of a tick already answered; beyond
`capacity` waiting ticks the oldest is dropped.
"""
from __future__ import annotations

import bisect
from typing import Any

PARTS = ("trajectory", "phase", "pelvis")


class ReferenceBuffer:
    def __init__(self, capacity: int):
        self.capacity = int(capacity)
        self.pending: dict[int, dict[str, Any]] = {}
        self.done: list[int] = []      # the last `capacity` completed stamps, ascending
        self.rejected: list[int] = []  # ticks with a bad part (most recent 100)

    def _stale(self, stamp_ns: int) -> bool:
        return len(self.done) >= self.capacity and stamp_ns < self.done[0]

    def offer(self, stamp_ns: int, part: str, value: Any) -> tuple[dict[str, Any] | None, list[str]]:
        """Add one part; returns (the complete tick's parts or None, warnings)."""
        if part not in PARTS:
            raise ValueError(f"unknown reference part {part!r}")
        warnings: list[str] = []
        if stamp_ns in self.done or self._stale(stamp_ns):
            return None, [f"dropping stale {part} stamped {stamp_ns} ns: that tick was answered or "
                          f"{self.capacity} newer ticks were"]
        if stamp_ns in self.rejected:
            return None, [f"dropping {part} stamped {stamp_ns} ns: another part of that tick was bad"]
        entry = self.pending.setdefault(stamp_ns, {})
        if part in entry:
            warnings.append(f"{part} stamped {stamp_ns} ns received twice; keeping the newer one")
        entry[part] = value
        if len(entry) == len(PARTS):
            del self.pending[stamp_ns]
            bisect.insort(self.done, stamp_ns)
            del self.done[:-self.capacity]
            for old in sorted(s for s in self.pending if self._stale(s)):
                warnings.append(self._drop_message(old, f"{self.capacity} newer ticks completed"))
                del self.pending[old]
            return entry, warnings
        while len(self.pending) > self.capacity:
            old = min(self.pending)
            warnings.append(self._drop_message(old, f"more than {self.capacity} ticks waiting"))
            del self.pending[old]
        return None, warnings

    def reject(self, stamp_ns: int) -> None:
        """Forget a tick (one of its parts was bad) and drop its other parts when they come."""
        self.pending.pop(stamp_ns, None)
        self.rejected = (self.rejected + [stamp_ns])[-100:]

    def _drop_message(self, stamp_ns: int, why: str) -> str:
        missing = [p for p in PARTS if p not in self.pending[stamp_ns]]
        return f"dropping incomplete reference stamped {stamp_ns} ns (missing {', '.join(missing)}): {why}"
