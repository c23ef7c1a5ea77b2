"""The compiled (numba) kernels of the box-push search; see :mod:`meetpoint.search`.

:func:`locus_minima_compiled` is :func:`meetpoint.search._generic_minima` (the numpy version)
one (triple, branch) at a time: the same floating-point operations on the same operands in the
same order, so the same bits (``tests/meetpoint/test_push_reuse.py`` checks it, and the other
kernels), without the numpy version's temporary arrays and its ~150 Python-level array passes
per batch.  numba
contracts nothing into fused multiply-adds unless asked (no ``fastmath``), and its ``sqrt`` and
``hypot`` are the C library's, which numpy calls too.

:func:`joint_bound_compiled` is :func:`meetpoint.search.joint_bound` the same way, and the rest
of the bounded search's arithmetic follows it: :func:`pair_bounds_compiled` (the pair bounds of
:meth:`~meetpoint.search.PushSearch.lower_bounds`), :func:`triple_bounds_compiled` (the triples of
a batch worth refining, in order), :func:`triple_candidates_compiled` (windows, locus minima and
the concentric case of :func:`~meetpoint.search._triple_candidates`) and
:func:`live_candidates_compiled` (the candidates to test for feasibility, in order).  Each is the
numpy code beside its call one element at a time, in the same operations and order; what stays
in Python is the search's loop and the feasibility tests (shapely and the visibility kernel).
Imported only once a process has done enough box-push searching to pay for loading numba (see
:data:`meetpoint.search.COMPILED_ABOVE`); from then on the search uses these kernels, and
:func:`meetpoint._kernels.segment_status` the compiled visibility kernel.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from meetpoint._compiled import segment_status_compiled
from meetpoint._kernels import BLOCKED, DEGENERATE


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False, inline="always")
def _np_max(a: float, b: float) -> float:  # pragma: no cover - compiled
    """``np.maximum`` for two floats (NaN wins)."""
    return a if (a >= b or a != a) else b


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False, inline="always")
def _np_min(a: float, b: float) -> float:  # pragma: no cover - compiled
    """``np.minimum`` for two floats (NaN wins)."""
    return a if (a <= b or a != a) else b


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False, inline="always")
def _free_meet_one(
    ta: float, tb: float, d: float, ka: float, kb: float, kab: float
) -> float:  # pragma: no cover
    """:func:`meetpoint.search.free_meet` for one pair (``kab = ka + kb``), the same operations."""
    return _np_max(_np_max(ta, tb), (d + ka * ta + kb * tb) / kab)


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
def _locus_one(  # pragma: no cover - compiled
    a0: float,
    a1: float,
    b0: float,
    b1: float,
    g0: float,
    g1: float,
    al: float,
    ga: float,
    dti: float,
    lo_i: float,
    h: float,
    ka: float,
    kb: float,
    kj: float,
    steps: npt.NDArray[np.float64],
    golden: float,
    golden_steps: int,
    samples: npt.NDArray[np.float64],
    values: npt.NDArray[np.float64],
    points: npt.NDArray[np.float64],
    row: int,
) -> None:
    """The locus minima of one triple's two branches into ``values[row]``, ``points[row]``.

    Both branches are refined in the same loops, each with exactly its own operations (so the
    same bits as one branch after the other): their golden-section steps are two independent
    chains of dependent evaluations, which the processor overlaps."""
    ns = steps.shape[0]
    diff0, diff1 = b0 - a0, b1 - a1
    d = math.hypot(diff0, diff1)
    safe = d if d > 0 else 1.0
    c, sn = diff0 / safe, diff1 / safe
    for k in range(ns):
        samples[k] = lo_i + (h - lo_i) * steps[k]
    width = (h - lo_i) / (ns - 1)
    # branch 0 is the upper side of n_a -> n_b (side +1), branch 1 the lower (side -1)
    best_k0, best_v0, best_k1, best_v1 = 0, 0.0, 0, 0.0
    for k in range(ns):
        v0 = _phi(samples[k], a0, a1, d, safe, c, sn, ka, kb, dti, 1.0, al, ga, g0, g1, kj)[0]
        v1 = _phi(samples[k], a0, a1, d, safe, c, sn, ka, kb, dti, -1.0, al, ga, g0, g1, kj)[0]
        # np.argmin: the first minimum, a NaN counting as the minimum
        if k == 0 or (best_v0 == best_v0 and (v0 < best_v0 or v0 != v0)):
            best_k0, best_v0 = k, v0
        if k == 0 or (best_v1 == best_v1 and (v1 < best_v1 or v1 != v1)):
            best_k1, best_v1 = k, v1
    centre0, centre1 = samples[best_k0], samples[best_k1]
    x00, x10 = _np_max(lo_i, centre0 - width), _np_min(h, centre0 + width)
    x01, x11 = _np_max(lo_i, centre1 - width), _np_min(h, centre1 + width)
    for _ in range(golden_steps):
        cc0 = x10 - golden * (x10 - x00)
        e0 = x00 + golden * (x10 - x00)
        cc1 = x11 - golden * (x11 - x01)
        e1 = x01 + golden * (x11 - x01)
        fc0 = _phi(cc0, a0, a1, d, safe, c, sn, ka, kb, dti, 1.0, al, ga, g0, g1, kj)[0]
        fe0 = _phi(e0, a0, a1, d, safe, c, sn, ka, kb, dti, 1.0, al, ga, g0, g1, kj)[0]
        fc1 = _phi(cc1, a0, a1, d, safe, c, sn, ka, kb, dti, -1.0, al, ga, g0, g1, kj)[0]
        fe1 = _phi(e1, a0, a1, d, safe, c, sn, ka, kb, dti, -1.0, al, ga, g0, g1, kj)[0]
        if fc0 < fe0:
            x10 = e0
        else:
            x00 = cc0
        if fc1 < fe1:
            x11 = e1
        else:
            x01 = cc1
    for branch in range(2):
        side = 1.0 if branch == 0 else -1.0
        centre = centre0 if branch == 0 else centre1
        x0 = x00 if branch == 0 else x01
        x1 = x10 if branch == 0 else x11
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
        values[row, branch] = pick_v
        points[row, branch, 0] = m0
        points[row, branch, 1] = m1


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
    values = np.empty((n, 2))
    points = np.empty((n, 2, 2))
    samples = np.empty(steps.shape[0])
    for i in range(n):
        _locus_one(
            a[i, 0], a[i, 1], b[i, 0], b[i, 1], g[i, 0], g[i, 1], alpha[i], gamma[i], dt[i], lo[i], hi[i],
            ka, kb, kj, steps, golden, golden_steps, samples, values, points, i,
        )  # fmt: skip
    return values, points


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False, inline="always")
def _windows_one(d: float, k1: float, k2: float, dt: float) -> tuple[float, float, bool]:  # pragma: no cover
    """:func:`meetpoint._numeric.windows` of one triple: (lo, hi, nonempty)."""
    eps = 1e-12
    t_l = (d + k2 * dt) / (k1 + k2)
    lo = _np_max(_np_max(0.0, dt), t_l)
    if k1 > k2:
        hi = (d - k2 * dt) / (k1 - k2)
        lo = _np_max(lo, -(d + k2 * dt) / (k1 - k2))
        ok = lo <= hi + eps * (abs(lo) + abs(hi) + abs(dt))
    elif k2 > k1:
        hi = (d + k2 * dt) / (k2 - k1)
        lo = _np_max(lo, (k2 * dt - d) / (k2 - k1))
        ok = lo <= hi + eps * (abs(lo) + abs(hi) + abs(dt))
    else:
        hi = np.inf
        ok = abs(k1 * dt) <= d + eps * (d + abs(k1 * dt))
    return lo, _np_max(lo, hi), ok


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)
def triple_candidates_compiled(  # pragma: no cover - compiled
    a: npt.NDArray[np.float64],
    alpha: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    beta: npt.NDArray[np.float64],
    g: npt.NDArray[np.float64],
    gamma: npt.NDArray[np.float64],
    ka: float,
    kb: float,
    kj: float,
    cap: float,
    steps: npt.NDArray[np.float64],
    golden: float,
    golden_steps: int,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """:func:`meetpoint.search._triple_candidates` one triple at a time, the same operations in
    order: values (T, 2) and points (T, 2, 2)."""
    n = a.shape[0]
    values = np.full((n, 2), np.inf)
    points = np.zeros((n, 2, 2))
    samples = np.empty(steps.shape[0])
    inv = 1 / ka - 1 / kb
    for i in range(n):
        a0, a1, b0, b1 = a[i, 0], a[i, 1], b[i, 0], b[i, 1]
        d = math.hypot(b0 - a0, b1 - a1)
        dt = beta[i] - alpha[i]
        lo, hi, ok = _windows_one(d, ka, kb, dt)
        hi = _np_min(hi, cap - alpha[i])
        ok = ok and lo <= hi
        if not ok:
            continue
        # coincident nodes (up to rounding of their coordinates) take the concentric branch
        if d > 1e-12 * _np_max(_np_max(abs(a0), abs(a1)), _np_max(abs(b0), abs(b1))):
            _locus_one(
                a0, a1, b0, b1, g[i, 0], g[i, 1], alpha[i], gamma[i], dt, lo, hi,
                ka, kb, kj, steps, golden, golden_steps, samples, values, points, i,
            )  # fmt: skip
        elif abs(inv) > 0:
            r = (beta[i] - alpha[i]) / inv
            t = alpha[i] + _np_max(r, 0.0) / ka
            t0, t1 = g[i, 0] - a0, g[i, 1] - a1
            dist = math.hypot(t0, t1)
            u0, u1 = (t0 / dist, t1 / dist) if dist > 0 else (1.0, 0.0)
            m0 = a0 + u0 * _np_max(r, 0.0)
            m1 = a1 + u1 * _np_max(r, 0.0)
            v = t + (gamma[i] + math.hypot(m0 - g[i, 0], m1 - g[i, 1])) / kj
            values[i, 0] = v if r >= 0 else np.inf
            points[i, 0, 0] = m0
            points[i, 0, 1] = m1
    return values, points


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)
def live_candidates_compiled(  # pragma: no cover - compiled
    values: npt.NDArray[np.float64],
    rank: npt.NDArray[np.int64],
    cap: float,
    best_v: float,
    best_i: int,
    has_best: bool,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Flat indices (2 triple + branch) of the candidates below ``cap`` that beat (``best_v``,
    ``best_i``) if ``has_best``, in flat order, with their values and ``2 rank + branch`` (the
    caller sorts: numba's stable sorts take seconds to compile)."""
    n = values.shape[0]
    keep = np.empty(2 * n, dtype=np.int64)
    key_v = np.empty(2 * n)
    key_i = np.empty(2 * n, dtype=np.int64)
    count = 0
    for t in range(n):
        for branch in range(2):
            v = values[t, branch]
            fi = 2 * rank[t] + branch
            if v < cap and (not has_best or v < best_v or (v == best_v and fi < best_i)):
                keep[count] = 2 * t + branch
                key_v[count] = v
                key_i[count] = fi
                count += 1
    return keep[:count], key_v[:count], key_i[:count]


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)
def _joint_one(  # pragma: no cover - compiled
    tai: float,
    tbi: float,
    gai: float,
    gbi: float,
    di: float,
    ka: float,
    kb: float,
    kj: float,
    la: npt.NDArray[np.float64],
    lb: npt.NDArray[np.float64],
    lc: npt.NDArray[np.float64],
) -> float:
    """:func:`meetpoint.search.joint_bound` of one pair (``la``, ``lb``, ``lc``: scratch of 9)."""
    kab = max(ka, kb)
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
    return best - 1e-12 * (abs(best) + abs(tai) + abs(tbi))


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
    la, lb, lc = np.empty(9), np.empty(9), np.empty(9)
    for i in range(n):
        out[i] = _joint_one(ta[i], tb[i], ga[i], gb[i], d[i], ka, kb, kj, la, lb, lc)
    return out


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)
def pair_bounds_compiled(  # pragma: no cover - compiled
    ap: npt.NDArray[np.float64],
    at: npt.NDArray[np.float64],
    bp: npt.NDArray[np.float64],
    bt: npt.NDArray[np.float64],
    gamma_a: npt.NDArray[np.float64],
    gamma_b: npt.NDArray[np.float64],
    ka: float,
    kb: float,
    kj: float,
    cap: float,
) -> npt.NDArray[np.float64]:
    """:meth:`meetpoint.search.PushSearch.lower_bounds` one pair at a time, the same operations
    in order: (A, B) lower bounds (s), the joint bound only where bounds 1-3 are below ``cap``.

    Where bound 2 or 3 alone is at or above ``cap`` (or NaN), the entry is that bound: the pair
    is never evaluated, whatever its exact bound (at least as high), and the distance between
    the nodes is never computed.  Every entry below ``cap`` has the numpy version's bits."""
    na, nb = ap.shape[0], bp.shape[0]
    out = np.empty((na, nb))
    la, lb, lc = np.empty(9), np.empty(9), np.empty(9)
    kaj, kbj, kab = max(ka, kj), max(kb, kj), ka + kb
    lb_b = np.empty(nb)
    for j in range(nb):
        lb_b[j] = bt[j] + gamma_b[j] / kbj
    for i in range(na):
        ta, lb_a = at[i], at[i] + gamma_a[i] / kaj
        for j in range(nb):
            tb = bt[j]
            partial = _np_max(lb_a, lb_b[j])
            if not partial < cap:
                out[i, j] = partial  # max(meet, partial) >= partial >= cap: never evaluated
                continue
            d = math.hypot(ap[i, 0] - bp[j, 0], ap[i, 1] - bp[j, 1])
            meet = _free_meet_one(ta, tb, d, ka, kb, kab)
            v = _np_max(meet, partial)
            if v < cap:
                v = _np_max(v, _joint_one(ta, tb, gamma_a[i], gamma_b[j], d, ka, kb, kj, la, lb, lc))
            out[i, j] = v
    return out


_LOCUS_LENGTH_SLACK = 1e-7
"""Relative error allowed for a computed locus point's distances to the pair's nodes (see
:func:`_locus_bound_one`): a point at a window's end, where a circle shrinks to its centre, can
sit ~1.5e-8 of the lengths away from the exact circles."""
_LOCUS_NEAR_COINCIDENT = 1e-4
"""Nodes closer than this fraction of the lengths involved get the joint bound instead: the
locus point's coordinates lose ``eps * length**2 / d`` there."""


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)
def _locus_bound_one(  # pragma: no cover - compiled
    ta: float,
    d: float,
    dt: float,
    lo: float,
    hi: float,
    gam: float,
    ha: float,
    hb: float,
    geo_a: float,
    geo_b: float,
    ka: float,
    kb: float,
    kj: float,
) -> float:
    """A lower bound (s) on the locus candidate of one triple with a usable window ``[lo, hi]``
    (the same window, capped, as :func:`triple_candidates_compiled`), or NaN where it promises
    nothing (the caller then uses the joint bound).

    A candidate is ``ta + s + (gam + |m - n_g|) / kj`` at a locus point m of some s in the
    window, where both arrive together: ``|m - n_a| = ka s`` and ``|m - n_b| = kb (s - dt)``.
    The triangle inequality gives ``|m - n_g| >= | |n_a - n_g| - ka s |`` (``ha``) and the same
    for n_b (``hb``); a feasible m sees n_a and n_g, so ``gam + |m - n_g| >= D(m, goal) >=
    geo_a - ka s`` (``geo_a``: the geodesic from n_a to the goal), and the same for n_b.  So the
    candidate is at least the convex piecewise-linear ``ta + s + max(lines) / kj`` at the same s,
    whose minimum over the window sits at an end or where a rising line meets a falling one.
    Each length is charged :data:`_LOCUS_LENGTH_SLACK` of the lengths for the computed point's
    rounding.  Unlike the joint bound this keeps the window and the equal arrival of the
    locus (neither robot waits on it)."""
    r_hi = ka * hi + kb * (hi - dt)
    if not (math.isfinite(r_hi) and math.isfinite(gam + ha + hb)):
        return np.nan
    if d < _LOCUS_NEAR_COINCIDENT * (d + r_hi + ha + hb):
        return np.nan
    # error of a length at s: e0 + e1 s (s - dt >= 0 inside the window)
    e1 = _LOCUS_LENGTH_SLACK * (ka + kb)
    e0 = _LOCUS_LENGTH_SLACK * (d + ha + hb - kb * dt)
    # lines c + k s bounding gam + |m - n_g| from below (numerator of the push time)
    c_fall_a = _np_max(gam + ha, geo_a) - e0
    c_fall_b = _np_max(gam + hb, geo_b) + kb * dt - e0
    cs = (c_fall_a, gam - ha - e0, c_fall_b, gam - hb - kb * dt - e0, gam)
    ks = (-ka - e1, ka - e1, -kb - e1, kb - e1, 0.0)
    best = np.inf
    # the ends, and every crossing of a line the objective falls along with one it rises along
    for p in range(27):
        if p == 0:
            s = lo
        elif p == 1:
            s = hi
        else:
            fall, rise = divmod(p - 2, 5)
            if not (1.0 + ks[fall] / kj < 0.0 <= 1.0 + ks[rise] / kj):
                continue
            s = (cs[fall] - cs[rise]) / (ks[rise] - ks[fall])
            if not lo < s < hi:
                continue
        top = cs[0] + ks[0] * s
        for q in range(1, 5):
            top = _np_max(top, cs[q] + ks[q] * s)
        best = _np_min(best, ta + s + top / kj)
    return best - 1e-12 * (abs(best) + abs(ta) + abs(ta + dt))


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)
def triple_bounds_compiled(  # pragma: no cover - compiled
    ia: npt.NDArray[np.int64],
    ib: npt.NDArray[np.int64],
    pair_lb: npt.NDArray[np.float64],
    ap: npt.NDArray[np.float64],
    at: npt.NDArray[np.float64],
    bp: npt.NDArray[np.float64],
    bt: npt.NDArray[np.float64],
    gp: npt.NDArray[np.float64],
    gt: npt.NDArray[np.float64],
    gamma_a: npt.NDArray[np.float64],
    gamma_b: npt.NDArray[np.float64],
    ka: float,
    kb: float,
    kj: float,
    cap: float,
    rounding: float,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """The triples of a batch worth refining below ``cap`` (flat index ``pair * ng + goal
    node``), in flat order, and a lower bound (s) on each one's locus candidates; the caller
    sorts them (stable): numba's stable sorts take seconds to compile.

    Not the numpy version's bounds: the bounded search only needs them admissible (below every
    feasible candidate of the triple, up to the slack of ``_beyond``), since the batch's answer
    is its feasible candidate of least (value, flat index) whichever triples are refined first
    and whichever are skipped for a bound beyond it.  A triple is left out when its window,
    capped as :func:`triple_candidates_compiled` caps it, is empty (no candidate at all), or
    when its bound is beyond ``cap``.  The bound is the numpy version's meeting and push bounds,
    the pair's bound, and :func:`_locus_bound_one` (the joint bound where that promises
    nothing: near-coincident nodes)."""
    ng = gp.shape[0]
    n = ia.shape[0] * ng
    found = np.empty(n, dtype=np.int64)
    bound = np.empty(n)
    la, lb, lc = np.empty(9), np.empty(9), np.empty(9)
    kaj, kbj, kab = max(ka, kj), max(kb, kj), ka + kb
    inv = 1 / ka - 1 / kb
    count = 0
    for p in range(ia.shape[0]):
        i, j = ia[p], ib[p]
        ta, tb = at[i], bt[j]
        a0, a1, b0, b1 = ap[i, 0], ap[i, 1], bp[j, 0], bp[j, 1]
        d = math.hypot(b0 - a0, b1 - a1)
        meet = _free_meet_one(ta, tb, d, ka, kb, kab)
        # the window of every triple of the pair, capped as the candidates' kernel caps it
        dt = tb - ta
        lo, hi, ok = _windows_one(d, ka, kb, dt)
        hi = _np_min(hi, cap - ta)
        if not (ok and lo <= hi):
            continue  # no candidate on either branch
        generic = d > 1e-12 * _np_max(_np_max(abs(a0), abs(a1)), _np_max(abs(b0), abs(b1)))
        if not generic and not abs(inv) > 0:
            continue  # coincident nodes at equal speeds: no candidate
        for k in range(ng):
            gam = gt[k]
            # lb0 below is at least each of these (a max of sums of them and lengths >= 0)
            if not (meet + gam / kj < cap and ta + gam / kj < cap and tb + gam / kj < cap):
                continue
            ha = math.hypot(a0 - gp[k, 0], a1 - gp[k, 1])
            hb = math.hypot(b0 - gp[k, 0], b1 - gp[k, 1])
            lb0 = _np_max(meet + gam / kj, _np_max(ta + gam / kj + ha / kaj, tb + gam / kj + hb / kbj))
            if not lb0 < cap:
                continue
            v = _np_max(lb0, pair_lb[p])
            locus = np.nan
            if generic:
                locus = _locus_bound_one(ta, d, dt, lo, hi, gam, ha, hb, gamma_a[i], gamma_b[j], ka, kb, kj)
            if locus == locus:
                v = _np_max(v, locus)
            else:
                v = _np_max(v, _joint_one(ta, tb, gam + ha, gam + hb, d, ka, kb, kj, la, lb, lc))
            if v > cap + rounding * (abs(cap) + abs(v)):
                continue
            found[count] = p * ng + k
            bound[count] = v
            count += 1
    return found[:count], bound[:count]


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)
def first_seeing(  # pragma: no cover - compiled
    points: npt.NDArray[np.float64],
    node_a: npt.NDArray[np.float64],
    node_b: npt.NDArray[np.float64],
    node_g: npt.NDArray[np.float64],
    edges: npt.NDArray[np.float64],
    tol: float,
    start: int,
) -> tuple[int, bool]:
    """The first candidate from ``start`` on whose segments to its three nodes no edge blocks
    (:func:`meetpoint._compiled.segment_status_compiled` of each, with ``tol``), and whether one
    of them is DEGENERATE (then the caller decides it exactly); (-1, False) if none."""
    seg_s = np.empty((3, 2))
    seg_e = np.empty((3, 2))
    for i in range(start, points.shape[0]):
        for r in range(3):
            seg_s[r, 0], seg_s[r, 1] = points[i, 0], points[i, 1]
        seg_e[0, 0], seg_e[0, 1] = node_a[i, 0], node_a[i, 1]
        seg_e[1, 0], seg_e[1, 1] = node_b[i, 0], node_b[i, 1]
        seg_e[2, 0], seg_e[2, 1] = node_g[i, 0], node_g[i, 1]
        status = segment_status_compiled(seg_s, seg_e, edges, tol)
        if status[0] == BLOCKED or status[1] == BLOCKED or status[2] == BLOCKED:
            continue
        return i, (status[0] == DEGENERATE or status[1] == DEGENERATE or status[2] == DEGENERATE)
    return -1, False
