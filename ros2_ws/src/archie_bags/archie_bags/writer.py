"""ROS-free rosbag2 writer core (rosbags): version-9 metadata, mcap (default) or sqlite3.

Each topic is registered once with its message type, the ROS 2 Jazzy message definition
and type description hash (RIHS01, from the rosbags Jazzy typestore) and its offered QoS,
so `ros2 bag info` / `ros2 bag play` on Jazzy accept the bag. Messages are written as the
CDR bytes received (no re-serialisation) or serialised here from rosbags message objects.

Crash safety (docs/bags.md): `flush()` puts everything written so far into the storage file
where a killed process cannot lose it. mcap: the pending chunk is closed and written with its
message indexes (unbuffered file: each record reaches the OS at once; chunks also close at
1 MiB as in rosbags); sqlite3: WAL journal, the transaction is committed. A failed write
(full disk, I/O error) drops only what was not flushed, and `close()` still finishes what it
can (mcap: the file is cut back to its last complete chunk and given its summary and footer if
they fit). A bag left unclosed is made readable by `archie_bags.repair` (`archie_bag_info --repair`).
"""
from __future__ import annotations

import errno
import os
import shutil
import sqlite3
from collections import defaultdict
from io import BytesIO
from pathlib import Path
from typing import Any, Sequence

from rosbags.interfaces import Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter, PendingChunk, write_record, write_uint16, write_uint32, \
    write_uint64
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer
from rosbags.typesys import Stores, get_typestore

from archie_interfaces.gait_reference import register_archie_types
from archie_interfaces.qos import TopicQos
from archie_interfaces.topics import topic_qos

STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
MCAP_CHUNK_BYTES = 2**20          # rosbags' chunk size: a chunk closes when it grows past it
_TYPESTORE = None
_NO_TIME = 2**63 - 1


class BagWriteError(RuntimeError):
    """The bag cannot be written (path exists, unknown type, closed bag ...)."""


class BagStorageError(BagWriteError):
    """Writing the storage failed (disk full, I/O error). `disk_full`: no space left (ENOSPC,
    quota, SQLITE_FULL). The bag keeps what was flushed before the failure."""

    def __init__(self, message: str, disk_full: bool):
        super().__init__(message)
        self.disk_full = disk_full


def is_disk_full(exc: BaseException) -> bool:
    if isinstance(exc, OSError):
        return exc.errno in (errno.ENOSPC, errno.EDQUOT)
    if isinstance(exc, sqlite3.Error):
        return getattr(exc, "sqlite_errorcode", None) == sqlite3.SQLITE_FULL or "full" in str(exc).lower()
    return False


def storage_error(exc: BaseException, doing: str) -> BagStorageError:
    """A BagStorageError naming the problem ('no space left on device ...')."""
    full = is_disk_full(exc)
    what = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
    if full:
        nospace = os.strerror(errno.ENOSPC)
        detail = "" if what == nospace else f" ({what})"
        return BagStorageError(f"disk full: {nospace}{detail} while {doing}", True)
    return BagStorageError(f"{what} while {doing}", False)


def jazzy_typestore():
    """The rosbags typestore of ROS 2 Jazzy plus the suite's own types (archie_msgs), built
    once per process."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = register_archie_types(get_typestore(Stores.ROS2_JAZZY))
    return _TYPESTORE


class _UnbufferedFile:
    """The mcap writer's output: every write goes to the OS at once (what a SIGKILL cannot
    lose), short writes are continued, so a full disk is an OSError at the record that did not
    fit; `truncate` cuts the file back to a record boundary."""

    def __init__(self, path: Path, offset: int):
        self.fd = os.open(path, os.O_WRONLY)
        os.lseek(self.fd, offset, os.SEEK_SET)

    def write(self, data) -> int:
        view = memoryview(data).cast("B")
        try:
            done = 0
            while done < len(view):
                n = os.write(self.fd, view[done:])
                if n <= 0:
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
                done += n
            return done
        finally:
            view.release()

    def tell(self) -> int:
        return os.lseek(self.fd, 0, os.SEEK_CUR)

    def truncate(self, offset: int) -> None:
        os.ftruncate(self.fd, offset)
        os.lseek(self.fd, offset, os.SEEK_SET)

    def flush(self) -> None:
        pass

    def close(self) -> None:
        if self.fd >= 0:
            fd, self.fd = self.fd, -1
            os.close(fd)


class _McapStorage(McapWriter):
    """rosbags' mcap storage with a flush (close the pending chunk now) and a rollback to the
    last complete chunk when a write fails."""

    def __init__(self, path: Path, compression) -> None:
        super().__init__(path, compression)
        self.bio.flush()
        offset = self.bio.tell()
        self.bio.close()
        self.bio = _UnbufferedFile(self.path, offset)
        self.complete_end = offset        # every record before this offset is complete

    def close_chunk(self) -> None:
        try:
            super().close_chunk()
        except BaseException:
            self.bio.truncate(self.complete_end)
            raise
        self.complete_end = self.bio.tell()

    def write(self, connection, timestamp: int, data) -> None:
        # rosbags closes a chunk after the message that made it too big; here before the next
        # one, so a failed close never involves a message the caller has not been told about
        if self.chunk.bio.tell() > MCAP_CHUNK_BYTES:
            self.close_chunk()
        self.message_start_time = min(timestamp, self.message_start_time)
        self.message_end_time = max(timestamp, self.message_end_time)
        self.channel_stats[connection.id] += 1
        self.chunk.message_start_time = min(timestamp, self.chunk.message_start_time)
        self.chunk.message_end_time = max(timestamp, self.chunk.message_end_time)
        self.chunk.msgs[connection.id].append((timestamp, self.chunk.bio.tell()))
        rec = BytesIO()
        write_uint16(rec, connection.id)
        write_uint32(rec, 0)
        write_uint64(rec, timestamp)
        write_uint64(rec, timestamp)
        rec.write(data)
        write_record(self.chunk.bio, 0x05, rec)

    def flush(self) -> None:
        if self.chunk.msgs:
            self.close_chunk()

    def drop_pending(self) -> dict[int, int]:
        """Forget the chunk not yet written (after a failed write); returns {connection id: n lost}."""
        lost = {cid: len(msgs) for cid, msgs in self.chunk.msgs.items()}
        for cid, n in lost.items():
            self.channel_stats[cid] -= n
        self.chunk = PendingChunk(_NO_TIME, 0, BytesIO(), defaultdict(list))
        self.message_start_time, self.message_end_time = self.time_range()
        return lost

    def time_range(self) -> tuple[int, int]:
        """(first, last) message time of the complete chunks (from their chunk indexes)."""
        times = [(int.from_bytes(c.getvalue()[0:8], "little"), int.from_bytes(c.getvalue()[8:16], "little"))
                 for c in self.chunks]
        if not times:
            return _NO_TIME, 0
        return min(t[0] for t in times), max(t[1] for t in times)

    def close(self, version: int, metadata: str) -> None:
        self.flush()
        try:
            super().close(version, metadata)
        except BaseException:
            self.bio.truncate(self.complete_end)
            raise


class _Sqlite3Storage(Sqlite3Writer):
    """rosbags' sqlite3 storage in WAL mode; `flush` commits. Closed in rollback-journal mode
    (one .db3 file, as rosbags and rosbag2 read it)."""

    def __init__(self, path: Path, compression) -> None:
        super().__init__(path, compression)
        self.conn.execute("PRAGMA journal_mode=WAL")
        # WAL + NORMAL: a committed transaction survives the process being killed (not a power cut)
        self.conn.execute("PRAGMA synchronous=NORMAL")
        self.pending: dict[int, int] = defaultdict(int)

    def write(self, connection, timestamp: int, data) -> None:
        super().write(connection, timestamp, data)
        self.pending[connection.id] += 1

    def flush(self) -> None:
        self.conn.commit()
        self.pending.clear()

    def drop_pending(self) -> dict[int, int]:
        try:
            self.conn.rollback()
        except sqlite3.Error:
            pass
        lost, self.pending = dict(self.pending), defaultdict(int)
        return lost

    def time_range(self) -> tuple[int, int]:
        try:
            lo, hi = self.conn.execute("SELECT min(timestamp), max(timestamp) FROM messages").fetchone()
        except sqlite3.Error:
            return _NO_TIME, 0
        return (_NO_TIME, 0) if lo is None else (int(lo), int(hi))

    def close(self, version: int, metadata: str) -> None:
        self.cursor.execute("INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)", (version, metadata))
        self.conn.commit()
        self.pending.clear()
        self.conn.execute("PRAGMA optimize")
        self.conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        self.conn.execute("PRAGMA journal_mode=DELETE")
        self.conn.close()


class _CrashSafeWriter(Writer):
    """rosbags' Writer on the storages above: flush() and drop_pending()."""

    STORAGE_PLUGINS = {StoragePlugin.SQLITE3: _Sqlite3Storage, StoragePlugin.MCAP: _McapStorage}

    def flush(self) -> None:
        self.storage.flush()

    def drop_pending(self) -> int:
        """Forget what was written since the last flush; returns how many messages."""
        if self.storage is None:
            return 0
        lost = self.storage.drop_pending()
        for cid, n in lost.items():
            self.counts[cid] -= n
        self.min_timestamp, self.max_timestamp = self.storage.time_range()
        return sum(lost.values())


class BagWriter:
    """Write one rosbag2 bag directory. Use as a context manager or call close().

    `flush()` makes everything written so far crash safe (module docstring). A failed write
    raises BagStorageError and leaves the writer `failed`: further writes are refused, what
    was flushed stays, close() finishes what it can (`complete` says whether the bag was
    closed normally, with its metadata.yaml)."""

    def __init__(self, path: str | Path, storage: str = "mcap", custom_data: dict[str, str] | None = None):
        if storage not in STORAGES:
            raise BagWriteError(f"storage {storage!r} unknown; use one of {sorted(STORAGES)}")
        self.path = Path(path)
        if self.path.exists():
            raise BagWriteError(f"bag path {self.path} exists already; not overwriting")
        self.storage = storage
        self.typestore = jazzy_typestore()
        self._writer = _CrashSafeWriter(self.path, version=9, storage_plugin=STORAGES[storage])
        # a non-empty custom_data map: rosbag2 (yaml-cpp) decodes custom_data as a map, and the
        # rosbags default for none is `custom_data: null`
        self._writer.set_custom_data("archie_writer", "archie_bags.writer (rosbags)")
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(key, value)
        try:
            self._writer.open()
        except (OSError, sqlite3.Error) as exc:
            shutil.rmtree(self.path, ignore_errors=True)    # did not exist before: all of it is ours
            if is_disk_full(exc):
                raise storage_error(exc, f"creating bag {self.path}") from None
            what = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            raise BagWriteError(f"cannot create bag directory {self.path}: {what}") from None
        self._rw = self._writer
        self._connections: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self.failed: BagStorageError | None = None
        self.complete = False
        self.lost_on_failure = 0

    @property
    def is_open(self) -> bool:
        return self._writer is not None

    def has_topic(self, topic: str) -> bool:
        return topic in self._connections

    def add_topic(self, topic: str, msgtype: str, qos: TopicQos | Sequence[Qos] | None = None,
                  msgdef: str | None = None, rihs01: str | None = None) -> None:
        """Register `topic` (once). qos: a TopicQos, a list of rosbags Qos (offered
        profiles, one per publisher) or None for the interfaces.md QoS of the topic.
        msgdef/rihs01 only for types outside the Jazzy typestore and archie_msgs."""
        self._check_writable()
        if topic in self._connections:
            raise BagWriteError(f"topic {topic} registered twice")
        if qos is None:
            qos = topic_qos(topic)
        profiles = [qos.to_rosbags()] if isinstance(qos, TopicQos) else list(qos)
        if msgdef is None and msgtype not in self.typestore.fielddefs:
            raise BagWriteError(f"message type {msgtype} of topic {topic} is not a ROS 2 Jazzy or archie_msgs type")
        kwargs = {"msgdef": msgdef, "rihs01": rihs01} if msgdef is not None else {"typestore": self.typestore}
        try:
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, serialization_format="cdr", offered_qos_profiles=profiles, **kwargs)
        except (OSError, sqlite3.Error) as exc:
            self._fail(exc, f"registering {topic} in {self.path}")
        self.counts[topic] = 0

    def _check_writable(self) -> None:
        if self._writer is None:
            raise BagWriteError("bag is closed")
        if self.failed is not None:
            raise BagWriteError(f"bag {self.path} is not writable any more: {self.failed}")

    def _fail(self, exc: BaseException, doing: str):
        """A storage write failed: forget what was not flushed, refuse further writes, raise."""
        self.failed = storage_error(exc, doing)
        try:
            self.lost_on_failure = self._writer.drop_pending()
        except Exception:  # noqa: BLE001 - best effort; close() retries
            pass
        self._recount()
        raise self.failed from None

    def _recount(self) -> None:
        self.counts = {t: self._rw.counts[c.id] for t, c in self._connections.items()}

    def write_raw(self, topic: str, timestamp_ns: int, cdr: bytes | memoryview) -> None:
        """Write CDR bytes received for `topic` at `timestamp_ns` (bag time, ns)."""
        self._check_writable()
        conn = self._connections.get(topic)
        if conn is None:
            raise BagWriteError(f"topic {topic} not registered")
        try:
            self._writer.write(conn, int(timestamp_ns), cdr)
        except (OSError, sqlite3.Error) as exc:
            self._fail(exc, f"writing bag {self.path}")
        self.counts[topic] += 1

    def write_msg(self, topic: str, timestamp_ns: int, msg: Any) -> None:
        """Serialise a rosbags message object (typestore.types[...]) and write it."""
        conn = self._connections.get(topic)
        if conn is None:
            raise BagWriteError(f"topic {topic} not registered")
        self.write_raw(topic, timestamp_ns, self.typestore.serialize_cdr(msg, conn.msgtype))

    def flush(self) -> None:
        """Put everything written so far into the storage file (survives a SIGKILL)."""
        self._check_writable()
        try:
            self._writer.flush()
        except (OSError, sqlite3.Error) as exc:
            self._fail(exc, f"writing bag {self.path}")

    def close(self) -> bool:
        """Finish the storage file and write metadata.yaml (idempotent). After a failed write
        (or if finishing fails) it finishes what it can; returns `complete`: the bag was closed
        normally (else it needs `archie_bag_info --repair`)."""
        if self._writer is None:
            return self.complete
        writer, self._writer = self._writer, None
        for _attempt in range(2):
            try:
                if writer.storage is None:   # storage closed, metadata.yaml failed: nothing more to do
                    break
                writer.close()
                self.complete = True
                break
            except (OSError, sqlite3.Error) as exc:
                if self.failed is None:
                    self.failed = storage_error(exc, f"closing bag {self.path}")
                # dropping the chunk that did not fit frees its space: try once more without it
                try:
                    self.lost_on_failure += writer.drop_pending()
                except Exception:  # noqa: BLE001
                    pass
        if not self.complete:
            try:
                writer.abort()
            except Exception:  # noqa: BLE001 - what is on disk is what there is
                pass
            (self.path / "metadata.yaml.tmp").unlink(missing_ok=True)
        self._recount()
        return self.complete

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
