"""torque_node parameters (ROS-free): names, defaults, descriptions and validation."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from .chain import STANCES
from .solver import DISTRIBUTION_METHODS

PARAMETERS = (
    ("friction_coefficient", 0.6, "Coulomb friction coefficient mu of the sole-ground contact (> 0); "
                                  "admissibility requires |f_t| <= mu f_n on every loaded foot"),
    ("distribution_method", "zmp_ratio", "double-support wrench split: 'zmp_ratio' (distance-ratio ZMP "
                                          "split with CoPs kept in the soles, docs/dynamics.md)"),
    ("double_support_root", "left", "sole rooting the DH chain in double support: 'left' or 'right' "
                                    "(results do not depend on it beyond rounding)"),
    ("buffer_size", 20, "references (distinct stamps) kept while waiting for their missing parts, 1..1000; "
                        "the oldest is dropped with a warning beyond it"),
)


@dataclass(frozen=True)
class TorqueNodeConfig:
    friction_coefficient: float
    distribution_method: str
    double_support_root: str
    buffer_size: int


def validate(values: Mapping[str, Any]) -> TorqueNodeConfig:
    """Check the parameter values; ValueError names the offending parameter."""
    mu = values["friction_coefficient"]
    if isinstance(mu, bool) or not isinstance(mu, (int, float)) or not math.isfinite(mu) or mu <= 0:
        raise ValueError(f"parameter friction_coefficient must be a finite number > 0, got {mu!r}")
    method = values["distribution_method"]
    if method not in DISTRIBUTION_METHODS:
        raise ValueError(f"parameter distribution_method must be one of {list(DISTRIBUTION_METHODS)}, got {method!r}")
    root = values["double_support_root"]
    if root not in STANCES:
        raise ValueError(f"parameter double_support_root must be 'left' or 'right', got {root!r}")
    size = values["buffer_size"]
    if isinstance(size, bool) or not isinstance(size, int) or not 1 <= size <= 1000:
        raise ValueError(f"parameter buffer_size must be an integer in 1..1000, got {size!r}")
    return TorqueNodeConfig(float(mu), method, root, size)
