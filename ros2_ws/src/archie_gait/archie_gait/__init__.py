"""archie_gait: Archie gait generation: footsteps, ZMP preview control (Kajita 2003), swing feet, IK, gait node.

Offline entry (ROS-free): `plan_walk(model, GaitParams()) -> WalkPlan` (docs/gait.md).

The names below are loaded on first use (PEP 562): importing a submodule such as
`archie_gait.leg_kinematics` or `archie_gait.footsteps` does not import the planner and scipy
(0.3-0.5 s per process).
"""
from __future__ import annotations

import importlib

# public name -> submodule that defines it
_LAZY = {"GaitParams": "params", "WalkPlan": "planner", "plan_walk": "planner"}

__all__ = ["GaitParams", "WalkPlan", "plan_walk"]


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
