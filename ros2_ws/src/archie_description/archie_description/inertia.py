"""Physical admissibility of principal moments of inertia (kg m^2).

A rigid body's principal moments satisfy I_a + I_b >= I_c for every permutation
(triangle inequality). Some rows of the paper's Table 2 do not; the minimal correction
used here is the Euclidean projection onto the admissible cone.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_AXES = ("Ixx", "Iyy", "Izz")
TOL = 1e-12


@dataclass(frozen=True)
class InertiaCorrection:
    """A Table 2 row that was corrected: printed and corrected [Ixx, Iyy, Izz] in kg m^2."""

    table2_row: int
    printed_kgm2: np.ndarray
    corrected_kgm2: np.ndarray
    violation: str


def check_principal_moments(m: np.ndarray) -> str:
    """Return '' if admissible, else a text naming the broken inequality."""
    for c in range(3):
        a, b = [i for i in range(3) if i != c]
        if m[a] + m[b] < m[c] * (1 - TOL):
            return f"{_AXES[a]} + {_AXES[b]} = {m[a] + m[b]:.4g} < {_AXES[c]} = {m[c]:.4g}"
    return ""


def project_to_triangle(m: np.ndarray, iterations: int = 50) -> np.ndarray:
    """Nearest (Euclidean) moments satisfying all three triangle inequalities.

    Dykstra's alternating projection onto the half-spaces I_a + I_b - I_c >= 0; for a
    single broken inequality it is one step: the excess v is shared as +v/3, +v/3, -v/3.
    """
    x = np.asarray(m, dtype=float).copy()
    normals = []
    for c in range(3):
        n = np.ones(3)
        n[c] = -1.0
        normals.append(n)
    increments = [np.zeros(3) for _ in normals]
    for _ in range(iterations):
        for k, n in enumerate(normals):
            y = x + increments[k]
            excess = n @ y
            proj = y - min(excess, 0.0) * n / (n @ n)
            increments[k] = y - proj
            x = proj
    if check_principal_moments(x) or np.any(x <= 0):
        raise ValueError(f"cannot correct inertia {m}")
    return x
