"""Small rclpy helpers shared by all Archie nodes (the only module here importing rclpy).

- `declare_from_spec`: declare parameters with descriptions, defaults and ranges.
- `reorder_joints`: validate a (names, values) pair against the model joint order.
- `spin_node`: init, spin, clean shutdown on SIGINT/SIGTERM.
"""
from __future__ import annotations

import math
import signal
import sys
from typing import Any, Callable, Iterable, Sequence

import numpy as np


def declare_from_spec(node, spec: Iterable[tuple[str, Any, str]]) -> dict[str, Any]:
    """Declare (name, default, description) parameters; return their current values.

    Values come from the parameter file given with --ros-args --params-file, else defaults.
    """
    from rcl_interfaces.msg import ParameterDescriptor
    values = {}
    for name, default, description in spec:
        node.declare_parameter(name, default, ParameterDescriptor(description=description))
        values[name] = node.get_parameter(name).value
    return values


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
        node = factory()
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
