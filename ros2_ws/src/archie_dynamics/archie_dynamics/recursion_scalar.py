"""The same Newton-Euler recursion as newton_euler.py (paper eq. 1-8), for ONE sample in plain
Python floats: numpy's per-call overhead (~1 us) dominates 3-vectors, so a single sample (the
node's tick) is ~20x faster this way. Equations and frames: see newton_euler.py.
"""
from __future__ import annotations

import math

import numpy as np

from .chain import DHChain


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _add(a, b, c=(0.0, 0.0, 0.0), d=(0.0, 0.0, 0.0)):
    return (a[0] + b[0] + c[0] + d[0], a[1] + b[1] + c[1] + d[1], a[2] + b[2] + c[2] + d[2])


def _mat_vec(m, v):
    return (m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2])


def _mat_mat(a, b):
    (b0, b1, b2) = b
    return tuple((r[0] * b0[0] + r[1] * b1[0] + r[2] * b2[0], r[0] * b0[1] + r[1] * b1[1] + r[2] * b2[1],
                  r[0] * b0[2] + r[1] * b1[2] + r[2] * b2[2]) for r in a)


class ScalarChain:
    """Plain-float copy of a DHChain's constants."""

    def __init__(self, chain: DHChain):
        self.chain = chain
        self.ca = [math.cos(a) for a in chain.alpha_rad]
        self.sa = [math.sin(a) for a in chain.alpha_rad]
        self.p = [tuple(map(float, p)) for p in chain.p_star_m]
        self.s = [tuple(map(float, s)) for s in chain.com_in_frame_m]
        self.ps = [tuple(map(float, p + s)) for p, s in zip(chain.p_star_m, chain.com_in_frame_m)]
        self.m = [float(m) for m in chain.mass_kg]
        self.inertia = [tuple(tuple(map(float, row)) for row in i) for i in chain.inertia_at_com_kgm2]
        self.base_rot = tuple(tuple(map(float, row)) for row in chain.base_in_sole[:3, :3])
        self.base_pos = tuple(map(float, chain.base_in_sole[:3, 3]))
        self.foot0_m = float(chain.foot0_mass_kg)
        self.foot0_c = tuple(map(float, chain.foot0_com_in_sole_m))

    def forward(self, theta, dtheta, ddtheta, gravity_in_sole):
        """Eq. (1)-(8) for one sample; returns the per-link state used by `backward`."""
        rot_abs, origin = self.base_rot, self.base_pos
        g = _mat_vec(tuple(zip(*self.base_rot)), gravity_in_sole)
        w, dw, dv = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (-g[0], -g[1], -g[2])
        rs, forces, moments, frames = [], [], [], [(rot_abs, origin)]
        for i in range(10):
            ct, st, ca, sa = math.cos(theta[i]), math.sin(theta[i]), self.ca[i], self.sa[i]
            r = ((ct, -st * ca, st * sa), (st, ct * ca, -ct * sa), (0.0, sa, ca))
            qd, qdd = dtheta[i], ddtheta[i]

            def rt(v):
                return (ct * v[0] + st * v[1], -st * ca * v[0] + ct * ca * v[1] + sa * v[2],
                        st * sa * v[0] - ct * sa * v[1] + ca * v[2])
            w_new = rt((w[0], w[1], w[2] + qd))                                           # (3)
            dw_new = rt((dw[0] + w[1] * qd, dw[1] - w[0] * qd, dw[2] + qdd))              # (4)
            p, s = self.p[i], self.s[i]
            dv_new = _add(_cross(dw_new, p), _cross(w_new, _cross(w_new, p)), rt(dv))     # (5)
            da = _add(_cross(dw_new, s), _cross(w_new, _cross(w_new, s)), dv_new)        # (6)
            m = self.m[i]
            inertia = self.inertia[i]
            forces.append((m * da[0], m * da[1], m * da[2]))                              # (7)
            moments.append(_add(_mat_vec(inertia, dw_new), _cross(w_new, _mat_vec(inertia, w_new))))  # (8)
            rot_abs = _mat_mat(rot_abs, r)
            origin = _add(origin, _mat_vec(rot_abs, p))
            rs.append(r)
            frames.append((rot_abs, origin))
            w, dw, dv = w_new, dw_new, dv_new
        return rs, forces, moments, frames

    def backward(self, state, gravity_in_sole, tip_force=(0.0, 0.0, 0.0), tip_moment=(0.0, 0.0, 0.0)):
        """Links 10 -> 1 with an external wrench ON link 10 (frame 10, about its origin).
        Returns (tau_dh (10 floats), ground wrench on the stance sole (6 floats, sole frame))."""
        rs, forces, moments, frames = state
        f = (-tip_force[0], -tip_force[1], -tip_force[2])
        n = (-tip_moment[0], -tip_moment[1], -tip_moment[2])
        r_next = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        tau = [0.0] * 10
        for i in range(9, -1, -1):
            rf = _mat_vec(r_next, f)
            force = forces[i]
            n = _add(_mat_vec(r_next, n), _cross(self.p[i], rf), _cross(self.ps[i], force), moments[i])
            f = _add(rf, force)
            tau[i] = n[1] * self.sa[i] + n[2] * self.ca[i]
            r_next = rs[i]
        rot1 = frames[1][0]
        force = _mat_vec(rot1, f)
        weight = tuple(-self.foot0_m * g for g in gravity_in_sole)
        moment = _add(_mat_vec(rot1, n), _cross(self.base_pos, force), _cross(self.foot0_c, weight))
        return tau, _add(force, weight) + moment


def frame_arrays(state):
    """(rot_in_sole (11,3,3), origin_in_sole_m (11,3)) of the DH frames from a forward state."""
    frames = state[3]
    return np.array([fr[0] for fr in frames]), np.array([fr[1] for fr in frames])
