"""Segment-visibility kernels: a numpy one for small jobs and a compiled (numba) one for large.

Shapely's prepared ``covers`` costs ~40 µs per segment against a 1000-vertex free region; the
visibility graph needs ~10^5 segment tests, so the common case runs here instead: exact orientation
tests of each segment against every boundary edge.  Segments that merely touch a vertex or run along
an edge are reported as *degenerate* and re-checked exactly with shapely by the caller, so the
kernels never have to decide a touching case.

Both kernels give bit-identical answers.  The compiled one is ~15x faster per segment-edge test
(~3 ns against ~40 ns), but loading it costs ~0.4 s (numba's import and its on-disk cache), and
~1.5 s more on the first run after installation, when numba compiles it.  So a process starts on
the numpy kernel and loads the compiled one only once its work would have paid for the load: a
single job, or all numpy jobs so far, above :data:`COMPILED_ABOVE` tests (rent-or-buy on the
count of tests, so at most about twice the better choice in hindsight for large jobs; the numpy
calls' fixed overhead is not counted, so a robot process pricing tasks in a small warehouse never
loads numba and its ~50 MB of resident memory).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from functools import cache
from typing import Any

import numpy as np
import numpy.typing as npt

FREE = 0
BLOCKED = 1
DEGENERATE = 2


COMPILED_ABOVE = 10_000_000
"""Segment-edge tests (in one job, or in all numpy jobs of the process so far) above which the
compiled kernel is loaded: ~0.4 s of numpy work, about what loading the compiled kernel costs."""
_CHUNK = 1_000_000
"""Segment-edge pairs per bounding-box pass of the numpy kernel (bounds its temporary memory)."""
_numpy_tests = 0  # tests run by the numpy kernel in this process (an estimate under threads)


def segment_status(
    starts: npt.NDArray[np.float64],
    ends: npt.NDArray[np.float64],
    edges: npt.NDArray[np.float64],
    tol: float,
) -> npt.NDArray[np.int8]:
    """FREE, BLOCKED or DEGENERATE for each segment starts[i] -> ends[i] against ``edges`` (E, 4).

    ``tol`` is an absolute length (m): orientations within ``tol * length`` count as collinear.
    """
    global _numpy_tests
    # only tests count, not the numpy calls' fixed overhead: a process answering small queries
    # stays lean (no numba) however long it runs
    work = len(starts) * len(edges)
    # once numba is loaded in this process it is the faster kernel for every job size
    if "meetpoint._compiled" in sys.modules or max(work, _numpy_tests) > COMPILED_ABOVE:
        status: npt.NDArray[np.int8] = load_compiled_kernel()(starts, ends, edges, tol)
        return status
    _numpy_tests += work
    return _status_numpy(starts, ends, edges, tol)


def _status_numpy(
    starts: npt.NDArray[np.float64],
    ends: npt.NDArray[np.float64],
    edges: npt.NDArray[np.float64],
    tol: float,
) -> npt.NDArray[np.int8]:
    """The compiled kernel's tests, vectorised: a dense bounding-box filter, then the exact
    orientation tests on the (few) segment-edge pairs whose boxes overlap, in the same operation
    order as the compiled kernel so both give bit-identical answers."""
    out = np.zeros(len(starts), dtype=np.int8)
    if len(edges) == 0 or len(starts) == 0:
        return out
    cx_all, cy_all, dx_all, dy_all = edges[:, 0], edges[:, 1], edges[:, 2], edges[:, 3]
    e_minx, e_maxx = np.minimum(cx_all, dx_all), np.maximum(cx_all, dx_all)
    e_miny, e_maxy = np.minimum(cy_all, dy_all), np.maximum(cy_all, dy_all)
    step = max(1, _CHUNK // len(edges))
    for lo in range(0, len(starts), step):
        p_all, q_all = starts[lo : lo + step], ends[lo : lo + step]
        s_minx = (np.minimum(p_all[:, 0], q_all[:, 0]) - tol)[:, None]
        s_maxx = (np.maximum(p_all[:, 0], q_all[:, 0]) + tol)[:, None]
        s_miny = (np.minimum(p_all[:, 1], q_all[:, 1]) - tol)[:, None]
        s_maxy = (np.maximum(p_all[:, 1], q_all[:, 1]) + tol)[:, None]
        box = (e_maxx >= s_minx) & (e_minx <= s_maxx) & (e_maxy >= s_miny) & (e_miny <= s_maxy)
        si, ei = np.nonzero(box)
        if len(si) == 0:
            continue
        px, py = p_all[si, 0], p_all[si, 1]
        qx, qy = q_all[si, 0], q_all[si, 1]
        cx, cy, dx, dy = cx_all[ei], cy_all[ei], dx_all[ei], dy_all[ei]
        slen2 = (qx - px) ** 2 + (qy - py) ** 2
        elen2 = (dx - cx) ** 2 + (dy - cy) ** 2
        ts, te = tol * np.sqrt(slen2), tol * np.sqrt(elen2)
        o1 = (dx - cx) * (py - cy) - (dy - cy) * (px - cx)
        o2 = (dx - cx) * (qy - cy) - (dy - cy) * (qx - cx)
        o3 = (qx - px) * (cy - py) - (qy - py) * (cx - px)
        o4 = (qx - px) * (dy - py) - (qy - py) * (dx - px)
        crosses = (((o1 > te) & (o2 < -te)) | ((o1 < -te) & (o2 > te))) & (
            ((o3 > ts) & (o4 < -ts)) | ((o3 < -ts) & (o4 > ts))
        )
        # touching needs an end within tolerance of the other's line: test only those pairs
        near = np.flatnonzero(
            (np.abs(o1) <= te) | (np.abs(o2) <= te) | (np.abs(o3) <= ts) | (np.abs(o4) <= ts)
        )
        touch = np.zeros(len(si), dtype=bool)
        if len(near):
            px, py, qx, qy = px[near], py[near], qx[near], qy[near]
            cx, cy, dx, dy = cx[near], cy[near], dx[near], dy[near]
            o1, o2, o3, o4 = o1[near], o2[near], o3[near], o4[near]
            slen2, elen2, ts, te = slen2[near], elen2[near], ts[near], te[near]
            safe_s = np.where(slen2 > 0, slen2, 1.0)
            safe_e = np.where(elen2 > 0, elen2, 1.0)
            margin_s, margin_e = tol / np.sqrt(safe_s), tol / np.sqrt(safe_e)

            def inside(t: Any, margin: Any, length2: Any) -> Any:
                return (length2 > 0) & (margin < t) & (t < 1.0 - margin)

            t3 = ((cx - px) * (qx - px) + (cy - py) * (qy - py)) / safe_s
            t4 = ((dx - px) * (qx - px) + (dy - py) * (qy - py)) / safe_s
            t1 = ((px - cx) * (dx - cx) + (py - cy) * (dy - cy)) / safe_e
            t2 = ((qx - cx) * (dx - cx) + (qy - cy) * (dy - cy)) / safe_e
            touch[near] = (
                ((np.abs(o3) <= ts) & inside(t3, margin_s, slen2))
                | ((np.abs(o4) <= ts) & inside(t4, margin_s, slen2))
                | ((np.abs(o1) <= te) & inside(t1, margin_e, elen2))
                | ((np.abs(o2) <= te) & inside(t2, margin_e, elen2))
            )
        chunk = out[lo : lo + step]
        chunk[si[touch]] = DEGENERATE
        chunk[si[crosses]] = BLOCKED  # a crossing anywhere wins over touching elsewhere
    return out


@cache
def load_compiled_kernel() -> Callable[..., npt.NDArray[np.int8]]:
    """The compiled kernel, imported now (compiled, or loaded from numba's cache) if not yet.

    Worlds load it on their own when their work pays for it; a long-running process that will
    build large worlds can call this at start-up (in a background thread, say) to take the
    ~0.4 s load -- ~2 s on the first run after installation -- off its first answer.  numba caches
    the compiled code next to the module, or, where that is read-only (a system site-packages),
    in the user's cache directory (``NUMBA_CACHE_DIR`` overrides both).
    """
    from meetpoint._compiled import segment_status_compiled

    return segment_status_compiled
