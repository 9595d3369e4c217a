"""ROS-free rosbag2 reading core (rosbags; mcap or sqlite3; ROS 2 Jazzy types).

`open_bag(path)` returns a `Bag`; every problem a user can meet is a `BagError` whose
message names it: a path that is not a bag, an empty bag, a truncated or corrupt storage
file, message types that are neither ROS 2 Jazzy types nor defined in the bag, topics
missing or of the wrong type (`Bag.require`). Command-line tools print the message and
exit non-zero (see `cli_errors`).
"""
from __future__ import annotations

import sys
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from .mcap_columns import Unsupported, read_columns

MCAP_MAGIC = b"\x89MCAP0\r\n"
EXIT_BAG_ERROR = 2


def repair_hint(path) -> str:
    return f"`archie_bag_info --repair {path}` recovers what it holds"


class BagError(Exception):
    """A bag problem; str() is the message for the user."""


@dataclass(frozen=True)
class TopicInfo:
    name: str
    msgtype: str
    count: int
    offered_qos_profiles: tuple
    known_type: bool


def _storage_files(path: Path) -> list[Path]:
    return sorted(p for p in path.iterdir() if p.suffix in (".mcap", ".db3") or p.name.endswith(".zstd"))


def _check_storage_file(f: Path) -> None:
    """Cheap integrity check: an mcap file starts and ends with its magic (a file cut
    short, e.g. by a killed writer, does not); an sqlite3 file has its header."""
    size = f.stat().st_size
    if size == 0:
        raise BagError(f"bag file {f} is empty (0 bytes): truncated or never written")
    with open(f, "rb") as fh:
        head = fh.read(16)
        if f.suffix == ".mcap":
            fh.seek(max(0, size - len(MCAP_MAGIC)))
            tail = fh.read()
            if not head.startswith(MCAP_MAGIC):
                raise BagError(f"bag file {f} is corrupt: not an MCAP file (bad start magic)")
            if tail != MCAP_MAGIC:
                raise BagError(f"bag file {f} is truncated or corrupt: the MCAP end magic is missing "
                               f"(the writer did not close it); {repair_hint(f.parent)}")
        elif f.suffix == ".db3" and not head.startswith(b"SQLite format 3\x00"):
            raise BagError(f"bag file {f} is corrupt: not an SQLite 3 database")
    wal = f.with_name(f.name + "-wal")
    if f.suffix == ".db3" and wal.exists() and wal.stat().st_size > 0:
        raise BagError(f"bag file {f} is truncated: the writer did not close it (its write-ahead log {wal.name} "
                       f"is still there); {repair_hint(f.parent)}")


def resolve_bag_dir(path: str | Path) -> Path:
    """The bag directory for `path` (a bag directory, or a storage file inside one)."""
    p = Path(path)
    if not p.exists():
        raise BagError(f"{p}: no such file or directory")
    if p.is_file():
        if p.suffix in (".mcap", ".db3") and (p.parent / "metadata.yaml").exists():
            return p.parent
        if p.suffix in (".mcap", ".db3"):
            raise BagError(f"{p} is not a rosbag2 bag: no metadata.yaml next to it (a recorder that did not "
                           f"close the bag?); {repair_hint(p.parent)}")
        raise BagError(f"{p} is not a rosbag2 bag: give the bag directory (with metadata.yaml)")
    if not (p / "metadata.yaml").exists():
        if any(c.suffix in (".mcap", ".db3") for c in p.iterdir()):
            raise BagError(f"{p} is not a rosbag2 bag: no metadata.yaml in the directory, only a storage file "
                           f"(a recorder that did not close the bag?); {repair_hint(p)}")
        raise BagError(f"{p} is not a rosbag2 bag: no metadata.yaml in the directory")
    return p


class Bag:
    """An open rosbag2 bag. Iterate with `messages()` (deserialised) or `raw_messages()`."""

    def __init__(self, path: str | Path, allow_empty: bool = False):
        self.path = resolve_bag_dir(path)
        files = _storage_files(self.path)
        if not files:
            raise BagError(f"{self.path} is not a rosbag2 bag: no .mcap or .db3 storage file")
        for f in files:
            _check_storage_file(f)
        self._reader = Reader(self.path)
        try:
            self._reader.open()
        except Exception as exc:  # rosbags raises ReaderError, YAML and sqlite errors
            raise BagError(f"bag {self.path} cannot be read (truncated or corrupt?): {exc}") from None
        self.storage = "mcap" if files[0].suffix == ".mcap" else "sqlite3"
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.topics: dict[str, TopicInfo] = {}
        self._unknown: dict[str, str] = {}
        extra = {}
        for conn in self._reader.connections:
            known = conn.msgtype in self.typestore.fielddefs
            if not known:
                data = conn.msgdef.data if conn.msgdef is not None else ""
                if data.strip():
                    try:
                        extra.update(get_types_from_msg(data, conn.msgtype))
                        known = True
                    except Exception:
                        known = False
            if not known:
                self._unknown[conn.topic] = conn.msgtype
            prev = self.topics.get(conn.topic)
            qos = tuple(getattr(conn.ext, "offered_qos_profiles", ()) or ())
            count = conn.msgcount + (prev.count if prev else 0)
            self.topics[conn.topic] = TopicInfo(conn.topic, conn.msgtype, count, qos, known)
        if extra:
            try:
                self.typestore.register(extra)
            except Exception as exc:
                raise BagError(f"bag {self.path}: message definitions in the bag are invalid: {exc}") from None
        self.message_count = int(self._reader.message_count)
        if self.message_count == 0 and not allow_empty:
            self.close()
            raise BagError(f"bag {self.path} is empty: it holds no messages")

    # --- metadata ---------------------------------------------------------------
    @property
    def start_ns(self) -> int:
        return int(self._reader.start_time) if self.message_count else 0

    @property
    def end_ns(self) -> int:
        """Time of the last message (ns)."""
        return int(self._reader.end_time) - 1 if self.message_count else 0

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_ns - self.start_ns)

    def unknown_types(self) -> dict[str, str]:
        """topic -> message type that can be neither found in ROS 2 Jazzy nor parsed from the bag."""
        return dict(self._unknown)

    def require(self, expected: dict[str, str], optional: Iterable[str] = ()) -> None:
        """Raise BagError naming every topic of `expected` ({topic: msgtype}) that is missing
        (unless in `optional`), has another type, or an unknown one."""
        optional = set(optional)
        missing = [t for t in expected if t not in self.topics and t not in optional]
        wrong = [f"{t} has type {self.topics[t].msgtype}, expected {m}"
                 for t, m in expected.items() if t in self.topics and self.topics[t].msgtype != m]
        unknown = [f"{t}: unknown message type {self._unknown[t]}" for t in expected if t in self._unknown]
        problems = []
        if missing:
            problems.append("missing topics: " + ", ".join(missing))
        if wrong:
            problems.append("wrong message types: " + "; ".join(wrong))
        if unknown:
            problems.append("; ".join(unknown))
        empty = [t for t in expected if t in self.topics and self.topics[t].count == 0 and t not in optional]
        if empty:
            problems.append("topics without messages: " + ", ".join(empty))
        if problems:
            raise BagError(f"bag {self.path}: " + "; ".join(problems))

    # --- messages ---------------------------------------------------------------
    def raw_messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, str, int, bytes]]:
        """(topic, msgtype, bag time ns, CDR bytes) in time order; BagError on a corrupt file
        or when fewer messages than the metadata promises can be read (truncated)."""
        wanted = set(topics) if topics is not None else None
        conns = [c for c in self._reader.connections if wanted is None or c.topic in wanted]
        if not conns:
            return
        expected = sum(c.msgcount for c in conns)
        n = 0
        try:
            for conn, t, raw in self._reader.messages(connections=conns):
                n += 1
                yield conn.topic, conn.msgtype, int(t), raw
        except BagError:
            raise
        except Exception as exc:
            raise BagError(f"bag {self.path} is truncated or corrupt: reading failed after {n} messages: "
                           f"{exc}") from None
        if n != expected:
            raise BagError(f"bag {self.path} is truncated or corrupt: metadata lists {expected} messages, "
                           f"the storage file holds {n}; {repair_hint(self.path)}")

    def raw_by_topic(self, topics: Iterable[str] | None = None) -> dict[str, tuple[list[int], list[bytes]]]:
        """{topic: (bag times ns, CDR bytes)} of each topic (all: None) with messages, in the
        order raw_messages gives them; the same BagErrors. An mcap bag of one uncompressed file
        is read with numpy (mcap_columns), any other through raw_messages."""
        wanted = [t for t in self.topics if topics is None or t in set(topics)]
        conns = [c for c in self._reader.connections if c.topic in wanted]
        files = _storage_files(self.path)
        if (self.storage == "mcap" and len(files) == 1 and not getattr(self._reader, "compression_mode", "?")
                and len(conns) == len({c.topic for c in conns})):
            try:
                got = read_columns(files[0], {c.topic for c in conns})
            except Unsupported:
                got = None
            if got is not None:
                expected = sum(c.msgcount for c in conns)
                n = sum(len(times) for times, _ in got.values())
                if n != expected:
                    raise BagError(f"bag {self.path} is truncated or corrupt: metadata lists {expected} messages, "
                                   f"the storage file holds {n}; {repair_hint(self.path)}")
                return {t: got[t] for t in wanted if t in got and got[t][0]}
        out: dict[str, tuple[list[int], list[bytes]]] = {}
        for topic, _, t, raw in self.raw_messages(wanted):
            times, raws = out.setdefault(topic, ([], []))
            times.append(t)
            raws.append(raw)
        return {t: out[t] for t in wanted if t in out}

    def deserialize(self, topic: str, msgtype: str, raw: bytes) -> Any:
        if topic in self._unknown:
            raise BagError(f"bag {self.path}: topic {topic} has unknown message type {msgtype} "
                           "(not a ROS 2 Jazzy type and no definition in the bag)")
        try:
            return self.typestore.deserialize_cdr(raw, msgtype)
        except Exception as exc:
            raise BagError(f"bag {self.path}: a {msgtype} message on {topic} cannot be decoded "
                           f"(corrupt data or wrong definition): {exc}") from None

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, Any]]:
        """(topic, bag time ns, message object) in time order."""
        for topic, msgtype, t, raw in self.raw_messages(topics):
            yield topic, t, self.deserialize(topic, msgtype, raw)

    def close(self) -> None:
        if self._reader is not None and self._reader.is_open:
            self._reader.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def open_bag(path: str | Path, allow_empty: bool = False) -> Bag:
    return Bag(path, allow_empty=allow_empty)


@contextmanager
def cli_errors(prog: str):
    """Turn BagError, an OSError on a path (permission denied, ...) and Ctrl-C into a one-line
    message on stderr and a non-zero exit."""
    try:
        yield
    except (BagError, OSError) as exc:
        if isinstance(exc, OSError) and not isinstance(exc, BrokenPipeError):
            exc = BagError(f"{exc.filename}: {exc.strerror}" if exc.filename else str(exc))
        elif isinstance(exc, BrokenPipeError):
            raise
        text = " ".join(str(exc).split())          # one line, whatever the wrapped error printed
        print(f"{prog}: error: {text[:600]}", file=sys.stderr)
        sys.exit(EXIT_BAG_ERROR)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        sys.exit(130)
