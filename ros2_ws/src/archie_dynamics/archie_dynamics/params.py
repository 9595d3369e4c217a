"""torque_node parameters (ROS-free): the spec (names, defaults, descriptions, rules) and validation."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from archie_interfaces.parameters import Param
from archie_interfaces.parameters import validate as validate_spec

from .chain import STANCES

SPEC = (
    Param("friction_coefficient", 0.6, "Coulomb friction coefficient mu of the sole-ground contact; "
                                       "admissibility requires |f_t| <= mu f_n on every loaded foot",
          bounds=(0.0, 10.0), exclusive=(True, False)),
    Param("double_support_root", "left", "sole rooting the DH chain in double support "
                                         "(results do not depend on it beyond rounding)", choices=STANCES),
    Param("buffer_size", 20, "references (distinct stamps) kept while waiting for their missing parts; "
                             "the oldest is dropped with a warning beyond it", bounds=(1, 1000)),
)


@dataclass(frozen=True)
class TorqueNodeConfig:
    friction_coefficient: float
    double_support_root: str
    buffer_size: int


def validate(values: Mapping[str, Any]) -> TorqueNodeConfig:
    """Check the parameter values (SPEC's rules); ValueError names the offending parameter."""
    v = validate_spec(SPEC, values)
    return TorqueNodeConfig(v["friction_coefficient"], v["double_support_root"], v["buffer_size"])
