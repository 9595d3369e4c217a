"""Second-order forward-mode differentiation ("jets") on numpy arrays.

A Jet carries a quantity and its first and second time derivatives (value, d, dd), so
the analytic IK and CoM formulas give q, qd, qdd in one pass by the chain rule, with no
finite differences. Works elementwise on arrays (one entry per plan sample).
"""
from __future__ import annotations

import numpy as np


class Jet:
    """x(t), x'(t), x''(t) as arrays of the same shape."""

    __slots__ = ("v", "d", "dd")

    def __init__(self, v, d=0.0, dd=0.0):
        self.v = np.asarray(v, dtype=float)
        self.d = np.broadcast_to(np.asarray(d, dtype=float), self.v.shape) if np.ndim(d) == 0 else np.asarray(d, float)
        self.dd = np.broadcast_to(np.asarray(dd, dtype=float), self.v.shape) if np.ndim(dd) == 0 else np.asarray(dd, float)

    @staticmethod
    def lift(x) -> "Jet":
        return x if isinstance(x, Jet) else Jet(x, 0.0, 0.0)

    def __add__(self, o):
        o = Jet.lift(o)
        return Jet(self.v + o.v, self.d + o.d, self.dd + o.dd)

    __radd__ = __add__

    def __neg__(self):
        return Jet(-self.v, -self.d, -self.dd)

    def __sub__(self, o):
        return self + (-Jet.lift(o))

    def __rsub__(self, o):
        return Jet.lift(o) - self

    def __mul__(self, o):
        o = Jet.lift(o)
        return Jet(self.v * o.v, self.d * o.v + self.v * o.d, self.dd * o.v + 2 * self.d * o.d + self.v * o.dd)

    __rmul__ = __mul__

    def reciprocal(self):
        inv = 1.0 / self.v
        f1, f2 = -inv ** 2, 2 * inv ** 3
        return Jet(inv, f1 * self.d, f1 * self.dd + f2 * self.d ** 2)

    def __truediv__(self, o):
        return self * Jet.lift(o).reciprocal()

    def __rtruediv__(self, o):
        return Jet.lift(o) * self.reciprocal()


def _chain(j: Jet, f0, f1, f2) -> Jet:
    """f(x(t)) from f, f', f'' evaluated at x."""
    return Jet(f0, f1 * j.d, f1 * j.dd + f2 * j.d ** 2)


def sin(j: Jet) -> Jet:
    s, c = np.sin(j.v), np.cos(j.v)
    return _chain(j, s, c, -s)


def cos(j: Jet) -> Jet:
    s, c = np.sin(j.v), np.cos(j.v)
    return _chain(j, c, -s, -c)


def sqrt(j: Jet) -> Jet:
    r = np.sqrt(j.v)
    return _chain(j, r, 0.5 / r, -0.25 / r ** 3)


def acos(j: Jet) -> Jet:
    w = 1.0 - j.v ** 2
    return _chain(j, np.arccos(j.v), -1.0 / np.sqrt(w), -j.v / w ** 1.5)


def atan2(y: Jet, x: Jet) -> Jet:
    """Angle of (x, y); derivatives from d(atan2) = (x dy - y dx) / (x^2 + y^2)."""
    y, x = Jet.lift(y), Jet.lift(x)
    r2 = x.v ** 2 + y.v ** 2
    n = x.v * y.d - y.v * x.d
    dn = x.v * y.dd - y.v * x.dd
    dr2 = 2 * (x.v * x.d + y.v * y.d)
    return Jet(np.arctan2(y.v, x.v), n / r2, (dn * r2 - n * dr2) / r2 ** 2)
