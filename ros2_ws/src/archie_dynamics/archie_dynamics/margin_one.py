"""The double-support ZMP margin of ONE sample in plain floats (the torque node's per-tick path):
admissibility.sole_corners, convex_hull and signed_distance_to_polygon with numpy's per-call
cost (~1 us per call on 2-vectors) taken out, the same arithmetic in the same order, so the
same floats (tests/test_margin_one.py compares them on random feet).
"""
from __future__ import annotations

import math

import numpy as np

from .admissibility import convex_hull

_CORNERS = ((1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0))  # admissibility.sole_corners' order


def _corners(rot, ox: float, oy: float, hl: float, hw: float) -> list:
    """The 4 sole corners (x, y) of a sole with rotation rot (rows, 3x3) and origin (ox, oy):
    o + R_xy (sx hl, sy hw), each sum from 0.0 as numpy's einsum accumulates it."""
    out = []
    for sx, sy in _CORNERS:
        lx, ly = sx * hl, sy * hw
        out.append((ox + (0.0 + rot[0][0] * lx + rot[0][1] * ly), oy + (0.0 + rot[1][0] * lx + rot[1][1] * ly)))
    return out


def signed_distance_one(px: float, py: float, hull: list) -> float:
    """admissibility.signed_distance_to_polygon of the point (px, py) to a counter-clockwise hull
    (list of (x, y)): the distance to the nearest edge line, + inside; outside, minus the
    distance to the nearest boundary point. Sums over x, y start from 0.0 (numpy's add.reduce)."""
    if px != px or py != py or len(hull) < 3:
        return math.nan
    if not (math.isfinite(px) and math.isfinite(py)):
        return -math.inf
    n = len(hull)
    edges = []
    for k in range(n):
        (ax, ay), (bx, by) = hull[k], hull[(k + 1) % n]
        ex, ey = bx - ax, by - ay
        edges.append((ax, ay, ex, ey, math.sqrt(0.0 + ex * ex + ey * ey)))
    lines = [0.0 + (px - ax) * (-ey / ln) + (py - ay) * (ex / ln) for ax, ay, ex, ey, ln in edges]
    if all(d >= 0 for d in lines):
        return min(lines)
    dists = []
    for ax, ay, ex, ey, ln in edges:
        t = (0.0 + (px - ax) * ex + (py - ay) * ey) / (ln * ln)
        t = t if t != t else min(max(t, 0.0), 1.0)          # np.clip (NaN stays NaN)
        dx, dy = px - (ax + t * ex), py - (ay + t * ey)
        dists.append(math.sqrt(0.0 + dx * dx + dy * dy))
    return math.nan if any(d != d for d in dists) else -min(dists)  # NaN as np.min gives it


def double_support_margin_one(zx: float, zy: float, other_in_root, length_m: float, width_m: float) -> float:
    """Signed distance (m) of the ZMP (zx, zy, root sole frame) to the convex hull of the root
    sole (at the origin, unrotated) and the other sole (other_in_root: 4x4 rows, root sole
    frame), + inside; NaN if the ZMP is NaN (solver._finish_one maps it to -inf)."""
    hl, hw = length_m / 2, width_m / 2
    eye = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    pts = _corners(eye, 0.0, 0.0, hl, hw) + _corners(other_in_root, other_in_root[0][3], other_in_root[1][3], hl, hw)
    hull = convex_hull(np.array(pts)).tolist()
    return signed_distance_one(zx, zy, hull)
