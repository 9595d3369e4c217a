"""recorder_node: writes the suite's topics to a rosbag2 bag (rosbags, mcap or sqlite3).

Raw subscriptions (CDR bytes, nothing re-serialised) with the QoS of docs/interfaces.md and
keep-all reader history; each message is stamped with its receive time on the node's ROS clock
(sim time under use_sim_time), as `ros2 bag record` stamps it. SIGINT/SIGTERM or the end of the
run drains the pending messages and closes the bag complete (metadata.yaml written).

Crash safety: the storage is flushed at least every `flush_period_s` of wall time, so a SIGKILL
loses at most the messages of that last period (`archie_bag_info --repair` then makes the bag
readable). A full disk: one error line, the bag is finished as far as it goes, exit status
EXIT_DISK_FULL (3); another write failure: EXIT_WRITE_FAILED (4). Unusable parameters or an
output_dir that cannot be created: exit 2.
"""
from __future__ import annotations

import signal
import sys
import time
from datetime import datetime
from pathlib import Path

from archie_interfaces.parameters import Param
from archie_interfaces.stamps import split_ns
from archie_interfaces.topics import SUITE_TOPICS, message_class, parse_topic_spec, topic_qos

from .recording import Recorder
from .writer import STORAGES, BagStorageError, BagWriteError

EXIT_BAD_PARAMS, EXIT_DISK_FULL, EXIT_WRITE_FAILED = 2, 3, 4
_failure_exit: dict[str, int] = {}     # a storage failure found after the spin ended (drain, close)

SPEC = (
    Param("topics", list(SUITE_TOPICS), "topics to record: '/name' (suite topic) or '/name:pkg/msg/Type'",
          length=(1, 1000)),
    Param("output_dir", "", "bag directory to create (must not exist); empty = ./archie_bag_<date>_<time>"),
    Param("storage", "mcap", "storage plugin", choices=tuple(STORAGES)),
    Param("drain_timeout_s", 2.0, "at shutdown, wall seconds to keep taking pending messages", bounds=(0.0, 30.0)),
    Param("flush_period_s", 1.0, "wall seconds a received message waits at most before it is in the storage file "
          "(what a SIGKILL or a full disk can lose)", bounds=(0.05, 10.0)),
)


def _qos_time(duration):
    from rosbags.interfaces import QosTime
    ns = int(duration.nanoseconds)
    return QosTime(*split_ns(ns))


def offered_profiles(node, topic: str):
    """Offered QoS of the topic's publishers (rosbags Qos list) from discovery."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
    out = []
    for info in node.get_publishers_info_by_topic(topic):
        p = info.qos_profile
        out.append(Qos(QosHistory(int(p.history)), int(p.depth), QosReliability(int(p.reliability)),
                       QosDurability(int(p.durability)), _qos_time(p.deadline), _qos_time(p.lifespan),
                       QosLiveliness(int(p.liveliness)), _qos_time(p.liveliness_lease_duration),
                       bool(p.avoid_ros_namespace_conventions)))
    return out


def _make_node():
    from rclpy.clock import Clock, ClockType
    from rclpy.node import Node

    from archie_interfaces.parameters import declare
    from archie_interfaces.ros_common import MatchWatch, end_spin, executor_kind, lean_subscription, take_all

    class RecorderNode(Node):
        def __init__(self):
            super().__init__("recorder_node")
            try:
                p = declare(self, SPEC)
                topics = dict(parse_topic_spec(s) for s in p["topics"])
                classes = {t: message_class(m) for t, m in topics.items()}
                path = p["output_dir"] or datetime.now().strftime("archie_bag_%Y%m%d_%H%M%S")
                self.recorder = Recorder(Path(path), topics, p["storage"],
                                         offered_qos=lambda t: offered_profiles(self, t),
                                         flush_period_s=float(p["flush_period_s"]))
            except (ValueError, BagWriteError) as exc:
                self.get_logger().error(f"refusing to start: {exc}")
                full = isinstance(exc, BagStorageError) and exc.disk_full
                raise SystemExit(EXIT_DISK_FULL if full else EXIT_BAD_PARAMS) from None
            self.drain_timeout_s = float(p["drain_timeout_s"])
            self.bag_path = Path(path)
            self._closed = False
            clock = self.get_clock()
            # The EventsExecutor runs one callback per message in arrival order, fast enough for
            # bursts, so each message gets its own receive time. The SingleThreadedExecutor needs
            # one wait per message and falls behind a burst (the writers' keep-last history then
            # overwrites unread samples): there a callback also takes what is queued behind it.
            drain = executor_kind() == "single"

            def recorder_for(topic):
                def record(data):
                    try:
                        self.recorder.on_message(topic, clock.now().nanoseconds, data)
                        if drain:
                            self._record_queued(topic)
                    except BagStorageError as exc:
                        self._storage_failed(exc)
                return record

            self._subs = {topic: lean_subscription(self, cls, topic, recorder_for(topic),
                                                   topic_qos(topic).to_rclpy(keep_all=True), raw=True)
                          for topic, cls in classes.items()}
            self.match_watch = MatchWatch(self, self._subs.values())
            # wall-clock flushes (also under sim time, and while no message arrives)
            self._flush_timer = self.create_timer(self.recorder.flush_tick_s, self._poll_flush,
                                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
            # SIGINT/SIGTERM set exit_code: spin_node stops between two callbacks, so the rclpy
            # context stays valid for the drain in on_shutdown and no write is interrupted.
            self.exit_code = None
            signal.signal(signal.SIGINT, self._request_stop)
            signal.signal(signal.SIGTERM, self._request_stop)
            self.get_logger().info(f"recording {len(topics)} topics to {self.bag_path} ({p['storage']})")

        def _record_queued(self, topic: str) -> int:
            """Record every message queued on `topic`, each with its take time; returns how many."""
            clock, queued = self.get_clock(), take_all(self._subs[topic])
            for data in queued:
                self.recorder.on_message(topic, clock.now().nanoseconds, data)
            return len(queued)

        def _take_all(self) -> int:
            """Record every message still queued on any topic (after the executor stopped)."""
            return sum(self._record_queued(topic) for topic in self._subs)

        def _request_stop(self, *_):
            if self.exit_code is None:       # a storage failure keeps its exit status
                end_spin(self, 0)

        def _poll_flush(self):
            try:
                self.recorder.poll()
            except BagStorageError as exc:
                self._storage_failed(exc)

        def _storage_failed(self, exc: BagStorageError):
            """One error line, stop recording, end the run with the failure's exit status."""
            if self.exit_code not in (None, 0):
                return
            code = EXIT_DISK_FULL if exc.disk_full else EXIT_WRITE_FAILED
            w = self.recorder.writer
            self.get_logger().error(
                f"{exc}: recording stopped after {sum(w.counts.values())} messages in the bag "
                f"({w.lost_on_failure} not yet flushed were lost); closing {self.bag_path}, exit {code}")
            _failure_exit["code"] = code
            end_spin(self, code)

        def _drain(self):
            """Take what DDS still delivers after the stop, until 3 quiet polls or the timeout."""
            deadline = time.monotonic() + self.drain_timeout_s
            quiet = 0
            while time.monotonic() < deadline and quiet < 3 and self.recorder.writing:
                try:
                    quiet = quiet + 1 if self._take_all() == 0 else 0
                except BagStorageError as exc:
                    self._storage_failed(exc)
                    break
                except Exception:  # noqa: BLE001 - context already shut down
                    break
                time.sleep(0.05)

        def on_shutdown(self):
            if self._closed:
                return
            self._closed = True
            self._drain()
            counts = self.recorder.close()
            if self.recorder.writer.failed is not None:     # finishing the bag failed (disk full at close)
                self._storage_failed(self.recorder.writer.failed)
            summary = ", ".join(f"{t}: {n}" for t, n in sorted(counts.items()))
            rec = self.recorder
            # print as well as log: the rcl logger may already be gone at interpreter exit
            line = (f"closed bag {self.bag_path}: {sum(counts.values())} messages ({summary}); "
                    f"{rec.flushes} flushes, longest unflushed {rec.max_unflushed_s:.3f} s, "
                    f"flush_period_s {rec.flush_period_s:g}")
            if not rec.writer.complete:
                line += f"; NOT closed complete: run `archie_bag_info --repair {self.bag_path}`"
                if rec.writer.failed is not None and rec.writer.failed.disk_full:
                    line += " once there is space again, or on a copy elsewhere"
            try:
                self.get_logger().info(line)
            except Exception:
                pass
            print(f"[recorder_node] {line}", flush=True)

    return RecorderNode()


def main(args=None) -> None:
    from archie_interfaces.ros_common import spin_node
    code = spin_node(_make_node, args)
    sys.exit(code or _failure_exit.get("code", 0))


if __name__ == "__main__":
    main()
