"""Per-tick messages as serialized CDR, written into a template (no rclpy message objects).

rclpy's `Publisher.publish(msg)` converts the Python message to C and serializes it: for the
small stamped messages of a control tick that costs more than the DDS write itself. A
`CdrTemplate` has rclpy serialize one prototype message (fixed strings such as frame ids and
joint names, arrays of their final length) and finds the byte offsets of its stamp and of
the float64 fields by sentinel values. A tick's message is then a copy of those bytes with
the stamp and the floats written in place (`encode`), and `Publisher.publish(bytes)` sends
it as it is. The bytes decode (rclpy and rosbags, tests) to the message rclpy would publish.

The prototype is serialized with rosbags (a store of the types in use: archie_interfaces.msg_store),
whose CDR is the one rmw_fastrtps writes:
`rclpy.serialization.serialize_message` aligns an empty float64 sequence to 8 bytes, which
neither the rmw nor rosbags does (a bag of such bytes does not decode).
"""
from __future__ import annotations

import array
import struct
from typing import Sequence

import numpy as np

from .msg_store import typestore_with
from .stamps import split_ns

# Sentinels: values that cannot occur by chance in the rest of a small message.
_SEC, _NANOSEC = 0x5EC0_A1B2, 0x3B9A_C9FE  # nanosec just below 1e9
_FLOAT_BASE = 1.234567890123e-200


def _get(obj, path: str):
    """`obj.a.b`, or `obj.points[0].x` written 'points.0.x'."""
    for part in path.split("."):
        obj = obj[int(part)] if part.isdigit() else getattr(obj, part)
    return obj


def _set(obj, path: str, value) -> None:
    head, _, last = path.rpartition(".")
    setattr(_get(obj, head) if head else obj, last, value)


def _to_rosbags(msg):
    """rclpy message -> (rosbags message, 'pkg/msg/Name'), field by field."""
    pkg, kind = type(msg).__module__.split(".")[:2]
    typename = f"{pkg}/{kind}/{type(msg).__name__}"
    fields = {name: _value(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    return typestore_with(typename).types[typename](**fields), typename


def _value(v):
    if hasattr(v, "get_fields_and_field_types"):
        return _to_rosbags(v)[0]
    if isinstance(v, array.array):
        return np.frombuffer(v, dtype=v.typecode).copy() if len(v) else np.zeros(0, dtype=v.typecode)
    if isinstance(v, list) and v and hasattr(v[0], "get_fields_and_field_types"):
        return [_to_rosbags(x)[0] for x in v]
    if isinstance(v, (list, tuple)):
        return list(v)
    if isinstance(v, bytes) and len(v) == 1:  # an IDL `byte` (DiagnosticStatus.level): rosbags wants an int
        return v[0]
    return v


def serialize(msg) -> bytes:
    """CDR bytes of an rclpy message, serialized by rosbags: alignment padding is always zero,
    so equal messages give equal bytes (rclpy's own serialization leaves stale bytes in the
    padding of variable-length messages such as DiagnosticArray)."""
    ros_msg, typename = _to_rosbags(msg)
    return bytes(typestore_with(typename).serialize_cdr(ros_msg, typename))


def _find_once(data: bytes, pattern: bytes, what: str) -> int:
    at = data.find(pattern)
    if at < 0 or data.find(pattern, at + 1) >= 0:
        raise ValueError(f"cdr template: cannot locate {what} uniquely in the serialized prototype")
    return at


class CdrTemplate:
    """Serialized `prototype` with a stamp and float64 fields to fill per message.

    float_fields: attribute paths of float fields (`'point.x'`; list items by index,
    `'points.0.positions'`) or of float arrays with their length (`('position', 10)`), in the order
    `encode` takes the values. stamp_field: path of the builtin_interfaces/Time to fill, or None.
    The prototype is not modified."""

    def __init__(self, prototype, float_fields: Sequence, stamp_field: str | None = "header.stamp"):
        from copy import deepcopy

        msg = deepcopy(prototype)
        fields = [(f, None) if isinstance(f, str) else (f[0], int(f[1])) for f in float_fields]
        sentinels = []
        for path, length in fields:
            if length is None:
                sentinels.append(_FLOAT_BASE * (len(sentinels) + 1))
                _set(msg, path, sentinels[-1])
            else:
                values = [_FLOAT_BASE * (len(sentinels) + 1 + i) for i in range(length)]
                sentinels.extend(values)
                _set(msg, path, values)
        if stamp_field is not None:
            stamp = _get(msg, stamp_field)
            stamp.sec, stamp.nanosec = _SEC, _NANOSEC
        ros_msg, typename = _to_rosbags(msg)
        data = bytes(typestore_with(typename).serialize_cdr(ros_msg, typename))
        if data[:2] != b"\x00\x01":
            raise ValueError("cdr template: expected little-endian CDR (encapsulation 0x0001)")
        self.size_values = len(sentinels)
        offsets = [_find_once(data, struct.pack("<d", v), f"float field #{i}") for i, v in enumerate(sentinels)]
        # contiguous runs of doubles: one struct.pack_into each
        self._runs: list[tuple[int, int, struct.Struct]] = []  # (byte offset, first value, packer)
        start = 0
        for i in range(1, len(offsets) + 1):
            if i == len(offsets) or offsets[i] != offsets[i - 1] + 8:
                self._runs.append((offsets[start], start, struct.Struct(f"<{i - start}d")))
                start = i
        self._stamp_at = None
        if stamp_field is not None:
            self._stamp_at = _find_once(data, struct.pack("<iI", _SEC, _NANOSEC), stamp_field)
        self._stamp = struct.Struct("<iI")
        self._template = bytes(data)

    def encode(self, stamp_ns: int | None, values: Sequence[float] = ()) -> bytes:
        """The serialized message with `stamp_ns` (ns) and the float values (as many as
        `size_values`, in the order of float_fields)."""
        if len(values) != self.size_values:
            raise ValueError(f"cdr template: {self.size_values} float values expected, got {len(values)}")
        buf = bytearray(self._template)
        if self._stamp_at is not None:
            self._stamp.pack_into(buf, self._stamp_at, *split_ns(stamp_ns))
        for at, first, packer in self._runs:
            packer.pack_into(buf, at, *values[first:first + packer.size // 8])
        return bytes(buf)


# -- the templates of the suite's per-tick message kinds ------------------------------------------
def joint_state_template(joint_names) -> CdrTemplate:
    """sensor_msgs/JointState with `joint_names`; values: positions, velocities, efforts."""
    from sensor_msgs.msg import JointState
    n = len(joint_names)
    msg = JointState(name=list(joint_names), position=[0.0] * n, velocity=[0.0] * n, effort=[0.0] * n)
    return CdrTemplate(msg, [("position", n), ("velocity", n), ("effort", n)])


def wrench_stamped_template(frame_id: str) -> CdrTemplate:
    """geometry_msgs/WrenchStamped in `frame_id`; values: force x, y, z, torque x, y, z."""
    from geometry_msgs.msg import WrenchStamped
    msg = WrenchStamped()
    msg.header.frame_id = frame_id
    return CdrTemplate(msg, [f"wrench.{v}.{c}" for v in ("force", "torque") for c in "xyz"])


def point_stamped_template(frame_id: str) -> CdrTemplate:
    """geometry_msgs/PointStamped in `frame_id`; values: x, y, z."""
    from geometry_msgs.msg import PointStamped
    msg = PointStamped()
    msg.header.frame_id = frame_id
    return CdrTemplate(msg, [f"point.{c}" for c in "xyz"])
