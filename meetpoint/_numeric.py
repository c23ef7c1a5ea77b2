"""Vectorised kernels shared by the searches: Thm 2 windows and points over arrays, and
golden-section refinement.  Pure numpy; shapes broadcast elementwise."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0
_EPS = 1e-12


def windows(d: FloatArray, k1: float, k2: float, dt: FloatArray) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Vectorised :func:`meetpoint.locus.meet_window`: (lo, hi, nonempty) in R1's clock.

    Emptiness allows a slack of 1e-12 relative to the times involved (never an absolute one), as
    the scalar version does.
    """
    t_l = (d + k2 * dt) / (k1 + k2)
    lo = np.maximum(np.maximum(0.0, dt), t_l)
    if k1 > k2:
        hi = (d - k2 * dt) / (k1 - k2)
        lo = np.maximum(lo, -(d + k2 * dt) / (k1 - k2))
        ok = lo <= hi + _EPS * (np.abs(lo) + np.abs(hi) + np.abs(dt))
    elif k2 > k1:
        hi = (d + k2 * dt) / (k2 - k1)
        lo = np.maximum(lo, (k2 * dt - d) / (k2 - k1))
        ok = lo <= hi + _EPS * (np.abs(lo) + np.abs(hi) + np.abs(dt))
    else:
        hi = np.full_like(lo, np.inf)
        ok = np.abs(k1 * dt) <= d + _EPS * (d + np.abs(k1 * dt))
    return lo, np.maximum(lo, hi), ok


def locus_points(
    a: FloatArray,
    b: FloatArray,
    k1: float,
    k2: float,
    dt: FloatArray,
    s: FloatArray,
    side: float | FloatArray,
) -> FloatArray:
    """Meet points (..., 2) at relative time ``s`` on a side (+1 upper, -1 lower) of a -> b.

    ERRATA Thm 2: ``x = (d^2 + r1^2 - r2^2)/(2d)``, ``y = ±sqrt(r1^2 - x^2)`` (clipped at 0 where
    rounding makes it negative at the window's ends), rotated onto a -> b (Cor. 1).
    """
    diff = b - a
    d = np.hypot(diff[..., 0], diff[..., 1])
    safe = np.where(d > 0, d, 1.0)
    r1 = k1 * np.maximum(s, 0.0)
    r2 = k2 * np.maximum(s - dt, 0.0)
    x = (d * d + r1 * r1 - r2 * r2) / (2.0 * safe)
    y = side * np.sqrt(np.maximum(r1 * r1 - x * x, 0.0))
    c, sn = diff[..., 0] / safe, diff[..., 1] / safe
    return np.stack([a[..., 0] + c * x - sn * y, a[..., 1] + sn * x + c * y], axis=-1)
