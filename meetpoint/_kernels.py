"""Segment-visibility kernels: a numpy one every process starts on, and a compiled (numba) one.

Shapely's prepared ``covers`` costs ~40 µs per segment against a 1000-vertex free region; the
visibility graph needs ~10^5 segment tests, so the common case runs here instead: exact orientation
tests of each segment against every boundary edge.  Segments that merely touch a vertex or run along
an edge are reported as *degenerate* and re-checked exactly with shapely by the caller, so the
kernels never have to decide a touching case.

Both kernels give bit-identical answers.  The numpy kernel first looks for a proper crossing
through a uniform grid of the edges (most candidate segments of a visibility graph are blocked,
and one crossing edge decides them), then tests the rest against every edge.  Measured on the
random worlds of ``launch_scripts.bench.geometry`` (CPU s, numpy against compiled): 0.05 / 0.01
at 400 vertices, 0.2 / 0.12 at 1000, 0.76 / 0.71 at 2000, 3.9 / 4.3 at 4000 (the compiled
kernel tests every segment against every edge).  Loading the compiled kernel costs ~0.7 s of CPU
(numba's import and its on-disk cache) and ~1.5 s more on the first run after installation, when
numba compiles it; it never pays for itself in one World build.  Small jobs (a path query's
few hundred segments) skip the grid, and there the compiled kernel is ~20x faster per test.  So a
process starts on the numpy kernel and loads the compiled one once its numpy work so far would
have paid for the load (rent-or-buy: :data:`COMPILED_ABOVE`, counted in dense-kernel tests, so
at most about twice the better choice in hindsight): the first World, of any size, is built
without numba, a robot process pricing tasks in a small warehouse never loads numba and its
~50 MB of resident memory, and a process answering many queries in a large world does.

The compiled kernel may also come from a build ahead of time (:mod:`meetpoint._ahead`: one
extension module, ~10 ms to load, no numba): :func:`load_compiled_kernel` takes it when there is
one for this code, and once it is loaded (the box-push search loads it at its first question)
this kernel runs on it.  Without a load, the numpy kernel stays first: on the visit-only market
(many small path queries) starting on the build measured no faster.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from functools import cache
from types import ModuleType
from typing import Any

import numpy as np
import numpy.typing as npt

FREE = 0
BLOCKED = 1
DEGENERATE = 2

COMPILED_ABOVE = 20_000_000
"""Numpy work, in dense-kernel segment-edge tests (~30 ns each), after which the compiled kernel
is loaded: ~0.6 s, about what loading it costs (a grid-searched test counts 1/16: measured ~15x
cheaper at 1000 vertices, so one World build of 1000 vertices counts ~6 M)."""
_GRID_TEST_COST = 1 / 16
_numpy_work = 0.0  # dense-test equivalents run by the numpy kernel in this process (racy: an estimate)

_CHUNK = 1_000_000
"""Segment-edge pairs per bounding-box pass of the dense kernel (bounds its temporary memory)."""
_GRID_ABOVE = 200_000
"""Segment-edge tests in one job above which the numpy kernel searches the grid for crossings
first (below, the grid's set-up costs more than it saves: ~0.3 ms against ~0.1 ms for one
segment against 20 edges)."""
_GRID_ENTRIES_PER_EDGE = 64
"""Cells per edge, on average, above which the crossing search is skipped (its memory bound)."""


def segment_status(
    starts: npt.NDArray[np.float64],
    ends: npt.NDArray[np.float64],
    edges: npt.NDArray[np.float64],
    tol: float,
) -> npt.NDArray[np.int8]:
    """FREE, BLOCKED or DEGENERATE for each segment starts[i] -> ends[i] against ``edges`` (E, 4).

    ``tol`` is an absolute length (m): orientations within ``tol * length`` count as collinear.
    """
    global _numpy_work
    # once compiled kernels are loaded in this process (by this kernel or another, e.g. the
    # box-push search's) the compiled kernel is the one for every job: what is left of its load
    # is small
    if compiled_loaded() or _numpy_work > COMPILED_ABOVE:
        status: npt.NDArray[np.int8] = load_compiled_kernel()(starts, ends, edges, tol)
        return status
    work = len(starts) * len(edges)
    _numpy_work += work if work <= _GRID_ABOVE else work * _GRID_TEST_COST
    return _status_numpy(starts, ends, edges, tol)


def _status_numpy(
    starts: npt.NDArray[np.float64],
    ends: npt.NDArray[np.float64],
    edges: npt.NDArray[np.float64],
    tol: float,
) -> npt.NDArray[np.int8]:
    """The numpy kernel: :func:`_status_searched` for jobs of more than :data:`_GRID_ABOVE`
    tests, :func:`_status_dense` for smaller ones (building the grid would cost more)."""
    if len(starts) * len(edges) <= _GRID_ABOVE:
        return _status_dense(starts, ends, edges, tol)
    return _status_searched(starts, ends, edges, tol)


def _status_searched(
    starts: npt.NDArray[np.float64],
    ends: npt.NDArray[np.float64],
    edges: npt.NDArray[np.float64],
    tol: float,
) -> npt.NDArray[np.int8]:
    """Segments with a proper crossing found through the grid (:func:`_crossing_found`) are
    BLOCKED; the others get every test (:func:`_status_dense`).  A crossing is BLOCKED whichever
    edge it is with, so the answers are the dense kernel's."""
    out = np.full(len(starts), BLOCKED, dtype=np.int8)
    rest = np.flatnonzero(~_crossing_found(starts, ends, edges, tol))
    out[rest] = _status_dense(starts[rest], ends[rest], edges, tol)
    return out


def _edge_grid(
    edges: npt.NDArray[np.float64],
) -> tuple[float, float, float, int, npt.NDArray[np.intp], npt.NDArray[np.int64]] | None:
    """A ``g`` x ``g`` grid of square cells over the edges' bounding box, each cell listing the
    edges whose bounding box meets it: ``(x0, y0, 1 / cell side, g, cell_start, cell_edges)``
    (the edges of cell ``c = row * g + column`` are ``cell_edges[cell_start[c]:cell_start[c+1]]``).
    None when the edges are so long and slanted that listing them would take more than
    :data:`_GRID_ENTRIES_PER_EDGE` entries per edge (the grid would not narrow the search)."""
    e_minx, e_maxx = np.minimum(edges[:, 0], edges[:, 2]), np.maximum(edges[:, 0], edges[:, 2])
    e_miny, e_maxy = np.minimum(edges[:, 1], edges[:, 3]), np.maximum(edges[:, 1], edges[:, 3])
    x0, y0 = float(e_minx.min()), float(e_miny.min())
    side = max(float(e_maxx.max()) - x0, float(e_maxy.max()) - y0)
    # about four edges' worth of cells per edge: measured fastest at 400 and 1000 vertices
    g = max(1, int(2 * np.sqrt(len(edges))))
    inv = g / side if side > 0 else 1.0

    def cell(v: npt.NDArray[np.float64], origin: float) -> npt.NDArray[np.int64]:
        return np.clip(((v - origin) * inv).astype(np.int64), 0, g - 1)

    ix0, ix1, iy0, iy1 = cell(e_minx, x0), cell(e_maxx, x0), cell(e_miny, y0), cell(e_maxy, y0)
    nx, ny = ix1 - ix0 + 1, iy1 - iy0 + 1
    count = nx * ny
    if int(count.sum()) > _GRID_ENTRIES_PER_EDGE * len(edges):
        return None
    eid = np.repeat(np.arange(len(edges)), count)
    k = np.arange(len(eid)) - np.repeat(np.cumsum(count) - count, count)  # rank within the edge
    cid = (iy0[eid] + k // nx[eid]) * g + ix0[eid] + k % nx[eid]
    order = np.argsort(cid, kind="stable")
    cell_start = np.searchsorted(cid[order], np.arange(g * g + 1))
    return x0, y0, inv, g, cell_start, eid[order]


def _crossing_found(
    starts: npt.NDArray[np.float64],
    ends: npt.NDArray[np.float64],
    edges: npt.NDArray[np.float64],
    tol: float,
) -> npt.NDArray[np.bool_]:
    """Whether a proper crossing of each segment with some edge was found (a search, not a
    proof of absence: False means "test it fully").

    Points along each segment, first its midpoint, then the quarter points, and so on to about one
    per grid cell, are looked up in :func:`_edge_grid`; the segment is tested (the exact crossing
    test of the dense kernel) against the edges of those cells, and a segment stops being
    searched once a crossing is found.
    """
    found = np.zeros(len(starts), dtype=bool)
    if len(starts) == 0 or len(edges) == 0:
        return found
    grid = _edge_grid(edges)
    if grid is None:
        return found
    x0, y0, inv, g, cell_start, cell_edges = grid
    px_all, py_all, qx_all, qy_all = starts[:, 0], starts[:, 1], ends[:, 0], ends[:, 1]
    vx_all, vy_all = qx_all - px_all, qy_all - py_all
    cells_long = np.hypot(vx_all, vy_all) * inv
    # levels of halving until the points are about a cell apart (capped: a segment far longer
    # than the grid is searched coarsely and, if need be, tested fully)
    levels = np.ceil(np.log2(np.clip(cells_long, 1.0, 4.0 * g))).astype(np.int64)
    active = np.flatnonzero(cells_long > 0)
    level = 0
    while len(active):
        m = 1 << level
        seg = np.repeat(active, m)
        t = (2 * (np.arange(len(seg)) % m) + 1) / (2.0 * m)
        fx = (px_all[seg] + t * vx_all[seg] - x0) * inv
        fy = (py_all[seg] + t * vy_all[seg] - y0) * inv
        inside = (fx >= 0) & (fx < g) & (fy >= 0) & (fy < g)
        seg = seg[inside]
        c = fy[inside].astype(np.int64) * g + fx[inside].astype(np.int64)
        first, n = cell_start[c], cell_start[c + 1] - cell_start[c]
        si = np.repeat(seg, n)
        ei = cell_edges[np.repeat(first - (np.cumsum(n) - n), n) + np.arange(len(si))]
        if len(si):
            pair = _Pairs(px_all[si], py_all[si], qx_all[si], qy_all[si], edges[ei], tol)
            found[si[pair.crosses()]] = True
        active = active[~found[active] & (levels[active] > level)]
        level += 1
    return found


def _status_dense(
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
        pair = _Pairs(p_all[si, 0], p_all[si, 1], q_all[si, 0], q_all[si, 1], edges[ei], tol)
        px, py, qx, qy, cx, cy, dx, dy = (
            pair.px,
            pair.py,
            pair.qx,
            pair.qy,
            pair.cx,
            pair.cy,
            pair.dx,
            pair.dy,
        )
        slen2, elen2, ts, te = pair.slen2, pair.elen2, pair.ts, pair.te
        o1, o2, o3, o4 = pair.o1, pair.o2, pair.o3, pair.o4
        crosses = pair.crosses()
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


class _Pairs:
    """Segment-edge pairs (segment ``p -> q``, edge ``c -> d``, one per row) and their exact
    orientation terms, computed once for both numpy passes, in the compiled kernel's operation
    order (so all three give bit-identical answers)."""

    def __init__(
        self,
        px: npt.NDArray[np.float64],
        py: npt.NDArray[np.float64],
        qx: npt.NDArray[np.float64],
        qy: npt.NDArray[np.float64],
        edges: npt.NDArray[np.float64],
        tol: float,
    ) -> None:
        cx, cy, dx, dy = edges[:, 0], edges[:, 1], edges[:, 2], edges[:, 3]
        self.px, self.py, self.qx, self.qy, self.cx, self.cy, self.dx, self.dy = (
            px,
            py,
            qx,
            qy,
            cx,
            cy,
            dx,
            dy,
        )
        self.slen2 = np.asarray((qx - px) ** 2 + (qy - py) ** 2, dtype=np.float64)
        self.elen2 = np.asarray((dx - cx) ** 2 + (dy - cy) ** 2, dtype=np.float64)
        self.ts, self.te = tol * np.sqrt(self.slen2), tol * np.sqrt(self.elen2)
        # orientations: twice the signed area of (edge, segment end), (segment, edge end)
        self.o1: npt.NDArray[np.float64] = (dx - cx) * (py - cy) - (dy - cy) * (px - cx)
        self.o2: npt.NDArray[np.float64] = (dx - cx) * (qy - cy) - (dy - cy) * (qx - cx)
        self.o3: npt.NDArray[np.float64] = (qx - px) * (cy - py) - (qy - py) * (cx - px)
        self.o4: npt.NDArray[np.float64] = (qx - px) * (dy - py) - (qy - py) * (dx - px)

    def crosses(self) -> npt.NDArray[np.bool_]:
        """Whether each pair crosses properly (each strictly on both sides of the other)."""
        o1, o2, o3, o4, ts, te = self.o1, self.o2, self.o3, self.o4, self.ts, self.te
        crosses: npt.NDArray[np.bool_] = (((o1 > te) & (o2 < -te)) | ((o1 < -te) & (o2 > te))) & (
            ((o3 > ts) & (o4 < -ts)) | ((o3 < -ts) & (o4 > ts))
        )
        return crosses


_ahead_kernels: ModuleType | None = None  # the kernels built ahead of time, once loaded
_ahead_tried = False


def load_ahead() -> ModuleType | None:
    """The kernels built ahead of time (:mod:`meetpoint._ahead`), loaded at the first call of
    this process; None when there is no build for this code (then numba compiles them)."""
    global _ahead_kernels, _ahead_tried
    if not _ahead_tried:
        _ahead_tried = True
        from meetpoint import _ahead

        _ahead_kernels = _ahead.load()
    return _ahead_kernels


def compiled_loaded() -> bool:
    """Whether this process has loaded compiled kernels (built ahead of time, or numba)."""
    return _ahead_kernels is not None or "numba" in sys.modules


@cache
def load_compiled_kernel() -> Callable[..., npt.NDArray[np.int8]]:
    """The compiled kernel: the one built ahead of time if there is a build for this code
    (:func:`load_ahead`), else imported now (compiled, or loaded from numba's cache) if not yet.

    Worlds load it on their own once their work pays for it, and once it is loaded every World
    of the process uses it.  A long-running process that will answer many queries in large
    worlds can call this at start-up (in a background thread, say) to take the load (~0.7 s of
    CPU, ~2 s on the first run after installation) off a later answer.  numba caches
    the compiled code next to the module, or, where that is read-only (a system site-packages),
    in the user's cache directory (``NUMBA_CACHE_DIR`` overrides both).
    """
    ahead = load_ahead()
    if ahead is not None:
        kernel: Callable[..., npt.NDArray[np.int8]] = ahead.segment_status_compiled
        return kernel
    from meetpoint._compiled import segment_status_compiled

    return segment_status_compiled
