"""The paper's "physical admissibility" of a trajectory sample.

Admissible when (a) the normal force is positive on every loaded foot, (b) the ZMP is inside
the support polygon (convex hull of the soles in contact, in the ground plane), (c) every
loaded foot's tangential force satisfies |f_t| <= mu f_n (friction cone of coefficient mu).
zmp_margin_m is the signed distance of the ZMP to the polygon boundary: positive inside.

The support-polygon geometry of the suite (the analysis uses it too; ROS-free). NaN rule of
every margin here: a point with a NaN coordinate has no margin, NaN (as does a polygon of
fewer than 3 vertices); a point with an infinite coordinate is infinitely outside, -inf.
"""
from __future__ import annotations

import math

import numpy as np


def sole_corners(rot_in_root: np.ndarray, origin_in_root_m: np.ndarray, length_m: float, width_m: float) -> np.ndarray:
    """The 4 sole corners (N,4,2) in the ground plane of the root sole frame."""
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float) * [length_m / 2, width_m / 2]
    return origin_in_root_m[:, None, :2] + np.einsum("nij,kj->nki", rot_in_root[:, :2, :2], local)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (monotone chain) of (K,2) points."""
    pts = sorted(map(tuple, np.round(points, 15)))
    if len(pts) <= 2:
        return np.array(pts)

    def half(seq):
        out = []
        for pt in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (pt[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (pt[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(pt)
        return out
    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def signed_distance_to_polygon(point: np.ndarray, hull: np.ndarray) -> float:
    """Signed distance (m) of a 2-D point to a counter-clockwise convex polygon (convex_hull), + inside."""
    point = np.asarray(point, dtype=float)
    if np.any(np.isnan(point)) or len(hull) < 3:
        return float("nan")
    if not np.all(np.isfinite(point)):
        return float("-inf")
    a, b = hull, np.roll(hull, -1, axis=0)
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    inward = np.stack([-edge[:, 1], edge[:, 0]], axis=1) / length[:, None]
    dist_lines = np.sum((point - a) * inward, axis=1)
    if np.all(dist_lines >= 0):
        return float(dist_lines.min())
    t = np.clip(np.sum((point - a) * edge, axis=1) / length ** 2, 0.0, 1.0)
    closest = a + t[:, None] * edge
    return -float(np.min(np.linalg.norm(point - closest, axis=1)))


def rectangle_margin(point_in_sole: np.ndarray, length_m: float, width_m: float) -> np.ndarray:
    """Signed distance (N,) of points (N,>=2, sole frame) to the sole rectangle, + inside."""
    q = np.abs(point_in_sole[:, :2]) - [length_m / 2, width_m / 2]
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    inside = np.minimum(np.max(q, axis=1), 0.0)
    margin = -(outside + inside)
    return np.where(np.any(np.isnan(point_in_sole[:, :2]), axis=1), np.nan, margin)


def friction_ratio(wrench_in_sole: np.ndarray) -> np.ndarray:
    """|f_t| / f_n per wrench (N,); inf where f_n <= 0 but a force is applied, 0 when unloaded."""
    ft = np.linalg.norm(wrench_in_sole[:, :2], axis=1)
    fn = wrench_in_sole[:, 2]
    return np.where(fn > 0, ft / np.where(fn > 0, fn, 1.0), np.where(ft > 0, np.inf, 0.0))


def rectangle_margin_one(x: float, y: float, length_m: float, width_m: float) -> float:
    """rectangle_margin for one point (plain floats: cheaper than numpy for one sample)."""
    if math.isnan(x) or math.isnan(y):
        return math.nan
    qx, qy = abs(x) - length_m / 2, abs(y) - width_m / 2
    ox, oy = max(qx, 0.0), max(qy, 0.0)
    return -(math.sqrt(ox * ox + oy * oy) + min(max(qx, qy), 0.0))


def friction_ratio_one(w) -> float:
    """friction_ratio for one wrench (list of 6 floats)."""
    ft, fn = math.sqrt(w[0] * w[0] + w[1] * w[1]), w[2]  # as np.linalg.norm: inf with NaN is NaN
    return ft / fn if fn > 0 else (math.inf if ft > 0 else 0.0)
