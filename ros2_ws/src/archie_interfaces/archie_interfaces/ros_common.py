"""Small rclpy helpers shared by all Archie nodes (the only module here importing rclpy).

- `reorder_joints`: validate a (names, values) pair against the model joint order.
- `spin_node`, `make_executor`, `end_spin`: init, spin (rclpy's EventsExecutor where
  available), clean shutdown on SIGINT/SIGTERM or when the node calls `end_spin`; `--help`
  prints the node's parameter table; a bad command line or params file is one line, exit 2.
- `RateLimitedLog`: at most one log line per field per period, with the count suppressed.
- `publisher_for`, `subscription_for`: endpoints of a contract topic (archie_interfaces.topics).
- `lean_publisher`, `lean_subscription`, `MatchWatch`: per-tick endpoints without rclpy's
  default QoS-event handlers (each adds a waitable that every executor wait rebuilds: a large
  share of a node's CPU at 200 Hz), and a 1 Hz check that warns instead when a discovered
  endpoint did not match (incompatible QoS or type), which is what those handlers reported.
"""
from __future__ import annotations

import math
import os
import re
import signal
import sys
import tempfile
import time
from typing import TYPE_CHECKING, Any, Callable, Iterable, Sequence

if TYPE_CHECKING:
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
    import numpy as np  # here: the live monitor, which reorders nothing, starts without numpy (0.1 s)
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
    import numpy as np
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


EXIT_BAD_ARGS = 2


class RateLimitedLog:
    """At most one line per `key` (the offending field) every `period_s` (steady time); the
    next line after a quiet period says how many were suppressed. `log` is a logger method
    (node.get_logger().warning)."""

    def __init__(self, log: Callable[[str], Any], period_s: float = 1.0):
        self.log, self.period_s = log, period_s
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}
        self.count = 0  # every report, logged or suppressed

    def __call__(self, key: str, text: str) -> bool:
        """Log `text` for `key` unless one was logged less than period_s ago; True if logged."""
        self.count += 1
        now = time.monotonic()
        last = self._last.get(key)
        if last is not None and now - last < self.period_s:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return False
        n = self._suppressed.pop(key, 0)
        self._last[key] = now
        self.log(text + (f" ({n} more like it suppressed in the last {now - last:.1f} s)" if n else ""))
        return True


def _program(args) -> str:
    return os.path.basename(str(args[0])) if args else "node"


def _spec_of(factory) -> Any:
    """The parameter spec of the node `factory` makes: the SPEC of its module (None if none)."""
    module = sys.modules.get(getattr(factory, "__module__", "") or "")
    return getattr(module, "SPEC", None)


def _wants_help(args) -> bool:
    """-h/--help before any --ros-args (ROS arguments never use them)."""
    for a in list(args)[1:]:
        if a == "--ros-args":
            return False
        if a in ("-h", "--help"):
            return True
    return False


def _clean_rcl_message(text: str) -> str:
    """One line from an rcl error: without the source locations and rclpy's prefix."""
    text = text.replace("failed to initialize rcl: ", "")
    text = re.sub(r",? at /[^,]*:\d+", "", text)
    return " ".join(text.split())


def _rclpy_init(args, program: str) -> None:
    """rclpy.init with rcl's own error lines held back: on a bad command line or params file one
    line naming the problem and SystemExit(2), no traceback."""
    import rclpy
    for i, a in enumerate(args):  # a params file that is not there: say so plainly
        if a == "--params-file" and i + 1 < len(args) and not os.path.isfile(args[i + 1]):
            print(f"{program}: error: params file {args[i + 1]}: not found (or not a file)", file=sys.stderr)
            raise SystemExit(EXIT_BAD_ARGS)
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        error = None
        try:
            rclpy.init(args=args)
        except Exception as exc:  # noqa: BLE001 - RCLError, UnknownROSArgsError, ... : reported as one line
            error = exc
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        if error is None:
            held.seek(0)
            text = held.read()
            if text:
                sys.stderr.buffer.write(text)
                sys.stderr.flush()
            return
    if type(error).__name__ == "UnknownROSArgsError":
        msg = f"unknown ROS argument(s) {error}"
    else:
        msg = _clean_rcl_message(str(error))
    print(f"{program}: error: {msg}", file=sys.stderr)
    raise SystemExit(EXIT_BAD_ARGS)


def print_help(program: str, spec, doc: str | None = None) -> None:
    """The node's usage and parameter table (parameters.describe)."""
    from .parameters import describe
    print(f"usage: {program} [--ros-args [-p NAME:=VALUE ...] [--params-file FILE] ...]")
    if doc:
        print("\n" + doc.strip().split("\n\n")[0])
    if spec:
        print("\nparameters (-p NAME:=VALUE or a params file; unknown names are refused):\n")
        print(describe(spec), end="")
    print("\nexit status 2: bad command line, params file or parameter value")


def spin_node(factory: Callable[[], Any], args=None, spec=None) -> int:
    """Create the node with `factory`, spin until SIGINT/SIGTERM or until the node ends the
    run with `end_spin(node, code)` (sets its `exit_code`, the process's exit status), shut
    down cleanly.

    `-h`/`--help` prints the parameters of `spec` (default: the SPEC of the factory's module)
    and returns 0 before anything starts (no rclpy.init). A bad command line or params file
    (rclpy.init fails) prints one line and returns 2.

    A node ends the run with end_spin, not by raising from a callback: the
    EventsExecutor logs an exception raised in a callback and goes on. The node may define
    `on_shutdown()` (called before destroy, e.g. to close a bag).
    """
    args = list(args if args is not None else sys.argv)
    program = _program(args)
    if spec is None:
        spec = _spec_of(factory)
    if _wants_help(args):
        module = sys.modules.get(getattr(factory, "__module__", "") or "")
        print_help(program, spec, getattr(module, "__doc__", None))
        return 0
    try:
        _rclpy_init(args, program)
    except SystemExit as exc:
        return int(exc.code or 0)
    import rclpy
    from rclpy.executors import ExternalShutdownException
    signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    node = None
    code = 0
    try:
        try:
            executor = make_executor()
            node = factory()
        except ValueError as exc:  # a parameter of the wrong type or out of range
            print(f"{program}: refusing to start: {exc}", file=sys.stderr)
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
