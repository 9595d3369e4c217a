"""Support polygon and ZMP margin (ROS-free).

Soles are rectangles sole_length x sole_width centred on the sole frames (FK of the measured
state). A foot supports when it is on the ground: its sole lies flat on it (every corner
within `contact_height_m` of z = 0) or its measured normal force exceeds a threshold. (Force
alone is not enough: a simulated foot standing flat beside a loaded one often carries exactly
0 N, yet it is part of the support: the CoP can move onto it.) The polygon is the convex hull
of the supporting soles' corners; the margin of a point is its signed distance to the polygon
boundary (positive inside, m)."""
from __future__ import annotations

import numpy as np


def sole_corners_xy(R: np.ndarray, p: np.ndarray, length_m: float, width_m: float) -> np.ndarray:
    """(4, 2) world xy of the sole rectangle corners (counter-clockwise)."""
    hl, hw = length_m / 2, width_m / 2
    local = np.array([[hl, hw, 0], [-hl, hw, 0], [-hl, -hw, 0], [hl, -hw, 0]])
    return (local @ R.T + p)[:, :2]


def sole_corner_heights_m(R: np.ndarray, p: np.ndarray, length_m: float, width_m: float) -> np.ndarray:
    """(4,) world z of the sole rectangle corners."""
    hl, hw = length_m / 2, width_m / 2
    local = np.array([[hl, hw, 0], [-hl, hw, 0], [-hl, -hw, 0], [hl, -hw, 0]])
    return (local @ R.T + p)[:, 2]


def supporting(R_all: np.ndarray, p_all: np.ndarray, fz_n: np.ndarray, length_m: float, width_m: float,
               force_n: float, height_m: float) -> np.ndarray:
    """(N,) bool: the foot supports (flat within height_m of the ground, or normal force > force_n)."""
    n = len(fz_n)
    flat = np.zeros(n, dtype=bool)
    for k in range(n):
        if np.all(np.isfinite(p_all[k])) and np.all(np.isfinite(R_all[k])):
            flat[k] = np.max(np.abs(sole_corner_heights_m(R_all[k], p_all[k], length_m, width_m))) <= height_m
    return flat | (np.nan_to_num(fz_n) > force_n)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise hull (Andrew's monotone chain) of (M, 2) points."""
    pts = sorted(map(tuple, np.asarray(points, float)))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def signed_margin(point_xy: np.ndarray, hull: np.ndarray) -> float:
    """Distance from point to the hull boundary, positive inside, negative outside (m)."""
    if len(hull) < 3 or not np.all(np.isfinite(point_xy)):
        return float("nan")
    p = np.asarray(point_xy, float)
    a = hull
    b = np.roll(hull, -1, axis=0)
    e = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, e) / np.einsum("ij,ij->i", e, e), 0.0, 1.0)
    closest = a + t[:, None] * e
    dist = float(np.min(np.linalg.norm(p - closest, axis=1)))
    inside = np.all(e[:, 0] * (p[1] - a[:, 1]) - e[:, 1] * (p[0] - a[:, 0]) >= 0)
    return dist if inside else -dist


def contact_intervals(in_contact: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index ranges where in_contact is true."""
    out, start = [], None
    for i, c in enumerate(in_contact):
        if c and start is None:
            start = i
        elif not c and start is not None:
            out.append((start, i))
            start = None
    if start is not None:
        out.append((start, len(in_contact)))
    return out
