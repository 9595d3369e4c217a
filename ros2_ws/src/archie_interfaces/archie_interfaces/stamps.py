"""Time stamps: integer nanoseconds <-> (sec, nanosec) and builtin_interfaces/Time (ROS-free
unless to_time_msg is called). Every stamp of the suite is an integer count of nanoseconds
of simulated time, >= 0."""
from __future__ import annotations

NS_PER_S = 1_000_000_000


def split_ns(ns: int) -> tuple[int, int]:
    """Integer nanoseconds -> (sec, nanosec), 0 <= nanosec < 1e9."""
    return divmod(int(ns), NS_PER_S)


def ns_of(sec: int, nanosec: int) -> int:
    """(sec, nanosec) -> integer nanoseconds."""
    return int(sec) * NS_PER_S + int(nanosec)


def to_time_msg(ns: int):
    """Integer nanoseconds -> builtin_interfaces/Time."""
    from builtin_interfaces.msg import Time
    sec, nanosec = split_ns(ns)
    return Time(sec=sec, nanosec=nanosec)


def from_time_msg(stamp) -> int:
    """builtin_interfaces/Time (or anything with sec and nanosec) -> integer nanoseconds."""
    return ns_of(stamp.sec, stamp.nanosec)
