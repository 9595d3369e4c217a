"""Inverse dynamics of Archie for single and double support (batch and per-sample API).

The stance sole (single support) or the `double_support_root` sole (double support) is the
root of the DH chain, flat and fixed on the ground; gravity is -z in that sole frame. Inputs
are model-order joint positions, velocities and accelerations (N,10) and a support phase per
sample; outputs are model-order torques, the ground wrench on each foot (sole frame, at the
sole origin), the ZMP and the admissibility margins.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from archie_description.model import ArchieModel

from . import admissibility as adm
from .chain import STANCES, build_chain
from .contact import (split_double_support, split_double_support_one, wrench_to_parent, zmp_on_ground,
                      zmp_on_ground_one)
from .newton_euler import backward, forward, ground_wrench_on_stance_sole
from .margin_one import double_support_margin_one
from .recursion_scalar import ScalarChain

PHASES = ("left_stance", "right_stance", "double_support")
LEG_INDEX = {"left": 0, "right": 1}


@dataclass
class DynamicsResult:
    """Per-sample results (N samples).

    tau_nm (N,10) model order; foot_wrench (N,2,6) ground on [left, right] foot, force then
    moment at the sole origin, sole frame (zero for a foot off the ground); zmp_m (N,3) in
    `zmp_frame` ('world' when pelvis poses were given, else 'root_sole'); root (N,) the sole
    rooting the chain; root_share (N,) the root foot's share of the load; cop_in_sole_m (N,2,3)
    each foot's centre of pressure in its sole frame (NaN if unloaded); root_sole_in_world
    (N,4,4) (identity without pelvis poses); other_sole_in_root (N,4,4); zmp_margin_m,
    min_normal_force_n, friction_ratio, admissible (N,). zmp_margin_m is -inf where the ZMP is
    undefined (no normal force: the geometry's margin is NaN there), so the sample is inadmissible
    and the worst margin of a batch shows it.
    """

    tau_nm: np.ndarray
    foot_wrench: np.ndarray
    zmp_m: np.ndarray
    zmp_frame: str
    root: np.ndarray
    root_share: np.ndarray
    cop_in_sole_m: np.ndarray
    root_sole_in_world: np.ndarray
    other_sole_in_root: np.ndarray
    zmp_margin_m: np.ndarray
    min_normal_force_n: np.ndarray
    friction_ratio: np.ndarray
    admissible: np.ndarray

    @property
    def worst_zmp_margin_m(self) -> float:
        """Smallest ZMP margin over the trajectory (m, negative: ZMP left the polygon)."""
        return float(np.min(self.zmp_margin_m))


def _homogeneous(rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
    t = np.zeros(rot.shape[:-2] + (4, 4))
    t[..., :3, :3], t[..., :3, 3], t[..., 3, 3] = rot, pos, 1.0
    return t


def _min_nan(a: float, b: float) -> float:
    """np.minimum for two floats: NaN if either is NaN (Python's min depends on the order)."""
    return a if a != a or (b == b and a <= b) else b


def _max_nan(a: float, b: float) -> float:
    """np.maximum for two floats: NaN if either is NaN."""
    return a if a != a or (b == b and a >= b) else b


class InverseDynamics:
    """Newton-Euler inverse dynamics (paper eq. 1-8) with contact handling and admissibility."""

    def __init__(self, model: ArchieModel, friction_coefficient: float = 0.6,
                 double_support_root: str = "left"):
        if not friction_coefficient > 0:
            raise ValueError(f"friction_coefficient must be positive, got {friction_coefficient}")
        if double_support_root not in STANCES:
            raise ValueError(f"double_support_root must be 'left' or 'right', got {double_support_root!r}")
        self.model = model
        self.mu = float(friction_coefficient)
        self.ds_root = double_support_root
        self.chains = {s: build_chain(model, s) for s in STANCES}
        self.scalar_chains = {s: ScalarChain(c) for s, c in self.chains.items()}
        self.gravity_in_sole = np.array([0.0, 0.0, -model.gravity_m_s2])
        self.sole = (model.sole_length_m, model.sole_width_m)

    def root_of(self, phase: str) -> str:
        if phase == "left_stance":
            return "left"
        if phase == "right_stance":
            return "right"
        if phase == "double_support":
            return self.ds_root
        raise ValueError(f"unknown support phase {phase!r}; expected one of {PHASES}")

    def sample(self, q, qd, qdd, phase: str, pelvis_in_world=None) -> DynamicsResult:
        """One sample ((10,) arrays), the recursion in plain floats (recursion_scalar): the
        same results as `batch` with N = 1, to rounding."""
        q, qd, qdd = (np.asarray(x, dtype=float)[None] for x in (q, qd, qdd))
        if q.shape != (1, 10) or qd.shape != (1, 10) or qdd.shape != (1, 10):
            raise ValueError(f"q, qd, qdd must be (N,10), got {q.shape}, {qd.shape}, {qdd.shape}")
        if not isinstance(phase, str):
            raise ValueError(f"phase: expected 1 value, got {phase!r}")
        root = self.root_of(phase)
        double = phase == "double_support"
        out = dict(tau=np.zeros((1, 10)), wrench=np.zeros((1, 2, 6)), zmp=np.zeros((1, 3)),
                   share=np.ones(1), other=np.zeros((1, 4, 4)), pelvis=np.zeros((1, 4, 4)))
        idx = np.zeros(1, dtype=np.intp)
        self._solve_root(root, idx, q, qd, qdd, np.array([double]), out, scalar=True)
        pose = None if pelvis_in_world is None else np.asarray(pelvis_in_world, dtype=float)[None]
        return self._finish_one(np.array([root], dtype=object), double, out, pose)

    def batch(self, q, qd, qdd, phase, pelvis_in_world=None) -> DynamicsResult:
        """N samples: q, qd, qdd (N,10) model order (rad, rad/s, rad/s^2); phase: one string or
        N strings; pelvis_in_world: optional (N,4,4) to report the ZMP in `world`. The
        recursion runs vectorised over the samples (newton_euler)."""
        return self._run(q, qd, qdd, phase, pelvis_in_world, scalar=False)

    def _run(self, q, qd, qdd, phase, pelvis_in_world, scalar: bool) -> DynamicsResult:
        q, qd, qdd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, qd, qdd))
        n = q.shape[0]
        if q.shape != (n, 10) or qd.shape != (n, 10) or qdd.shape != (n, 10):
            raise ValueError(f"q, qd, qdd must be (N,10), got {q.shape}, {qd.shape}, {qdd.shape}")
        phases = np.array([phase] * n if isinstance(phase, str) else list(phase), dtype=object)
        if phases.shape != (n,):
            raise ValueError(f"phase: expected 1 or {n} values, got {phases.shape[0]}")
        roots = np.array([self.root_of(p) for p in phases], dtype=object)
        double = phases == "double_support"
        out = dict(tau=np.zeros((n, 10)), wrench=np.zeros((n, 2, 6)), zmp=np.zeros((n, 3)),
                   share=np.ones(n), other=np.zeros((n, 4, 4)), pelvis=np.zeros((n, 4, 4)))
        for root in STANCES:
            idx = np.nonzero(roots == root)[0]
            if idx.size:
                self._solve_root(root, idx, q[idx], qd[idx], qdd[idx], double[idx], out, scalar)
        if scalar:
            return self._finish_one(roots, bool(double[0]), out, pelvis_in_world)
        return self._finish(q, roots, double, out, pelvis_in_world)

    def _solve_root(self, root, idx, q, qd, qdd, double, out, scalar):
        chain = self.chains[root]
        g = self.gravity_in_sole
        theta, dtheta, ddtheta = chain.dh_angles(q), chain.dh_rates(qd), chain.dh_rates(qdd)
        if scalar:
            sc = self.scalar_chains[root]
            g_list = tuple(float(v) for v in g)
            state = sc.forward(theta[0].tolist(), dtheta[0].tolist(), ddtheta[0].tolist(), g_list)
            frames = state[3]  # DH frames 0..10: only 5 (pelvis) and 10 (other sole) are used below
            rot_in_sole = np.zeros((1, 11, 3, 3))
            origin_in_sole = np.zeros((1, 11, 3))
            for k in (5, 10):
                rot_in_sole[0, k], origin_in_sole[0, k] = frames[k]

            def solve(tip=None):
                if tip is None:
                    tau_s, wrench = sc.backward(state, g_list)
                else:
                    tau_s, wrench = sc.backward(state, g_list, tuple(tip[0, :3].tolist()), tuple(tip[0, 3:].tolist()))
                return np.array([tau_s]), np.array([wrench])
        else:
            fwd = forward(chain, theta, dtheta, ddtheta, g)
            rot_in_sole, origin_in_sole = fwd.rot_in_sole, fwd.origin_in_sole_m

            def solve(tip=None):
                tau_v, f, nm = backward(chain, fwd, None if tip is None else tip[:, :3],
                                        None if tip is None else tip[:, 3:])
                return tau_v, ground_wrench_on_stance_sole(chain, fwd, f, nm, g)
        tau, total = solve()
        tool = chain.tool_in_frame10
        other_rot = rot_in_sole[:, 10] @ tool[:3, :3]
        other_pos = origin_in_sole[:, 10] + np.einsum("nij,j->ni", rot_in_sole[:, 10], tool[:3, 3])
        root_w, other_w = total, np.zeros_like(total)
        share = np.ones(len(idx))
        if np.any(double):
            ds = np.nonzero(double)[0]
            if scalar:  # one sample: the plain-float split (same formulas, no numpy overhead)
                _, o1, a1, _, _ = split_double_support_one(total[0], other_rot[0], other_pos[0], *self.sole)
                o_w, alpha = np.array([o1]), np.array([a1])
            else:
                _, o_w, alpha, _, _ = split_double_support(total[ds], other_rot[ds], other_pos[ds], *self.sole)
            other_w = other_w.copy()
            other_w[ds] = o_w
            share[ds] = alpha
            tip = wrench_to_parent(other_w, tool[:3, :3], tool[:3, 3])  # other sole -> frame 10 origin
            tau, root_w = solve(tip)
        out["tau"][idx] = chain.to_model_order(tau)
        out["wrench"][idx, LEG_INDEX[root]] = root_w
        out["wrench"][idx, LEG_INDEX[chain.swing]] = other_w
        out["zmp"][idx] = [zmp_on_ground_one(total[0].tolist())] if scalar else zmp_on_ground(total)
        out["share"][idx] = share
        out["other"][idx] = _homogeneous(other_rot, other_pos)
        out["pelvis"][idx] = _homogeneous(rot_in_sole[:, 5], origin_in_sole[:, 5]) @ chain.pelvis_in_frame5

    def _finish_one(self, roots, double: bool, out, pelvis_in_world) -> DynamicsResult:
        """`_finish` for one sample in plain floats (numpy costs more than the arithmetic for
        one sample); equal to it to rounding (tests/test_dynamics_pinocchio.py)."""
        wrench, share = out["wrench"][0], float(out["share"][0])
        ri = LEG_INDEX[roots[0]]
        w_root, w_other = wrench[ri].tolist(), wrench[1 - ri].tolist()
        cop = np.array([[zmp_on_ground_one(wrench[k].tolist()) for k in range(2)]])
        length, width = self.sole
        zmp_root = out["zmp"][0].tolist()
        if double:
            margin = double_support_margin_one(zmp_root[0], zmp_root[1], out["other"][0].tolist(), length, width)
        else:
            margin = adm.rectangle_margin_one(zmp_root[0], zmp_root[1], length, width)
        if math.isnan(margin):
            margin = -math.inf
        other_loaded = double and share < 1.0
        root_loaded = not double or share > 0.0
        fn_root, fn_other = w_root[2], w_other[2]
        min_fn = _min_nan(fn_root if root_loaded else math.inf, fn_other if other_loaded else math.inf)
        if not math.isfinite(min_fn):
            min_fn = fn_root + fn_other
        friction = _max_nan(adm.friction_ratio_one(w_root) if root_loaded else 0.0,
                            adm.friction_ratio_one(w_other) if other_loaded else 0.0)
        admissible = min_fn > 0 and margin >= 0 and friction <= self.mu
        zmp, frame, root_in_world = out["zmp"], "root_sole", np.eye(4)[None]
        if pelvis_in_world is not None:
            root_in_world = (np.asarray(pelvis_in_world, dtype=float).reshape(4, 4) @ np.linalg.inv(out["pelvis"][0]))[None]
            zmp = (root_in_world[0, :3, :3] @ zmp[0] + root_in_world[0, :3, 3])[None]
            frame = "world"
        return DynamicsResult(out["tau"], out["wrench"], zmp, frame, roots, out["share"], cop, root_in_world,
                              out["other"], np.array([margin]), np.array([min_fn]), np.array([friction]),
                              np.array([admissible]))

    def _finish(self, q, roots, double, out, pelvis_in_world) -> DynamicsResult:
        n = q.shape[0]
        wrench, share = out["wrench"], out["share"]
        root_i = np.array([LEG_INDEX[r] for r in roots])
        rows = np.arange(n)
        cop = np.stack([zmp_on_ground(wrench[:, k]) for k in range(2)], axis=1)
        length, width = self.sole
        margin = adm.rectangle_margin(out["zmp"], length, width)       # single support: stance sole
        for k in np.nonzero(double)[0]:
            corners = adm.sole_corners(np.stack([np.eye(3), out["other"][k, :3, :3]]),
                                       np.stack([np.zeros(3), out["other"][k, :3, 3]]), length, width)
            margin[k] = adm.signed_distance_to_polygon(out["zmp"][k, :2], adm.convex_hull(corners.reshape(-1, 2)))
        margin[np.isnan(margin)] = -np.inf
        fn_root, fn_other = wrench[rows, root_i, 2], wrench[rows, 1 - root_i, 2]
        fr_root = adm.friction_ratio(wrench[rows, root_i])
        fr_other = adm.friction_ratio(wrench[rows, 1 - root_i])
        other_loaded = double & (share < 1.0)
        root_loaded = ~double | (share > 0.0)
        min_fn = np.minimum(np.where(root_loaded, fn_root, np.inf), np.where(other_loaded, fn_other, np.inf))
        min_fn = np.where(np.isfinite(min_fn), min_fn, fn_root + fn_other)
        friction = np.maximum(np.where(root_loaded, fr_root, 0.0), np.where(other_loaded, fr_other, 0.0))
        admissible = (min_fn > 0) & (margin >= 0) & (friction <= self.mu)
        zmp, frame = out["zmp"], "root_sole"
        root_in_world = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
        if pelvis_in_world is not None:
            pelvis_in_world = np.asarray(pelvis_in_world, dtype=float).reshape(n, 4, 4)
            root_in_world = pelvis_in_world @ np.linalg.inv(out["pelvis"])
            zmp = np.einsum("nij,nj->ni", root_in_world[:, :3, :3], zmp) + root_in_world[:, :3, 3]
            frame = "world"
        return DynamicsResult(out["tau"], wrench, zmp, frame, roots, share, cop, root_in_world, out["other"],
                              margin, min_fn, friction, admissible)
