"""analyze_bag: one bag in, figures + CSVs + summary.json + report.md out (ROS-free)."""
from __future__ import annotations

from archie_interfaces import topics
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from archie_bags.reader import BagError, open_bag
from archie_dynamics.admissibility import convex_hull, sole_corners
from archie_interfaces.topics import SUITE_TOPICS
from archie_interfaces.vocabulary import PHASES
from . import estimator as est_mod
from . import events
from .kinematics import LEGS, PinocchioRobot
from .report import wanted_figures
from .series import (absmax, joint_matrix, match_stamps, odometry_pose, point_xyz, rms, take,
                     unique_by_stamp, wrench6)
from .support import supporting
from .tables import export_csv, read_tables
from .torques import recompute_torques

# Topics the analysis cannot do without (each feeds a figure and a summary field).
REQUIRED_TOPICS = (topics.JOINT_STATES.name, topics.GAIT_REFERENCE.name, topics.JOINT_COMMAND.name,
                   topics.SIM_PELVIS_ODOMETRY.name, topics.SIM_FOOT_WRENCH['left'].name,
                   topics.SIM_FOOT_WRENCH['right'].name, topics.SIM_ZMP.name,
                   topics.DYNAMICS_ZMP.name)
DEFAULT_MARGIN_BOUND_M = 0.02
CONTACT_FORCE_FRACTION = 0.01     # a foot supports when Fz > 1 % of the robot's weight ...
CONTACT_HEIGHT_M = 0.001          # ... or when its sole lies flat within 1 mm of the ground


@dataclass
class Run:
    """Everything aligned on the /joint_states ticks (index k)."""

    joint_names: tuple
    stamps_ns: np.ndarray
    t_s: np.ndarray
    dt_s: float
    q: np.ndarray
    qd: np.ndarray
    tau_applied: np.ndarray
    q_ref: np.ndarray
    tau_ff: np.ndarray
    tau_pin: np.ndarray
    base_residual: np.ndarray
    pelvis_pos: np.ndarray
    pelvis_quat: np.ndarray
    pelvis_ref_pos: np.ndarray
    com_meas: np.ndarray
    com_ref: np.ndarray
    wrench: dict
    in_contact: dict
    sole_pose: dict
    zmp: dict                    # source -> (N, 3)
    margin: dict                 # source -> (N,)
    polygons: list = field(default_factory=list)   # (k, hull) at support changes
    status: dict = field(default_factory=dict)
    phase: list = field(default_factory=list)
    # the command each applied effort answers: /joint_states effort at stamp t is the mean over
    # the tick that ended at t, i.e. the response to the command stamped t - dt (row 0: NaN)
    tau_ff_prev: np.ndarray | None = None
    pushes: list = field(default_factory=list)   # events.pushes: /sim/applied_push, times on t_s
    terrain: dict | None = None                  # events.terrain: /sim/terrain (None: flat, not in the bag)
    estimator: dict | None = None                # estimator.compare: /control/balance_state vs truth (None: no topic)


def _check_topics(bag, allow_missing: bool) -> list[str]:
    warnings = []
    present = {t: m for t, m in SUITE_TOPICS.items() if t in bag.topics}
    # wrong/unknown types of suite topics; a suite topic without messages is fine unless the
    # analysis needs it (/sim/push, /sim/applied_push are empty in a run without pushes)
    bag.require(present, optional=[t for t in present if t not in REQUIRED_TOPICS])
    missing = [t for t in REQUIRED_TOPICS if t not in bag.topics or bag.topics[t].count == 0]
    if missing and not allow_missing:
        raise BagError(f"bag {bag.path}: missing topics needed by the analysis: {', '.join(missing)} "
                       "(use --allow-missing for a partial analysis)")
    if topics.JOINT_STATES.name in missing:
        raise BagError(f"bag {bag.path}: no {topics.JOINT_STATES.name} messages: nothing to analyse")
    if missing:
        warnings.append(f"missing topics (their figures and numbers are left out): {', '.join(missing)}")
    return warnings


def _aligned(tables, topic, stamps_ns, tol_ns, getter):
    """getter(table) on `topic`, aligned to stamps_ns (NaN rows where no sample within tol)."""
    tab = tables.get(topic)
    if tab is None or tab.n == 0:
        return None
    vals = getter(tab)
    vals = vals if isinstance(vals, tuple) else (vals,)
    s, *vals = unique_by_stamp(tab.stamps_ns(), *vals)
    idx = match_stamps(stamps_ns, s, tol_ns)
    out = tuple(take(v, idx) for v in vals)
    return out if len(out) > 1 else out[0]


def _status(tables) -> dict:
    """fell / real-time factor / missed commands from /sim/status (DiagnosticArray)."""
    tab = tables.get(topics.SIM_STATUS.name)
    res = {"fell": None, "fall_time_ns": None, "real_time_factor": None, "missed_commands": None,
           "fall_message": ""}
    if tab is None or tab.n == 0:
        return res
    stamps = tab.stamps_ns()
    fell = np.zeros(tab.n, dtype=bool)
    for key in tab.num:
        low = key.lower()
        col = tab.column(key)
        if low.endswith((".fallen", ".fell", ".has_fallen")):
            fell |= np.nan_to_num(col) > 0.5
        elif "real_time_factor" in low:
            good = np.isfinite(col)
            if good.any():
                res["real_time_factor"] = float(col[good][-1])
        elif "missed_command" in low:
            good = np.isfinite(col)
            if good.any():
                res["missed_commands"] = int(np.nanmax(col))
    for key in tab.text:
        if key.endswith(".message"):
            msgs = tab.text_column(key)
            levels = tab.column(key[: -len(".message")] + ".level") if tab.has(key[: -len(".message")] + ".level") \
                else np.zeros(tab.n)
            for i, m in enumerate(msgs):
                if levels[i] >= 2 and ("fall" in m.lower() or "fell" in m.lower()):
                    fell[i] = True
                    res["fall_message"] = res["fall_message"] or m
    for key in tab.text:
        if key.endswith(".fall_reason"):
            reasons = [r for r in tab.text_column(key) if r]
            if reasons and fell.any():
                res["fall_message"] = reasons[0]
    res["fell"] = bool(fell.any())
    if fell.any():
        res["fall_time_ns"] = int(stamps[np.argmax(fell)])
    return res


def build_run(tables, robot: PinocchioRobot, contact_force_n: float, contact_height_m: float = CONTACT_HEIGHT_M) -> Run:
    model = robot.model
    names = model.joint_names
    js = tables[topics.JOINT_STATES.name]
    stamps, q, qd, tau = unique_by_stamp(js.stamps_ns(), joint_matrix(js, "position", names),
                                         joint_matrix(js, "velocity", names), joint_matrix(js, "effort", names))
    n = len(stamps)
    dt_ns = int(np.median(np.diff(stamps))) if n > 1 else 5_000_000
    dt_s = dt_ns * 1e-9
    tol = dt_ns // 2
    nan_j = np.full((n, len(names)), np.nan)
    nan3 = np.full((n, 3), np.nan)

    gref = topics.GAIT_REFERENCE.name  # q_ref, pelvis, ZMP, CoM and phase of the plan: one message per tick
    q_ref = _aligned(tables, gref, stamps, tol, lambda t: joint_matrix(t, "position", names))
    tau_ff = _aligned(tables, topics.JOINT_COMMAND.name, stamps, tol, lambda t: joint_matrix(t, "effort", names))
    tau_ff_prev = _aligned(tables, topics.JOINT_COMMAND.name, stamps - dt_ns, tol,
                           lambda t: joint_matrix(t, "effort", names))
    tau_ff_prev = tau_ff_prev if tau_ff_prev is not None else nan_j.copy()
    tau_ff_prev[:1] = np.nan            # tick 0: nothing applied yet (effort 0 by definition)
    odom = _aligned(tables, topics.SIM_PELVIS_ODOMETRY.name, stamps, tol, odometry_pose)
    pelvis_pos, pelvis_quat = odom if odom is not None else (nan3, np.full((n, 4), np.nan))
    pref = _aligned(tables, gref, stamps, tol, lambda t: point_xyz(t, "pelvis_pose.position"))
    wrench = {}
    for leg in LEGS:
        w = _aligned(tables, topics.SIM_FOOT_WRENCH[leg].name, stamps, tol, wrench6)
        wrench[leg] = w if w is not None else np.full((n, 6), np.nan)
    zmp = {}
    for src, topic, getter in (("planned", gref, lambda t: point_xyz(t, "zmp")),
                               ("dynamics", topics.DYNAMICS_ZMP.name, point_xyz), ("measured", topics.SIM_ZMP.name, point_xyz)):
        z = _aligned(tables, topic, stamps, tol, getter)
        if z is not None:
            zmp[src] = z
    com_ref = _aligned(tables, gref, stamps, tol, lambda t: point_xyz(t, "com"))
    phase = []
    if gref in tables and tables[gref].n and tables[gref].has("support_phase"):
        tab = tables[gref]  # by header stamp, one per stamp (a re-sent tick counts once)
        s_phase, code = unique_by_stamp(np.asarray(tab.stamps_ns()), tab.column("support_phase"))
        phase = [PHASES[int(code[i])] if i >= 0 and 0 <= code[i] < len(PHASES) else ""
                 for i in match_stamps(stamps, s_phase, tol)]

    tau_pin, residual, qconfs = recompute_torques(robot, dt_s, q, qd, pelvis_pos, pelvis_quat, wrench)

    # forward kinematics of the measured state: soles, CoM (and, with a balance state to compare
    # with, the CoM velocity from the odometry's twist and the joint rates in the same pass)
    sole_pose = {leg: (np.full((n, 3, 3), np.nan), np.full((n, 3), np.nan)) for leg in LEGS}
    com = nan3.copy()
    usable = (np.all(np.isfinite(pelvis_pos), axis=1) & np.all(np.isfinite(pelvis_quat), axis=1)
              & np.any(pelvis_quat != 0, axis=1) & np.all(np.isfinite(q), axis=1))
    estimate = est_mod.estimate_arrays(tables, stamps, tol)
    vcom = nan3.copy()
    if estimate is not None:
        v = np.concatenate([est_mod.twist(tables, stamps, tol), qd], axis=1)
        with_v = usable & np.all(np.isfinite(v), axis=1)
    for k in np.flatnonzero(usable).tolist():
        qconf = qconfs[k]              # robot.configuration of the tick (usable: it has one)
        if estimate is not None and with_v[k]:
            soles, com[k], vcom[k] = robot.soles_com_and_velocity(qconf, v[k])
        else:
            soles, com[k] = robot.soles_and_com(qconf)
        for leg, (R, p) in soles.items():
            sole_pose[leg][0][k], sole_pose[leg][1][k] = R, p
    terrain = events.terrain(tables)
    ground = events.ground_height(terrain)         # None: flat (z = 0)
    in_contact = {leg: supporting(sole_pose[leg][0], sole_pose[leg][1], wrench[leg][:, 2], model.sole_length_m,
                                  model.sole_width_m, contact_force_n, contact_height_m, ground) for leg in LEGS}

    margin, polygons = support_margins(sole_pose, in_contact, zmp, model.sole_length_m, model.sole_width_m)
    estimator = None if estimate is None else est_mod.compare(
        estimate, com, vcom, pelvis_pos, zmp.get("measured"), {leg: wrench[leg][:, 2] for leg in LEGS})

    return Run(joint_names=names, stamps_ns=stamps, t_s=(stamps - stamps[0]) * 1e-9, dt_s=dt_s, q=q, qd=qd,
               tau_applied=tau, q_ref=q_ref if q_ref is not None else nan_j.copy(),
               tau_ff=tau_ff if tau_ff is not None else nan_j.copy(), tau_pin=tau_pin, base_residual=residual,
               pelvis_pos=pelvis_pos, pelvis_quat=pelvis_quat, pelvis_ref_pos=pref if pref is not None else nan3.copy(),
               com_meas=com, com_ref=com_ref if com_ref is not None else nan3.copy(), wrench=wrench,
               in_contact=in_contact, sole_pose=sole_pose, zmp=zmp, margin=margin, polygons=polygons, phase=phase,
               tau_ff_prev=tau_ff_prev, pushes=events.pushes(tables, int(stamps[0]), int(stamps[-1])),
               terrain=terrain, estimator=estimator)


def support_margins(sole_pose: dict, in_contact: dict, zmp: dict, length_m: float, width_m: float):
    """Per tick: the support polygon (convex hull of the supporting soles' corners) and each
    ZMP's signed distance to it (archie_dynamics.admissibility.signed_distance_to_polygon,
    evaluated for all ticks at once with the same arithmetic). Returns ({src: (N,)}, [(k, hull)
    at every change of the supporting feet])."""
    n = len(next(iter(sole_pose.values()))[1])
    # the corners rounded as convex_hull rounds them
    corners = {leg: np.round(sole_corners(sole_pose[leg][0], sole_pose[leg][1], length_m, width_m), 15) for leg in LEGS}
    usable = {leg: in_contact[leg] & np.all(np.isfinite(sole_pose[leg][1]), axis=1) for leg in LEGS}
    # the hull of each tick's supporting corners: (vertices (R, m, 2) padded with vertex 0, count (R,))
    # per set of supporting feet, for all of its ticks at once
    which = sum(usable[leg].astype(int) << i for i, leg in enumerate(LEGS))
    ticks, verts, counts = [], [], []
    for code in range(1, 1 << len(LEGS)):
        rows = np.flatnonzero(which == code)
        if len(rows):
            pts = np.concatenate([corners[leg][rows] for i, leg in enumerate(LEGS) if code >> i & 1], axis=1)
            v, c = hulls_ccw(pts)
            ticks.append(rows)
            verts.append(v)
            counts.append(c)
    margin = {src: np.full(n, np.nan) for src in zmp}
    if not ticks:
        return margin, []
    m = max(v.shape[1] for v in verts)
    ticks = np.concatenate(ticks)
    order = np.argsort(ticks, kind="stable")
    rows = ticks[order]
    a = np.concatenate([np.concatenate([v, np.repeat(v[:, :1], m - v.shape[1], axis=1)], axis=1) for v in verts])[order]
    nv = np.concatenate(counts)[order]
    # the polygon at every change of the supporting feet (ticks without one reset the change)
    at = np.full(n, -1)
    at[rows] = np.arange(len(rows))
    contact = list(zip(*(np.asarray(in_contact[leg]).tolist() for leg in LEGS)))
    polygons = []
    last_key = None
    for k, i in enumerate(at.tolist()):
        if i < 0:
            last_key = None
        elif contact[k] != last_key:
            polygons.append((k, a[i, :nv[i]].copy()))
            last_key = contact[k]
    keep = nv >= 3
    if not keep.any() or not zmp:
        return margin, polygons
    rows, a, nv = rows[keep], a[keep], nv[keep]
    valid = np.arange(m)[None, :] < nv[:, None]
    b = a[np.arange(len(rows))[:, None], (np.arange(m)[None, :] + 1) % nv[:, None]]   # next vertex (np.roll)
    edge = b - a
    length = np.sqrt(edge[..., 0] * edge[..., 0] + edge[..., 1] * edge[..., 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        inward = np.stack([-edge[..., 1], edge[..., 0]], axis=-1) / length[..., None]
        for src, z in zmp.items():
            p = np.asarray(z[rows, :2], dtype=float)[:, None, :]
            d = p - a
            dist_lines = d[..., 0] * inward[..., 0] + d[..., 1] * inward[..., 1]
            inside = np.all(np.where(valid, dist_lines >= 0, True), axis=1)
            t = np.clip((d[..., 0] * edge[..., 0] + d[..., 1] * edge[..., 1]) / length ** 2, 0.0, 1.0)
            closest = a + t[..., None] * edge
            off = p - closest
            dist = np.sqrt(off[..., 0] * off[..., 0] + off[..., 1] * off[..., 1])
            res = np.where(inside, np.min(np.where(valid, dist_lines, np.inf), axis=1),
                           -np.min(np.where(valid, dist, np.inf), axis=1))
            pz = p[:, 0, :]
            res = np.where(np.all(np.isfinite(pz), axis=1), res, -np.inf)
            res = np.where(np.any(np.isnan(pz), axis=1), np.nan, res)
            margin[src][rows] = res
    return margin, polygons


HULL_TOLERANCE = 1e-9     # m^2 (times max(1, |coordinate|)^2): orientation tests closer to 0 go to convex_hull


def hulls_ccw(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """archie_dynamics.admissibility.convex_hull of each row of pts (R, K, 2, m, rounded to 15
    decimals as convex_hull rounds them), vectorised: (vertices (R, K, 2) counter-clockwise
    from the lexicographically smallest, padded with vertex 0; counts (R,)). In general
    position the monotone chain's vertices are the points with an edge to another point that
    has every other point strictly on its left, in that order: found with every orientation
    determinant at once. A row where one of them is within HULL_TOLERANCE of zero (collinear
    or repeated corners, e.g. two feet side by side at equal x) is handed to convex_hull
    itself, so the result is convex_hull's for every row."""
    R, K, _ = pts.shape
    d = pts[:, None, :, :] - pts[:, :, None, :]                     # d[r, i, j] = p_j - p_i
    det = d[:, :, :, None, 0] * d[:, :, None, :, 1] - d[:, :, :, None, 1] * d[:, :, None, :, 0]   # [r, i, j, k]
    eye = np.eye(K, dtype=bool)
    other = ~(eye[:, :, None] | eye[:, None, :] | eye[None, :, :])  # k not i, j; j not i
    scale = np.maximum(1.0, np.max(np.abs(pts), axis=(1, 2))) ** 2
    near = np.any((np.abs(det) < HULL_TOLERANCE * scale[:, None, None, None]) & other, axis=(1, 2, 3))
    edge = np.all((det > 0) | ~other, axis=3) & ~eye                # i -> j a counter-clockwise hull edge
    succ = np.argmax(edge, axis=2)
    count = edge.any(axis=2).sum(axis=1)
    start = np.lexsort((pts[..., 1], pts[..., 0]), axis=1)[:, 0]
    idx = np.empty((R, K), dtype=int)
    idx[:, 0] = start
    r = np.arange(R)
    for step in range(1, K):
        idx[:, step] = np.where(step < count, succ[r, idx[:, step - 1]], start)
    closed = succ[r, idx[r, np.maximum(count - 1, 0)]] == start
    verts = pts[r[:, None], idx]
    for i in np.flatnonzero(near | ~closed | (count < 3)).tolist():
        hull = convex_hull(pts[i])
        count[i] = len(hull)
        verts[i, :len(hull)] = hull
        verts[i, len(hull):] = hull[0]
    return verts, count


def _per_joint(names, values) -> dict:
    return {n: (None if not np.isfinite(v) else float(v)) for n, v in zip(names, values)}


def _diff_stats(names, a, b) -> dict:
    d = a - b
    return {"rms_nm": _per_joint(names, rms(d)), "max_nm": _per_joint(names, absmax(d)),
            "overall_rms_nm": _finite(rms(d.ravel())), "overall_max_nm": _finite(absmax(d.ravel()))}


def _finite(x):
    x = float(x) if np.size(x) == 1 else x
    return None if (isinstance(x, float) and not math.isfinite(x)) else x


def _first_last(x: np.ndarray):
    good = np.all(np.isfinite(x), axis=1)
    return (x[good][0], x[good][-1]) if good.any() else (None, None)


def summarize(run: Run, bag, status: dict, margin_bound_m: float, contact_force_n: float) -> dict:
    names = run.joint_names
    p0, p1 = _first_last(run.pelvis_pos)
    c0, c1 = _first_last(run.com_meas)
    fell, fell_source = status["fell"], topics.SIM_STATUS.name
    if fell is None:          # no status topic: the simulator's default thresholds on the pelvis
        fell_source = f"pelvis height < 0.35 m or tilt > 0.6 rad (no {topics.SIM_STATUS.name})"
        z = run.pelvis_pos[:, 2]
        qz = run.pelvis_quat
        tilt = 2 * np.arcsin(np.clip(np.hypot(qz[:, 0], qz[:, 1]), 0, 1))
        fell = bool(np.nanmin(z) < 0.35 or np.nanmax(tilt) > 0.6) if np.isfinite(z).any() else None
    margin_stats = {}
    for src, m in run.margin.items():
        good = np.isfinite(m)
        margin_stats[src] = {
            "worst_m": _finite(np.min(m[good])) if good.any() else None,
            "median_m": _finite(np.median(m[good])) if good.any() else None,
            "share_above_bound": _finite(np.mean(m[good] > margin_bound_m)) if good.any() else None,
            "samples": int(good.sum())}
    meas = run.margin.get("measured", np.full(len(run.t_s), np.nan))
    any_contact = np.zeros(len(run.t_s), dtype=bool)
    for leg in LEGS:
        any_contact |= run.in_contact[leg]
    zmp_dev = None
    if "measured" in run.zmp and "planned" in run.zmp:
        d = np.linalg.norm(run.zmp["measured"][:, :2] - run.zmp["planned"][:, :2], axis=1)
        good = np.isfinite(d)
        if good.any():
            zmp_dev = {"median_m": float(np.median(d[good])), "max_m": float(np.max(d[good]))}
    track = run.q - run.q_ref
    ok_meas = np.isfinite(meas)
    summary = {
        "bag": str(bag.path), "storage": bag.storage,
        "bag_duration_s": bag.duration_ns * 1e-9,
        "duration_s": float(run.t_s[-1]) if len(run.t_s) else 0.0,
        "ticks": int(len(run.t_s)), "tick_s": run.dt_s,
        "message_counts": {t: int(i.count) for t, i in sorted(bag.topics.items())},
        "distance_walked_m": _finite(p1[0] - p0[0]) if p0 is not None else None,
        "pelvis_initial_m": p0.tolist() if p0 is not None else None,
        "pelvis_final_m": p1.tolist() if p1 is not None else None,
        "com_initial_m": c0.tolist() if c0 is not None else None,
        "com_final_m": c1.tolist() if c1 is not None else None,
        "fell": fell, "fell_source": fell_source,
        "fall_time_s": (status["fall_time_ns"] - int(run.stamps_ns[0])) * 1e-9 if status["fall_time_ns"] is not None else None,
        "fall_message": status["fall_message"],
        "worst_zmp_margin_m": margin_stats.get("measured", {}).get("worst_m"),
        "zmp_margin_bound_m": margin_bound_m,
        "share_margin_above_bound": margin_stats.get("measured", {}).get("share_above_bound"),
        "zmp_margin": margin_stats,
        "zmp_measured_vs_planned": zmp_dev,
        "share_without_support": float(np.mean(~any_contact)) if len(any_contact) else None,
        "contact_force_threshold_n": contact_force_n,
        "contact_height_m": CONTACT_HEIGHT_M,
        "peak_torque_nm": _per_joint(names, absmax(run.tau_applied)),
        "peak_feedforward_torque_nm": _per_joint(names, absmax(run.tau_ff)),
        # like with like: the effort at t against the command it answers (stamped t - dt), tick 0 out
        "feedforward_vs_applied": _diff_stats(names, run.tau_ff_prev, run.tau_applied),
        "pinocchio_vs_applied": _diff_stats(names, run.tau_pin, run.tau_applied),
        "pinocchio_vs_feedforward": _diff_stats(names, run.tau_pin, run.tau_ff),
        "base_residual_rms": {"force_n": _finite(rms(np.linalg.norm(run.base_residual[:, :3], axis=1))),
                              "torque_nm": _finite(rms(np.linalg.norm(run.base_residual[:, 3:], axis=1)))},
        "tracking": {"rms_rad": _per_joint(names, rms(track)), "max_rad": _per_joint(names, absmax(track)),
                     "overall_rms_rad": _finite(rms(track.ravel())), "overall_max_rad": _finite(absmax(track.ravel()))},
        "real_time_factor": status["real_time_factor"],
        "missed_commands": status["missed_commands"],
        "measured_zmp_samples_with_support": int(ok_meas.sum()),
        "pushes": run.pushes,
        "terrain": run.terrain,
        "estimator": est_mod.summary(run.estimator),
    }
    return summary


def stamp_counts(tables) -> dict[str, int]:
    """{topic: distinct header stamps (/clock: distinct clock values)}: a re-sent tick (a lockstep
    retry re-publishes /clock and re-sends the references and commands of that tick and its
    lookahead) counts once. Topics without a header count their messages."""
    return {t: int(len(np.unique(tab.stamps_ns()))) if tab.n else 0 for t, tab in sorted(tables.items())}


def analyze_bag(path, out_dir, margin_bound_m: float = DEFAULT_MARGIN_BOUND_M, contact_force_n: float | None = None,
                progress: bool | None = None, allow_missing: bool = False, csv: bool = True,
                figures: bool = True, timings: dict | None = None, decode: str = "numpy",
                parallel: bool = True) -> dict:
    """Analyse the bag at `path`; write into `out_dir`: fig*.png, zmp/com/tracking PNGs,
    csv/<topic>.csv, summary.json, report.md. Returns the summary dict (BagError on bad bags).
    decode: 'numpy' (fixed-layout topics by offsets) or 'objects' (every message deserialised;
    the same tables, slower: see tables.read_tables). parallel: the figures are drawn by a forked
    worker (two processes) while this one writes the CSVs (timings: 'csv', then 'figures': the
    rest of the wait for the worker and what it left to draw here)."""
    out = Path(out_dir)
    timings = timings if timings is not None else {}
    clock = time.perf_counter()

    def lap(name):
        nonlocal clock
        now = time.perf_counter()
        timings[name] = now - clock
        clock = now
    worker = None
    try:
        with open_bag(path) as bag:
            warnings = _check_topics(bag, allow_missing)
            # the figure worker imports matplotlib while this process reads the bag
            worker = FigureWorker.start() if (figures and parallel) else None
            tables = read_tables(bag, progress=progress, decode=decode)
            lap("read")
            out.mkdir(parents=True, exist_ok=True)
            robot = PinocchioRobot()
            if contact_force_n is None:
                contact_force_n = CONTACT_FORCE_FRACTION * robot.model.total_mass_kg * robot.model.gravity_m_s2
            run = build_run(tables, robot, contact_force_n)
            status = _status(tables)
            summary = summarize(run, bag, status, margin_bound_m, contact_force_n)
            summary["stamp_counts"] = stamp_counts(tables)
            lap("dynamics")
        summary["warnings"] = warnings
        wanted = wanted_figures(run) if figures else []
        # the worker draws (two processes) while this process writes the CSVs
        sent = worker is not None and worker.send(run, robot.model, out, margin_bound_m)
        summary["csv"] = {t: f"csv/{f}" for t, f in export_csv(tables, out / "csv").items()} if csv else {}
        lap("csv")
        drawn = worker.collect() if sent else {}
        if any(k not in drawn for k in wanted):     # sequential, or what the worker did not draw: here
            from .figures import make_figures
            drawn.update(make_figures(run, robot.model, out, margin_bound_m,
                                      only=[k for k in wanted if k not in drawn]))
        summary["figures"] = {k: drawn[k] for k in wanted}
        lap("figures")
    finally:
        if worker is not None:
            worker.close()
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default))
    from .report import write_report
    write_report(summary, out / "report.md")
    return summary


CHILD_TIMEOUT_S = 300.0


def _fork_safe() -> bool:
    """fork is available and no other thread runs in this process (e.g. inside archie_walk: a
    lock one of them holds would stay locked in the child; tqdm's monitor thread excepted: it
    only sleeps and polls its bars)."""
    import os
    import threading
    others = [t for t in threading.enumerate()
              if t is not threading.current_thread() and type(t).__name__ != "TMonitor"]
    return hasattr(os, "fork") and not others


class FigureWorker:
    """The figures in two other processes, with matplotlib's import off the critical path:
    started (forked) before the bag is read, the worker imports the figures module (matplotlib,
    about 0.3 s) on the other core meanwhile and waits; `send` hands it the run (pickled through
    a pipe, ~14 MB for 60 s: tens of ms); it forks once more (the fork has matplotlib and the run
    already) and both draw one group of figures (figures.split_groups); `collect` returns
    {key: file} of the figures drawn; the caller draws any other (a failed or stuck worker)."""

    def __init__(self, proc, conn):
        self.proc, self.conn, self.grandchild = proc, conn, None

    @classmethod
    def start(cls) -> "FigureWorker | None":
        import multiprocessing
        if not _fork_safe():
            return None
        ctx = multiprocessing.get_context("fork")
        mine, theirs = ctx.Pipe()
        proc = ctx.Process(target=_figure_worker, args=(theirs,), daemon=True)
        proc.start()
        theirs.close()
        return cls(proc, mine)

    def send(self, run, model, out: Path, margin_bound_m: float) -> bool:
        """Hand the worker the run (once its import is done); False: it failed or hangs
        (closed: the caller draws)."""
        import pickle
        try:
            if self.conn.poll(CHILD_TIMEOUT_S) and self.conn.recv() == ("ready", None):
                self.conn.send_bytes(pickle.dumps((run, model, str(out), margin_bound_m), pickle.HIGHEST_PROTOCOL))
                return True
        except (OSError, EOFError):     # the worker died
            pass
        self.close()
        return False

    def collect(self) -> dict[str, str]:
        """Wait for the figures sent: {key: file} of those drawn ({}: the worker died or is stuck);
        the worker is closed then."""
        deadline = time.monotonic() + CHILD_TIMEOUT_S
        try:
            while self.conn.poll(max(0.0, deadline - time.monotonic())):
                kind, value = self.conn.recv()
                if kind == "pid":
                    self.grandchild = value
                elif kind == "done":
                    return value
            return {}                  # stuck: close() kills it
        except (OSError, EOFError):     # the worker died: the caller draws
            return {}
        finally:
            self.close()

    def close(self) -> None:
        """End the worker (at once if it is still waiting or stuck) and its fork."""
        import os
        import signal
        self.conn.close()
        self.proc.join(1.0 if self.proc.exitcode is None else 0)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
        if self.grandchild is not None:
            try:
                os.kill(self.grandchild, signal.SIGKILL)     # already gone when the worker waited for it
            except (ProcessLookupError, PermissionError):
                pass
            self.grandchild = None


def _figure_worker(conn) -> None:
    """FigureWorker's process: import, wait for the run, draw in two processes, report."""
    import os
    import pickle
    from . import figures                      # matplotlib: the import this process exists for
    try:
        conn.send(("ready", None))
        run, model, out, margin_bound_m = pickle.loads(conn.recv_bytes())
    except (EOFError, OSError):                # closed without a job (no figures wanted after all, an error)
        return
    first, second = figures.split_groups(wanted_figures(run))
    pid = os.fork()
    if pid == 0:                               # the second drawing process
        code = 1
        try:
            figures.make_figures(run, model, out, margin_bound_m, second)
            code = 0
        finally:
            os._exit(code)
    conn.send(("pid", pid))
    drawn = {}
    try:
        drawn.update(figures.make_figures(run, model, out, margin_bound_m, first))
    except Exception:                          # noqa: BLE001 - the caller draws them again (and shows the error)
        pass
    _, status = os.waitpid(pid, 0)
    if os.waitstatus_to_exitcode(status) == 0:
        drawn.update({k: f"{k}.png" for k in second})
    conn.send(("done", drawn))


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.bool_):
        return bool(o)
    raise TypeError(type(o))
