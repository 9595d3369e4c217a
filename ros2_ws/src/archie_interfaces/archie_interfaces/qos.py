"""QoS of the suite's topics as plain values, and the two forms derived from them: rclpy's
`QoSProfile` (the nodes) and rosbags' `Qos` (what rosbag2 stores in `offered_qos_profiles`).

Depths: a writer of a per-tick stream keeps its last STREAM_DEPTH samples (10 s at 200 Hz),
so a reliable reader that falls behind catches up from the writer's history (a recorder
stopped for 0.8 s mid-walk lost nothing; with 100 a 0.3 s stop lost about 60 messages per
topic). A control node's own subscriptions keep READER_DEPTH (/clock: CLOCK_READER_DEPTH):
a node that falls behind in realtime should not work through seconds of stale ticks. Depth
takes no part in QoS matching.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

STREAM_DEPTH = 2000
READER_DEPTH, CLOCK_READER_DEPTH = 100, 10

RELIABILITIES = ("reliable", "best_effort")
DURABILITIES = ("volatile", "transient_local")
HISTORIES = ("keep_last", "keep_all")


@dataclass(frozen=True)
class TopicQos:
    """reliability: 'reliable' | 'best_effort'; durability: 'volatile' | 'transient_local';
    history: 'keep_last' | 'keep_all'; depth: queue length (messages)."""

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 100

    def with_depth(self, depth: int) -> "TopicQos":
        return replace(self, depth=int(depth))

    def to_rclpy(self, keep_all: bool = False):
        """rclpy QoSProfile; keep_all: KEEP_ALL history (the recorder's readers buffer every
        sample, so a slow Python callback never overwrites one)."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        keep_all = keep_all or self.history == "keep_all"
        return QoSProfile(
            history=HistoryPolicy.KEEP_ALL if keep_all else HistoryPolicy.KEEP_LAST,
            depth=self.depth,
            reliability=ReliabilityPolicy.BEST_EFFORT if self.reliability == "best_effort" else ReliabilityPolicy.RELIABLE,
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if self.durability == "transient_local"
                        else DurabilityPolicy.VOLATILE))

    def to_rosbags(self):
        """rosbags Qos, as rosbag2 metadata (version 9) stores an offered profile."""
        from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
        infinite = QosTime(9223372036, 854775807)  # rmw's "infinite", as ros2 bag writes the defaults
        return Qos(history=QosHistory[self.history.upper()], depth=int(self.depth),
                   reliability=QosReliability[self.reliability.upper()],
                   durability=QosDurability[self.durability.upper()],
                   deadline=infinite, lifespan=infinite, liveliness=QosLiveliness.AUTOMATIC,
                   liveliness_lease_duration=infinite, avoid_ros_namespace_conventions=False)

    @classmethod
    def from_rosbags(cls, qos, fallback: "TopicQos") -> "TopicQos":
        """TopicQos of a recorded profile; unknown/system-default fields come from `fallback`
        (discovery reports history 'unknown', depth 0)."""
        rel, dur, hist = qos.reliability.name.lower(), qos.durability.name.lower(), qos.history.name.lower()
        return cls(reliability=rel if rel in RELIABILITIES else fallback.reliability,
                   durability=dur if dur in DURABILITIES else fallback.durability,
                   history=hist if hist in HISTORIES else fallback.history,
                   depth=int(qos.depth) if qos.depth > 0 else fallback.depth)

    def describe(self) -> str:
        """Short text for tables: 'reliable, volatile, keep_last 2000'."""
        depth = f" {self.depth}" if self.history == "keep_last" else ""
        return f"{self.reliability}, {self.durability}, {self.history}{depth}"


STREAM = TopicQos("reliable", "volatile", "keep_last", STREAM_DEPTH)
LATCHED = TopicQos("reliable", "transient_local", "keep_last", 1)
