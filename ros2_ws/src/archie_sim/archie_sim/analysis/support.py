"""Support polygon and ZMP margin (ROS-free).

Soles are rectangles sole_length x sole_width centred on the sole frames (FK of the measured
state); a foot supports when its measured normal force exceeds a threshold. The polygon is
the convex hull of the supporting soles' corners; the margin of a point is its signed
distance to the polygon boundary (positive inside, m)."""
from __future__ import annotations

import numpy as np


def sole_corners_xy(R: np.ndarray, p: np.ndarray, length_m: float, width_m: float) -> np.ndarray:
    """(4, 2) world xy of the sole rectangle corners (counter-clockwise)."""
    hl, hw = length_m / 2, width_m / 2
    local = np.array([[hl, hw, 0], [-hl, hw, 0], [-hl, -hw, 0], [hl, -hw, 0]])
    return (local @ R.T + p)[:, :2]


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
