"""Make a bag that was not closed readable again (`archie_bag_info --repair BAG`), like
`ros2 bag reindex`: after a recorder was killed (SIGKILL) or ran out of disk space.

- sqlite3: the database is opened read-write, so SQLite applies its write-ahead log (every
  committed transaction) and rolls back the one in progress; the log is checkpointed into the
  .db3 file (journal mode back to DELETE, one file as rosbags and rosbag2 read it) and
  metadata.yaml is rebuilt from the database (topics, counts, times).
- mcap: a file without its summary and footer cannot be opened by rosbags or by mcap's seeking
  reader. mcap's stream reader reads it from the start; every complete record (schemas,
  channels, the messages of every complete chunk) goes into a new complete mcap file written
  like the recorder's (rosbags, summary, chunk indexes, metadata.yaml); the reading stops at the
  first incomplete or unreadable record. The damaged original is kept as `<file>.damaged`.

A bag that reads complete already is left as it is.
"""
from __future__ import annotations

import os
import shutil
import sqlite3
from dataclasses import dataclass, field
from io import StringIO
from pathlib import Path

from ruamel.yaml import YAML

from .reader import BagError, open_bag
from .writer import BagStorageError, BagWriteError, BagWriter, is_disk_full, jazzy_typestore

STAGING = ".archie_repair"


@dataclass
class RepairResult:
    path: Path
    storage: str
    repaired: bool                      # False: the bag read complete, nothing was changed
    counts: dict[str, int] = field(default_factory=dict)
    note: str = ""                      # where the recovered data ends, what was kept
    kept: Path | None = None            # the damaged original (mcap)

    def line(self) -> str:
        if not self.repaired:
            return f"bag {self.path} is complete: nothing to repair"
        n = sum(self.counts.values())
        per = ", ".join(f"{t}: {c}" for t, c in sorted(self.counts.items()))
        return f"repaired bag {self.path} ({self.storage}): {n} messages ({per}); {self.note}"


def _storage_file(path: Path) -> tuple[Path, Path]:
    """(bag directory, its one storage file) for a bag directory or a storage file."""
    if not path.exists():
        raise BagError(f"{path}: no such file or directory")
    if path.is_file():
        if path.suffix not in (".mcap", ".db3"):
            raise BagError(f"{path} is not a rosbag2 bag or its .mcap/.db3 storage file")
        return path.parent, path
    files = sorted(p for p in path.iterdir() if p.is_file() and p.suffix in (".mcap", ".db3"))
    if not files:
        raise BagError(f"{path} is not a rosbag2 bag: no .mcap or .db3 storage file in it")
    if len(files) > 1:
        raise BagError(f"bag {path} has {len(files)} storage files ({', '.join(f.name for f in files)}): "
                       "repair handles bags of one file")
    return path, files[0]


def _reads_complete(bag_dir: Path) -> bool:
    try:
        with open_bag(bag_dir, allow_empty=True) as bag:
            for _ in bag.raw_messages():
                pass
        return True
    except BagError:
        return False


def _old_metadata(bag_dir: Path) -> dict:
    """The bag's metadata.yaml if it is there and parses (hashes, custom data), else {}."""
    try:
        info = YAML(typ="safe").load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        return info if isinstance(info, dict) else {}
    except Exception:  # noqa: BLE001 - a damaged metadata.yaml is what repair replaces
        return {}


def _dump(data) -> str:
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    out = StringIO()
    yaml.dump(data, out)
    return out.getvalue()


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(text, "utf8")
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _space_error(bag_dir: Path, exc: BaseException) -> BagError:
    if is_disk_full(exc):
        return BagError(f"cannot repair {bag_dir}: no space left on device (free space, or copy the bag to "
                        "another disk and repair the copy)")
    what = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
    return BagError(f"cannot repair {bag_dir}: {what}")


def repair_bag(path: str | Path) -> RepairResult:
    """Repair the bag at `path` in place (module docstring); BagError if it cannot."""
    bag_dir, storage_file = _storage_file(Path(path))
    storage = "mcap" if storage_file.suffix == ".mcap" else "sqlite3"
    if _reads_complete(bag_dir):
        return RepairResult(bag_dir, storage, repaired=False)
    try:
        if storage == "sqlite3":
            return _repair_sqlite3(bag_dir, storage_file)
        return _repair_mcap(bag_dir, storage_file)
    except (OSError, sqlite3.Error, BagStorageError) as exc:
        raise _space_error(bag_dir, exc) from None


# --- sqlite3 ----------------------------------------------------------------------------------
def _repair_sqlite3(bag_dir: Path, db: Path) -> RepairResult:
    old = _old_metadata(bag_dir)
    try:
        con = sqlite3.connect(f"file:{db}?mode=rw", uri=True)
    except sqlite3.Error as exc:
        raise BagError(f"bag file {db} is corrupt: cannot open it as an SQLite database: {exc}") from None
    try:
        try:
            check = con.execute("PRAGMA integrity_check").fetchone()[0]
            topics = con.execute("SELECT id, name, type, serialization_format, offered_qos_profiles, "
                                 "type_description_hash FROM topics ORDER BY id").fetchall()
        except sqlite3.DatabaseError as exc:
            if is_disk_full(exc):
                raise
            raise BagError(f"bag file {db} is corrupt: {exc}") from None
        if check != "ok":
            raise BagError(f"bag file {db} is corrupt: SQLite integrity check: {check}")
        con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        mode = con.execute("PRAGMA journal_mode=DELETE").fetchone()[0]
        if str(mode).lower() != "delete":
            raise BagError(f"cannot repair {bag_dir}: the write-ahead log could not be merged (journal mode {mode})")
        stats = {tid: (n, lo, hi) for tid, n, lo, hi in con.execute(
            "SELECT topic_id, count(*), min(timestamp), max(timestamp) FROM messages GROUP BY topic_id")}
        entries = []
        for tid, name, msgtype, fmt, qos_text, rihs01 in topics:
            qos = YAML(typ="safe").load(qos_text) if qos_text else []
            entries.append({"topic_metadata": {"name": name, "type": msgtype, "serialization_format": fmt,
                                               "offered_qos_profiles": qos or [],
                                               "type_description_hash": rihs01},
                            "message_count": stats.get(tid, (0,))[0]})
        count = sum(s[0] for s in stats.values())
        start = min((s[1] for s in stats.values()), default=0)
        duration = max((s[2] for s in stats.values()), default=0) - start if stats else 0
        custom = dict(old.get("custom_data") or {}) or {"archie_writer": "archie_bags.writer (rosbags)"}
        custom["archie_repair"] = "archie_bags.repair: metadata rebuilt from the database"
        info = {
            "version": 9, "storage_identifier": "sqlite3", "relative_file_paths": [db.name],
            "duration": {"nanoseconds": duration}, "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count, "topics_with_message_count": entries,
            "compression_format": "", "compression_mode": "",
            "files": [{"path": db.name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": custom, "ros_distro": "rosbags",
        }
        if con.execute("SELECT count(*) FROM metadata").fetchone()[0] == 0:
            con.execute("INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)", (9, _dump(info).strip()))
            con.commit()
    finally:
        con.close()
    _write_atomic(bag_dir / "metadata.yaml", _dump({"rosbag2_bagfile_information": info}))
    counts = {e["topic_metadata"]["name"]: e["message_count"] for e in entries}
    return RepairResult(bag_dir, "sqlite3", True, counts,
                        "write-ahead log merged into the database, metadata.yaml rebuilt")


# --- mcap ------------------------------------------------------------------------------------
def _rihs01(msgtype: str, msgdef: str, encoding: str, old_hashes: dict[str, str]) -> str:
    """The type hash: from the old metadata.yaml, the Jazzy typestore (+ archie_msgs), or the
    definition in the file; rosbag2's all-zero placeholder if none of them has it."""
    if old_hashes.get(msgtype):
        return old_hashes[msgtype]
    try:
        store = jazzy_typestore()
        if msgtype not in store.fielddefs:
            from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
            store = get_typestore(Stores.EMPTY)
            store.register(get_types_from_idl(msgdef) if encoding == "ros2idl"
                           else get_types_from_msg(msgdef, msgtype))
        return store.hash_rihs01(msgtype)
    except Exception:  # noqa: BLE001 - no usable definition
        return "RIHS01_" + "0" * 64


def _repair_mcap(bag_dir: Path, mcap_file: Path) -> RepairResult:
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from rosbags.rosbag2.metadata import parse_qos

    old = _old_metadata(bag_dir)
    old_hashes = {t["topic_metadata"]["type"]: t["topic_metadata"].get("type_description_hash", "")
                  for t in old.get("topics_with_message_count", []) or [] if isinstance(t, dict)}
    custom = dict(old.get("custom_data") or {})
    custom["archie_repair"] = f"archie_bags.repair: recovered from {mcap_file.name} with mcap's stream reader"
    staging = bag_dir / STAGING
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir()
    out_dir = staging / mcap_file.stem          # the writer names its file <dir name>.mcap
    schemas, channels, topic_of = {}, {}, {}
    skipped = 0
    stop = "the file ends after its last complete record"
    try:
        writer = BagWriter(out_dir, "mcap", custom_data=custom)
        with open(mcap_file, "rb") as fh:
            try:
                for rec in StreamReader(fh, record_size_limit=2**31).records:
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        channels[rec.id] = rec
                    elif isinstance(rec, Message):
                        topic = topic_of.get(rec.channel_id)
                        if topic is None:
                            topic = _register(writer, channels.get(rec.channel_id), schemas, old_hashes, parse_qos)
                            if topic is None:
                                skipped += 1
                                continue
                            topic_of[rec.channel_id] = topic
                        writer.write_raw(topic, rec.log_time, rec.data)
            except (BagWriteError, OSError):
                raise
            except Exception as exc:  # noqa: BLE001 - the damage: where the complete records end
                stop = f"reading stopped where the complete records end ({type(exc).__name__}: no summary, no footer)"
        counts = dict(writer.counts)
        if not writer.close():
            raise writer.failed or BagError(f"cannot repair {bag_dir}: writing the new file failed")
        kept = mcap_file.with_name(mcap_file.name + ".damaged")
        k = 1
        while kept.exists():
            kept, k = mcap_file.with_name(f"{mcap_file.name}.damaged{k}"), k + 1
        os.replace(mcap_file, kept)
        os.replace(out_dir / mcap_file.name, mcap_file)
        os.replace(out_dir / "metadata.yaml", bag_dir / "metadata.yaml")
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    note = f"{stop}; the damaged original is kept as {kept.name}"
    if skipped:
        note += f"; {skipped} messages of channels without a definition were left out"
    return RepairResult(bag_dir, "mcap", True, counts, note, kept)


def _register(writer: BagWriter, channel, schemas, old_hashes, parse_qos) -> str | None:
    """Register the channel's topic in the new bag; None if it cannot be (no channel record)."""
    if channel is None:
        return None
    schema = schemas.get(channel.schema_id)
    msgtype = schema.name if schema is not None else "unknown/msg/Unknown"
    msgdef = schema.data.decode("utf8", "replace") if schema is not None else ""
    encoding = schema.encoding if schema is not None else "ros2msg"
    if writer.has_topic(channel.topic):
        return channel.topic
    qos_text = channel.metadata.get("offered_qos_profiles", "")
    try:
        qos = parse_qos(YAML(typ="safe").load(qos_text)) if qos_text else []
    except Exception:  # noqa: BLE001 - unreadable QoS: store none (rosbag2 then uses defaults)
        qos = []
    writer.add_topic(channel.topic, msgtype, qos, msgdef=msgdef,
                     rihs01=_rihs01(msgtype, msgdef, encoding, old_hashes))
    return channel.topic
