"""ROS-free recording core: registers each topic on its first message (with the QoS its
publishers offer, like `ros2 bag record`) and writes the CDR bytes with receive times."""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

from rosbags.interfaces import Qos

from archie_interfaces.topics import topic_qos
from .writer import BagWriter


class Recorder:
    """topics: {topic: msgtype}. `offered_qos(topic)` returns the offered profiles of the
    topic's publishers (empty if unknown: the interfaces.md QoS is stored instead)."""

    def __init__(self, path: str | Path, topics: dict[str, str], storage: str = "mcap",
                 offered_qos: Callable[[str], Sequence[Qos]] | None = None):
        self.topics = dict(topics)
        self.writer = BagWriter(path, storage)
        self.received = {t: 0 for t in self.topics}
        self._offered_qos = offered_qos

    def on_message(self, topic: str, receive_time_ns: int, cdr: bytes) -> None:
        """One received message (raw CDR) at `receive_time_ns` on the recorder's clock."""
        if not self.writer.is_open:
            return
        if not self.writer.has_topic(topic):
            profiles = list(self._offered_qos(topic)) if self._offered_qos else []
            self.writer.add_topic(topic, self.topics[topic], profiles or [topic_qos(topic).to_rosbags()])
        self.writer.write_raw(topic, receive_time_ns, cdr)
        self.received[topic] += 1

    @property
    def total(self) -> int:
        return sum(self.received.values())

    def close(self) -> dict[str, int]:
        """Close the bag; returns messages written per topic."""
        self.writer.close()
        return dict(self.writer.counts)
