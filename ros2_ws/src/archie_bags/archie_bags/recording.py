"""ROS-free recording core: registers each topic on its first message (with the QoS its
publishers offer, like `ros2 bag record`), writes the CDR bytes with receive times, and
flushes the storage so that no message stays unwritten longer than `flush_period_s` of wall
time (what a SIGKILL or a full disk can cost; docs/bags.md, "Crash safety")."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Sequence

from rosbags.interfaces import Qos

from archie_interfaces.topics import topic_qos
from .writer import BagWriter

FLUSH_TICK_MAX_S = 0.1


class Recorder:
    """topics: {topic: msgtype}. `offered_qos(topic)` returns the offered profiles of the
    topic's publishers (empty if unknown: the interfaces.md QoS is stored instead).

    Flushing: on each message and on each `poll()` (the node calls it every `flush_tick_s`
    of wall time), the storage is flushed once the oldest unflushed message is
    `flush_period_s - 2 flush_tick_s` old, so even with a poll one tick late none waits longer
    than `flush_period_s`. `max_unflushed_s` is the longest any waited (measured, monotonic clock).
    A failed write raises BagStorageError (writer.failed is set; later messages are ignored)."""

    def __init__(self, path: str | Path, topics: dict[str, str], storage: str = "mcap",
                 offered_qos: Callable[[str], Sequence[Qos]] | None = None, flush_period_s: float = 1.0,
                 now: Callable[[], float] = time.monotonic):
        if not flush_period_s > 0:
            raise ValueError(f"flush_period_s must be > 0, got {flush_period_s}")
        self.topics = dict(topics)
        self.writer = BagWriter(path, storage)
        self.received = {t: 0 for t in self.topics}
        self._offered_qos = offered_qos
        self.flush_period_s = float(flush_period_s)
        self.flush_tick_s = min(FLUSH_TICK_MAX_S, self.flush_period_s / 4)
        self._flush_after = self.flush_period_s - 2 * self.flush_tick_s
        self._now = now
        self._oldest: float | None = None     # when the oldest unflushed message was written
        self.flushes = 0
        self.max_unflushed_s = 0.0

    @property
    def writing(self) -> bool:
        return self.writer.is_open and self.writer.failed is None

    def on_message(self, topic: str, receive_time_ns: int, cdr: bytes) -> None:
        """One received message (raw CDR) at `receive_time_ns` on the recorder's clock."""
        if not self.writing:
            return
        if not self.writer.has_topic(topic):
            profiles = list(self._offered_qos(topic)) if self._offered_qos else []
            self.writer.add_topic(topic, self.topics[topic], profiles or [topic_qos(topic).to_rosbags()])
        self.writer.write_raw(topic, receive_time_ns, cdr)
        self.received[topic] += 1
        now = self._now()
        if self._oldest is None:
            self._oldest = now
        elif now - self._oldest >= self._flush_after:
            self.flush()

    def poll(self) -> None:
        """Flush if the oldest unflushed message is due (call every flush_tick_s)."""
        if self._oldest is not None and self.writing and self._now() - self._oldest >= self._flush_after:
            self.flush()

    def flush(self) -> None:
        if self._oldest is None or not self.writing:
            return
        self.writer.flush()
        self.max_unflushed_s = max(self.max_unflushed_s, self._now() - self._oldest)
        self._oldest = None
        self.flushes += 1

    @property
    def total(self) -> int:
        return sum(self.received.values())

    def close(self) -> dict[str, int]:
        """Close the bag (as complete as it can be: writer.complete); returns messages in the
        bag per topic."""
        self.writer.close()
        return dict(self.writer.counts)
