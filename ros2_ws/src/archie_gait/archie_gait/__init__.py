"""archie_gait: Archie gait generation: footsteps, ZMP preview control (Kajita 2003), swing feet, IK, gait node.

Offline entry (ROS-free): `plan_walk(model, GaitParams()) -> WalkPlan` (docs/gait.md).
"""
from .params import GaitParams  # noqa: F401
from .planner import WalkPlan, plan_walk  # noqa: F401

__all__ = ["GaitParams", "WalkPlan", "plan_walk"]
