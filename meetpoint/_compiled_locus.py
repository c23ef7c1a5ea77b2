"""The compiled (numba) locus-minimum kernel of the box-push search; see :mod:`meetpoint.search`.

:func:`locus_minima_compiled` is :func:`meetpoint.search._generic_minima` (the numpy version)
one (triple, branch) at a time: the same floating-point operations on the same operands in the
same order, so the same bits (``tests/meetpoint/test_locus_kernel.py`` checks it), without the
numpy version's temporary arrays and its ~150 Python-level array passes per batch.  numba
contracts nothing into fused multiply-adds unless asked (no ``fastmath``), and its ``sqrt`` and
``hypot`` are the C library's, which numpy calls too.

Imported only once a process has done enough box-push searching to pay for loading numba (see
:data:`meetpoint.search.COMPILED_ABOVE`).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False, inline="always")
def _np_max(a: float, b: float) -> float:  # pragma: no cover - compiled
    """``np.maximum`` for two floats (NaN wins)."""
    return a if (a >= b or a != a) else b


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False, inline="always")
def _np_min(a: float, b: float) -> float:  # pragma: no cover - compiled
    """``np.minimum`` for two floats (NaN wins)."""
    return a if (a <= b or a != a) else b


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False, inline="always")
def _phi(  # pragma: no cover - compiled
    s: float,
    a0: float,
    a1: float,
    d: float,
    safe: float,
    c: float,
    sn: float,
    k1: float,
    k2: float,
    dt: float,
    side: float,
    al: float,
    ga: float,
    g0: float,
    g1: float,
    kj: float,
) -> tuple[float, float, float]:
    """Finish time at relative time ``s`` on the locus, and the locus point there (x, y)."""
    r1 = k1 * _np_max(s, 0.0)
    r2 = k2 * _np_max(s - dt, 0.0)
    x = (d * d + r1 * r1 - r2 * r2) / (2.0 * safe)
    y = side * math.sqrt(_np_max(r1 * r1 - x * x, 0.0))
    m0 = a0 + c * x - sn * y
    m1 = a1 + sn * x + c * y
    return al + s + (ga + math.hypot(m0 - g0, m1 - g1)) / kj, m0, m1


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)
def locus_minima_compiled(  # pragma: no cover - compiled
    a: npt.NDArray[np.float64],
    alpha: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    g: npt.NDArray[np.float64],
    gamma: npt.NDArray[np.float64],
    dt: npt.NDArray[np.float64],
    lo: npt.NDArray[np.float64],
    hi: npt.NDArray[np.float64],
    ka: float,
    kb: float,
    kj: float,
    steps: npt.NDArray[np.float64],
    golden: float,
    golden_steps: int,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Values (T, 2) and points (T, 2, 2) of the locus minima of each triple's two branches."""
    n = a.shape[0]
    ns = steps.shape[0]
    values = np.empty((n, 2))
    points = np.empty((n, 2, 2))
    samples = np.empty(ns)
    for i in range(n):
        a0, a1 = a[i, 0], a[i, 1]
        diff0, diff1 = b[i, 0] - a0, b[i, 1] - a1
        d = math.hypot(diff0, diff1)
        safe = d if d > 0 else 1.0
        c, sn = diff0 / safe, diff1 / safe
        al, ga, dti = alpha[i], gamma[i], dt[i]
        g0, g1 = g[i, 0], g[i, 1]
        lo_i, h = lo[i], hi[i]
        for k in range(ns):
            samples[k] = lo_i + (h - lo_i) * steps[k]
        width = (h - lo_i) / (ns - 1)
        for branch in range(2):
            side = 1.0 if branch == 0 else -1.0
            best_k = 0
            best_v = 0.0
            for k in range(ns):
                v = _phi(samples[k], a0, a1, d, safe, c, sn, ka, kb, dti, side, al, ga, g0, g1, kj)[0]
                # np.argmin: the first minimum, a NaN counting as the minimum
                if k == 0 or (best_v == best_v and (v < best_v or v != v)):
                    best_k, best_v = k, v
            centre = samples[best_k]
            x0 = _np_max(lo_i, centre - width)
            x1 = _np_min(h, centre + width)
            for _ in range(golden_steps):
                cc = x1 - golden * (x1 - x0)
                e = x0 + golden * (x1 - x0)
                fc = _phi(cc, a0, a1, d, safe, c, sn, ka, kb, dti, side, al, ga, g0, g1, kj)[0]
                fe = _phi(e, a0, a1, d, safe, c, sn, ka, kb, dti, side, al, ga, g0, g1, kj)[0]
                if fc < fe:
                    x1 = e
                else:
                    x0 = cc
            # the sampled best, the refined point and both window ends compete
            cands = (centre, (x0 + x1) / 2.0, lo_i, h)
            pick_s = centre
            pick_v = 0.0
            for k in range(4):
                s = cands[k]
                v = _phi(s, a0, a1, d, safe, c, sn, ka, kb, dti, side, al, ga, g0, g1, kj)[0]
                if k == 0 or (pick_v == pick_v and (v < pick_v or v != v)):
                    pick_s, pick_v = s, v
            _, m0, m1 = _phi(pick_s, a0, a1, d, safe, c, sn, ka, kb, dti, side, al, ga, g0, g1, kj)
            values[i, branch] = pick_v
            points[i, branch, 0] = m0
            points[i, branch, 1] = m1
    return values, points
