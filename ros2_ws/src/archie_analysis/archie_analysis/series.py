"""Time series from the topic tables: joint matrices in model order, poses, wrenches, points,
and alignment of streams by their header stamps (tick times)."""
from __future__ import annotations

import numpy as np

from .tables import Table


def unique_by_stamp(stamps: np.ndarray, *arrays: np.ndarray):
    """Sort by stamp and keep the last sample of each stamp (a re-sent tick)."""
    order = np.argsort(stamps, kind="stable")
    s = stamps[order]
    keep = np.ones(len(s), dtype=bool)
    keep[:-1] = s[1:] != s[:-1]
    return (s[keep],) + tuple(a[order][keep] for a in arrays)


def joint_matrix(table: Table, field: str, joint_names, prefix: str = "") -> np.ndarray:
    """(N, n_joints) of `field` (position/velocity/effort) in model order; NaN if absent."""
    cols = []
    for name in joint_names:
        key = f"{prefix}{field}.{name}"
        cols.append(table.column(key) if table.has(key) else np.full(table.n, np.nan))
    return np.stack(cols, axis=1) if cols else np.zeros((table.n, 0))


def vector(table: Table, keys) -> np.ndarray:
    return np.stack([table.column(k) if table.has(k) else np.full(table.n, np.nan) for k in keys], axis=1)


def point_xyz(table: Table, field: str = "point") -> np.ndarray:
    """x, y, z of a geometry_msgs/Point field (`point` of a PointStamped; `com`, `zmp`,
    `pelvis_pose.position` of an archie_msgs/GaitReference)."""
    return vector(table, (f"{field}.x", f"{field}.y", f"{field}.z"))


def wrench6(table: Table) -> np.ndarray:
    return vector(table, [f"wrench.{p}.{a}" for p in ("force", "torque") for a in "xyz"])


def odometry_pose(table: Table):
    pos = vector(table, [f"pose.pose.position.{a}" for a in "xyz"])
    quat = vector(table, [f"pose.pose.orientation.{a}" for a in "xyzw"])
    return pos, quat


def match_stamps(ref_ns: np.ndarray, stamps_ns: np.ndarray, tol_ns: int) -> np.ndarray:
    """For each ref stamp, index of the nearest stamp within tol_ns (sorted stamps), else -1."""
    if len(stamps_ns) == 0:
        return np.full(len(ref_ns), -1)
    idx = np.searchsorted(stamps_ns, ref_ns)
    lo = np.clip(idx - 1, 0, len(stamps_ns) - 1)
    hi = np.clip(idx, 0, len(stamps_ns) - 1)
    pick = np.where(np.abs(stamps_ns[hi] - ref_ns) < np.abs(stamps_ns[lo] - ref_ns), hi, lo)
    ok = np.abs(stamps_ns[pick] - ref_ns) <= tol_ns
    return np.where(ok, pick, -1)


def take(arr: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """arr[idx] with NaN rows where idx == -1."""
    out = arr[np.clip(idx, 0, max(len(arr) - 1, 0))].astype(float) if len(arr) else \
        np.full((len(idx),) + arr.shape[1:], np.nan)
    out[idx < 0] = np.nan
    return out


def rms(x: np.ndarray, axis=0):
    x = np.asarray(x, float)
    with np.errstate(invalid="ignore"):
        return np.sqrt(np.nanmean(x * x, axis=axis))


def absmax(x: np.ndarray, axis=0):
    with np.errstate(invalid="ignore"):
        return np.nanmax(np.abs(np.asarray(x, float)), axis=axis)
