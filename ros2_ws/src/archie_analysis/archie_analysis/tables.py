"""One pass over a bag -> per-topic column tables of every numeric field (and a few text
fields), ready for CSV export and for the analysis.

Column names are field paths: `header.stamp_ns` (a builtin_interfaces/Time as integer ns),
`pose.pose.position.x`, arrays indexed `[i]`, or by joint name when the message carries the
names (`position.left_knee` for sensor_msgs/JointState and archie_msgs/GaitReference,
`points[0].positions.left_knee` for trajectory_msgs/JointTrajectory); diagnostic_msgs/DiagnosticArray as
`<status name>.level` and `<status name>.<key>` (numeric values; others are text).
Every table has `bag_time_ns` (the receive time the recorder stored).
"""
from __future__ import annotations

import sys

import csv
import hashlib
import io
import math
import struct
from dataclasses import fields, is_dataclass
from pathlib import Path

import numpy as np

from archie_interfaces.stamps import ns_of

TEXT_MAX_LEN = 200      # longer strings (the URDF on /robot_description) are not tabulated


class Table:
    """Columns of one topic; rows padded with NaN (numbers) / '' (text) where a field is absent.
    A column is a list of Python values (rows added one by one) or, for a topic decoded by
    offsets (`fastcdr`), a numpy array (float64, int64 or bool) holding the same values."""

    def __init__(self, topic: str, msgtype: str):
        self.topic, self.msgtype = topic, msgtype
        self.n = 0
        self.num: dict[str, list] = {}
        self.text: dict[str, list] = {}
        self._arrays: dict[str, np.ndarray] | None = None

    def add(self, bag_time_ns: int, nums: dict, texts: dict) -> None:
        nums["bag_time_ns"] = bag_time_ns
        for store, row, pad in ((self.num, nums, math.nan), (self.text, texts, "")):
            for key, val in row.items():
                col = store.get(key)
                if col is None:
                    col = store[key] = [pad] * self.n
                col.append(val)
            if len(row) != len(store):
                for col in store.values():
                    if len(col) == self.n:
                        col.append(pad)
        self.n += 1
        self._arrays = None

    @classmethod
    def from_columns(cls, topic: str, msgtype: str, n: int, num: dict, text: dict) -> "Table":
        """A table of n rows from whole columns (num: arrays, text: lists of str)."""
        t = cls(topic, msgtype)
        t.n, t.num, t.text = n, num, text
        return t

    def column(self, name: str) -> np.ndarray:
        """Numeric column as float64 (integer ns columns as int64)."""
        if self._arrays is None:
            self._arrays = {}
        if name not in self._arrays:
            vals = self.num[name]
            if isinstance(vals, np.ndarray):
                arr = vals.astype(np.int64 if name.endswith("_ns") else float)
            elif name.endswith("_ns"):
                arr = np.array([(-1 if (isinstance(v, float) and math.isnan(v)) else v) for v in vals], dtype=np.int64)
            else:
                arr = np.asarray(vals, dtype=float)
            self._arrays[name] = arr
        return self._arrays[name]

    def has(self, name: str) -> bool:
        return name in self.num

    def text_column(self, name: str) -> list[str]:
        return list(self.text.get(name, [""] * self.n))

    def stamps_ns(self) -> np.ndarray:
        """header.stamp_ns if the message has a header (stamp_ns: it is a std_msgs/Header;
        clock_ns: rosgraph_msgs/Clock), else bag_time_ns."""
        for key in ("header.stamp_ns", "stamp_ns", "clock_ns"):
            if key in self.num:
                return self.column(key)
        return self.column("bag_time_ns")

    def write_csv(self, path: Path, memo: dict | None = None) -> None:
        """memo: {column bytes digest: texts} shared between tables (export_csv): a float
        column equal to one already written (the commands repeat the reference's positions and
        velocities, /tf the odometry's pose) is not formatted again."""
        names = ["bag_time_ns"] + [k for k in self.num if k != "bag_time_ns"]
        texts = list(self.text)
        plain = len(names) + len(texts) > 1 and not any(_needs_quotes(v) for k in texts for v in set(self.text[k]))
        arrow = _arrow()
        if plain and arrow is not None and self.n:
            # nothing to quote: the rows csv.writer would write, built in Arrow (csv_arrow)
            from .csv_arrow import csv_rows
            head = io.StringIO(newline="")
            csv.writer(head).writerow(names + texts)
            rows = csv_rows(arrow, [self.num[k] for k in names], [self.text[k] for k in texts], memo)
            with open(path, "wb") as f:
                f.write(head.getvalue().encode())
                f.write(rows)
            return
        cols = [_cells_memo(self.num[k], memo) for k in names] + [self.text[k] for k in texts]
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(names + texts)
            if plain:
                # nothing to quote: the rows csv.writer would write, joined directly (faster)
                f.write("".join(map(_LINE.format, map(",".join, zip(*cols)))))
            else:
                w.writerows(zip(*cols))


_LINE = "{}\r\n"          # csv.writer's (excel dialect) line terminator


def _needs_quotes(v: str) -> bool:
    return any(c in v for c in ',"\r\n') or v[:1].isspace() or v[-1:].isspace()


def _cells(vals) -> list[str]:
    """CSV texts of a column, as `_cell` writes them (numpy columns: the same text)."""
    if not isinstance(vals, np.ndarray):
        return list(map(_cell, vals))
    if vals.dtype.kind != "f":
        return list(map(str, vals.tolist()))             # int: digits; bool: True/False
    n = len(vals)
    if n > 64 and not np.any((vals == 0) & np.signbit(vals)):     # (np.unique merges -0.0 and 0.0)
        uniq, inv = np.unique(vals, return_inverse=True)
        if len(uniq) <= n // 4:                                     # few distinct values: repr each once
            texts = np.array(["" if u != u else repr(u) for u in uniq.tolist()], dtype=object)
            return texts[inv.ravel()].tolist()
    return float_texts(vals)


_ARROW: list = []


def _arrow():
    """pyarrow.compute (imported once), or None where pyarrow is not installed."""
    if not _ARROW:
        try:
            import pyarrow
            import pyarrow.compute
            _ARROW.append((pyarrow, pyarrow.compute))
        except ImportError:
            _ARROW.append(None)
    return _ARROW[0]


# Arrow's float -> string cast writes the shortest digits that read back as the number, as repr()
# does, and the same notation for 1e-4 <= |x| < 1e10 (but '12' for 12.0) and for zero ('-0'):
# those values take the cast (about 4x faster than repr), the others repr. Checked against repr on
# 34 million random bit patterns, scaled normals, decimals and the values around the bounds and the
# powers of ten (tests/test_analysis_fast.py holds a sample of it).
ARROW_MIN, ARROW_MAX = 1e-4, 1e10


def float_texts(vals: np.ndarray, arrow: bool = True) -> list[str]:
    """repr() of each float of a float64 array ('' for NaN): the CSV text of a number."""
    pa = _arrow() if arrow and len(vals) >= 256 else None
    if pa is None:
        out = list(map(float.__repr__, vals.tolist()))
        for i in np.flatnonzero(np.isnan(vals)).tolist():
            out[i] = ""
        return out
    vals = np.ascontiguousarray(vals, dtype=np.float64)
    out = pa[1].cast(pa[0].array(vals, type=pa[0].float64()), pa[0].string()).to_pylist()
    with np.errstate(invalid="ignore"):
        mag = np.abs(vals)
        fast = ((mag >= ARROW_MIN) & (mag < ARROW_MAX)) | (vals == 0)
        integral = fast & (vals == np.floor(vals))
    slow = np.flatnonzero(~fast)                                # tiny, huge, inf, NaN: repr
    for i, v in zip(slow.tolist(), map(float.__repr__, vals[slow].tolist())):
        out[i] = "" if v == "nan" else v
    for i in np.flatnonzero(integral).tolist():               # '12' -> '12.0', '-0' -> '-0.0'
        out[i] += ".0"
    return out


def _cells_memo(vals, memo: dict | None) -> list[str]:
    if memo is None or not isinstance(vals, np.ndarray) or vals.dtype.kind != "f" or len(vals) < 64:
        return _cells(vals)
    key = (len(vals), hashlib.blake2b(np.ascontiguousarray(vals).view(np.uint8), digest_size=16).digest())
    out = memo.get(key)
    if out is None:
        out = memo[key] = _cells(vals)
    return out


def _cell(v) -> str:
    """CSV text of a number: ints as is, floats round-trip (repr), NaN (absent) empty."""
    if isinstance(v, float):
        return "" if v != v else repr(v)
    return str(v)


def _is_time(obj) -> bool:
    return getattr(obj, "__msgtype__", "") in ("builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration")


_FIELDS: dict[type, tuple[str, ...]] = {}


def _field_names(cls) -> tuple[str, ...]:
    names = _FIELDS.get(cls)
    if names is None:
        names = _FIELDS[cls] = tuple(f.name for f in fields(cls) if not f.name.startswith("__"))
    return names


def flatten(msg, nums: dict, texts: dict, prefix: str = "") -> None:
    """Numeric leaves of a rosbags message into nums, short strings into texts."""
    msgtype = getattr(msg, "__msgtype__", "")
    if msgtype == "diagnostic_msgs/msg/DiagnosticArray":
        if hasattr(msg, "header"):
            flatten(msg.header, nums, texts, prefix + "header.")
        for st in msg.status:
            name = st.name or "status"
            nums[f"{prefix}{name}.level"] = int(st.level)
            if st.message:
                texts[f"{prefix}{name}.message"] = st.message[:TEXT_MAX_LEN]
            for kv in st.values:
                try:
                    nums[f"{prefix}{name}.{kv.key}"] = float(kv.value)
                except ValueError:
                    low = kv.value.strip().lower()
                    if low in ("true", "false"):
                        nums[f"{prefix}{name}.{kv.key}"] = 1.0 if low == "true" else 0.0
                    else:
                        texts[f"{prefix}{name}.{kv.key}"] = kv.value[:TEXT_MAX_LEN]
        return
    names = None
    if msgtype == "sensor_msgs/msg/JointState":
        names = list(msg.name)
    elif msgtype == "archie_msgs/msg/GaitReference":
        names = list(msg.joint_names)
    elif msgtype == "trajectory_msgs/msg/JointTrajectory":
        flatten(msg.header, nums, texts, prefix + "header.")
        jn = list(msg.joint_names)
        for i, pt in enumerate(msg.points):
            p = f"{prefix}points[{i}]."
            for fname in ("positions", "velocities", "accelerations", "effort"):
                arr = getattr(pt, fname)
                for name, v in zip(jn if len(arr) == len(jn) else [str(k) for k in range(len(arr))], arr):
                    nums[f"{p}{fname}.{name}"] = float(v)
            nums[f"{p}time_from_start_ns"] = ns_of(pt.time_from_start.sec, pt.time_from_start.nanosec)
        return
    ops = _PLANS.get((type(msg), prefix))
    if ops is None:
        ops = _PLANS[(type(msg), prefix)] = _compile(msg, prefix)
    for kind, fname, key in ops:
        val = getattr(msg, fname)
        if kind == 0:                                   # number
            nums[key] = val
        elif kind == 1:                                 # builtin_interfaces Time/Duration
            nums[key] = ns_of(val.sec, val.nanosec)
        elif kind == 2:                                 # nested message
            flatten(val, nums, texts, key)
        elif kind == 3:                                 # string
            if len(val) <= TEXT_MAX_LEN:
                texts[key] = val
        elif kind == 4:                                 # numeric array
            labels = names if (names is not None and len(names) == len(val)) else None
            if labels is not None:
                for name, v in zip(labels, val.tolist()):
                    nums[f"{key}.{name}"] = v
            else:
                for i, v in enumerate(val.tolist()):
                    nums[f"{key}[{i}]"] = v
        elif kind == 5:                                 # list (of messages, numbers or strings)
            if names is not None and fname in ("name", "joint_names"):
                continue
            for i, item in enumerate(val):
                if is_dataclass(item):
                    flatten(item, nums, texts, f"{key}[{i}].")
                elif isinstance(item, (int, float)):
                    nums[f"{key}[{i}]"] = float(item)
                elif isinstance(item, str) and len(item) <= TEXT_MAX_LEN:
                    texts[f"{key}[{i}]"] = item


_PLANS: dict = {}


def _compile(msg, prefix: str) -> list[tuple[int, str, str]]:
    """Per (message class, prefix): what each field is and its column name (types of a
    rosbags message class are fixed, so the first instance decides)."""
    ops = []
    for fname in _field_names(type(msg)):
        key = prefix + fname
        val = getattr(msg, fname)
        if isinstance(val, (bool, np.bool_, int, float, np.integer, np.floating)):
            ops.append((0, fname, key))
        elif isinstance(val, str):
            ops.append((3, fname, key))
        elif isinstance(val, np.ndarray):
            if val.dtype.kind in "biuf":
                ops.append((4, fname, key))
        elif _is_time(val):
            ops.append((1, fname, key + "_ns"))
        elif is_dataclass(val):
            ops.append((2, fname, key + "."))
        elif isinstance(val, list):
            ops.append((5, fname, key))
    return ops


def read_tables(bag, topics=None, progress: bool | None = None, decode: str = "numpy") -> dict[str, Table]:
    """Every message of the bag into column tables; tqdm progress bar for long bags (> 20000
    messages) unless progress is False. decode='numpy' (default): topics of a fixed byte
    layout are decoded by offsets over all their raw payloads at once (`fastcdr`), the others
    deserialised message by message; decode='objects': every message deserialised (the
    reference the numpy path is held to: same columns, values and types)."""
    from tqdm import tqdm
    from .fastcdr import SPECIAL_TYPES
    if decode not in ("numpy", "objects"):
        raise ValueError(f"decode={decode!r}: numpy or objects")
    tables: dict[str, Table] = {t: Table(t, info.msgtype) for t, info in bag.topics.items()
                                if topics is None or t in topics}
    total = sum(bag.topics[t].count for t in tables)
    show = progress if progress is not None else (total > 20000 and sys.stderr.isatty())  # bars on a terminal only
    latest_text: dict[str, str] = {}
    columnar = {t: ([], []) for t, tab in tables.items()
                if decode == "numpy" and tab.msgtype not in SPECIAL_TYPES}   # topic -> (bag times, payloads)
    # DiagnosticArray topics (one per tick: /dynamics/admissibility) parsed straight from the CDR,
    # each topic's first message checked against the deserialiser (False: per message after all)
    diag_ok: dict[str, bool] = {} if decode == "numpy" else {t: False for t in tables}
    with tqdm(total=total, unit="msg", desc="reading bag", disable=not show, mininterval=0.5) as bar:
        for topic, (times, raws) in bag.raw_by_topic(list(tables)).items():
            msgtype = tables[topic].msgtype
            if topic in columnar:
                columnar[topic] = (times, raws)
                bar.update(len(raws))
                continue
            for i, (t_ns, raw) in enumerate(zip(times, raws)):
                if msgtype == DIAGNOSTIC_ARRAY and diag_ok.get(topic, True) and \
                        (got := _diag_row(raw, bag, topic, msgtype, diag_ok)) is not None:
                    tables[topic].add(t_ns, *got)
                else:
                    msg = bag.deserialize(topic, msgtype, raw)
                    nums: dict = {}
                    texts: dict = {}
                    flatten(msg, nums, texts)
                    if msgtype == "std_msgs/msg/String" and len(msg.data) > TEXT_MAX_LEN:
                        latest_text[topic] = msg.data
                    tables[topic].add(t_ns, nums, texts)
                if i % 2000 == 1999:
                    bar.update(2000)
            bar.update(len(raws) % 2000)
        bar.update(total - bar.n)
    for topic, (times, raws) in columnar.items():
        if raws:
            tables[topic] = _columnar_table(bag, tables[topic], times, raws)
    for topic, data in latest_text.items():
        tables[topic].long_text = data
    return tables


DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
_I32_U32 = struct.Struct("<iI")
_U32 = struct.Struct("<I")


def diagnostic_fields(raw: bytes) -> tuple[dict, dict]:
    """flatten() of a diagnostic_msgs/DiagnosticArray, read straight from its CDR bytes (little
    endian; ValueError for anything else or a malformed message): (nums, texts)."""
    if raw[:2] != b"\x00\x01":
        raise ValueError("not little-endian CDR")
    buf = memoryview(raw)[4:]
    unpack = _U32.unpack_from

    def string(pos: int) -> tuple[str, int]:
        pos = (pos + 3) & ~3
        n = unpack(buf, pos)[0]
        end = pos + 4 + n
        if end > len(buf):
            raise ValueError("string runs past the message")
        return str(buf[pos + 4:end - 1 if n else end], "utf-8"), end

    sec, nsec = _I32_U32.unpack_from(buf, 0)
    nums: dict = {"header.stamp_ns": ns_of(sec, nsec)}
    texts: dict = {}
    frame, pos = string(8)
    if len(frame) <= TEXT_MAX_LEN:
        texts["header.frame_id"] = frame
    pos = (pos + 3) & ~3
    nstatus = unpack(buf, pos)[0]
    pos += 4
    for _ in range(nstatus):
        level = buf[pos]
        name, pos = string(pos + 1)
        message, pos = string(pos)
        _hardware_id, pos = string(pos)
        name = name or "status"
        nums[f"{name}.level"] = level
        if message:
            texts[f"{name}.message"] = message[:TEXT_MAX_LEN]
        pos = (pos + 3) & ~3
        nvalues = unpack(buf, pos)[0]
        pos += 4
        for _ in range(nvalues):
            key, pos = string(pos)
            value, pos = string(pos)
            try:
                nums[f"{name}.{key}"] = float(value)
            except ValueError:
                low = value.strip().lower()
                if low in ("true", "false"):
                    nums[f"{name}.{key}"] = 1.0 if low == "true" else 0.0
                else:
                    texts[f"{name}.{key}"] = value[:TEXT_MAX_LEN]
    return nums, texts


def _diag_row(raw, bag, topic: str, msgtype: str, ok: dict) -> tuple[dict, dict] | None:
    """diagnostic_fields of one message; the first of each topic is held to the deserialiser
    (ok[topic]: the topic's messages are parsed this way; None: deserialise this one)."""
    try:
        got = diagnostic_fields(raw)
    except (ValueError, IndexError, struct.error, UnicodeDecodeError):
        got = None
    if topic not in ok:
        nums: dict = {}
        texts: dict = {}
        flatten(bag.deserialize(topic, msgtype, raw), nums, texts)
        ok[topic] = got is not None and _same(nums, got[0]) and list(texts.items()) == list(got[1].items())
        return got if ok[topic] else None
    return got


def _row(table: Table, k: int) -> tuple[dict, dict]:
    return ({key: (v[k].item() if isinstance(v, np.ndarray) else v[k]) for key, v in table.num.items()},
            {key: v[k] for key, v in table.text.items()})


def _same(a: dict, b: dict) -> bool:
    """Equal keys in the same order, equal values of the same Python type (NaN equals NaN)."""
    if list(a) != list(b):
        return False
    for k, x in a.items():
        y = b[k]
        if type(x) is not type(y) or not (x == y or (isinstance(x, float) and x != x and y != y)):
            return False
    return True


def _columnar_table(bag, slow: Table, times: list, raws: list) -> Table:
    """The topic's table decoded by offsets, checked against `flatten` on its first and last
    message; per message (as read_tables(decode='objects')) if it cannot be or disagrees."""
    from .fastcdr import NotFixed, decode, layout
    topic, msgtype = slow.topic, slow.msgtype
    first = bag.deserialize(topic, msgtype, raws[0])
    try:
        lay = layout(bag.typestore, msgtype, raws[0])
        cols = decode(lay, raws)
        num = {k: cols[k] for k in lay.keys}
        num["bag_time_ns"] = np.asarray(times, dtype=np.int64)
        fast = Table.from_columns(topic, msgtype, len(raws), num, {k: [v] * len(raws) for k, v in lay.texts})
        for k, msg in ((0, first), (len(raws) - 1, bag.deserialize(topic, msgtype, raws[-1]))):
            nums: dict = {}
            texts: dict = {}
            flatten(msg, nums, texts)
            nums["bag_time_ns"] = times[k]
            got_nums, got_texts = _row(fast, k)
            if not (_same(nums, got_nums) and list(texts.items()) == list(got_texts.items())):
                raise NotFixed("offset decoding disagrees with the deserialiser")
        fast.decoded_by = "numpy"
        return fast
    except NotFixed:
        for t_ns, raw in zip(times, raws):
            nums: dict = {}
            texts: dict = {}
            flatten(bag.deserialize(topic, msgtype, raw), nums, texts)
            slow.add(t_ns, nums, texts)
        slow.decoded_by = "objects"
        return slow


def export_csv(tables: dict[str, Table], out_dir: Path) -> dict[str, str]:
    """One CSV per topic (`/sim/zmp` -> sim__zmp.csv); returns topic -> file name."""
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {}
    memo: dict = {}
    for topic, table in tables.items():
        if table.n == 0:
            continue
        name = topic.strip("/").replace("/", "__") + ".csv"
        table.write_csv(out_dir / name, memo)
        files[topic] = name
    return files
