"""Savitzky-Golay first derivative in numpy: scipy.signal.savgol_filter(x, window, order,
deriv=1, delta, axis=0, mode="interp") with the same floating-point operations in the same
order (coefficients and edge fits by LAPACK gelsd least squares, the interior by
scipy.ndimage's correlation loop), without scipy.signal's import (about 0.7 s).
tests/test_analysis_fast.py holds it to scipy bit for bit."""
from __future__ import annotations

import numpy as np

_EPS = float(np.finfo(np.float64).eps)


def _coeffs(window: int, order: int, delta: float) -> np.ndarray:
    """scipy.signal.savgol_coeffs(window, order, deriv=1, delta=delta) (odd window, use='conv')."""
    half = window // 2
    x = np.arange(-half, window - half, dtype=np.float64)[::-1]
    a = x ** np.arange(order + 1, dtype=np.float64).reshape(-1, 1)
    y = np.zeros(order + 1)
    y[1] = 1.0 / delta
    return np.linalg.lstsq(a, y, rcond=_EPS * max(a.shape))[0]


def _correlate(x: np.ndarray, w: np.ndarray) -> np.ndarray:
    """scipy.ndimage.correlate1d(x, w, axis=0, mode='constant') for an odd-length w, its three
    loops (symmetric, antisymmetric within DBL_EPSILON, general) summed in ndimage's order."""
    h = len(w) // 2
    n = len(x)
    pad = np.zeros((h,) + x.shape[1:])
    xp = np.concatenate([pad, x, pad])

    def at(j):             # x shifted by j samples (zero outside)
        return xp[h + j:h + j + n]
    pairs = range(1, h + 1)
    if all(abs(w[h + i] - w[h - i]) <= _EPS for i in pairs):
        out = at(0) * w[h]
        for j in range(-h, 0):
            out = out + (at(j) + at(-j)) * w[h + j]
    elif all(abs(w[h + i] + w[h - i]) <= _EPS for i in pairs):
        out = at(0) * w[h]
        for j in range(-h, 0):
            out = out + (at(j) - at(-j)) * w[h + j]
    else:
        out = at(h) * w[2 * h]
        for j in range(-h, h):
            out = out + at(j) * w[h + j]
    return out


def _polyfit(t: np.ndarray, y: np.ndarray, order: int) -> np.ndarray:
    """scipy.signal's polyfit (column-scaled Vandermonde, gelsd) of each column of y (K, M)."""
    if not np.all(np.isfinite(y)):
        raise ValueError("array must not contain infs or NaNs")      # scipy.linalg.lstsq's check
    lhs = t[:, None] ** np.arange(order + 1, dtype=t.dtype)[::-1][None, :]
    scale = np.sqrt(np.sum(lhs * lhs, axis=0))
    lhs /= scale
    c = np.linalg.lstsq(lhs, y, rcond=t.shape[0] * _EPS)[0]
    return (c.T / scale).T


def savgol_derivative(x: np.ndarray, window: int, order: int, delta: float) -> np.ndarray:
    """d/dt along axis 0 of x (N, ..., float64) sampled every delta s (odd window <= N samples, order <
    window): the interior by the Savitzky-Golay filter, the first and last window // 2 samples
    from a polynomial fit of the first and last window samples (scipy's mode='interp')."""
    x = np.asarray(x, dtype=np.float64)
    n = len(x)
    if window % 2 == 0 or not order < window <= n:
        raise ValueError(f"window {window}, order {order}, {n} samples: need an odd order < window <= samples")
    y = _correlate(x, _coeffs(window, order, delta)[::-1])
    half = window // 2
    t = np.arange(window, dtype=x.dtype)
    for lo, first in ((0, 0), (n - window, n - half)):
        p = _polyfit(t, x[lo:lo + window].reshape(window, -1), order)
        dp = p[:-1] * np.arange(order, 0, -1, dtype=p.dtype).reshape(order, 1)      # d/dt of the fit
        at = np.arange(first - lo, first - lo + half, dtype=dp.dtype).reshape(-1, 1)
        v = np.zeros_like(at)
        for c in dp:                                       # Horner, as scipy's polyval
            v = v * at + c
        y[first:first + half] = (v / delta).reshape((half,) + x.shape[1:])
    return y
