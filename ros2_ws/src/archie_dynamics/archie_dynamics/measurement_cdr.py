"""The torque node's measurements read from their serialized CDR (raw subscriptions): stamp and
values of sensor_msgs/JointState, sensor_msgs/Imu and geometry_msgs/WrenchStamped without
building rclpy message objects (~20 us a message). Little-endian XCDR1 as rmw_fastrtps writes it:
alignment counted from the end of the 4-byte encapsulation header, a float64 sequence aligned
to 8 only when it has elements. CdrError on anything else (truncated data, big-endian), so the
caller can fall back to rclpy's deserialization. tests/test_measurement_cdr.py compares
with rclpy.
"""
from __future__ import annotations

import struct

_U32 = struct.Struct("<I")


class CdrError(ValueError):
    """Data this module does not read (not little-endian CDR, truncated, a bad string)."""

_STAMP = struct.Struct("<iI")
_ENCAPSULATION_LE = b"\x00\x01"


def _align(off: int, n: int) -> int:
    return off + (-(off - 4) % n)


def _string(data: bytes, off: int) -> tuple[str, int]:
    off = _align(off, 4)
    (n,) = _U32.unpack_from(data, off)
    end = off + 4 + n
    if n == 0 or end > len(data):
        raise CdrError("cdr: bad string length")
    return data[off + 4:end - 1].decode(), end


def _doubles(data: bytes, off: int, n: int) -> tuple[tuple, int]:
    off = _align(off, 8)
    return struct.unpack_from(f"<{n}d", data, off), off + 8 * n


def _header(data: bytes) -> tuple[int, int]:
    """(stamp ns, offset after frame_id)."""
    if data[:2] != _ENCAPSULATION_LE:
        raise CdrError("cdr: not little-endian CDR")
    sec, nanosec = _STAMP.unpack_from(data, 4)
    _, off = _string(data, 12)
    return sec * 1_000_000_000 + nanosec, off


def stamp_ns(data: bytes) -> int:
    """The header stamp (ns) of a serialized stamped message."""
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


_last_names: list = [b"", []]  # the names section (bytes from its count) of the last JointState, its names


def joint_state(data: bytes) -> tuple[int, list, tuple, tuple]:
    """(stamp ns, names, positions, velocities) of a serialized JointState. The names are decoded
    once: a message whose names section has the bytes of the last one has its names (a copy)."""
    stamp, off = _header(data)
    off = start = _align(off, 4)
    blob, known = _last_names
    if blob and data.startswith(blob, start):
        names, off = list(known), start + len(blob)
    else:
        (n,) = _U32.unpack_from(data, off)
        off += 4
        names = []
        for _ in range(n):
            name, off = _string(data, off)
            names.append(name)
        _last_names[:] = [data[start:off], list(names)]
    seqs = []
    for _ in range(2):  # position, velocity (effort is not read)
        off = _align(off, 4)
        (k,) = _U32.unpack_from(data, off)
        off += 4
        values, off = _doubles(data, off, k) if k else ((), off)
        seqs.append(values)
    return stamp, names, seqs[0], seqs[1]


def imu(data: bytes) -> tuple[int, tuple, tuple]:
    """(stamp ns, orientation (x, y, z, w), angular velocity (x, y, z)) of a serialized Imu."""
    stamp, off = _header(data)
    values, _ = _doubles(data, off, 4 + 9 + 3)  # orientation, its covariance, angular_velocity
    return stamp, values[:4], values[13:16]


def wrench_stamped(data: bytes) -> tuple[int, tuple]:
    """(stamp ns, (Fx, Fy, Fz, Mx, My, Mz)) of a serialized WrenchStamped."""
    stamp, off = _header(data)
    values, _ = _doubles(data, off, 6)
    return stamp, values


def _checked(reader):
    def read(data: bytes):
        try:
            return reader(data)
        except (struct.error, UnicodeDecodeError) as exc:
            raise CdrError(f"cdr: {exc}") from None
    read.__doc__, read.__name__ = reader.__doc__, reader.__name__
    return read


joint_state, imu, wrench_stamped = (_checked(f) for f in (joint_state, imu, wrench_stamped))
