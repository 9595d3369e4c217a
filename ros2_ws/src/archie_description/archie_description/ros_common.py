"""Small rclpy helpers shared by all Archie nodes (the only module here importing rclpy).

- `declare_from_spec`: declare parameters with descriptions and defaults, typed like the defaults.
- `reorder_joints`: validate a (names, values) pair against the model joint order.
- `spin_node`: init, spin, clean shutdown on SIGINT/SIGTERM.
- `stream_qos`, `clock_qos`, `latched_qos`: the QoS of docs/interfaces.md, defined once.
"""
from __future__ import annotations

import math
import signal
import sys
from typing import Any, Callable, Iterable, Sequence

import numpy as np


def stream_qos():
    """Recorded / lock-stepped streams: reliable, volatile, keep_last 100 (docs/interfaces.md)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                      history=HistoryPolicy.KEEP_LAST, depth=100)


def clock_qos():
    """/clock: reliable, volatile, keep_last 10 (rclpy's time source subscribes best effort)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                      history=HistoryPolicy.KEEP_LAST, depth=10)


def latched_qos():
    """Latched topics (/robot_description, /gait/walk_state): reliable, transient local, depth 1."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                      history=HistoryPolicy.KEEP_LAST, depth=1)


def declare_from_spec(node, spec: Iterable[tuple[str, Any, str]]) -> dict[str, Any]:
    """Declare (name, default, description) parameters; return their values, typed as the default.

    Values come from the parameter file given with --ros-args --params-file, else defaults.
    An integer given for a float parameter is accepted (1 -> 1.0); any other type mismatch
    raises ValueError naming the parameter (spin_node turns it into a refusal to start).
    The parameters are read once at start: later `ros2 param set` calls are rejected with a
    reason instead of being silently ignored.
    """
    from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
    values = {}
    for name, default, description in spec:
        node.declare_parameter(name, default, ParameterDescriptor(description=description, dynamic_typing=True))
        values[name] = _typed_like(name, node.get_parameter(name).value, default)
    names = set(values)

    def reject_runtime_changes(params):
        changed = sorted(p.name for p in params if p.name in names)
        if changed:
            return SetParametersResult(successful=False,
                                       reason=f"{', '.join(changed)}: read at start only; restart the node to change")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(reject_runtime_changes)
    return values


def _typed_like(name: str, value: Any, default: Any) -> Any:
    """`value` converted to the type of `default` where that loses nothing, else ValueError."""
    if isinstance(default, bool) or default is None:
        if default is not None and not isinstance(value, bool):
            raise ValueError(f"parameter {name}: expected true/false, got {value!r}")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"parameter {name}: expected a number, got {value!r}")
        return float(value)
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"parameter {name}: expected an integer, got {value!r}")
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ValueError(f"parameter {name}: expected a string, got {value!r}")
        return value
    if isinstance(default, (list, tuple)):
        if not isinstance(value, (list, tuple)) and not hasattr(value, "tolist"):
            raise ValueError(f"parameter {name}: expected a list, got {value!r}")
        items = list(value.tolist() if hasattr(value, "tolist") else value)
        if default:
            return [_typed_like(f"{name}[{i}]", v, default[0]) for i, v in enumerate(items)]
        return items
    return value


def reorder_joints(names: Sequence[str], values: Sequence[float], expected: Sequence[str],
                   field: str = "position") -> np.ndarray:
    """Values of `field` in the `expected` joint order. Raises ValueError on bad input
    (wrong count, unknown or duplicate names, NaN/inf)."""
    names = list(names)
    if len(values) != len(names):
        raise ValueError(f"{field}: {len(values)} values for {len(names)} joint names")
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate joint names in {names}")
    unknown = sorted(set(names) - set(expected))
    missing = sorted(set(expected) - set(names))
    if unknown or missing:
        raise ValueError(f"joint names do not match the model: unknown {unknown}, missing {missing}")
    index = {n: i for i, n in enumerate(names)}
    out = np.array([float(values[index[n]]) for n in expected])
    if not np.all(np.isfinite(out)):
        bad = [n for n, v in zip(expected, out) if not math.isfinite(v)]
        raise ValueError(f"{field}: non-finite value for {bad}")
    return out


def stamp_to_ns(stamp) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int):
    from builtin_interfaces.msg import Time
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _raise_keyboard_interrupt(*_):
    raise KeyboardInterrupt


def spin_node(factory: Callable[[], Any], args=None) -> int:
    """Create the node with `factory`, spin until SIGINT/SIGTERM, shut down cleanly.

    The node may define `on_shutdown()` (called before destroy, e.g. to close a bag).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    rclpy.init(args=args if args is not None else sys.argv)
    signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    node = None
    code = 0
    try:
        try:
            node = factory()
        except ValueError as exc:  # a parameter of the wrong type or out of range
            print(f"refusing to start: {exc}", file=sys.stderr)
            raise SystemExit(2) from None
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:  # a node may end the run with sys.exit(code)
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
