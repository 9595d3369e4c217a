"""archie_dynamics.margin_one (the per-tick double-support ZMP margin in plain floats) gives the
floats of the numpy geometry (admissibility) it replaces, bit for bit, on random feet and ZMPs
(inside, outside, on the hull's edges and corners)."""
from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from archie_dynamics import admissibility as adm
from archie_dynamics.margin_one import double_support_margin_one, signed_distance_one

LENGTH, WIDTH = 0.1, 0.05


def _numpy_margin(zmp_xy, other):
    corners = adm.sole_corners(np.stack([np.eye(3), other[:3, :3]]), np.stack([np.zeros(3), other[:3, 3]]),
                               LENGTH, WIDTH)
    return adm.signed_distance_to_polygon(np.asarray(zmp_xy), adm.convex_hull(corners.reshape(-1, 2)))


def _other_sole(rng):
    yaw, tilt = rng.normal(0.0, 0.2), rng.normal(0.0, 0.05, 2)
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    cx, sx, cy, sy = math.cos(tilt[0]), math.sin(tilt[0]), math.cos(tilt[1]), math.sin(tilt[1])
    rot = rot @ np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]]) @ np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = rot, [rng.uniform(-0.2, 0.2), rng.uniform(-0.25, 0.25), rng.normal(0.0, 0.01)]
    return pose


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


def test_double_support_margin_equals_the_numpy_geometry():
    rng = np.random.default_rng(13)
    for _ in range(3000):
        other = _other_sole(rng)
        zmp = rng.uniform(-0.3, 0.3, 2) if rng.random() < 0.5 else other[:2, 3] * rng.uniform(-0.2, 1.2)
        got = double_support_margin_one(float(zmp[0]), float(zmp[1]), other.tolist(), LENGTH, WIDTH)
        assert _bits(got) == _bits(_numpy_margin(zmp, other)), (zmp, other)


def test_on_the_hull_and_axis_aligned_feet():
    """Points on corners and edges (exact zeros), feet side by side unrotated (exact products)."""
    other = np.eye(4)
    other[1, 3] = 0.12
    corners = adm.sole_corners(np.stack([np.eye(3), other[:3, :3]]), np.stack([np.zeros(3), other[:3, 3]]),
                               LENGTH, WIDTH).reshape(-1, 2)
    hull = adm.convex_hull(corners)
    points = [*hull, *(0.5 * (hull + np.roll(hull, -1, axis=0))), (0.0, 0.0), (0.0, 0.06), (0.2, 0.3)]
    for p in points:
        got = double_support_margin_one(float(p[0]), float(p[1]), other.tolist(), LENGTH, WIDTH)
        assert _bits(got) == _bits(_numpy_margin(p, other)), p


@pytest.mark.parametrize("point,expected", [((math.nan, 0.0), "nan"), ((math.inf, 0.0), -math.inf)])
def test_undefined_points(point, expected):
    hull = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]
    got = signed_distance_one(*point, hull)
    assert math.isnan(got) if expected == "nan" else got == expected
    assert math.isnan(signed_distance_one(0.1, 0.1, hull[:2]))
