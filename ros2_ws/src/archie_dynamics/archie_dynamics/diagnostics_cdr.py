"""diagnostic_msgs/DiagnosticArray written as serialized CDR directly (little-endian XCDR1, what
rosbags' serializer and rmw_fastrtps write: archie_interfaces.cdr_template): the torque node's
admissibility status per tick without building the message and converting it field by field
(cdr_template.serialize: ~50 us a tick). Padding is zero, so equal messages give equal bytes;
tests/test_diagnostics_cdr.py compares the bytes with cdr_template.serialize.
"""
from __future__ import annotations

import struct

from archie_interfaces.stamps import split_ns

_HEADER = b"\x00\x01\x00\x00"   # encapsulation: CDR little-endian
_U32 = struct.Struct("<I")


def _string(out: bytearray, text: str) -> None:
    """CDR string at the end of `out`: aligned uint32 length (with the NUL), UTF-8 bytes, NUL."""
    out += b"\x00" * (-(len(out) - 4) % 4)   # alignment counts from the end of the encapsulation header
    data = text.encode()
    out += _U32.pack(len(data) + 1)
    out += data
    out += b"\x00"


def _u32(out: bytearray, value: int) -> None:
    out += b"\x00" * (-(len(out) - 4) % 4)
    out += _U32.pack(value)


def diagnostic_array_cdr(stamp_ns: int, frame_id: str, statuses) -> bytes:
    """Serialized DiagnosticArray: header (stamp_ns, frame_id) and `statuses`, each (level 0-3,
    name, message, hardware_id, [(key, value), ...])."""
    out = bytearray(_HEADER)
    out += struct.pack("<iI", *split_ns(stamp_ns))
    _string(out, frame_id)
    _u32(out, len(statuses))
    for level, name, message, hardware_id, values in statuses:
        out.append(level)
        _string(out, name)
        _string(out, message)
        _string(out, hardware_id)
        _u32(out, len(values))
        for key, value in values:
            _string(out, key)
            _string(out, value)
    return bytes(out)
