"""ROS-free rosbag2 writer core (rosbags): version-9 metadata, mcap (default) or sqlite3.

Each topic is registered once with its message type, the ROS 2 Jazzy message definition
and type description hash (RIHS01, from the rosbags Jazzy typestore) and its offered QoS,
so `ros2 bag info` / `ros2 bag play` on Jazzy accept the bag. Messages are written as the
CDR bytes received (no re-serialisation) or serialised here from rosbags message objects.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from rosbags.interfaces import Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from archie_interfaces.gait_reference import register_archie_types
from archie_interfaces.qos import TopicQos
from archie_interfaces.topics import topic_qos

STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
_TYPESTORE = None


class BagWriteError(RuntimeError):
    """The bag cannot be written (path exists, unknown type, closed bag ...)."""


def jazzy_typestore():
    """The rosbags typestore of ROS 2 Jazzy plus the suite's own types (archie_msgs), built
    once per process."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = register_archie_types(get_typestore(Stores.ROS2_JAZZY))
    return _TYPESTORE


class BagWriter:
    """Write one rosbag2 bag directory. Use as a context manager or call close()."""

    def __init__(self, path: str | Path, storage: str = "mcap"):
        if storage not in STORAGES:
            raise BagWriteError(f"storage {storage!r} unknown; use one of {sorted(STORAGES)}")
        self.path = Path(path)
        if self.path.exists():
            raise BagWriteError(f"bag path {self.path} exists already; not overwriting")
        self.storage = storage
        self.typestore = jazzy_typestore()
        self._writer = Writer(self.path, version=9, storage_plugin=STORAGES[storage])
        # a non-empty custom_data map: rosbag2 (yaml-cpp) decodes custom_data as a map, and the
        # rosbags default for none is `custom_data: null`
        self._writer.set_custom_data("archie_writer", "archie_bags.writer (rosbags)")
        self._writer.open()
        self._connections: dict[str, Any] = {}
        self.counts: dict[str, int] = {}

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
        if self._writer is None:
            raise BagWriteError("bag is closed")
        if topic in self._connections:
            raise BagWriteError(f"topic {topic} registered twice")
        if qos is None:
            qos = topic_qos(topic)
        profiles = [qos.to_rosbags()] if isinstance(qos, TopicQos) else list(qos)
        if msgdef is None and msgtype not in self.typestore.fielddefs:
            raise BagWriteError(f"message type {msgtype} of topic {topic} is not a ROS 2 Jazzy or archie_msgs type")
        kwargs = {"msgdef": msgdef, "rihs01": rihs01} if msgdef is not None else {"typestore": self.typestore}
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, serialization_format="cdr", offered_qos_profiles=profiles, **kwargs)
        self.counts[topic] = 0

    def write_raw(self, topic: str, timestamp_ns: int, cdr: bytes | memoryview) -> None:
        """Write CDR bytes received for `topic` at `timestamp_ns` (bag time, ns)."""
        if self._writer is None:
            raise BagWriteError("bag is closed")
        conn = self._connections.get(topic)
        if conn is None:
            raise BagWriteError(f"topic {topic} not registered")
        self._writer.write(conn, int(timestamp_ns), cdr)
        self.counts[topic] += 1

    def write_msg(self, topic: str, timestamp_ns: int, msg: Any) -> None:
        """Serialise a rosbags message object (typestore.types[...]) and write it."""
        conn = self._connections.get(topic)
        if conn is None:
            raise BagWriteError(f"topic {topic} not registered")
        self.write_raw(topic, timestamp_ns, self.typestore.serialize_cdr(msg, conn.msgtype))

    def close(self) -> None:
        """Finish the storage file and write metadata.yaml (idempotent)."""
        if self._writer is not None:
            writer, self._writer = self._writer, None
            writer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
