"""Sweep figures: the push-recovery map and one plot per mismatch/terrain axis (matplotlib, Agg)."""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .axes import PUSH_AXES  # noqa: E402


def critical_values(rows, axis: str) -> dict:
    """Per bisection line: (params of the line, largest surviving, smallest failing value)."""
    out = {}
    for r in rows:
        line = r.get("bisect_line")
        if line in ("", None) or r.get("status") != "ok" or r.get(axis) in ("", None):
            continue
        lo, hi, params = out.get(line, (-math.inf, math.inf, r))
        v = float(r[axis])
        if r.get("success") is True:
            lo = max(lo, v)
        else:
            hi = min(hi, v)
        out[line] = (lo, hi, params)
    return out


def push_map(rows, path: Path) -> Path | None:
    ok = [r for r in rows if r.get("status") == "ok" and r.get("push_impulse_ns") not in (None, "")]
    if not ok:
        return None
    moments = sorted({float(r.get("push_time_s", 3.0) or 3.0) for r in ok})
    fig, axs = plt.subplots(1, len(moments), subplot_kw={"projection": "polar"}, figsize=(4.5 * len(moments), 4.5),
                            squeeze=False)
    crit = critical_values(rows, "push_impulse_ns")
    for ax, t in zip(axs[0], moments):
        sel = [r for r in ok if float(r.get("push_time_s", 3.0) or 3.0) == t]
        for good, marker, colour in ((True, "o", "tab:green"), (False, "x", "tab:red")):
            pts = [r for r in sel if (r.get("success") is True) == good]
            ax.scatter([math.radians(float(r.get("push_direction_deg", 0) or 0)) for r in pts],
                       [float(r["push_impulse_ns"]) for r in pts], marker=marker, c=colour,
                       label="survived" if good else "fell / failed")
        bound = sorted((float(p.get("push_direction_deg", 0) or 0), (lo + hi) / 2 if math.isfinite(hi) else lo)
                       for lo, hi, p in crit.values() if float(p.get("push_time_s", 3.0) or 3.0) == t
                       and math.isfinite(lo))
        if bound:
            th = [math.radians(d) for d, _ in bound] + [math.radians(bound[0][0])]
            ax.plot(th, [v for _, v in bound] + [bound[0][1]], "k-", lw=1.5, label="bisected boundary")
        ax.set_title(f"push at t = {t:g} s (impulse N s radial, direction: 0 = forward)", fontsize=9)
    axs[0][0].legend(loc="lower left", fontsize=7, bbox_to_anchor=(-0.2, -0.15))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def axis_plot(rows, axis: str, path: Path) -> Path | None:
    ok = [r for r in rows if r.get("status") == "ok" and r.get(axis) not in (None, "")]
    values = sorted({float(r[axis]) for r in ok}) if ok and all(
        isinstance(r[axis], (int, float)) for r in ok) else []
    if len(values) < 2:
        return None
    rate = [sum(1 for r in ok if float(r[axis]) == v and r.get("success") is True) /
            max(1, sum(1 for r in ok if float(r[axis]) == v)) for v in values]
    dist = [max((float(r["distance_m"]) for r in ok if float(r[axis]) == v), default=float("nan")) for v in values]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(values, rate, "o-", label="success rate")
    ax.set_xlabel(axis)
    ax.set_ylabel("success rate")
    ax2 = ax.twinx()
    ax2.plot(values, dist, "s--", c="tab:orange", label="distance (m)")
    ax2.set_ylabel("distance walked (m)")
    fig.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def make_figures(rows, spec, out: Path) -> list[str]:
    out.mkdir(parents=True, exist_ok=True)
    made = []
    if any(a in spec["grid"] or a in spec["base"] or (spec.get("bisect") or {}).get("axis") == a for a in PUSH_AXES):
        p = push_map(rows, out / "push_recovery_map.png")
        made += [str(p)] if p else []
    for axis in spec["grid"]:
        if axis in PUSH_AXES:
            continue
        p = axis_plot(rows, axis, out / f"axis_{axis}.png")
        made += [str(p)] if p else []
    return made
