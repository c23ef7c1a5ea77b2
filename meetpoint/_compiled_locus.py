"""The compiled (numba) kernels of the box-push search; see :mod:`meetpoint.search`.

:func:`locus_minima_compiled` is :func:`meetpoint.search._generic_minima` (the numpy version)
one (triple, branch) at a time: the same floating-point operations on the same operands in the
same order, so the same bits (``tests/meetpoint/test_locus_kernel.py`` checks it), without the
numpy version's temporary arrays and its ~150 Python-level array passes per batch.  numba
contracts nothing into fused multiply-adds unless asked (no ``fastmath``), and its ``sqrt`` and
``hypot`` are the C library's, which numpy calls too.

:func:`joint_bound_compiled` is :func:`meetpoint.search.joint_bound` the same way.  Imported
only once a process has done enough box-push searching to pay for loading numba (see
:data:`meetpoint.search.COMPILED_ABOVE`); from then on the search uses both kernels, and
:func:`meetpoint._kernels.segment_status` the compiled visibility kernel.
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


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)
def joint_bound_compiled(  # pragma: no cover - compiled
    ta: npt.NDArray[np.float64],
    tb: npt.NDArray[np.float64],
    ga: npt.NDArray[np.float64],
    gb: npt.NDArray[np.float64],
    d: npt.NDArray[np.float64],
    ka: float,
    kb: float,
    kj: float,
) -> npt.NDArray[np.float64]:
    """:func:`meetpoint.search.joint_bound` one pair at a time, the same operations in order."""
    n = ta.shape[0]
    out = np.empty(n)
    la = np.empty(9)
    lb = np.empty(9)
    lc = np.empty(9)
    kab = max(ka, kb)
    for i in range(n):
        tai, tbi, gai, gbi, di = ta[i], tb[i], ga[i], gb[i], d[i]
        # lines a*ra + b*rb = c, as listed in joint_bound
        la[0], lb[0], lc[0] = 1.0, 0.0, 0.0
        la[1], lb[1], lc[1] = 0.0, 1.0, 0.0
        la[2], lb[2], lc[2] = 1.0, 1.0, di
        la[3], lb[3], lc[3] = 1.0, -1.0, di
        la[4], lb[4], lc[4] = -1.0, 1.0, di
        la[5], lb[5], lc[5] = 1.0 / ka, -1.0 / kb, tbi - tai
        la[6], lb[6], lc[6] = 1.0, -1.0, gai - gbi
        la[7], lb[7], lc[7] = 1.0, 0.0, gai
        la[8], lb[8], lc[8] = 0.0, 1.0, gbi
        fa = abs(gai) if math.isfinite(gai) else 0.0
        fb = abs(gbi) if math.isfinite(gbi) else 0.0
        slack = 1e-9 * _np_max(_np_max(di, _np_max(fa, fb)), abs(tbi - tai) * kab)
        best = np.inf
        for p in range(9):
            a1, b1, c1 = la[p], lb[p], lc[p]
            for q in range(p + 1, 9):
                a2, b2, c2 = la[q], lb[q], lc[q]
                det = a1 * b2 - a2 * b1
                ok = abs(det) > 1e-12 * (abs(a1 * b2) + abs(a2 * b1))
                safe = det if ok else 1.0
                ra = (c1 * b2 - c2 * b1) / safe
                rb = (a1 * c2 - a2 * c1) / safe
                ok = ok and ra >= -slack and rb >= -slack and ra + rb >= di - slack
                ok = ok and abs(ra - rb) <= di + slack
                if not ok:
                    continue
                ra, rb = _np_max(ra, 0.0), _np_max(rb, 0.0)
                value = _np_max(tai + ra / ka, tbi + rb / kb) + _np_max(0.0, _np_max(gai - ra, gbi - rb)) / kj
                best = _np_min(best, value)
        out[i] = best - 1e-12 * (abs(best) + abs(tai) + abs(tbi))
    return out
