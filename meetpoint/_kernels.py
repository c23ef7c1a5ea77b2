"""Segment-visibility kernels: a numpy one for small jobs and a compiled (numba) one for large.

Shapely's prepared ``covers`` costs ~40 µs per segment against a 1000-vertex free region; the
visibility graph needs ~10^5 segment tests, so the common case runs here instead: exact orientation
tests of each segment against every boundary edge.  Segments that merely touch a vertex or run along
an edge are reported as *degenerate* and re-checked exactly with shapely by the caller, so the
kernels never have to decide a touching case.

Both kernels give identical answers.  numba is imported only for jobs above
:data:`COMPILED_ABOVE` segment-edge tests: a robot process pricing tasks in a small warehouse never
pays numba's ~50 MB of resident memory and its compile time.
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


COMPILED_ABOVE = 20_000
"""Segment-edge test count above which the compiled kernel is used."""
_CHUNK = 250_000


def segment_status(
    starts: npt.NDArray[np.float64],
    ends: npt.NDArray[np.float64],
    edges: npt.NDArray[np.float64],
    tol: float,
) -> npt.NDArray[np.int8]:
    """FREE, BLOCKED or DEGENERATE for each segment starts[i] -> ends[i] against ``edges`` (E, 4).

    ``tol`` is an absolute length (m): orientations within ``tol * length`` count as collinear.
    """
    # once numba is loaded in this process it is the faster kernel for every job size
    if len(starts) * len(edges) > COMPILED_ABOVE or "meetpoint._compiled" in sys.modules:
        status: npt.NDArray[np.int8] = _compiled()(starts, ends, edges, tol)
        return status
    return _status_numpy(starts, ends, edges, tol)


def _status_numpy(
    starts: npt.NDArray[np.float64],
    ends: npt.NDArray[np.float64],
    edges: npt.NDArray[np.float64],
    tol: float,
) -> npt.NDArray[np.int8]:
    out = np.zeros(len(starts), dtype=np.int8)
    if len(edges) == 0 or len(starts) == 0:
        return out
    step = max(1, _CHUNK // len(edges))
    c, d = edges[None, :, 0:2], edges[None, :, 2:4]
    e = d - c
    elen2 = (e**2).sum(-1)
    elen = np.sqrt(elen2)
    for lo in range(0, len(starts), step):
        p = starts[lo : lo + step, None, :]
        q = ends[lo : lo + step, None, :]
        s = q - p
        slen2 = (s**2).sum(-1)
        slen = np.sqrt(slen2)
        box = (
            (np.maximum(c[..., 0], d[..., 0]) >= np.minimum(p[..., 0], q[..., 0]) - tol)
            & (np.minimum(c[..., 0], d[..., 0]) <= np.maximum(p[..., 0], q[..., 0]) + tol)
            & (np.maximum(c[..., 1], d[..., 1]) >= np.minimum(p[..., 1], q[..., 1]) - tol)
            & (np.minimum(c[..., 1], d[..., 1]) <= np.maximum(p[..., 1], q[..., 1]) + tol)
        )

        def orient(a: Any, b: Any, x: Any) -> Any:
            return (b[..., 0] - a[..., 0]) * (x[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (
                x[..., 0] - a[..., 0]
            )

        o1, o2 = orient(c, d, p), orient(c, d, q)
        o3, o4 = orient(p, q, c), orient(p, q, d)
        te, ts = tol * elen, tol * slen
        crosses = (
            box
            & (((o1 > te) & (o2 < -te)) | ((o1 < -te) & (o2 > te)))
            & (((o3 > ts) & (o4 < -ts)) | ((o3 < -ts) & (o4 > ts)))
        )

        def inside(t: Any, length2: Any) -> Any:
            margin = tol / np.sqrt(np.where(length2 > 0, length2, 1.0))
            return (length2 > 0) & (t > margin) & (t < 1.0 - margin)

        safe_s = np.where(slen2 > 0, slen2, 1.0)
        safe_e = np.where(elen2 > 0, elen2, 1.0)
        t3 = ((c - p) * s).sum(-1) / safe_s
        t4 = ((d - p) * s).sum(-1) / safe_s
        t1 = ((p - c) * e).sum(-1) / safe_e
        t2 = ((q - c) * e).sum(-1) / safe_e
        touch = box & (
            ((np.abs(o3) <= ts) & inside(t3, slen2))
            | ((np.abs(o4) <= ts) & inside(t4, slen2))
            | ((np.abs(o1) <= te) & inside(t1, elen2))
            | ((np.abs(o2) <= te) & inside(t2, elen2))
        )
        blocked = crosses.any(axis=1)
        degenerate = touch.any(axis=1) & ~blocked
        chunk = out[lo : lo + step]
        chunk[blocked] = BLOCKED
        chunk[degenerate] = DEGENERATE
    return out


@cache
def _compiled() -> Callable[..., npt.NDArray[np.int8]]:
    """The compiled kernel, imported (compiled or loaded from numba's cache) on first use."""
    from meetpoint._compiled import segment_status_compiled

    return segment_status_compiled
