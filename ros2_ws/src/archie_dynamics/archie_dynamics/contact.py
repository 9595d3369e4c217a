"""Ground wrenches: transforms, the ZMP, and the double-support split (vectorised over N).

A wrench is (N,6): force (N) then moment (N m) about the named origin. The ground is the
plane z = 0 of the root sole frame (sole flat).

Double-support split (Kajita's ZMP-ratio distribution, made exact and continuous):
  1. alpha_ramp = d_o / (d_o + d_r), d_k: distance from the ZMP to sole k (0 inside it). The
     ZMP inside the root sole gives alpha = 1, inside the other sole alpha = 0, in between it
     varies continuously (linearly across the gap between side-by-side feet): the split
     reaches the single-support wrench as the ZMP enters the next stance sole.
  2. Centres of pressure c_r = p + (1 - alpha) Delta, c_o = p - alpha Delta (Delta = root
     centre - other centre), so alpha c_r + (1 - alpha) c_o = p exactly and each CoP sits at
     the same place relative to its own sole. alpha is clipped to the interval of values that
     keeps both CoPs inside their soles (slab intersection in each sole's axes) when it exists.
  3. Forces f_r = alpha F, f_o = (1 - alpha) F; free moments about the CoPs alpha tau_z and
     (1 - alpha) tau_z, tau_z = vertical moment of the total wrench about the ZMP.
The sum of the two foot wrenches equals the total wrench to rounding.
"""
from __future__ import annotations

import math

import numpy as np

from .newton_euler import cross

EPS_FORCE_N = 1e-9


def wrench_to_parent(wrench_in_child: np.ndarray, rot_child_in_parent: np.ndarray,
                     origin_child_in_parent_m: np.ndarray) -> np.ndarray:
    """Wrench at the child origin (child axes) -> at the parent origin (parent axes)."""
    f = np.einsum("...ij,...j->...i", rot_child_in_parent, wrench_in_child[..., :3])
    n = np.einsum("...ij,...j->...i", rot_child_in_parent, wrench_in_child[..., 3:])
    return np.concatenate([f, n + cross(origin_child_in_parent_m, f)], axis=-1)


def zmp_on_ground(wrench: np.ndarray) -> np.ndarray:
    """ZMP (N,3) on z = 0 of the frame the wrench is about (origin on the ground):
    p_x = -n_y / f_z, p_y = n_x / f_z. NaN where f_z <= 0 (no contact force)."""
    fz = wrench[..., 2]
    ok = fz > EPS_FORCE_N
    safe = np.where(ok, fz, 1.0)
    p = np.stack([-wrench[..., 4] / safe, wrench[..., 3] / safe, np.zeros_like(fz)], axis=-1)
    p[~ok] = np.nan
    return p


def zmp_on_ground_one(w) -> list[float]:
    """zmp_on_ground for one wrench (list of 6 floats; plain floats for one sample)."""
    fz = w[2]
    return [-w[4] / fz, w[3] / fz, 0.0] if fz > EPS_FORCE_N else [math.nan] * 3


def _outside_distance(point_local: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Distance (N,) from points (N,2, sole axes, from the sole centre) to the sole, 0 inside."""
    return np.linalg.norm(np.maximum(np.abs(point_local) - half, 0.0), axis=1)


def _slab_interval(a0, b, half, lo, hi):
    """Restrict [lo, hi] to the t with |a0 - t b| <= half (vectorised)."""
    moving = np.abs(b) > 1e-12
    safe_b = np.where(moving, b, 1.0)
    t1, t2 = (a0 - half) / safe_b, (a0 + half) / safe_b
    lo = np.where(moving, np.maximum(lo, np.minimum(t1, t2)), np.where(np.abs(a0) <= half, lo, np.inf))
    hi = np.where(moving, np.minimum(hi, np.maximum(t1, t2)), np.where(np.abs(a0) <= half, hi, -np.inf))
    return lo, hi


def split_double_support(total_at_root: np.ndarray, other_rot_in_root: np.ndarray,
                         other_origin_in_root_m: np.ndarray, sole_length_m: float, sole_width_m: float):
    """Split the total ground wrench (N,6, root sole frame and origin) between the feet.

    Returns (root_wrench (N,6) root sole frame, other_wrench (N,6) other sole frame and origin,
    alpha (N,) share of the root foot, cop_root (N,3), cop_other (N,3) in the root sole frame).
    """
    n = total_at_root.shape[0]
    half = np.array([sole_length_m / 2, sole_width_m / 2])
    force = total_at_root[:, :3]
    p = zmp_on_ground(total_at_root)
    loaded = np.isfinite(p[:, 0])
    p = np.where(loaded[:, None], p, 0.0)
    o = other_origin_in_root_m[:, :2]
    delta = -o                                              # root centre (0) - other centre
    u_o, v_o = other_rot_in_root[:, :2, 0], other_rot_in_root[:, :2, 1]
    rel = p[:, :2] - o                                          # ZMP from the other sole centre
    dist_o = _outside_distance(np.stack([np.sum(rel * u_o, 1), np.sum(rel * v_o, 1)], 1), half)
    dist_r = _outside_distance(p[:, :2], half)
    both = dist_o + dist_r
    ramp = np.where(both > 1e-12, dist_o / np.where(both > 1e-12, both, 1.0), 0.5)
    lo, hi = np.zeros(n), np.ones(n)
    for axis_vec, h in ((u_o, half[0]), (v_o, half[1])):       # other sole: c_o inside
        lo, hi = _slab_interval(np.sum(rel * axis_vec, 1), np.sum(delta * axis_vec, 1), h, lo, hi)
    for k in range(2):                                          # root sole: c_r - 0 = rel - t delta too
        lo, hi = _slab_interval(rel[:, k], delta[:, k], half[k], lo, hi)
    feasible = lo <= hi
    alpha = np.where(feasible, np.clip(ramp, lo, np.where(feasible, hi, 1.0)), ramp)
    alpha = np.where(loaded, alpha, 1.0)
    cop_r = p.copy()
    cop_r[:, :2] += (1 - alpha)[:, None] * delta
    cop_o = p.copy()
    cop_o[:, :2] -= alpha[:, None] * delta
    tau_z = total_at_root[:, 5] - (p[:, 0] * force[:, 1] - p[:, 1] * force[:, 0])
    f_r = alpha[:, None] * force
    f_o = (1 - alpha)[:, None] * force
    zhat = np.zeros((n, 3))
    zhat[:, 2] = 1.0
    root = np.concatenate([f_r, cross(cop_r, f_r) + (alpha * tau_z)[:, None] * zhat], axis=1)
    other_at_o = np.concatenate([f_o, cross(cop_o - other_origin_in_root_m, f_o)
                                 + ((1 - alpha) * tau_z)[:, None] * zhat], axis=1)
    rt = np.swapaxes(other_rot_in_root, 1, 2)
    other = np.concatenate([np.einsum("nij,nj->ni", rt, other_at_o[:, :3]),
                            np.einsum("nij,nj->ni", rt, other_at_o[:, 3:])], axis=1)
    # unloaded samples (f_z <= 0): everything stays on the root, no meaningful CoP
    root = np.where(loaded[:, None], root, total_at_root)
    other = np.where(loaded[:, None], other, 0.0)
    cop_r[~loaded] = np.nan
    cop_o[~loaded] = np.nan
    return root, other, alpha, cop_r, cop_o


def _slab_one(a0: float, b: float, half: float, lo: float, hi: float) -> tuple[float, float]:
    """_slab_interval for one sample (plain floats)."""
    if abs(b) > 1e-12:
        t1, t2 = (a0 - half) / b, (a0 + half) / b
        return max(lo, min(t1, t2)), min(hi, max(t1, t2))
    return (lo, hi) if abs(a0) <= half else (math.inf, -math.inf)


def split_double_support_one(total_at_root, other_rot_in_root, other_origin_in_root_m,
                             sole_length_m: float, sole_width_m: float):
    """split_double_support for one sample in plain floats (the torque node's per-tick path;
    the same formulas step by step, equal to rounding, tests/test_dynamics_double_support.py):
    total (6,), other sole rotation (3,3) and origin (3,) in the root sole frame. Returns
    (root_wrench, other_wrench, alpha, cop_root, cop_other) as in split_double_support."""
    fx, fy, fz, nx, ny, nz = (float(v) for v in total_at_root)
    if not fz > EPS_FORCE_N:  # unloaded: everything stays on the root, no meaningful CoP
        nan3 = [math.nan] * 3
        return [fx, fy, fz, nx, ny, nz], [0.0] * 6, 1.0, nan3, nan3
    hx, hy = sole_length_m / 2, sole_width_m / 2
    rot = [[float(v) for v in row] for row in other_rot_in_root]
    ox, oy, oz = (float(v) for v in other_origin_in_root_m)
    px, py = -ny / fz, nx / fz
    dx, dy = -ox, -oy                                           # root centre (0) - other centre
    ux, uy, vx, vy = rot[0][0], rot[1][0], rot[0][1], rot[1][1]
    rx, ry = px - ox, py - oy                                   # ZMP from the other sole centre
    a_u, a_v = rx * ux + ry * uy, rx * vx + ry * vy
    dist_o = math.hypot(max(abs(a_u) - hx, 0.0), max(abs(a_v) - hy, 0.0))
    dist_r = math.hypot(max(abs(px) - hx, 0.0), max(abs(py) - hy, 0.0))
    both = dist_o + dist_r
    ramp = dist_o / both if both > 1e-12 else 0.5
    lo, hi = 0.0, 1.0
    for a0, b, h in ((a_u, dx * ux + dy * uy, hx), (a_v, dx * vx + dy * vy, hy), (rx, dx, hx), (ry, dy, hy)):
        lo, hi = _slab_one(a0, b, h, lo, hi)
    alpha = min(max(ramp, lo), hi) if lo <= hi else ramp
    beta = 1.0 - alpha
    cop_r = [px + beta * dx, py + beta * dy, 0.0]
    cop_o = [px - alpha * dx, py - alpha * dy, 0.0]
    tau_z = nz - (px * fy - py * fx)
    fr = (alpha * fx, alpha * fy, alpha * fz)
    fo = (beta * fx, beta * fy, beta * fz)
    root = [*fr, cop_r[1] * fr[2] - cop_r[2] * fr[1], cop_r[2] * fr[0] - cop_r[0] * fr[2],
            cop_r[0] * fr[1] - cop_r[1] * fr[0] + alpha * tau_z]
    r = (cop_o[0] - ox, cop_o[1] - oy, cop_o[2] - oz)
    m = (r[1] * fo[2] - r[2] * fo[1], r[2] * fo[0] - r[0] * fo[2], r[0] * fo[1] - r[1] * fo[0] + beta * tau_z)
    other = [sum(rot[k][i] * fo[k] for k in range(3)) for i in range(3)] + \
            [sum(rot[k][i] * m[k] for k in range(3)) for i in range(3)]
    return root, other, alpha, cop_r, cop_o
