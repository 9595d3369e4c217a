"""Column decoding of fixed-layout topics straight from the raw CDR bytes with numpy.

The per-tick streams (JointState, WrenchStamped, PointStamped, Odometry, GaitReference,
Clock, TFMessage, ...) keep one byte layout for a whole bag: same joint names, frame ids
and sequence lengths, so every numeric field sits at the same offset in every message.
`layout()` walks the message definition (the bag's typestore) over the first message and
returns the offset, dtype and column name of every numeric leaf plus the byte ranges that
fix the layout (string and sequence headers, string bytes); `decode()` checks that all
payloads have the first one's length and the same layout bytes, then reads each column
with one strided `np.frombuffer` view. Column names and value types are those of
`tables.flatten`, and `tables.read_tables` checks the decoded first and last rows against
`flatten` of the deserialised messages: any difference (or a topic whose layout varies)
falls back to one Python object per message for that topic.
"""
from __future__ import annotations

import numpy as np

ENCAPSULATION_CDR_LE = (b"\x00\x01\x00\x00", b"\x00\x01\x00\x01", b"\x00\x01\x00\x02", b"\x00\x01\x00\x03")
TEXT_MAX_LEN = 200
# flatten() handles these by hand (names of their own), and long strings: per message
SPECIAL_TYPES = ("diagnostic_msgs/msg/DiagnosticArray", "trajectory_msgs/msg/JointTrajectory", "std_msgs/msg/String")
NAMED_ARRAYS = {"sensor_msgs/msg/JointState": "name", "archie_msgs/msg/GaitReference": "joint_names"}
TIME_TYPES = ("builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration")
PRIMITIVES = {"bool": ("?", 1, bool), "int8": ("<i1", 1, int), "uint8": ("<u1", 1, int), "byte": ("<u1", 1, int),
              "char": ("<u1", 1, int), "octet": ("<u1", 1, int),
              "int16": ("<i2", 2, int), "uint16": ("<u2", 2, int), "int32": ("<i4", 4, int),
              "uint32": ("<u4", 4, int), "int64": ("<i8", 8, int), "uint64": ("<u8", 8, int),
              "float32": ("<f4", 4, float), "float64": ("<f8", 8, float)}


class NotFixed(Exception):
    """The topic cannot be decoded by offsets (the caller decodes it per message)."""


class Layout:
    def __init__(self, size: int):
        self.size = size
        self.nums: list[tuple] = []      # (key, offset, dtype, pytype) or (key, off_sec, None, 'time')
        self.texts: list[tuple] = []     # (key, value)
        self.fixed: list[tuple] = []     # (start, end) byte ranges equal in every message

    @property
    def keys(self) -> list[str]:
        return [k for k, *_ in self.nums]


class _Walker:
    def __init__(self, typestore, raw: bytes):
        self.ts, self.raw, self.pos = typestore, raw, 4
        self.out = Layout(len(raw))

    def align(self, n: int) -> None:
        self.pos = 4 + ((self.pos - 4 + n - 1) // n) * n

    def u32(self) -> int:
        self.align(4)
        if self.pos + 4 > len(self.raw):
            raise NotFixed("message shorter than its definition")
        v = int.from_bytes(self.raw[self.pos:self.pos + 4], "little")
        self.out.fixed.append((self.pos, self.pos + 4))
        self.pos += 4
        return v

    def string(self) -> str:
        n = self.u32()
        if n == 0 or self.pos + n > len(self.raw):
            raise NotFixed("bad string length")
        s = self.raw[self.pos:self.pos + n - 1].decode()
        self.out.fixed.append((self.pos, self.pos + n))
        self.pos += n
        return s

    def prim(self, typ: str) -> tuple[int, str, type]:
        if typ not in PRIMITIVES:
            raise NotFixed(f"type {typ}")
        dt, size, py = PRIMITIVES[typ]
        self.align(size)
        off = self.pos
        self.pos += size
        if self.pos > len(self.raw):
            raise NotFixed("message shorter than its definition")
        return off, dt, py

    def message(self, msgtype: str, prefix: str) -> None:
        if msgtype in SPECIAL_TYPES:
            raise NotFixed(msgtype)
        names = None
        name_field = NAMED_ARRAYS.get(msgtype)
        for fname, (node, detail) in self.ts.fielddefs[msgtype][1]:
            key = prefix + fname
            if node == 2:                                          # nested message
                if detail in TIME_TYPES:
                    sec, _, _ = self.prim("int32")
                    self.prim("uint32")
                    self.out.nums.append((key + "_ns", sec, None, "time"))
                else:
                    self.message(detail, key + ".")
            elif node == 1:                                        # base type
                typ = detail[0]
                if typ == "string":
                    s = self.string()
                    if len(s) <= TEXT_MAX_LEN:
                        self.out.texts.append((key, s))
                else:
                    off, dt, py = self.prim(typ)
                    self.out.nums.append((key, off, dt, py))
            elif node in (3, 4):                                   # array / sequence
                (sub_node, sub), count = detail
                if node == 4:
                    count = self.u32()
                if sub_node == 1 and sub[0] == "string":
                    items = [self.string() for _ in range(count)]
                    if fname == name_field:
                        names = items
                    if names is not None and fname == name_field:
                        continue
                    self.out.texts.extend((f"{key}[{i}]", s) for i, s in enumerate(items) if len(s) <= TEXT_MAX_LEN)
                elif sub_node == 1:                                # numeric array (ndarray in rosbags)
                    if sub[0] not in PRIMITIVES:
                        raise NotFixed(f"type {sub[0]}")
                    if count == 0:
                        if (self.pos - 4) % PRIMITIVES[sub[0]][1]:
                            raise NotFixed("empty sequence at an unaligned offset")
                        continue
                    labels = names if (names is not None and len(names) == count) else None
                    for i in range(count):
                        off, dt, py = self.prim(sub[0])
                        self.out.nums.append((f"{key}.{labels[i]}" if labels else f"{key}[{i}]", off, dt, py))
                elif sub_node == 2 and sub not in TIME_TYPES:      # list of messages
                    for i in range(count):
                        self.message(sub, f"{key}[{i}].")
                else:
                    raise NotFixed(f"{key}: array of {sub}")
            else:
                raise NotFixed(f"{key}: node type {node}")
        if name_field is not None and names is None:
            raise NotFixed("joint names after the arrays")
        self.constants(msgtype, prefix)

    def constants(self, msgtype: str, prefix: str) -> None:
        """Constants the message class carries as dataclass fields (flatten tabulates them)."""
        import dataclasses
        cls = self.ts.types.get(msgtype)
        if cls is None or not dataclasses.is_dataclass(cls):
            return
        declared = {f for f, _ in self.ts.fielddefs[msgtype][1]}
        for f in dataclasses.fields(cls):
            if f.name.startswith("__") or f.name in declared:
                continue
            val = getattr(cls, f.name, None)
            if isinstance(val, (bool, int, float)):
                self.out.nums.append((prefix + f.name, val, None, "const"))
            elif isinstance(val, str):
                if len(val) <= TEXT_MAX_LEN:
                    self.out.texts.append((prefix + f.name, val))
            else:
                raise NotFixed(f"constant {f.name}")


def layout(typestore, msgtype: str, raw: bytes) -> Layout:
    """The fixed layout of `msgtype` as the first message `raw` has it (NotFixed if it has none)."""
    if raw[:4] not in ENCAPSULATION_CDR_LE:
        raise NotFixed("not little-endian plain CDR")
    if msgtype not in typestore.fielddefs:
        raise NotFixed(f"unknown type {msgtype}")
    w = _Walker(typestore, raw)
    w.message(msgtype, "")
    if not 0 <= len(raw) - w.pos <= 7:
        raise NotFixed("message longer than its definition")
    w.out.fixed.append((0, 4))
    return w.out


def decode(lay: Layout, raws: list[bytes]) -> dict[str, np.ndarray]:
    """{column: array} of every numeric leaf over all payloads (NotFixed if a payload's
    length or layout bytes differ from the first one's). Floats float64, integers int64,
    bools bool, times int64 ns."""
    n, size = len(raws), lay.size
    buf = b"".join(raws)
    if len(buf) != n * size:
        raise NotFixed("payload lengths differ")
    rows = np.frombuffer(buf, np.uint8).reshape(n, size)
    for a, b in _merge(lay.fixed):
        block = rows[:, a:b]
        if not (block == block[0]).all():
            raise NotFixed("layout bytes differ")

    def col(off, dt):
        return np.ndarray((n,), dtype=dt, buffer=buf, offset=off, strides=(size,))
    out = {}
    for key, off, dt, py in lay.nums:
        if py == "const":
            out[key] = np.full(n, off, dtype=bool if isinstance(off, bool) else (np.float64 if isinstance(off, float)
                                                                                  else np.int64))
        elif py == "time":
            out[key] = col(off, "<i4").astype(np.int64) * 1_000_000_000 + col(off + 4, "<u4").astype(np.int64)
        elif py is float:
            out[key] = col(off, dt).astype(np.float64)
        elif py is bool:
            out[key] = col(off, "<u1").astype(bool)
        else:
            v = col(off, dt)
            if v.dtype == np.uint64 and len(v) and v.max() >= 2**63:
                raise NotFixed("uint64 beyond int64")
            out[key] = v.astype(np.int64)
    return out


def _merge(ranges):
    out = []
    for a, b in sorted(ranges):
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out
