"""The world: polygonal obstacles inside optional bounds, and its visibility graph (Thm 1).

Obstacles are inflated by ``clearance`` (the robot radius) with a mitred buffer, so corners stay
corners; the bounds shrink by the same amount.  Free space is closed: touching an obstacle's edge
is allowed, entering its interior is not.

The visibility graph is built once per :class:`World` and never mutated afterwards.  The shapely
geometries it queries are *prepared* (GEOS builds spatial indexes into them), and GEOS's prepared
geometries are not thread-safe: their indexes are built lazily and change during queries
(https://github.com/libgeos/geos/issues/825), and two threads querying one at once can crash the
process.  So a thread other than the one that built a world queries its own
:meth:`World.replica`, which shares the graph and distance tables and prepares copies of the
geometries.

Only corners that can lie on a shortest path are nodes: vertices of the free region where the
free angle exceeds 180 degrees (convex obstacle corners).
Only *bitangent* edges are kept (the line through both ends has each end's obstacle wedge on one
side): a shortest path can bend at a corner only by wrapping around it, so no other edge can be on
one (de Berg et al., "Visibility graphs", and the paper's Section II).  All-pairs shortest distances
between nodes are computed once (vectorised Floyd-Warshall up to 150 nodes, scipy's Dijkstra
beyond); a query then only connects its two points.  Distances *to* a node also allow a last leg
that is tangent only where it bends: a path may end at a corner without wrapping it.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import MultiPolygon, Polygon, box
from shapely.geometry.base import BaseGeometry

from meetpoint._kernels import BLOCKED, DEGENERATE, segment_status
from meetpoint.errors import (
    GeometryError,
    InvalidObstacleError,
    InvalidPointError,
    InvalidWorldError,
    PointBlockedError,
    UnreachableError,
)
from meetpoint.limits import COORDINATE_MAX, DETAIL_MIN, ROUNDING_TOL, SCALE_MIN, TOUCH_TOL
from meetpoint.types import Point, as_number, as_point

FloatArray = npt.NDArray[np.float64]

MITRE_LIMIT = 5.0
"""Shapely's default: a corner sharper than ~23 degrees is bevelled at 5 x clearance, not spiked."""

_FLOYD_MAX_NODES = 150
"""Up to this many nodes all-pairs distances come from a vectorised Floyd-Warshall: no scipy import
(~18 MB per robot process) and, this small, as fast as Dijkstra from every node."""


@dataclass(frozen=True, slots=True)
class Reach:
    """Shortest distances from one point to every graph node, and the nodes it sees directly."""

    point: Point
    to_node: FloatArray  # (n,) geodesic distance point -> node i (inf if unreachable), ending at
    #                      the node (no need to wrap it); empty for World.sight()
    visible: npt.NDArray[np.intp]  # indices of nodes visible from point (and tangent there)
    direct: FloatArray  # (len(visible),) Euclidean distance point -> those nodes
    on_boundary: bool = False  # the point lies on the free region's boundary (within tolerance)


class World:
    """Polygonal obstacles, optional rectangular bounds, and a robot ``clearance`` (m).

    Parameters
    ----------
    obstacles:
        Polygons as sequences of (x, y) vertices (metres); overlapping ones are merged.
    bounds:
        ``(xmin, ymin, xmax, ymax)`` in metres, or ``None`` for the unbounded plane.
    clearance:
        Robot radius (m): obstacles grow and bounds shrink by this much.

    Attributes
    ----------
    scale:
        The largest coordinate magnitude (m) of the bounds and obstacles (0 for the empty
        unbounded plane); every tolerance is relative to it.

    Accepted ranges (:mod:`meetpoint.limits`)
    ------------------------------------------
    Every coordinate (bounds, vertices, query points) within ±1e6 m.  The world's ``scale`` -- the
    largest coordinate magnitude of its bounds and obstacles -- at least 1e-6 m; every obstacle
    edge and a non-zero clearance at least ``1e-9 * scale``.  All tolerances are relative to the
    scale (lengths below ``1e-10 * scale`` count as touching), so inside these ranges a world
    scaled by any factor gives the same distances, paths and meetings scaled by that factor, to
    ~1e-9 relative.

    Raises
    ------
    InvalidObstacleError
        ``obstacles`` is not a list of polygons, or a polygon has fewer than 3 distinct vertices,
        zero area, self-intersections, non-finite or out-of-range coordinates, or an edge shorter
        than ``1e-9 * scale`` (the message gives its index and the reason).
    InvalidWorldError
        Invalid or out-of-range bounds or clearance, a world smaller than 1e-6 m, or no free
        space left.
    """

    def __init__(
        self,
        obstacles: Iterable[Sequence[Sequence[float]]] = (),
        bounds: Sequence[float] | None = None,
        clearance: float = 0.0,
    ) -> None:
        self.clearance = _check_clearance(clearance)
        outlines = [_ring(o, f"obstacles[{i}]") for i, o in enumerate(_obstacle_list(obstacles))]
        self.bounds: tuple[float, float, float, float] | None = (
            None if bounds is None else _check_bounds(bounds)
        )
        # largest coordinate magnitude (m): every tolerance is relative to it
        self.scale: float = _scale(outlines, self.bounds)
        _check_details(outlines, self.clearance, self.scale)
        self.obstacles: tuple[Polygon, ...] = tuple(
            _polygon(r, f"obstacles[{i}]") for i, r in enumerate(outlines)
        )
        blocked = _inflate(self.obstacles, self.clearance)
        self._blocked: BaseGeometry = blocked
        inner: Polygon | None = None
        if self.bounds is not None:
            xmin, ymin, xmax, ymax = self.bounds
            c = self.clearance
            if xmax - xmin <= 2 * c or ymax - ymin <= 2 * c:
                raise InvalidWorldError(f"bounds {self.bounds} leave no room for clearance {c} m")
            inner = box(xmin + c, ymin + c, xmax - c, ymax - c)
        self._inner = inner
        free: BaseGeometry | None = None if inner is None else inner.difference(blocked)
        if free is not None and free.is_empty:
            raise InvalidWorldError("the obstacles (with clearance) cover the whole world")
        self._free = free
        self._tol = TOUCH_TOL * self.scale
        # lazily built, write-once data (a racing duplicate build is harmless)
        self._cache: dict[str, Any] = {}
        rings = _free_side_rings(free, blocked)
        self._edges = _edges(rings)
        self._boundary = shapely.boundary(free) if free is not None else shapely.boundary(blocked)
        for geom in (free, blocked, self._boundary):
            if geom is not None and not geom.is_empty:
                shapely.prepare(geom)
        self.nodes, self._prev, self._next = _reflex_corners(rings)
        self._dist, self._pred = self._all_pairs()

    def replica(self) -> World:
        """A world that answers every query exactly as this one, for use by another thread.

        The node set, visibility graph and distance tables (numpy arrays never written after
        construction) are shared; the shapely geometries are copied through WKB (the same
        coordinates to the bit) and prepared anew, since GEOS's prepared geometries may not be
        queried by two threads at once (see the module docstring).
        """
        twin = copy.copy(self)
        for name, value in vars(self).items():
            if isinstance(value, BaseGeometry):
                setattr(twin, name, _prepared_copy(value))
        twin._cache = {
            k: _prepared_copy(v) if isinstance(v, BaseGeometry) else v for k, v in self._cache.items()
        }
        return twin

    # ------------------------------------------------------------------ construction helpers

    def _all_pairs(self) -> tuple[FloatArray, npt.NDArray[np.int32]]:
        n = len(self.nodes)
        if n == 0:
            empty = np.zeros(0, dtype=np.intp)
            self._one_sided = (empty, empty, np.zeros(0, dtype=bool))
            self._bitangent = (empty, empty, np.zeros(0))
            return np.zeros((0, 0)), np.zeros((0, 0), dtype=np.int32)
        i, j = np.triu_indices(n, 1)
        pts = self.nodes
        at_i, at_j = self._tangent(i, pts[j]), self._tangent(j, pts[i])
        both = at_i & at_j
        # pairs tangent at one end only can be a path's last leg into a node (see _last_legs);
        # they are tested on first use, so a World that only answers distance queries never pays
        one = at_i ^ at_j
        self._one_sided = (i[one], j[one], at_i[one])
        i, j = i[both], j[both]
        ok = self._segments_free(pts[i], pts[j])
        i, j = i[ok], j[ok]
        w = np.hypot(*(pts[i] - pts[j]).T)
        self._bitangent = (i, j, w)
        if n <= _FLOYD_MAX_NODES:
            return _floyd_warshall(n, i, j, w)
        # large graphs: scipy's Dijkstra from every node (imported here: robot processes in small
        # worlds never load scipy, which saves ~18 MB of resident memory each)
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import shortest_path

        graph = coo_matrix(
            (np.concatenate([w, w]), (np.concatenate([i, j]), np.concatenate([j, i]))),
            shape=(n, n),
        ).tocsr()
        # both directions are in the matrix: directed=True skips scipy's symmetrisation (~15 %)
        dist, pred = shortest_path(graph, method="D", directed=True, return_predecessors=True)
        return np.asarray(dist, dtype=np.float64), np.asarray(pred, dtype=np.int32)

    def _tangent(self, node: npt.NDArray[np.intp], toward: FloatArray) -> npt.NDArray[np.bool_]:
        """Whether the line from each ``node`` toward a point leaves its obstacle wedge on one side."""
        base = self.nodes[node]
        d = toward - base
        a = self._prev[node] - base
        b = self._next[node] - base
        ca = d[:, 0] * a[:, 1] - d[:, 1] * a[:, 0]
        cb = d[:, 0] * b[:, 1] - d[:, 1] * b[:, 0]
        # cross products are areas (m^2): the tolerance is a length times the longer side
        length = np.hypot(d[:, 0], d[:, 1])
        ta = self._tol * np.maximum(length, np.hypot(a[:, 0], a[:, 1]))
        tb = self._tol * np.maximum(length, np.hypot(b[:, 0], b[:, 1]))
        crossing: npt.NDArray[np.bool_] = ((ca > ta) & (cb < -tb)) | ((ca < -ta) & (cb > tb))
        return ~crossing

    def _segments_free(self, starts: FloatArray, ends: FloatArray) -> npt.NDArray[np.bool_]:
        """Exact free-space test for each segment (both ends assumed free)."""
        if len(starts) == 0:
            return np.zeros(0, dtype=bool)
        starts = np.ascontiguousarray(starts, dtype=np.float64)
        ends = np.ascontiguousarray(ends, dtype=np.float64)
        # far query points (unbounded plane) carry more rounding than the world's own scale
        far = max(float(np.abs(starts).max()), float(np.abs(ends).max()))
        return self._segments_free_within(starts, ends, max(self._tol, ROUNDING_TOL * far))

    def _segments_free_each(self, starts: FloatArray, ends: FloatArray) -> npt.NDArray[np.bool_]:
        """:meth:`_segments_free` of each segment on its own (its own rounding tolerance), for a
        batch of unrelated segments: the answer for a segment does not depend on the others."""
        starts = np.ascontiguousarray(starts, dtype=np.float64)
        ends = np.ascontiguousarray(ends, dtype=np.float64)
        ok = np.zeros(len(starts), dtype=bool)
        far = np.maximum(np.abs(starts).max(axis=1, initial=0.0), np.abs(ends).max(axis=1, initial=0.0))
        tols = np.maximum(self._tol, ROUNDING_TOL * far)
        for tol in np.unique(tols):  # almost always one value: the world's own tolerance
            group = np.flatnonzero(tols == tol)
            ok[group] = self._segments_free_within(starts[group], ends[group], float(tol))
        return ok

    def _segments_free_within(
        self, starts: FloatArray, ends: FloatArray, tol: float
    ) -> npt.NDArray[np.bool_]:
        status = segment_status(starts, ends, self._edges, tol)
        ok: npt.NDArray[np.bool_] = status != BLOCKED
        unsure = np.flatnonzero(status == DEGENERATE)
        if len(unsure):
            ok[unsure] = self._segments_free_exact(starts[unsure], ends[unsure])
        return ok

    def _segments_free_exact(self, starts: FloatArray, ends: FloatArray) -> npt.NDArray[np.bool_]:
        lines = shapely.linestrings(np.stack([starts, ends], axis=1))
        if self._free is not None:
            covered: npt.NDArray[np.bool_] = np.asarray(shapely.covers(self._free, lines), dtype=bool)
            doubt = np.flatnonzero(~covered)
            if len(doubt):  # ends on an edge up to rounding: judge against the tolerance band
                covered[doubt] = shapely.covers(self._free_band(), lines[doubt])
            return covered
        if self._blocked.is_empty:
            return np.ones(len(starts), dtype=bool)
        inside: npt.NDArray[np.bool_] = np.asarray(
            shapely.relate_pattern(lines, self._blocked_core(), "T********"), dtype=bool
        )
        return ~inside

    def _free_band(self) -> BaseGeometry:
        """Free space grown by the rounding tolerance (built on first use; immutable after)."""
        band = self._cache.get("free_band")
        if band is None:
            assert self._free is not None
            band = self._free.buffer(self._tol, join_style="mitre")
            shapely.prepare(band)
            self._cache["free_band"] = band
        return band

    def _blocked_core(self) -> BaseGeometry:
        """Obstacles shrunk by the rounding tolerance (built on first use; immutable after)."""
        core = self._cache.get("blocked_core")
        if core is None:
            core = self._blocked.buffer(-self._tol, join_style="mitre")
            shapely.prepare(core)
            self._cache["blocked_core"] = core
        return core

    # ------------------------------------------------------------------ public queries

    def is_free(self, p: Sequence[float]) -> bool:
        """True when ``p`` is in free space (inside the bounds, not inside an inflated obstacle)."""
        x, y = as_point(p, "point")
        return bool(self._free_mask(np.array([[x, y]]))[0])

    def _free_mask(self, pts: FloatArray) -> npt.NDArray[np.bool_]:
        geoms = shapely.points(pts)
        # points within the rounding tolerance of free space count as free: a meeting computed on
        # an obstacle's edge must not be rejected because interpolation put it 1e-16 m inside
        if self._free is not None:
            free: npt.NDArray[np.bool_] = np.asarray(shapely.covers(self._free, geoms), dtype=bool)
            near = np.flatnonzero(~free)
            if len(near):
                free[near] = shapely.dwithin(self._free, geoms[near], self._tol)
            return free
        if self._blocked.is_empty:
            return np.ones(len(pts), dtype=bool)
        # unbounded plane: free unless strictly inside an obstacle (its boundary is free)
        inside: npt.NDArray[np.bool_] = np.asarray(
            shapely.contains_properly(self._blocked, geoms), dtype=bool
        )
        deep = np.flatnonzero(inside)
        if len(deep):
            inside[deep] = ~shapely.dwithin(self._boundary, geoms[deep], self._tol)
        return ~inside

    def visible(self, a: Sequence[float], b: Sequence[float]) -> bool:
        """True when the segment a-b stays in free space (touching an edge is fine)."""
        pa, pb = as_point(a, "a"), as_point(b, "b")
        if not (self.is_free(pa) and self.is_free(pb)):
            return False
        return self._visible_pair(pa, pb)

    def _visible_pair(self, pa: Point, pb: Point, a_on: bool | None = None, b_on: bool | None = None) -> bool:
        """Whether free ``pa`` sees free ``pb``; ``a_on``/``b_on``: whether each is on the
        boundary, if known (a :class:`Reach` says)."""
        s, e = np.array([pa]), np.array([pb])
        a_on = self._on_boundary(pa) if a_on is None else a_on
        if a_on or (self._on_boundary(pb) if b_on is None else b_on):
            return bool(self._segments_free_exact(s, e)[0])
        return bool(self._segments_free(s, e)[0])

    def _on_boundary(self, p: Point) -> bool:
        if self._boundary.is_empty:
            return False
        return bool(shapely.dwithin(self._boundary, shapely.Point(p), self._tol))

    def visible_from(self, p: Sequence[float], targets: FloatArray) -> npt.NDArray[np.bool_]:
        """Which of ``targets`` (k, 2) the free point ``p`` sees (vectorised :meth:`visible`)."""
        pp = as_point(p, "point")
        targets = _as_points(targets, "targets")
        starts = np.repeat(np.array([pp]), len(targets), axis=0)
        free = self._free_mask(targets)
        out = np.zeros(len(targets), dtype=bool)
        idx = np.flatnonzero(free)
        if len(idx):
            if self._on_boundary(pp):
                out[idx] = self._segments_free_exact(starts[idx], targets[idx])
            else:
                out[idx] = self._segments_free(starts[idx], targets[idx])
        return out

    def require_free(self, p: Sequence[float], name: str) -> Point:
        """``p`` as a point, or :class:`PointBlockedError` saying why ``name`` is not free."""
        pp = as_point(p, name)
        if self.is_free(pp):
            return pp
        if self._inner is not None and not self._inner.covers(shapely.Point(pp)):
            raise PointBlockedError(
                f"{name} {pp} is outside the bounds {self.bounds}"
                + (f" (shrunk by clearance {self.clearance} m)" if self.clearance else "")
            )
        where = shapely.Point(pp)
        grown = (_inflate([o], self.clearance) for o in self.obstacles)
        hit = [i for i, g in enumerate(grown) if g.contains(where)]
        which = f"obstacles[{hit[0]}]" if hit else "an obstacle"
        extra = f" or within clearance {self.clearance} m of it" if self.clearance else ""
        raise PointBlockedError(f"{name} {pp} is inside {which}{extra}")

    def _last_legs(self) -> FloatArray:
        """``L[u, k]``: length of the free segment u -> k that is tangent at u (inf if none).

        A path that bends at u may end at node k without wrapping k, so its last leg needs
        tangency at u only.  Built on first use and never changed afterwards.
        """
        cached = self._cache.get("last_legs")
        if cached is None:
            n = len(self.nodes)
            i, j, at_i = self._one_sided
            ok = self._segments_free(self.nodes[i], self.nodes[j])
            i, j, at_i = i[ok], j[ok], at_i[ok]
            length = np.hypot(*(self.nodes[i] - self.nodes[j]).T)
            legs = np.full((n, n), np.inf)
            bi, bj, bw = self._bitangent
            legs[bi, bj] = bw
            legs[bj, bi] = bw
            legs[i[at_i], j[at_i]] = length[at_i]
            legs[j[~at_i], i[~at_i]] = length[~at_i]
            legs.flags.writeable = False
            self._cache["last_legs"] = legs
            cached = legs
        assert isinstance(cached, np.ndarray)
        return cached

    def sight(self, p: Sequence[float], name: str = "point") -> Reach:
        """The graph nodes free point ``p`` sees tangentially (enough to join it to another
        point); ``to_node`` is left empty."""
        pp = self.require_free(p, name)
        n = len(self.nodes)
        on = self._on_boundary(pp)
        if n == 0:
            return Reach(pp, np.zeros(0), np.zeros(0, dtype=np.intp), np.zeros(0), on)
        target = np.array(pp)
        cand = np.flatnonzero(self._tangent(np.arange(n), np.repeat(target[None], n, axis=0)))
        starts = np.repeat(target[None], len(cand), axis=0)
        if on:
            ok = self._segments_free_exact(starts, self.nodes[cand])
        else:
            ok = self._segments_free(starts, self.nodes[cand])
        vis = cand[ok]
        direct = np.hypot(*(self.nodes[vis] - target).T) if len(vis) else np.zeros(0)
        return Reach(pp, np.zeros(0), vis, direct, on)

    def sights(self, points: Sequence[Sequence[float]]) -> list[Reach | None]:
        """:meth:`sight` of each of ``points`` (``None`` where it would raise a
        :class:`GeometryError`), computed together: every test is elementwise and each point's
        segments are judged against its own rounding tolerance (the one :meth:`sight` takes from
        its farthest coordinate), so each answer is :meth:`sight`'s, bit for bit, at a fraction
        of the per-call set-up of asking one point at a time."""
        out: list[Reach | None] = [None] * len(points)
        kept: list[int] = []
        coords: list[Point] = []
        for k, p in enumerate(points):
            try:
                coords.append(as_point(p, "point"))
            except GeometryError:
                continue
            kept.append(k)
        if not kept:
            return out
        free = self._free_mask(np.array(coords))
        kept = [k for k, f in zip(kept, free.tolist(), strict=True) if f]
        coords = [c for c, f in zip(coords, free.tolist(), strict=True) if f]
        if not kept:
            return out
        targets = np.array(coords)
        m, n = len(coords), len(self.nodes)
        if self._boundary.is_empty:
            on = [False] * m
        else:
            on = np.asarray(shapely.dwithin(self._boundary, shapely.points(targets), self._tol)).tolist()
        if n == 0:
            for k, pp, o in zip(kept, coords, on, strict=True):
                out[k] = Reach(pp, np.zeros(0), np.zeros(0, dtype=np.intp), np.zeros(0), bool(o))
            return out
        tangent = self._tangent(np.tile(np.arange(n), m), np.repeat(targets, n, axis=0)).reshape(m, n)
        cands = [np.flatnonzero(row) for row in tangent]
        oks = self._sights_free(targets, cands, on)
        for k, pp, target, cand, ok, o in zip(kept, coords, targets, cands, oks, on, strict=True):
            vis = cand[ok]
            direct = np.hypot(*(self.nodes[vis] - target).T) if len(vis) else np.zeros(0)
            out[k] = Reach(pp, np.zeros(0), vis, direct, bool(o))
        return out

    def _sights_free(
        self, targets: FloatArray, cands: list[npt.NDArray[np.intp]], on: list[bool]
    ) -> list[npt.NDArray[np.bool_]]:
        """Per target, :meth:`sight`'s visibility test of its segments to the nodes ``cands``:
        exact for a target on the boundary, else the kernel with the target's own tolerance
        (segments of targets with the same tolerance share one kernel call)."""
        oks = [np.zeros(len(c), dtype=bool) for c in cands]
        groups: dict[float, list[int]] = {}
        for k, cand in enumerate(cands):
            if len(cand) == 0:
                continue
            starts = np.repeat(targets[k][None], len(cand), axis=0)
            if on[k]:
                oks[k] = self._segments_free_exact(starts, self.nodes[cand])
                continue
            far = max(float(np.abs(starts).max()), float(np.abs(self.nodes[cand]).max()))
            groups.setdefault(max(self._tol, ROUNDING_TOL * far), []).append(k)
        for tol, members in groups.items():
            starts = np.repeat(targets[members], [len(cands[k]) for k in members], axis=0)
            ends = self.nodes[np.concatenate([cands[k] for k in members])]
            ok = self._segments_free_within(starts, ends, tol)
            bounds = np.cumsum([len(cands[k]) for k in members])[:-1]
            for k, part in zip(members, np.split(ok, bounds), strict=True):
                oks[k] = part
        return oks

    def reach(self, p: Sequence[float], name: str = "point") -> Reach:
        """Geodesic distances from free point ``p`` to every graph node (and its :meth:`sight`)."""
        pp = self.require_free(p, name)
        n = len(self.nodes)
        on = self._on_boundary(pp)
        if n == 0:
            return Reach(pp, np.zeros(0), np.zeros(0, dtype=np.intp), np.zeros(0), on)
        target = np.array(pp)
        starts = np.repeat(target[None], n, axis=0)
        if on:
            seen = self._segments_free_exact(starts, self.nodes)
        else:
            seen = self._segments_free(starts, self.nodes)
        straight = np.where(seen, np.hypot(*(self.nodes - target).T), np.inf)
        # paths that bend at a node leave p tangentially to it; a path may also end at a node
        # without wrapping it (straight from p, or a last leg tangent only where it bends)
        vis = np.flatnonzero(seen & self._tangent(np.arange(n), starts))
        direct = straight[vis]
        if len(vis):
            through = np.min(direct[:, None] + self._dist[vis], axis=0)
            last = np.min(through[:, None] + self._last_legs(), axis=0)
            to_node = np.minimum(np.minimum(through, last), straight)
        else:
            to_node = straight
        return Reach(pp, to_node, vis, direct, on)

    def distance(self, a: Sequence[float], b: Sequence[float]) -> float:
        """Obstacle-avoiding shortest distance from ``a`` to ``b`` (m).

        Raises :class:`PointBlockedError` for a point that is not free and
        :class:`UnreachableError` when no free path joins them.
        """
        return self._shortest(a, b)[0]

    def path(self, a: Sequence[float], b: Sequence[float]) -> list[Point]:
        """The shortest free polyline from ``a`` to ``b`` (both ends included)."""
        return self._shortest(a, b)[1]

    def _shortest(self, a: Sequence[float], b: Sequence[float]) -> tuple[float, list[Point]]:
        pa, pb = self.require_free(a, "a"), self.require_free(b, "b")
        if pa == pb:
            return 0.0, [pa, pb]
        if self._visible_pair(pa, pb):
            return math.dist(pa, pb), [pa, pb]
        return self.join(self.sight(pa, "a"), self.sight(pb, "b"))

    def connect(self, ra: Reach, rb: Reach) -> tuple[float, list[Point]]:
        """Shortest distance and path between two already reached points (reuses their reach)."""
        if ra.point == rb.point:
            return 0.0, [ra.point, rb.point]
        if self._visible_pair(ra.point, rb.point, ra.on_boundary, rb.on_boundary):
            return math.dist(ra.point, rb.point), [ra.point, rb.point]
        return self.join(ra, rb)

    def join(self, ra: Reach, rb: Reach) -> tuple[float, list[Point]]:
        """Shortest path between two reached points that do not see each other."""
        if len(ra.visible) == 0 or len(rb.visible) == 0:
            raise UnreachableError(f"no free path from {ra.point} to {rb.point}")
        total = ra.direct[:, None] + self._dist[np.ix_(ra.visible, rb.visible)] + rb.direct[None, :]
        k = int(np.argmin(total))
        best = float(total.flat[k])
        if not math.isfinite(best):
            raise UnreachableError(
                f"no free path from {ra.point} to {rb.point}: they lie in separate free regions"
            )
        i, j = divmod(k, len(rb.visible))
        chain = self.node_chain(int(ra.visible[i]), int(rb.visible[j]))
        return best, [ra.point, *[self.node_point(c) for c in chain], rb.point]

    def node_chain(self, i: int, j: int) -> list[int]:
        """Node indices of the shortest graph path from node ``i`` to node ``j``."""
        chain = [j]
        while chain[-1] != i:
            prev = int(self._pred[i, chain[-1]])
            if prev < 0:
                raise UnreachableError(f"graph nodes {i} and {j} are not connected")
            chain.append(prev)
        return chain[::-1]

    def node_point(self, i: int) -> Point:
        return (float(self.nodes[i, 0]), float(self.nodes[i, 1]))

    @property
    def free_region(self) -> BaseGeometry | None:
        """Free space as a shapely geometry (``None`` for the unbounded plane)."""
        return self._free

    @property
    def blocked_region(self) -> BaseGeometry:
        """The inflated obstacles as one shapely geometry."""
        return self._blocked

    def __repr__(self) -> str:
        return (
            f"World({len(self.obstacles)} obstacles, bounds={self.bounds}, "
            f"clearance={self.clearance}, {len(self.nodes)} nodes)"
        )


# ---------------------------------------------------------------------- validation helpers


def _check_clearance(value: Any) -> float:
    try:
        c = as_number(value)
    except (TypeError, ValueError):
        raise InvalidWorldError(f"clearance must be a number of metres, got {value!r}") from None
    if not (math.isfinite(c) and 0 <= c <= COORDINATE_MAX):
        raise InvalidWorldError(
            f"clearance must be finite and within 0 .. {COORDINATE_MAX:g} m, got {value!r}"
        )
    return c


def _check_bounds(bounds: Any) -> tuple[float, float, float, float]:
    try:
        if isinstance(bounds, (str, bytes)):
            raise TypeError
        xmin, ymin, xmax, ymax = (as_number(v) for v in bounds)
    except (TypeError, ValueError):
        raise InvalidWorldError(
            f"bounds must be (xmin, ymin, xmax, ymax) in metres, got {bounds!r}"
        ) from None
    if not all(math.isfinite(v) for v in (xmin, ymin, xmax, ymax)):
        raise InvalidWorldError(f"bounds must be finite, got {bounds!r}")
    if max(abs(xmin), abs(ymin), abs(xmax), abs(ymax)) > COORDINATE_MAX:
        raise InvalidWorldError(
            f"bounds {bounds!r} are out of range: coordinates must be within ±{COORDINATE_MAX:g} m"
        )
    if not (xmin < xmax and ymin < ymax):
        raise InvalidWorldError(f"bounds need xmin < xmax and ymin < ymax, got {bounds!r}")
    return (xmin, ymin, xmax, ymax)


def _as_points(value: Any, name: str) -> FloatArray:
    """``value`` as a (k, 2) array of finite in-range points, or :class:`InvalidPointError`."""
    try:
        if isinstance(value, (str, bytes)):
            raise TypeError
        pts = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidPointError(f"{name} must be a list of (x, y) points, got {value!r}") from None
    if pts.size == 0:
        return np.zeros((0, 2))
    if pts.shape[-1] != 2:
        raise InvalidPointError(f"{name} must be a list of (x, y) points, got shape {pts.shape}")
    pts = pts.reshape(-1, 2)
    bad = ~np.isfinite(pts).all(axis=1) | (np.abs(pts) > COORDINATE_MAX).any(axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise InvalidPointError(
            f"{name}[{k}] {tuple(float(c) for c in pts[k])} must have finite coordinates within "
            f"±{COORDINATE_MAX:g} m"
        )
    return pts


def _obstacle_list(obstacles: Any) -> list[Any]:
    if obstacles is None or isinstance(obstacles, (str, bytes)):
        raise InvalidObstacleError(
            f"obstacles must be a list of polygons (lists of (x, y) vertices), got {obstacles!r}"
        )
    try:
        return list(obstacles)
    except TypeError:
        raise InvalidObstacleError(
            f"obstacles must be a list of polygons (lists of (x, y) vertices), got {obstacles!r}"
        ) from None


def _ring(vertices: Any, name: str) -> FloatArray:
    """The vertices (k, 2) of one obstacle, checked for shape and range, with repeated
    consecutive vertices and the closing vertex dropped."""
    try:
        if isinstance(vertices, (str, bytes)):
            raise TypeError
        pts = np.asarray(vertices, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidObstacleError(f"{name} must be a list of (x, y) vertices") from None
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise InvalidObstacleError(f"{name} must be a list of (x, y) vertices, got shape {pts.shape}")
    if not np.isfinite(pts).all():
        raise InvalidObstacleError(f"{name} has a non-finite coordinate (NaN or inf)")
    if len(pts) and float(np.abs(pts).max()) > COORDINATE_MAX:
        raise InvalidObstacleError(
            f"{name} has a coordinate of {float(np.abs(pts).max()):g} m, out of range: "
            f"coordinates must be within ±{COORDINATE_MAX:g} m"
        )
    if len(pts) > 1:
        keep = np.any(pts != np.roll(pts, 1, axis=0), axis=1)
        keep[0] = True
        pts = pts[keep]
    if len(pts) > 1 and np.array_equal(pts[0], pts[-1]):
        pts = pts[:-1]
    return pts


def _scale(rings: Sequence[FloatArray], bounds: tuple[float, float, float, float] | None) -> float:
    """Largest coordinate magnitude (m) of the obstacles and bounds; refused below SCALE_MIN."""
    mags = [float(np.abs(r).max()) for r in rings if len(r)]
    if bounds is not None:
        mags += [abs(v) for v in bounds]
    if not mags:
        return 0.0
    scale = max(mags)
    if scale < SCALE_MIN:
        raise InvalidWorldError(
            f"the world's scale (its largest coordinate magnitude) is {scale:g} m, below the "
            f"smallest accepted {SCALE_MIN:g} m"
        )
    return scale


def _check_details(rings: Sequence[FloatArray], clearance: float, scale: float) -> None:
    """Refuse details finer than the tolerances can resolve (edges, clearance) at this scale."""
    finest = DETAIL_MIN * scale
    if 0 < clearance < finest:
        raise InvalidWorldError(
            f"clearance {clearance:g} m is below {DETAIL_MIN:g} x the world's scale "
            f"({scale:g} m): use 0 or at least {finest:g} m"
        )
    for i, r in enumerate(rings):
        if len(r) < 2:
            continue
        edge = np.hypot(*(np.roll(r, -1, axis=0) - r).T)
        if float(edge.min()) < finest:
            raise InvalidObstacleError(
                f"obstacles[{i}] has an edge of {float(edge.min()):g} m, shorter than "
                f"{DETAIL_MIN:g} x the world's scale ({scale:g} m) = {finest:g} m"
            )


def _polygon(pts: FloatArray, name: str) -> Polygon:
    distinct = np.unique(pts, axis=0)
    if len(distinct) < 3:
        raise InvalidObstacleError(f"{name} needs at least 3 distinct vertices, got {len(distinct)}")
    poly = Polygon(pts)
    if poly.area <= 0.0:
        raise InvalidObstacleError(f"{name} is degenerate (zero area)")
    if not poly.is_valid:
        reason = shapely.is_valid_reason(poly)
        raise InvalidObstacleError(f"{name} is not a simple polygon: {reason}")
    return poly


def _inflate(obstacles: Sequence[Polygon], clearance: float) -> BaseGeometry:
    if not obstacles:
        return Polygon()
    if clearance > 0:
        grown = [o.buffer(clearance, join_style="mitre", mitre_limit=MITRE_LIMIT) for o in obstacles]
    else:
        grown = list(obstacles)
    merged = shapely.union_all(grown)
    return shapely.normalize(merged)


def _polygons(geom: BaseGeometry | None) -> list[Polygon]:
    if geom is None or geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [geom]
    if isinstance(geom, MultiPolygon):
        return list(geom.geoms)
    return [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon)]


def _free_side_rings(free: BaseGeometry | None, blocked: BaseGeometry) -> list[FloatArray]:
    """Boundary rings of free space, each oriented with free space on its left (closing vertex
    dropped)."""
    rings: list[FloatArray] = []
    if free is not None:
        for poly in _polygons(free):
            poly = shapely.orient_polygons(poly, exterior_cw=False)  # exterior CCW, holes CW
            rings.append(np.asarray(poly.exterior.coords, dtype=np.float64)[:-1])
            rings += [np.asarray(r.coords, dtype=np.float64)[:-1] for r in poly.interiors]
    else:
        for poly in _polygons(blocked):
            poly = shapely.orient_polygons(poly, exterior_cw=True)  # free outside: exterior CW
            rings.append(np.asarray(poly.exterior.coords, dtype=np.float64)[:-1])
            rings += [np.asarray(r.coords, dtype=np.float64)[:-1] for r in poly.interiors]
    return [r for r in rings if len(r) >= 3]


def _edges(rings: list[FloatArray]) -> FloatArray:
    if not rings:
        return np.zeros((0, 4))
    return np.ascontiguousarray(
        np.concatenate([np.hstack([r, np.roll(r, -1, axis=0)]) for r in rings]), dtype=np.float64
    )


def _reflex_corners(rings: list[FloatArray]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Vertices where free space turns more than 180 degrees (right turns, free on the left),
    with each one's previous and next ring vertex."""
    nodes, prev, nxt = [], [], []
    for r in rings:
        p, n = np.roll(r, 1, axis=0), np.roll(r, -1, axis=0)
        u, v = r - p, n - r
        turn: FloatArray = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
        keep = turn < 0
        nodes.append(r[keep])
        prev.append(p[keep])
        nxt.append(n[keep])
    if not nodes:
        empty = np.zeros((0, 2))
        return empty, empty, empty
    return (np.concatenate(nodes), np.concatenate(prev), np.concatenate(nxt))


def _floyd_warshall(
    n: int, i: npt.NDArray[np.intp], j: npt.NDArray[np.intp], w: FloatArray
) -> tuple[FloatArray, npt.NDArray[np.int32]]:
    """All-pairs shortest distances and predecessors (``pred[s, t]`` = node before t on the way
    from s; -9999 where none, as scipy does) of the undirected graph with edges (i, j, w)."""
    dist = np.full((n, n), np.inf)
    dist[i, j] = w
    dist[j, i] = w
    np.fill_diagonal(dist, 0.0)
    pred = np.full((n, n), -9999, dtype=np.int32)
    pred[i, j] = i
    pred[j, i] = j
    for k in range(n):
        via = dist[:, k, None] + dist[None, k, :]
        better = via < dist
        if better.any():
            dist = np.where(better, via, dist)
            pred = np.where(better, pred[k][None, :], pred)
    return dist, pred


def _prepared_copy(geom: BaseGeometry) -> BaseGeometry:
    """A new geometry with ``geom``'s coordinates to the bit (WKB keeps doubles), prepared when
    ``geom`` was."""
    twin: BaseGeometry = shapely.from_wkb(shapely.to_wkb(geom))
    if shapely.is_prepared(geom) and not twin.is_empty:
        shapely.prepare(twin)
    return twin
