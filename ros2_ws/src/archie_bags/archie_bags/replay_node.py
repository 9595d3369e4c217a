"""replay_node: republishes a bag's topics with their recorded timing, like `ros2 bag play`.

Parameters: bag_path, rate, start_offset_s, topics (empty: all), loop, publish_clock with
clock_rate_hz (/clock from the bag's time, so nodes under use_sim_time re-run against the
recording; the recorded /clock is then not replayed), start_delay_s / wait_for_subscribers
(let discovery finish first), exit_when_done. Each topic is published with its recorded QoS
(reliability, durability; /robot_description transient local) as the recorded CDR bytes.
"""
from __future__ import annotations

import sys
import threading
import time

from archie_interfaces import topics
from archie_interfaces.stamps import to_time_msg
from archie_interfaces.parameters import Param
from archie_interfaces.topics import message_class

from .reader import BagError, open_bag
from .replay import ReplayOptions, header_timed, leads_with_stamp, playback_time_ns, replay_topics, schedule

SPEC = (
    Param("bag_path", "", "bag directory to replay (mcap or sqlite3)"),
    Param("rate", 1.0, "playback speed factor", bounds=(0.0, 1000.0), exclusive=(True, False)),
    Param("start_offset_s", 0.0, "skip this many seconds of the bag's start", bounds=(0.0, None)),
    Param("topics", [""], "topics to replay; [''] or empty = every topic of the bag", type="str[]"),
    Param("loop", False, "start again at the end"),
    Param("timing", "receive", "'receive': recorded (receive) times, like ros2 bag play; 'header': header stamps "
                               "(tick times) for stamped messages, to re-run nodes against a lockstep recording",
          choices=("receive", "header")),
    Param("publish_clock", True, f"publish {topics.CLOCK.name} from the playback (bag) time"),
    Param("clock_rate_hz", 200.0, f"{topics.CLOCK.name} publication rate while playing (Hz)", bounds=(1.0, 10000.0)),
    Param("start_delay_s", 0.5, "wall seconds to wait before playing (discovery)", bounds=(0.0, 60.0)),
    Param("wait_for_subscribers", 0, "before playing, wait until every replayed topic has this many subscribers",
          bounds=(0, 100)),
    Param("wait_timeout_s", 10.0, "longest wait for subscribers (s)", bounds=(0.0, 3600.0)),
    Param("exit_when_done", True, "end the node when the bag is played (without loop)"),
)


def _make_node():
    from rclpy.clock import Clock, ClockType
    from rclpy.node import Node

    from archie_interfaces.parameters import declare
    from archie_interfaces.ros_common import end_spin

    class ReplayNode(Node):
        def __init__(self):
            super().__init__("replay_node")
            try:
                p = declare(self, SPEC)
                selected = tuple(t for t in p["topics"] if t)
                if not p["bag_path"]:
                    raise ValueError("parameter bag_path: empty (give the bag directory)")
                self.options = ReplayOptions(float(p["rate"]), float(p["start_offset_s"]), selected, bool(p["loop"]),
                                             bool(p["publish_clock"]), str(p["timing"])).validated()
                self.bag = open_bag(p["bag_path"])
                self.plan = replay_topics(self.bag.topics, self.options)
                if self.options.start_offset_s * 1e9 > self.bag.duration_ns:
                    raise ValueError(f"parameter start_offset_s: {self.options.start_offset_s} s is past the bag's "
                                     f"end ({self.bag.duration_ns * 1e-9:.3f} s)")
                classes = {t: message_class(m) for t, (m, _) in self.plan.items()}
            except (ValueError, BagError) as exc:
                self.get_logger().error(f"refusing to start: {exc}")
                raise SystemExit(2) from None
            self.pubs = {t: self.create_publisher(classes[t], t, q.to_rclpy()) for t, (_, q) in self.plan.items()}
            self.latched = {t for t, (_, q) in self.plan.items() if q.durability == "transient_local"}
            self.stamped = {t for t, (m, _) in self.plan.items() if leads_with_stamp(self.bag.typestore, m)}
            self.clock_pub = None
            if self.options.publish_clock:
                from rosgraph_msgs.msg import Clock as ClockMsg
                self._ClockMsg = ClockMsg
                self.clock_pub = self.create_publisher(ClockMsg, topics.CLOCK.name, topics.CLOCK.reader_qos())
            self.clock_period_s = 1.0 / float(p["clock_rate_hz"])
            self.start_delay_s = float(p["start_delay_s"])
            self.wait_subs = int(p["wait_for_subscribers"])
            self.wait_timeout_s = float(p["wait_timeout_s"])
            self.exit_when_done = bool(p["exit_when_done"])
            self.published = {t: 0 for t in self.pubs}
            self.loops = 0
            self.error = None
            self._stop = threading.Event()
            self._done = threading.Event()
            self._thread = threading.Thread(target=self._play, daemon=True)
            self._thread.start()
            self.create_timer(0.05, self._check_done, clock=Clock(clock_type=ClockType.STEADY_TIME))
            self.get_logger().info(
                f"replaying {len(self.pubs)} topics of {self.bag.path} at rate {self.options.rate}, offset "
                f"{self.options.start_offset_s} s{', loop' if self.options.loop else ''}"
                f"{', ' + topics.CLOCK.name + ' from bag time' if self.clock_pub else ''}")

        def _publish_clock(self, ns: int):
            self.clock_pub.publish(self._ClockMsg(clock=to_time_msg(ns)))

        def _sleep_until(self, wall_target: float, t0_wall: float, start_ns: int, next_ns: int | None):
            """Sleep until wall_target, publishing /clock from the playback time meanwhile."""
            while not self._stop.is_set():
                now = time.monotonic()
                if self.clock_pub is not None and now - self._last_clock_wall >= self.clock_period_s:
                    p_ns = playback_time_ns(start_ns, self.options, now - t0_wall)
                    if next_ns is not None:
                        p_ns = min(p_ns, next_ns)
                    if p_ns > self._last_clock_ns:
                        self._publish_clock(p_ns)
                        self._last_clock_ns = p_ns
                    self._last_clock_wall = now
                left = wall_target - now
                if left <= 0:
                    return
                time.sleep(min(left, self.clock_period_s, 0.05))

        def _wait_for_subscribers(self):
            deadline = time.monotonic() + self.wait_timeout_s
            while self.wait_subs and not self._stop.is_set():
                short = [t for t, pub in self.pubs.items() if pub.get_subscription_count() < self.wait_subs]
                if not short:
                    return
                if time.monotonic() > deadline:
                    self.get_logger().warning(f"playing without {self.wait_subs} subscriber(s) on: {', '.join(short)}")
                    return
                time.sleep(0.05)

        def _play(self):
            try:
                time.sleep(self.start_delay_s)
                self._wait_for_subscribers()
                start_ns = self.bag.start_ns
                while not self._stop.is_set():
                    t0_wall = time.monotonic()
                    self._last_clock_wall = -1e9
                    self._last_clock_ns = -1
                    msgs = ((t, tm, d) for t, _, tm, d in self.bag.raw_messages(list(self.pubs)))
                    if self.options.timing == "header":
                        msgs = header_timed(msgs, self.stamped)
                        start_ns = min(self.bag.start_ns, msgs[0][1]) if msgs else self.bag.start_ns
                    for item in schedule(msgs, start_ns, self.options, self.latched):
                        self._sleep_until(t0_wall + item.wall_offset_s, t0_wall, start_ns, item.bag_time_ns)
                        if self._stop.is_set():
                            break
                        if self.clock_pub is not None and item.bag_time_ns > self._last_clock_ns:
                            self._publish_clock(item.bag_time_ns)
                            self._last_clock_ns = item.bag_time_ns
                            self._last_clock_wall = time.monotonic()
                        self.pubs[item.topic].publish(item.data)
                        self.published[item.topic] += 1
                    self.loops += 1
                    if not self.options.loop:
                        break
            except BagError as exc:
                self.error = str(exc)
            except Exception as exc:  # context shut down while publishing, etc.
                if not self._stop.is_set():
                    self.error = f"replay failed: {exc}"
            finally:
                self._done.set()

        def _check_done(self):
            if self._done.is_set() and (self.exit_when_done or self.error):
                end_spin(self, 1 if self.error else 0)  # spin_node stops

        def on_shutdown(self):
            self._stop.set()
            self._thread.join(5)
            total = sum(self.published.values())
            line = (f"replayed {total} messages in {self.loops} pass(es) "
                    f"({', '.join(f'{t}: {n}' for t, n in sorted(self.published.items()))})")
            if self.error:
                line = f"error: {self.error}; " + line
            print(f"[replay_node] {line}", flush=True)
            self.bag.close()

    return ReplayNode()


def main(args=None) -> None:
    from archie_interfaces.ros_common import spin_node
    sys.exit(spin_node(_make_node, args))


if __name__ == "__main__":
    main()
