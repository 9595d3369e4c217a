"""Live side of the walk command: waits until the nodes are discovered, then follows the run
over DDS, independently of the recorder, and on SIGINT writes what it saw to JSON: the last
/sim/status values (they carry the pelvis position at tick 0 and now, so the distance walked
needs no 200 Hz odometry subscription) and how many status messages arrived.
The walk command compares these live numbers with the analysis of the bag.

    python -m archie_bringup.walk_monitor --ready FILE --out FILE --wait [pub:]TOPIC=N [...]
                                          [--liveness-fd FD --clock-gap S]

`TOPIC=N` waits for N subscribers of TOPIC, `pub:TOPIC=N` for N publishers.

The monitor is the walk's start gate: it subscribes to /sim/status only once every wait holds
(and writes the ready file then), and the simulator, started at the same time as every other
node, waits for that subscription (its start_status_subscribers) before tick 0.

Topic liveness (--liveness-fd): the monitor also reads the per-tick topics /clock,
/gait/reference, /archie/joint_command and /tf (archie_bringup.supervisor.LIVENESS_TOPICS)
with best-effort keep-last-1 readers of a second node that no executor spins: every 0.05 s it
takes the newest sample of each (raw CDR; only the header stamp is read), so the per-message
cost stays in DDS. A `TopicLiveness` judges who owes a message; its report goes as one JSON
line every 0.05 s to the pipe FD (non-blocking: a full pipe skips a report), where archie_walk's
supervisor reads it.
"""
from __future__ import annotations

import argparse
import json
import os
import struct
import sys
import time
from pathlib import Path

from archie_interfaces import topics
from archie_interfaces.ros_common import spin_node, subscription_for
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from .supervisor import LIVENESS_TOPICS, TopicLiveness

LIVENESS_PERIOD_S = 0.05


def cdr_stamp_ns(data: bytes, stream: str) -> int | None:
    """The header stamp (ns) of a serialized message of a liveness stream: the first field of
    Clock, JointState and GaitReference is the time (sec int32, nanosec uint32); a TFMessage
    starts with the sequence length, then the first transform's header. None if too short."""
    offset = 8 if stream == "tf" else 4
    if len(data) < offset + 8:
        return None
    endian = "<" if data[1] == 1 else ">"
    if stream == "tf" and struct.unpack_from(endian + "I", data, 4)[0] == 0:
        return None
    sec, nanosec = struct.unpack_from(endian + "iI", data, offset)
    return sec * 1_000_000_000 + nanosec


class WalkMonitor(Node):
    def __init__(self, ready: Path, out: Path, wait: dict[str, int], timeout_s: float,
                 liveness_fd: int | None = None, clock_gap_s: float = 0.6):
        super().__init__("archie_walk_monitor")
        self.ready, self.out, self.wait = ready, out, wait
        self.deadline = time.monotonic() + timeout_s
        self.status: dict[str, str] = {}
        self.counts = {topics.SIM_STATUS.name: 0}
        self._sub_status = None
        self._timer = self.create_timer(0.02, self._check_graph)
        self.liveness = TopicLiveness(clock_gap_s)
        self.liveness_fd = liveness_fd
        self._taker = None
        if liveness_fd is not None:
            self._start_liveness()
        self._check_graph()

    def _start_liveness(self):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from archie_interfaces.ros_common import lean_subscription
        import rclpy
        # a node of its own that no executor spins: its readers only fill DDS's keep-last-1 caches
        self._taker = rclpy.create_node("archie_walk_liveness", context=self.context)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)
        self._liveness_subs = {stream: lean_subscription(self._taker, t.msg_class(), t.name, lambda _m: None, qos,
                                                         raw=True)
                               for stream, t in LIVENESS_TOPICS.items()}
        self._liveness_timer = self.create_timer(LIVENESS_PERIOD_S, self._liveness_tick)

    def _liveness_tick(self):
        now = time.monotonic()
        for stream, sub in self._liveness_subs.items():
            try:
                with sub.handle:
                    got = sub.handle.take_message(sub.msg_type, True)
            except Exception:  # noqa: BLE001 - shutting down
                return
            if got is not None:
                stamp = cdr_stamp_ns(got[0], stream)
                if stamp is not None:
                    self.liveness.saw(stream, stamp, now)
        if self.liveness_fd is None:
            return
        line = (json.dumps(self.liveness.report(now)) + "\n").encode()
        try:
            os.write(self.liveness_fd, line)
        except BlockingIOError:  # archie_walk is not reading just now: the next report will do
            pass
        except OSError:  # archie_walk is gone
            self.liveness_fd = None

    def _check_graph(self):
        missing = {t: n for t, n in self.wait.items()
                   if (self.count_publishers(t[4:]) if t.startswith("pub:") else self.count_subscribers(t)) < n}
        if not missing:
            # the gate opens: the simulator's tick 0 waits for this subscription to match
            self._sub_status = subscription_for(self, topics.SIM_STATUS, self._status)
            self.ready.write_text("ready\n")
            self._timer.cancel()
        elif time.monotonic() > self.deadline:
            self.get_logger().error(f"nodes not discovered in time, still missing subscribers: {missing}")
            self.ready.write_text(f"timeout {missing}\n")
            self._timer.cancel()

    def _status(self, msg: DiagnosticArray):
        self.counts[topics.SIM_STATUS.name] += 1
        for st in msg.status:
            self.status.update({kv.key: kv.value for kv in st.values})
        if self.status.get("run_finished") == "true":
            self.liveness.finished = True  # the simulator's last tick: nobody owes anything now

    def _pelvis(self, prefix: str):
        try:
            return [float(self.status[f"{prefix}{axis}_m"]) for axis in "xyz"]
        except (KeyError, ValueError):
            return None

    def on_shutdown(self):
        first, last = self._pelvis("pelvis_start_"), self._pelvis("pelvis_")
        live = {"pelvis_first_m": first, "pelvis_last_m": last,
                "distance_walked_m": (last[0] - first[0]) if first and last else None,
                "status": self.status, "message_counts": self.counts}
        try:
            self.out.write_text(json.dumps(live, indent=2))
        except OSError as exc:  # a full disk: say so in one line, archie_walk reports the rest
            print(f"walk_monitor: cannot write {self.out}: {exc.strerror or exc}", file=sys.stderr, flush=True)
            try:
                self.out.unlink()  # no truncated JSON
            except OSError:
                pass
        if self._taker is not None:
            self._taker.destroy_node()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="follow an Archie walk live")
    ap.add_argument("--ready", type=Path, required=True, help="file written once the nodes are discovered")
    ap.add_argument("--out", type=Path, required=True, help="JSON written on SIGINT")
    ap.add_argument("--wait", nargs="*", default=[],
                    help="TOPIC=N: wait for N subscribers of TOPIC; pub:TOPIC=N: for N publishers")
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--liveness-fd", type=int, default=None,
                    help="write topic-liveness reports (JSON lines) to this inherited pipe")
    ap.add_argument("--clock-gap", type=float, default=0.6,
                    help=f"the simulator is silent after this long without any {topics.CLOCK.name} message (wall s)")
    a, ros_args = ap.parse_known_args(argv)
    wait = {t: int(n) for t, n in (w.rsplit("=", 1) for w in a.wait)}
    if a.liveness_fd is not None:
        os.set_blocking(a.liveness_fd, False)
    return spin_node(lambda: WalkMonitor(a.ready, a.out, wait, a.timeout, a.liveness_fd, a.clock_gap),
                     args=[sys.argv[0]] + ros_args)


if __name__ == "__main__":
    from archie_bringup.lean_imports import lean_rosidl_generator_py
    lean_rosidl_generator_py()  # without the message code generator's imports (0.06-0.12 s)
    code = main()  # live.json is written (on_shutdown) and rclpy shut down by now
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code or 0)  # without the interpreter's teardown of rclpy & co. (0.2 s; archie_bringup.node_exec)
