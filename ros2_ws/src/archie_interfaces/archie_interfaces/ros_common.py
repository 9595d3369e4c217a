"""Small rclpy helpers shared by all Archie nodes (the only module here importing rclpy).

- `reorder_joints`: validate a (names, values) pair against the model joint order.
- `spin_node`, `make_executor`, `end_spin`: init, spin (rclpy's EventsExecutor where
  available), clean shutdown on SIGINT/SIGTERM or when the node calls `end_spin`.
- `publisher_for`, `subscription_for`: endpoints of a contract topic (archie_interfaces.topics).
- `lean_publisher`, `lean_subscription`, `MatchWatch`: per-tick endpoints without rclpy's
  default QoS-event handlers (each adds a waitable that every executor wait rebuilds: a large
  share of a node's CPU at 200 Hz), and a 1 Hz check that warns instead when a discovered
  endpoint did not match (incompatible QoS or type), which is what those handlers reported.
"""
from __future__ import annotations

import math
import signal
import sys
from typing import Any, Callable, Iterable, Sequence

import numpy as np



def lean_publisher(node, msg_type, topic: str, qos):
    """create_publisher without the default QoS-event handlers (see MatchWatch)."""
    from rclpy.event_handler import PublisherEventCallbacks
    return node.create_publisher(msg_type, topic, qos,
                                 event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))


def lean_subscription(node, msg_type, topic: str, callback, qos, raw: bool = False, callback_group=None):
    """create_subscription without the default QoS-event handlers (see MatchWatch)."""
    from rclpy.event_handler import SubscriptionEventCallbacks
    return node.create_subscription(msg_type, topic, callback, qos, raw=raw, callback_group=callback_group,
                                    event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))


def publisher_for(node, topic):
    """Lean publisher of a contract topic (archie_interfaces.topics): its type and offered QoS."""
    return lean_publisher(node, topic.msg_class(), topic.name, topic.publisher_qos())


def subscription_for(node, topic, callback, raw: bool = False, qos=None):
    """Lean subscription of a contract topic: its type and a control node's reader QoS
    (`topic.reader_qos()`) unless `qos` is given."""
    return lean_subscription(node, topic.msg_class(), topic.name, callback,
                             qos if qos is not None else topic.reader_qos(), raw=raw)


def take_all(subscription, limit: int = 1000) -> list:
    """Every message waiting in `subscription` (at most `limit`), oldest first; raw bytes for a
    raw subscription. For use while no executor spins the node (the recorder's drain at exit)."""
    out = []
    with subscription.handle:
        for _ in range(limit):
            info = subscription.handle.take_message(subscription.msg_type, subscription.raw)
            if info is None:
                break
            out.append(info[0])
    return out


class MatchWatch:
    """Warns (once per topic and count) when `node` discovers more publishers of a topic it
    subscribes, or more subscribers of a topic it publishes, than its endpoint matched: an
    incompatible QoS or message type, reported by the graph instead of per-endpoint event
    handlers. Checks every `period_s` of wall (steady) time."""

    def __init__(self, node, endpoints: Iterable[Any], period_s: float = 1.0):
        from rclpy.clock import Clock, ClockType
        self.node, self.endpoints, self._warned = node, list(endpoints), {}
        node.create_timer(period_s, self.check, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def unmatched(self) -> dict[str, tuple[int, int]]:
        """{topic: (discovered, matched)} for endpoints with unmatched peers."""
        out = {}
        for ep in self.endpoints:
            if hasattr(ep, "get_subscription_count"):  # a publisher: its subscribers
                found, matched = self.node.count_subscribers(ep.topic_name), ep.get_subscription_count()
            else:
                found, matched = self.node.count_publishers(ep.topic_name), ep.get_publisher_count()
            if found > matched:
                out[ep.topic_name] = (found, matched)
        return out

    def check(self) -> None:
        for topic, (found, matched) in self.unmatched().items():
            if self._warned.get(topic) != (found, matched):
                self._warned[topic] = (found, matched)
                self.node.get_logger().warning(
                    f"{topic}: {found} peer endpoint(s) discovered, {matched} matched: incompatible QoS or "
                    f"message type (docs/interfaces.md gives each topic's QoS)")


def reorder_joints(names: Sequence[str], values: Sequence[float], expected: Sequence[str],
                   field: str = "position") -> np.ndarray:
    """Values of `field` in the `expected` joint order. Raises ValueError on bad input
    (wrong count, unknown or duplicate names, NaN/inf)."""
    names = list(names)
    if len(values) != len(names):
        raise ValueError(f"{field}: {len(values)} values for {len(names)} joint names")
    if names == list(expected):  # already in model order (every Archie node sends it so): no lookup
        return _finite(np.array(values, dtype=float), expected, field)
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate joint names in {names}")
    unknown = sorted(set(names) - set(expected))
    missing = sorted(set(expected) - set(names))
    if unknown or missing:
        raise ValueError(f"joint names do not match the model: unknown {unknown}, missing {missing}")
    index = {n: i for i, n in enumerate(names)}
    return _finite(np.array([float(values[index[n]]) for n in expected]), expected, field)


def _finite(out: np.ndarray, names: Sequence[str], field: str) -> np.ndarray:
    if not np.isfinite(out).all():
        bad = [n for n, v in zip(names, out) if not math.isfinite(v)]
        raise ValueError(f"{field}: non-finite value for {bad}")
    return out




def _raise_keyboard_interrupt(*_):
    raise KeyboardInterrupt


def executor_kind() -> str:
    """'events' (rclpy's EventsExecutor: C++ event queue, no wait set rebuilt per callback, about
    25 % less CPU per node in the lockstep walk, scripts/bench_walk.py) where this rclpy has it,
    else 'single' (SingleThreadedExecutor). ARCHIE_EXECUTOR=single forces the latter (for
    comparison); ARCHIE_EXECUTOR=events insists on the former. Both run callbacks one at a
    time, in arrival order."""
    import os
    choice = os.environ.get("ARCHIE_EXECUTOR", "")
    if choice not in ("", "events", "single"):
        raise ValueError(f"ARCHIE_EXECUTOR={choice!r}: expected 'events' or 'single'")
    if choice == "single":
        return "single"
    try:
        from rclpy.experimental import EventsExecutor  # noqa: F401
    except ImportError:
        if choice == "events":
            raise ValueError("ARCHIE_EXECUTOR=events: this rclpy has no rclpy.experimental.EventsExecutor") from None
        return "single"
    return "events"


def make_executor(context=None):
    """The executor of every Archie node process (see executor_kind)."""
    if executor_kind() == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor(context=context)


def end_spin(node, code: int) -> None:
    """End the node's process with exit status `code`: spin_node stops after this callback."""
    node.exit_code = code
    until = getattr(node, "_archie_spin_until", None)
    if until is not None and not until.done():
        until.set_result(code)


def spin_node(factory: Callable[[], Any], args=None) -> int:
    """Create the node with `factory`, spin until SIGINT/SIGTERM or until the node ends the
    run with `end_spin(node, code)` (sets its `exit_code`, the process's exit status), shut
    down cleanly.

    A node ends the run with end_spin, not by raising from a callback: the
    EventsExecutor logs an exception raised in a callback and goes on. The node may define
    `on_shutdown()` (called before destroy, e.g. to close a bag).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    rclpy.init(args=args if args is not None else sys.argv)
    signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    node = None
    code = 0
    try:
        try:
            executor = make_executor()
            node = factory()
        except ValueError as exc:  # a parameter of the wrong type or out of range
            print(f"refusing to start: {exc}", file=sys.stderr)
            raise SystemExit(2) from None
        executor.add_node(node)
        from rclpy.task import Future
        # The executor runs callbacks until the node ends the run (end_spin) or for at most
        # 0.1 s: then Python signal handlers (SIGTERM, the recorder's SIGINT) that arrived
        # while no callback ran get their turn, and exit_code is checked. Not spin_once per
        # callback: the Python loop around it cost the recorder 16 % of its CPU. A new future
        # per slice: the SingleThreadedExecutor adds a done-callback to it per call.
        while rclpy.ok() and getattr(node, "exit_code", None) is None:
            node._archie_spin_until = until = Future()  # end_spin completes it
            executor.spin_until_future_complete(until, timeout_sec=0.1)
        code = int(getattr(node, "exit_code", None) or 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:  # a constructor refusing to start
        code = int(exc.code or 0)
    finally:
        if node is not None:
            hook = getattr(node, "on_shutdown", None)
            if hook is not None:
                hook()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code
