"""Pairs the parts of one reference tick by exact stamp (ROS-free).

A tick is complete when its trajectory, support phase and pelvis pose (equal stamps, integer
nanoseconds) have all arrived. A completed tick makes every older incomplete tick stale
(dropped, reported); parts older than the last completed tick are dropped on arrival; beyond
`capacity` waiting ticks the oldest is dropped.
"""
from __future__ import annotations

from typing import Any

PARTS = ("trajectory", "phase", "pelvis")


class ReferenceBuffer:
    def __init__(self, capacity: int):
        self.capacity = int(capacity)
        self.pending: dict[int, dict[str, Any]] = {}
        self.last_done_ns: int | None = None
        self.rejected: list[int] = []  # ticks with a bad part (most recent 100)

    def offer(self, stamp_ns: int, part: str, value: Any) -> tuple[dict[str, Any] | None, list[str]]:
        """Add one part; returns (the complete tick's parts or None, warnings)."""
        if part not in PARTS:
            raise ValueError(f"unknown reference part {part!r}")
        warnings: list[str] = []
        if self.last_done_ns is not None and stamp_ns <= self.last_done_ns:
            return None, [f"dropping stale {part} stamped {stamp_ns} ns: tick {self.last_done_ns} ns already answered"]
        if stamp_ns in self.rejected:
            return None, [f"dropping {part} stamped {stamp_ns} ns: another part of that tick was bad"]
        entry = self.pending.setdefault(stamp_ns, {})
        if part in entry:
            warnings.append(f"{part} stamped {stamp_ns} ns received twice; keeping the newer one")
        entry[part] = value
        if len(entry) == len(PARTS):
            del self.pending[stamp_ns]
            for old in sorted(s for s in self.pending if s < stamp_ns):
                warnings.append(self._drop_message(old, "a newer tick completed"))
                del self.pending[old]
            self.last_done_ns = stamp_ns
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
