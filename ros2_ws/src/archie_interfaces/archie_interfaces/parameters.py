"""Node parameters declared once, in one declarative spec per node (in the spirit of
ros2_controllers' generate_parameter_library).

A spec is a tuple of `Param`: name, default, description, type (derived from the default
unless given), inclusive `bounds` (either end None = unbounded; `exclusive` opens an end),
`choices`, and for lists `length` (min, max); bounds and choices of a list apply to each item.
From it:

- `validate(spec, values)`: typed values, or ValueError with one message naming the
  parameter, its value and the rule ("parameter lookahead_ticks=11: must be in [0, 10]");
- `defaults(spec)`, `to_yaml(spec, node_name)` (the ROS params file, config/<node>.yaml),
  `describe(spec)` (a table for --help and docs);
- `declare(node, spec)` (the one rclpy function): declares each parameter with a
  ParameterDescriptor (description, range, constraints text), refuses unknown parameter
  overrides, validates, and rejects later `ros2 param set` calls.

`python -m archie_interfaces.parameters` rewrites every node's config YAML from its spec
(scripts/generate_node_configs.py does the same).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

_SCALARS = ("bool", "int", "float", "str")
TYPES = _SCALARS + tuple(t + "[]" for t in _SCALARS)
_WHAT = {"bool": "true/false", "int": "an integer", "float": "a number", "str": "a string"}


def _type_of(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "str"
    if isinstance(value, (list, tuple)) and value:
        item = _type_of(value[0])
        if item in _SCALARS:
            return item + "[]"
    raise ValueError(f"cannot derive a parameter type from {value!r}: give type=")


@dataclass(frozen=True)
class Param:
    """One node parameter. `bounds`, `exclusive` and `choices` apply to each item of a list."""

    name: str
    default: Any
    description: str
    type: str | None = None
    bounds: tuple[float | None, float | None] | None = None
    exclusive: tuple[bool, bool] = (False, False)
    choices: tuple | None = None
    length: tuple[int, int | None] | None = None

    def __post_init__(self):
        if self.type is None:
            object.__setattr__(self, "type", _type_of(self.default))
        if self.type not in TYPES:
            raise ValueError(f"Param {self.name}: unknown type {self.type!r}")
        if isinstance(self.default, tuple):
            object.__setattr__(self, "default", list(self.default))
        # the default itself must satisfy the rules (a spec error, found at import)
        self.check(self.default)

    @property
    def item_type(self) -> str:
        return self.type[:-2] if self.type.endswith("[]") else self.type

    def _scalar_rule(self) -> str:
        """The bounds and choices of one value (an item of a list) in words."""
        parts = []
        if self.bounds is not None:
            lo, hi = self.bounds
            if lo is not None and hi is not None:
                parts.append(f"in {'(' if self.exclusive[0] else '['}{_fmt(lo)}, {_fmt(hi)}{')' if self.exclusive[1] else ']'}")
            elif lo is not None:
                parts.append(f"{'>' if self.exclusive[0] else '>='} {_fmt(lo)}")
            elif hi is not None:
                parts.append(f"{'<' if self.exclusive[1] else '<='} {_fmt(hi)}")
        if self.choices is not None:
            parts.append("one of " + ", ".join(str(c) for c in self.choices))
        return " and ".join(parts)

    def rule(self) -> str:
        """The constraints in words ('' if none), as in the messages and the descriptor."""
        text = self._scalar_rule()
        if self.type.endswith("[]") and text:
            text = "each item " + text
        if self.length is not None:
            lo, hi = self.length
            n = f"{lo}..{hi} items" if hi is not None else f"at least {lo} item{'s' if lo != 1 else ''}"
            text = n + (f", {text}" if text else "")
        return text

    def check(self, value: Any) -> Any:
        """`value` typed as this parameter (an int for a float is accepted), or ValueError."""
        if self.type.endswith("[]"):
            if hasattr(value, "tolist"):
                value = value.tolist()
            if isinstance(value, str) or not isinstance(value, (list, tuple)):
                raise ValueError(f"parameter {self.name}: expected a list of {self.item_type}, got {value!r}")
            items = [self._scalar(f"{self.name}[{i}]", v) for i, v in enumerate(value)]
            if self.length is not None:
                lo, hi = self.length
                if len(items) < lo or (hi is not None and len(items) > hi):
                    want = f"{lo}..{hi}" if hi is not None else f"at least {lo}"
                    raise ValueError(f"parameter {self.name}={_show(items)}: must have {want} items "
                                     f"(got {len(items)})")
            for i, v in enumerate(items):
                self._rules(f"{self.name}[{i}]", v)
            return items
        v = self._scalar(self.name, value)
        self._rules(self.name, v)
        return v

    def _scalar(self, name: str, v: Any) -> Any:
        t = self.item_type
        ok = {"bool": isinstance(v, bool), "str": isinstance(v, str),
              "int": isinstance(v, int) and not isinstance(v, bool),
              "float": isinstance(v, (int, float)) and not isinstance(v, bool)}[t]
        if not ok:
            raise ValueError(f"parameter {name}: expected {_WHAT[t]}, got {v!r}")
        if t == "float":
            v = float(v)
            if not math.isfinite(v):
                raise ValueError(f"parameter {name}={v!r}: must be a finite number")
        return v

    def _rules(self, name: str, v: Any) -> None:
        if self.bounds is not None:
            lo, hi = self.bounds
            low_ok = lo is None or (v > lo if self.exclusive[0] else v >= lo)
            high_ok = hi is None or (v < hi if self.exclusive[1] else v <= hi)
            if not (low_ok and high_ok):
                raise ValueError(f"parameter {name}={_show(v)}: must be {self._scalar_rule().split(' and one of')[0]}")
        if self.choices is not None and v not in self.choices:
            raise ValueError(f"parameter {name}={_show(v)}: must be one of {', '.join(map(str, self.choices))}")


def _fmt(x: float) -> str:
    if isinstance(x, float) and x == math.pi:
        return "pi"
    return f"{x:g}" if isinstance(x, float) else str(x)


def _show(v: Any) -> str:
    return repr(v) if isinstance(v, str) else str(v)


def _by_name(spec: Iterable[Param]) -> dict[str, Param]:
    out = {}
    for p in spec:
        if p.name in out:
            raise ValueError(f"parameter {p.name} declared twice in the spec")
        out[p.name] = p
    return out


def defaults(spec: Iterable[Param]) -> dict[str, Any]:
    """{name: default}."""
    return {p.name: (list(p.default) if isinstance(p.default, list) else p.default) for p in spec}


def validate(spec: Iterable[Param], values: Mapping[str, Any]) -> dict[str, Any]:
    """Every parameter of `spec`, typed and checked: `values[name]` where given, else the
    default. ValueError (one message naming the parameter, value and rule) on the first
    wrong value or on a name not in the spec."""
    params = _by_name(spec)
    unknown = sorted(set(values) - set(params))
    if unknown:
        raise ValueError(f"unknown parameter {', '.join(unknown)}")
    return {name: p.check(values[name] if name in values else p.default) for name, p in params.items()}


def _yaml_value(v: Any) -> str:
    import yaml
    return yaml.safe_dump(v, default_flow_style=True, width=10_000).strip().removesuffix("\n...").strip()


def to_yaml(spec: Iterable[Param], node_name: str, extra: Mapping[str, Any] | None = None,
            header: str = "") -> str:
    """The ROS params file of the defaults: `node_name: {ros__parameters: {...}}`, each
    parameter preceded by its description (and rule) as a comment. `extra` adds settings of
    rclpy's own parameters (e.g. use_sim_time) after the spec's."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()] if header else []
    lines += ["# Generated from the node's parameter spec by scripts/generate_node_configs.py: do not edit.",
              f"{node_name}:", "  ros__parameters:"]
    for p in spec:
        rule = p.rule()
        lines.append(f"    # {p.description}" + (f" [{rule}]" if rule and rule not in p.description else ""))
        if isinstance(p.default, list) and len(p.default) > 4:  # long lists one item a line
            lines.append(f"    {p.name}:")
            lines += [f"      - {_yaml_value(v)}" for v in p.default]
        else:
            lines.append(f"    {p.name}: {_yaml_value(p.default)}")
    for name, value in (extra or {}).items():
        lines.append(f"    {name}: {_yaml_value(value)}")
    return "\n".join(lines) + "\n"


def describe(spec: Iterable[Param]) -> str:
    """A plain-text table: name, type, default, bounds/choices, description."""
    rows = [("name", "type", "default", "rule", "description")]
    rows += [(p.name, p.type, _yaml_value(p.default), p.rule() or "-", p.description) for p in spec]
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r[:4], widths)) + "  " + r[4] for r in rows) + "\n"


# --- rclpy --------------------------------------------------------------------------------
_RCLPY_OWN = ("use_sim_time", "start_type_description_service")


def _descriptor(p: Param):
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    d = ParameterDescriptor(description=p.description, dynamic_typing=True, additional_constraints=p.rule())
    if p.bounds is not None and None not in p.bounds and not p.type.endswith("[]"):
        lo, hi = p.bounds
        if p.type == "float":
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
        elif p.type == "int":
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
    return d


def declare(node, spec: Sequence[Param]) -> dict[str, Any]:
    """Declare the spec's parameters on `node` and return their validated values.

    Values come from the parameter overrides (--ros-args -p / --params-file), else the
    defaults. ValueError (spin_node: refusal to start, exit 2) on a wrong type, a value
    outside its rule, or an override naming no parameter of the spec (rclpy would ignore it
    silently). The values are checked before declaring, so rclpy's own range checks never
    fire first. Parameters are read once at start: later `ros2 param set` calls are rejected
    with a reason instead of being silently ignored."""
    from rcl_interfaces.msg import SetParametersResult
    spec = tuple(spec)
    params = _by_name(spec)
    overrides = dict(getattr(node, "_parameter_overrides", {}))
    given = {}
    for name, override in overrides.items():
        if name in params:
            given[name] = override.value
        elif name not in _RCLPY_OWN and not node.has_parameter(name):
            raise ValueError(f"unknown parameter {name}")
    values = validate(spec, given)
    for p in spec:
        node.declare_parameter(p.name, p.default, _descriptor(p))
    names = set(params)

    def reject_runtime_changes(changes):
        changed = sorted(c.name for c in changes if c.name in names)
        if changed:
            return SetParametersResult(successful=False,
                                       reason=f"{', '.join(changed)}: read at start only; restart the node to change")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(reject_runtime_changes)
    return values
