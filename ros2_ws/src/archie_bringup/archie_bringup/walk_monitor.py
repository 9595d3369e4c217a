"""Live side of the walk command: waits until the nodes are discovered, then follows the run
over DDS, independently of the recorder, and on SIGINT writes what it saw to JSON: the last
/sim/status values (they carry the pelvis position at tick 0 and now, so the distance walked
needs no 200 Hz odometry subscription) and how many status messages arrived.
The walk command compares these live numbers with the analysis of the bag.

    python -m archie_bringup.walk_monitor --ready FILE --out FILE --wait [pub:]TOPIC=N [...]

`TOPIC=N` waits for N subscribers of TOPIC, `pub:TOPIC=N` for N publishers.

The monitor is the walk's start gate: it subscribes to /sim/status only once every wait holds
(and writes the ready file then), and the simulator, started at the same time as every other
node, waits for that subscription (its start_status_subscribers) before tick 0.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from archie_interfaces import topics
from archie_interfaces.ros_common import spin_node, subscription_for
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node


class WalkMonitor(Node):
    def __init__(self, ready: Path, out: Path, wait: dict[str, int], timeout_s: float):
        super().__init__("archie_walk_monitor")
        self.ready, self.out, self.wait = ready, out, wait
        self.deadline = time.monotonic() + timeout_s
        self.status: dict[str, str] = {}
        self.counts = {topics.SIM_STATUS.name: 0}
        self._sub_status = None
        self._timer = self.create_timer(0.02, self._check_graph)
        self._check_graph()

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
        self.out.write_text(json.dumps(live, indent=2))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="follow an Archie walk live")
    ap.add_argument("--ready", type=Path, required=True, help="file written once the nodes are discovered")
    ap.add_argument("--out", type=Path, required=True, help="JSON written on SIGINT")
    ap.add_argument("--wait", nargs="*", default=[],
                    help="TOPIC=N: wait for N subscribers of TOPIC; pub:TOPIC=N: for N publishers")
    ap.add_argument("--timeout", type=float, default=60.0)
    a, ros_args = ap.parse_known_args(argv)
    wait = {t: int(n) for t, n in (w.rsplit("=", 1) for w in a.wait)}
    return spin_node(lambda: WalkMonitor(a.ready, a.out, wait, a.timeout), args=[sys.argv[0]] + ros_args)


if __name__ == "__main__":
    sys.exit(main())
