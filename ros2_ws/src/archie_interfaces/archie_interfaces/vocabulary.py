"""Words the nodes agree on: legs, support phases, walk states, frame names, joint order source."""
from __future__ import annotations

LEGS = ("left", "right")

# Support phases, in the order of archie_msgs/GaitReference's PHASE_* constants (0, 1, 2).
DOUBLE_SUPPORT, LEFT_STANCE, RIGHT_STANCE = "double_support", "left_stance", "right_stance"
PHASES = (DOUBLE_SUPPORT, LEFT_STANCE, RIGHT_STANCE)

# /gait/walk_state values.
STANDING, WALKING, DONE = "standing", "walking", "done"
WALK_STATES = (STANDING, WALKING, DONE)

# Frames (REP-103 axes: x forward, y left, z up).
WORLD_FRAME = "world"      # ground; origin midway between the feet of the nominal posture
PELVIS_FRAME = "pelvis"    # URDF root link


def sole_frame(leg: str) -> str:
    """URDF link at the centre of the `leg` sole, foot axes."""
    if leg not in LEGS:
        raise ValueError(f"unknown leg {leg!r}; expected one of {LEGS}")
    return f"{leg}_sole"
