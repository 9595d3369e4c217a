"""ROS-free replay core: which recorded messages to publish and when, like `ros2 bag play`.

Playback time p (ns, on the bag's clock) starts at bag start + start offset and advances
`rate` times faster than the wall clock: a message recorded at bag time t is due at wall
time (t - p0) / rate after the start. Latched (transient-local) topics also get their last
message from before the offset, at the start, so late joiners (and a run from an offset)
still see e.g. /robot_description.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Iterable, Iterator

from archie_interfaces import topics
from archie_interfaces.qos import TopicQos
from archie_interfaces.stamps import ns_of
from archie_interfaces.topics import topic_qos


@dataclass(frozen=True)
class ReplayOptions:
    rate: float = 1.0                  # playback speed factor (> 0)
    start_offset_s: float = 0.0        # skip this much of the bag's start (>= 0)
    topics: tuple = ()                 # empty: every topic of the bag
    loop: bool = False
    publish_clock: bool = True         # /clock from playback time (the recorded /clock is then not replayed)
    timing: str = "receive"            # 'receive': bag (receive) times, like ros2 bag play; 'header': header stamps

    def validated(self) -> "ReplayOptions":
        if not (self.rate > 0 and self.rate <= 1000):
            raise ValueError(f"parameter rate: {self.rate} must be in (0, 1000]")
        if not self.start_offset_s >= 0:
            raise ValueError(f"parameter start_offset_s: {self.start_offset_s} must be >= 0")
        if self.timing not in ("receive", "header"):
            raise ValueError(f"parameter timing: {self.timing!r}, expected 'receive' or 'header'")
        return self


@dataclass(frozen=True)
class PlayItem:
    wall_offset_s: float               # seconds after the playback start (wall)
    bag_time_ns: int                   # the message's recorded time = playback time when published
    topic: str
    data: bytes


def replay_topics(bag_topics: dict, options: ReplayOptions) -> dict[str, tuple[str, TopicQos]]:
    """{topic: (msgtype, publisher QoS from the recorded offered QoS)} to replay;
    ValueError naming topics the bag does not have."""
    wanted = list(options.topics) or list(bag_topics)
    missing = [t for t in wanted if t not in bag_topics]
    if missing:
        raise ValueError(f"topics not in the bag: {', '.join(missing)}")
    out = {}
    for t in wanted:
        if options.publish_clock and t == topics.CLOCK.name:
            continue
        info = bag_topics[t]
        profiles = info.offered_qos_profiles
        qos = TopicQos.from_rosbags(profiles[0], topic_qos(t)) if profiles else topic_qos(t)
        out[t] = (info.msgtype, qos)
    return out


def leads_with_stamp(typestore, msgtype: str) -> bool:
    """True if the type's CDR starts with a builtin_interfaces/Time (a std_msgs/Header first
    field, a Header itself, rosgraph_msgs/Clock)."""
    seen = 0
    while msgtype in typestore.fielddefs and seen < 4:
        fields = typestore.fielddefs[msgtype][1]
        if not fields or fields[0][1][0].name != "NAME":
            return False
        msgtype = fields[0][1][1]
        if msgtype == "builtin_interfaces/msg/Time":
            return True
        seen += 1
    return False


def leading_stamp_ns(cdr: bytes) -> int | None:
    """The Time at the start of a CDR payload (after the 4-byte encapsulation header)."""
    if len(cdr) < 12:
        return None
    fmt = "<iI" if cdr[1] & 1 else ">iI"        # CDR_LE / CDR_BE
    sec, nsec = struct.unpack_from(fmt, cdr, 4)
    if nsec >= 1_000_000_000:
        return None
    return ns_of(sec, nsec)


def header_timed(messages: Iterable[tuple[str, int, bytes]], stamped_topics: set[str]) -> list[tuple[str, int, bytes]]:
    """Messages re-timed by their header stamps (topics in `stamped_topics`; others keep
    their bag time), sorted by time; equal times keep the recorded order. Under sim time a
    recorder stamps a message of tick k with the /clock it has seen, which races with the
    data, so receive times can swap ticks across topics; header stamps are the ticks."""
    out = []
    for i, (topic, t, data) in enumerate(messages):
        s = leading_stamp_ns(data) if topic in stamped_topics else None
        out.append((s if s is not None else t, i, topic, data))
    out.sort(key=lambda x: (x[0], x[1]))
    return [(topic, t, data) for t, _, topic, data in out]


def schedule(messages: Iterable[tuple[str, int, bytes]], start_ns: int, options: ReplayOptions,
             latched: set[str] = frozenset()) -> Iterator[PlayItem]:
    """Items in publication order from (topic, bag time ns, CDR) in bag time order."""
    p0 = start_ns + int(round(options.start_offset_s * 1e9))
    pending_latched: dict[str, tuple[int, bytes]] = {}
    started = False
    for topic, t, data in messages:
        if t < p0:
            if topic in latched:
                pending_latched[topic] = (t, data)
            continue
        if not started:
            started = True
            for lt, (_, ld) in pending_latched.items():
                yield PlayItem(0.0, p0, lt, ld)
        yield PlayItem((t - p0) * 1e-9 / options.rate, t, topic, data)
    if not started:
        for lt, (_, ld) in pending_latched.items():
            yield PlayItem(0.0, p0, lt, ld)


def playback_time_ns(start_ns: int, options: ReplayOptions, wall_elapsed_s: float) -> int:
    """Bag-clock time (ns) `wall_elapsed_s` after the playback start."""
    return start_ns + int(round(options.start_offset_s * 1e9)) + int(round(wall_elapsed_s * options.rate * 1e9))
