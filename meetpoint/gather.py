"""The earliest gathering of N movers at one free point, waiting allowed (exact).

Mover i starts at p_i at time s_i (s) and moves at k_i (m/s).  With geodesic distances D_i (m)

    T* = min over p in Omega of F(p),     F(p) = max_i T_i(p),     T_i(p) = s_i + D_i(p) / k_i,

where Omega is free space, intersected with ``region`` when one is given (a closed set).  For
N = 2 this is the rendezvous of ERRATA (waiting allowed).

Why a finite family of candidates contains an optimum
-----------------------------------------------------
*Anchors.*  Every shortest path to p ends with a straight leg from its last graph node (a convex
obstacle corner, see :mod:`meetpoint.world`) or from the mover's own start.  An *anchor* of mover
i is such a point a with its arrival time tau_ia = s_i + D_i(a)/k_i; the anchor's *cone* is
f_ia(p) = tau_ia + |p - a|/k_i.  If a sees p then T_i(p) <= f_ia(p) (a real path), with equality
for the last node of a shortest path.

*Relaxation.*  For an assignment sigma of one anchor a_i to every mover, let
g_sigma(p) = max_i f_ia_i(p) (convex: a max of cones) and R_sigma = {p in Omega : p sees every
a_i}.  Then T* = min over (sigma, p in R_sigma) of g_sigma(p): ">=" holds because at any p the
last nodes of shortest paths form an assignment with g = F(p); "<=" because g_sigma >= F on
R_sigma.  Take an optimal p* and, for every mover, its anchor a_i = the *last* node lying on a
shortest path to p* (so the open segment (a_i, p*) contains no graph node).  Then
g_sigma(p*) = F(p*) = T* and p* minimises g_sigma over R_sigma.

*No shadow boundaries.*  The set of points seeing a_i is a closed polygonal region whose boundary
is made of pieces of obstacle edges and of *windows*: segments on a ray from a_i through a convex
obstacle corner w, beyond w (the standard visibility-polygon structure).  A point of a window has
w on the segment from a_i, which our choice of a_i excludes.  Hence near p* the set R_sigma
coincides with Omega (p* is not on any of the finitely many, closed windows), and p* is a *local*
minimum of the convex g_sigma on Omega.  Three cases:

1. p* is a vertex of Omega (a free-space corner, a region corner, or where a region edge crosses
   an obstacle edge): candidate family **V**.
2. p* is interior to Omega: a local minimum of a convex function is global, so p* is the
   (unique: no cone is constant on a segment, so the max of cones has one minimiser)
   unconstrained minimiser of g_sigma.  At p*, 0 lies in the convex hull of the subgradients of
   the active cones (value T*).  If p* is the apex of an active cone, p* = a_i: family **A**
   (graph nodes and starts).  Otherwise the subgradients are unit vectors (p* - a_i)/|p* - a_i|
   scaled by 1/k_i and, by Caratheodory in the plane, 0 is in the hull of two or three of them:
   two opposite ones put p* on the segment a_i a_j where both cones are equal, the minimiser of
   max(f_i, f_j), found in closed form (ERRATA's rendezvous, Section IV's bound 1): family **P**
   (mover-anchor pairs).  Three that positively span the plane need three non-collinear apexes;
   then p* solves |p - a_l| = k_l (T - tau_l) for l = 1, 2, 3.  Subtracting the first equation
   from the others leaves two equations linear in p, so p is quadratic in T, and the first
   equation becomes a quartic in T: p* is one of its (at most four) real roots — the weighted
   Apollonius vertex of the three cones: family **T** (mover-anchor triples).
3. p* is interior to an edge e of Omega (an obstacle, bounds or region edge): Omega is locally
   a half-disc, so p* minimises g_sigma over the half-plane, hence over the line of e.  Restricted
   to a line each cone is convex and constant on no interval, so the same argument in one
   dimension gives p* = the foot of the perpendicular from one anchor (family **E1**, edge x
   mover-anchor; an apex on the line is family A) or the point between two feet where two cones
   are equal, where their difference is strictly monotone and is found by bisection to machine
   precision (family **E2**, edge x pair).

Every candidate point that is in Omega is scored with the *true* objective F (its own geodesics),
so each score is a time the movers can really achieve and the smallest score over the families
A, V, P, T, E1, E2 is T*.

Bounds (Section IV style; each admissible for the *optimal* basis, which is all pruning needs)
----------------------------------------------------------------------------------------------
At p* every mover j arrives through a true anchor b_j with f_jb_j(p*) = T_j(p*) <= T*, and the
members of the optimal basis B have f = T* there.  So T* is at least the minimum over p (in any
set known to hold p*) of the max of any cones of true anchors; with some anchors unknown, the
minimum over their choices.  With the free-plane earliest meeting of two cones,
``max(t1, t2, (d + k1 t1 + k2 t2)/(k1 + k2))`` (ERRATA), this gives:

* anchor bound ``A_ia``: tau_ia, and for every other mover j the least meeting bound with any of
  j's anchor cones (j must arrive through one of them);
* pair bound ``P_ij[a, b]``: the two cones' meeting bound and both anchor bounds, refined (for
  pairs still below the incumbent) by every third mover l: ``min_c max(P_il[a, c], P_jl[b, c])``;
* triple bound: the largest of its three pair bounds;
* edge bounds: a cone's least value on segment e is tau + dist(a, e)/k; an edge's own bound is
  the largest over movers of their best anchor's value; E1 takes the largest that applies,
  refined by every other mover j: ``min_b max(EA_j[e, b], P_ij[a, b])``; E2 the largest of its
  pair bound and both edge-anchor bounds;
* localisation: a pair's optimum lies on the segment of its apexes, a triple's inside their
  triangle (0 is in the hull of the gradients), an E2 crossing between the two feet; no mover
  can be there before ``s_j + dist(p_j, that set)/k_j``;
* arrival wedges: a shortest path bends at (or passes) a node only by wrapping its obstacle, so
  the last leg leaves node a inside the wedge between the extension of its incoming leg and the
  obstacle's edge (any direction when several predecessors tie; none when the shortest path
  reaches a without a leg tangent there).  A family is dropped when some member's wedge misses
  the directions towards where its optimum must lie (the segment, triangle or edge piece).
  Triples are the most numerous families, so their test reads the per-pair quantities (is the
  direction from one apex to another in the wedge; its cross and dot products with the wedge's
  sides) from tables built once per three movers, over every triple below the incumbent before
  the sorted enumeration; the pair bounds' refinement by third movers stops for a pair as soon
  as it reaches the incumbent (it stays pruned: the incumbent only falls).

A family whose bound is >= the incumbent cannot hold a better optimum and is skipped.  A computed
candidate point p is scored only while ``max(g_B(p), max_j s_j + |p - p_j|/k_j)`` is below the
incumbent, and only if it sees its own anchors (the optimal basis does).  The first incumbent is
the best graph node (exact from the single-source distances); then come pairs, Omega's vertices,
edge families and triples, each in increasing bound.  ``search="exhaustive"`` computes every
family's candidates and scores every one of them that lies in Omega; both searches score with the
same function, so they return the same optimum.  Units: metres, seconds, m/s.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Literal

import numpy as np
import numpy.typing as npt
import shapely

from meetpoint.errors import GeometryError, InvalidRegionError, UnreachableError
from meetpoint.rendezvous import _edges as _region_edges
from meetpoint.rendezvous import _region
from meetpoint.rendezvous import _vertices as _region_vertices
from meetpoint.search import Side, make_side
from meetpoint.types import Mover, Point, check_speed
from meetpoint.world import Reach, World

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]
Search = Literal["bounded", "exhaustive"]

_BATCH = 4096
"""Families whose candidates are computed per vectorised step (bounded search)."""
_EXACT_CHUNK = 16
"""Candidate points scored per step, in increasing bound (bounded search)."""
_BISECT_STEPS = 80
"""Bisection halvings for E2 crossings: 2^-80 of an edge, below double precision."""
_NEWTON_STEPS = 3
_WEDGE_EPS = 1e-9
"""Tolerance of the arrival-wedge tests on unit directions (keeps borderline families)."""

_Compute = Callable[[IntArray], tuple[FloatArray, FloatArray, FloatArray | None]]
"""Candidate points, their family values g_B(p) and anchor points of a batch of families."""
_Hull = Callable[[IntArray], FloatArray]
_Rays = Callable[[IntArray], list[tuple[int | IntArray, IntArray, FloatArray, FloatArray]]]
_ALL, _WEDGE, _EMPTY = 0, 1, 2
"""Arrival wedge kinds: any direction (a start, or tied predecessors), one wedge, none (the
shortest path reaches the node without wrapping it, so no shortest path bends there)."""


@dataclass(frozen=True, slots=True)
class Gathering:
    """Where and when N movers can all be together, earliest (times absolute, s).

    ``paths[i]`` is mover i's shortest polyline from its start to ``point``; ``waits[i]`` the
    seconds it waits there for the last one.  ``stats`` holds search counters
    (``candidates_total``, ``candidates_evaluated`` (families whose candidates were computed),
    ``points_scored`` (exact objective evaluations), ``seconds``).
    """

    point: Point
    time: float
    paths: tuple[tuple[Point, ...], ...]
    waits: tuple[float, ...]
    stats: dict[str, float] = field(default_factory=dict)


def gather(
    world: World,
    movers: Sequence[Mover],
    region: Sequence[Sequence[float]] | None = None,
    search: Search = "bounded",
) -> Gathering:
    """The earliest time (s) all ``movers`` can be at one free point (inside ``region`` if given).

    ``search="exhaustive"`` scores every candidate of every family (module docstring); the
    default ``"bounded"`` skips families and points whose admissible bound cannot beat the best so
    far and returns the same optimum.  Raises :class:`PointBlockedError` for a start that is not
    free, :class:`InvalidSpeedError` for a speed <= 0, :class:`UnreachableError` when the movers
    are in separate pieces of free space and :class:`InvalidRegionError` for a degenerate region
    or one no point of which all movers can reach.
    """
    started = time.perf_counter()
    if search not in ("bounded", "exhaustive"):
        raise GeometryError(f"search must be 'bounded' or 'exhaustive', got {search!r}")
    movers = list(movers)
    if not movers:
        raise GeometryError("movers must hold at least one meetpoint.Mover")
    for i, m in enumerate(movers):
        if not isinstance(m, Mover):
            raise GeometryError(f"movers[{i}] must be a meetpoint.Mover, got {type(m).__name__}")
        check_speed(m.speed, f"movers[{i}].speed")
    reaches = [world.reach(m.position, f"movers[{i}].position") for i, m in enumerate(movers)]
    domain = _Domain(world, region)
    solver = _GatherSearch(world, movers, reaches, domain, bounded=(search == "bounded"))
    solver.run()
    if solver.best_point is None or not math.isfinite(solver.best_value):
        if region is not None:
            raise InvalidRegionError("no free point of the region can be reached by every mover")
        raise UnreachableError("the movers lie in separate pieces of free space: they cannot gather")
    point = solver.best_point
    reach_point = world.sight(point, "gathering point")
    paths: list[tuple[Point, ...]] = []
    arrivals: list[float] = []
    for m, r in zip(movers, reaches, strict=True):
        length, path = world.connect(r, reach_point)
        paths.append(tuple(path))
        arrivals.append(m.ready_at + length / m.speed)
    t = max(arrivals)
    stats = dict(solver.stats)
    stats["seconds"] = time.perf_counter() - started
    return Gathering(point, t, tuple(paths), tuple(t - a for a in arrivals), stats)


class _Domain:
    """Omega = free space (∩ region): its edges (E, 4), vertices (V, 2) and a membership test."""

    def __init__(self, world: World, region: Sequence[Sequence[float]] | None) -> None:
        self.poly: shapely.Geometry | None = None
        if region is None:
            edges = world._edges
            self.edges = np.asarray(edges, dtype=np.float64).reshape(-1, 4)
            self.vertices = np.unique(self.edges[:, :2], axis=0) if len(self.edges) else np.zeros((0, 2))
            return
        poly = _region(region)
        free = world.free_region
        allowed = poly.intersection(free) if free is not None else poly.difference(world.blocked_region)
        allowed = shapely.normalize(allowed)
        if allowed.is_empty or allowed.area <= 0:
            raise InvalidRegionError("region has no free point (it lies inside obstacles or outside bounds)")
        shapely.prepare(allowed)
        self.poly = allowed
        self.edges = _region_edges(allowed)
        verts = _region_vertices(allowed)
        self.vertices = np.array(verts, dtype=np.float64).reshape(-1, 2)

    def contains(self, pts: FloatArray) -> BoolArray:
        if self.poly is None:
            return np.ones(len(pts), dtype=bool)
        # edge candidates sit on the boundary: allow the rounding of their construction
        tol = 1e-9 * (1.0 + np.abs(pts).sum(axis=1))
        return np.asarray(shapely.dwithin(self.poly, shapely.points(pts), tol), dtype=bool)


def meet_bound(d: FloatArray, t1: FloatArray, k1: FloatArray, t2: FloatArray, k2: FloatArray) -> FloatArray:
    """Free-plane earliest meeting (s) of two cones whose apexes are ``d`` apart (ERRATA)."""
    return np.asarray(np.maximum(np.maximum(t1, t2), (d + k1 * t1 + k2 * t2) / (k1 + k2)))


class _GatherSearch:
    def __init__(
        self, world: World, movers: list[Mover], reaches: list[Reach], domain: _Domain, bounded: bool
    ) -> None:
        self.world, self.domain, self.bounded = world, domain, bounded
        self.n_movers = len(movers)
        self.starts = np.array([m.position for m in movers], dtype=np.float64)
        self.ready = np.array([m.ready_at for m in movers], dtype=np.float64)
        self.speed = np.array([m.speed for m in movers], dtype=np.float64)
        n = len(world.nodes)
        self.to_node = np.array([r.to_node for r in reaches], dtype=np.float64).reshape(len(movers), n)
        self.sides: list[Side] = [
            make_side(m.position, m.ready_at, r.to_node, m.speed, world.nodes)
            for m, r in zip(movers, reaches, strict=True)
        ]
        self.wedges = [_arrival_wedges(world, side, r) for side, r in zip(self.sides, reaches, strict=True)]
        # raw pair bounds: free-plane earliest meeting of every two anchor cones (i < j)
        self.raw: dict[tuple[int, int], FloatArray] = {}
        for i, j in itertools.combinations(range(self.n_movers), 2):
            A, B = self.sides[i], self.sides[j]
            d = np.hypot(
                A.points[:, None, 0] - B.points[None, :, 0], A.points[:, None, 1] - B.points[None, :, 1]
            )
            self.raw[(i, j)] = meet_bound(d, A.times[:, None], self.speed[i], B.times[None, :], self.speed[j])
        # anchor bound: its own time, and for every other mover the earliest meeting with the
        # best of that mover's anchors (it must arrive through one of them)
        self.anchor_lb: list[FloatArray] = [side.times.copy() for side in self.sides]
        for (i, j), r in self.raw.items():
            self.anchor_lb[i] = np.maximum(self.anchor_lb[i], r.min(axis=1))
            self.anchor_lb[j] = np.maximum(self.anchor_lb[j], r.min(axis=0))
        self.pair_lb: dict[tuple[int, int], FloatArray] = {
            (i, j): np.maximum(r, np.maximum(self.anchor_lb[i][:, None], self.anchor_lb[j][None, :]))
            for (i, j), r in self.raw.items()
        }
        self.refined: dict[tuple[int, int], BoolArray] = {
            key: np.zeros(v.shape, dtype=bool) for key, v in self.pair_lb.items()
        }
        self.best_value = math.inf
        self.best_point: Point | None = None
        self.total = 0
        self.evaluated = 0
        self.scored = 0

    @property
    def stats(self) -> dict[str, float]:
        return {
            "candidates_total": float(self.total),
            "candidates_evaluated": float(self.evaluated),
            "candidates_pruned": float(self.total - self.evaluated),
            "points_scored": float(self.scored),
        }

    # ------------------------------------------------------------------ scoring

    def straight_lb(self, pts: FloatArray) -> FloatArray:
        """max_j s_j + |p - p_j| / k_j: no mover can be at p earlier (s)."""
        d = np.hypot(pts[:, None, 0] - self.starts[None, :, 0], pts[:, None, 1] - self.starts[None, :, 1])
        return np.asarray((self.ready[None, :] + d / self.speed[None, :]).max(axis=1))

    def score(self, pts: FloatArray) -> FloatArray:
        """The true objective F at points already known to lie in Omega (inf if unreachable)."""
        world = self.world
        out = np.full(len(pts), np.inf)
        for k, p in enumerate(pts):
            pp = (float(p[0]), float(p[1]))
            self.scored += 1
            rp = world.sight(pp, "candidate point")
            seen = world.visible_from(pp, self.starts)
            straight = np.hypot(*(self.starts - p).T)
            if len(rp.visible):
                through = (self.to_node[:, rp.visible] + rp.direct[None, :]).min(axis=1)
            else:
                through = np.full(self.n_movers, np.inf)
            dist = np.where(seen, straight, through)
            out[k] = float((self.ready + dist / self.speed).max())
        return out

    def offer(self, pts: FloatArray, relaxed: FloatArray, anchors: FloatArray | None) -> None:
        """Score candidate points (K, 2) of families with values ``relaxed`` = g_B(p) and anchor
        points ``anchors`` (K, r, 2) that each must see (None: no such condition)."""
        if len(pts) == 0:
            return
        ok = np.isfinite(pts).all(axis=1) & (relaxed < np.inf)
        lb = np.maximum(relaxed, self.straight_lb(np.where(ok[:, None], pts, 0.0)))
        if self.bounded:
            ok &= lb < self.best_value
        idx = np.flatnonzero(ok)
        if len(idx) == 0:
            return
        idx = idx[np.argsort(lb[idx], kind="stable")]
        inside = self.world._free_mask(pts[idx]) & self.domain.contains(pts[idx])
        idx = idx[inside]
        if anchors is not None and len(idx):
            r = anchors.shape[1]
            starts = np.repeat(pts[idx], r, axis=0)
            ends = anchors[idx].reshape(-1, 2)
            same = (starts == ends).all(axis=1)
            seen = np.ones(len(starts), dtype=bool)
            if (~same).any():
                seen[~same] = self.world._segments_free(starts[~same], ends[~same])
            idx = idx[seen.reshape(-1, r).all(axis=1)]
        step = _EXACT_CHUNK if self.bounded else len(idx)
        for lo in range(0, len(idx), max(step, 1)):
            chunk = idx[lo : lo + step]
            if self.bounded:
                chunk = chunk[lb[chunk] < self.best_value]
                if len(chunk) == 0:
                    break
            values = self.score(pts[chunk])
            k = int(np.argmin(values))
            if values[k] < self.best_value:
                self.best_value = float(values[k])
                self.best_point = (float(pts[chunk[k], 0]), float(pts[chunk[k], 1]))

    # ------------------------------------------------------------------ the search

    def run(self) -> None:
        self._nodes_and_starts()
        self._pairs()
        self._vertices()
        self._edge_singles()
        self._edge_pairs()
        self._triples()

    def _nodes_and_starts(self) -> None:
        world = self.world
        n = len(world.nodes)
        self.total += n + self.n_movers
        self.evaluated += n + self.n_movers
        if n:
            # exact from the single-source distances: no visibility test needed at a node
            values = (self.ready[:, None] + self.to_node / self.speed[:, None]).max(axis=0)
            inside = self.domain.contains(world.nodes)
            values = np.where(inside, values, np.inf)
            k = int(np.argmin(values))
            if values[k] < self.best_value:
                self.best_value, self.best_point = float(values[k]), world.node_point(k)
        self.offer(self.starts, self.ready.copy(), None)

    def _vertices(self) -> None:
        v = self.domain.vertices
        self.total += len(v)
        self.evaluated += len(v)
        self.offer(v, np.full(len(v), -np.inf), None)

    def pair_matrix(self, i: int, j: int) -> FloatArray:
        """Pair bounds with mover i's anchors on rows and mover j's on columns."""
        return self.pair_lb[(i, j)] if i < j else self.pair_lb[(j, i)].T

    def refine_pairs(self, i: int, j: int, a: IntArray, b: IntArray) -> FloatArray:
        """Tighter bounds for pairs (i, a), (j, b) below the incumbent: every third mover l must
        arrive through one of its anchors c, so the bound is at least
        ``min_c max(P_il[a, c], P_jl[b, c])``.  Stored back, so later families reuse them."""
        plb, done = self.pair_lb[(i, j)], self.refined[(i, j)]
        todo = np.flatnonzero(~done[a, b] & (plb[a, b] < self.best_value))
        for lo in range(0, len(todo), _BATCH):
            sel = todo[lo : lo + _BATCH]
            aa, bb = a[sel], b[sel]
            lb = plb[aa, bb]
            for m3 in range(self.n_movers):
                if m3 in (i, j):
                    continue
                # a pair already at the incumbent stays pruned (the incumbent only falls), so
                # its partial bound is final: refine only the rest
                live = np.flatnonzero(lb < self.best_value)
                if len(live) == 0:
                    break
                third = np.maximum(self.pair_matrix(i, m3)[aa[live]], self.pair_matrix(j, m3)[bb[live]])
                lb[live] = np.maximum(lb[live], third.min(axis=1))
            plb[aa, bb] = lb
            done[aa, bb] = True
        return plb[a, b]

    def _pairs(self) -> None:
        fam_i, fam_j, fam_a, fam_b, fam_lb = [], [], [], [], []
        for (i, j), lb in self.pair_lb.items():
            self.total += lb.size
            if self.bounded:
                a, b = np.nonzero(lb < self.best_value)
                value = self.refine_pairs(i, j, a, b)
            else:
                a, b = np.indices(lb.shape).reshape(2, -1)
                value = lb[a, b]
            fam_i.append(np.full(len(a), i))
            fam_j.append(np.full(len(a), j))
            fam_a.append(a)
            fam_b.append(b)
            fam_lb.append(value)
        if not fam_i:
            return
        fi, fj, fa, fb = (np.concatenate(x).astype(np.intp) for x in (fam_i, fam_j, fam_a, fam_b))
        flb = np.concatenate(fam_lb)
        self._process(
            flb,
            lambda sel: self._pair_candidates(fi[sel], fa[sel], fj[sel], fb[sel]),
            lambda sel: np.stack(
                [self._anchor(fi[sel], fa[sel])[0], self._anchor(fj[sel], fb[sel])[0]], axis=1
            ),
            partial(self._pair_rays, fi, fa, fj, fb),
        )

    def _process(
        self, lb: FloatArray, compute: _Compute, hull: _Hull | None = None, rays: _Rays | None = None
    ) -> None:
        """Families in increasing bound, in batches, stopping when the bound reaches the best.

        ``hull(sel)`` gives the convex set (K, r, 2: a segment or a triangle) that must hold each
        family's optimum; families whose every mover's straight cone is above the incumbent on
        it are skipped before their candidates are computed (bounded search only)."""
        order = np.argsort(lb, kind="stable") if self.bounded else np.arange(len(lb))
        for lo in range(0, len(order), _BATCH):
            sel = order[lo : lo + _BATCH]
            if self.bounded:
                sel = sel[lb[sel] < self.best_value]
                if len(sel) == 0:
                    break
                if rays is not None:
                    sel = sel[self.wedges_meet(rays(sel))]
                    if len(sel) == 0:
                        continue
                if hull is not None:
                    sel = sel[self.hull_lb(hull(sel)) < self.best_value]
                    if len(sel) == 0:
                        continue
            self.evaluated += len(sel)
            pts, relaxed, anchors = compute(sel)
            self.offer(pts, relaxed, anchors)

    def wedges_meet(
        self, members: list[tuple[int | IntArray, IntArray, FloatArray, FloatArray]]
    ) -> BoolArray:
        """For each family, whether every member's arrival wedge meets the cone of directions
        (spanned by two rays from its anchor) in which the family's optimum must lie."""
        ok: BoolArray | None = None
        for mover, anchor, r1, r2 in members:
            movers = np.broadcast_to(np.asarray(mover), anchor.shape)
            here = np.ones(len(anchor), dtype=bool)
            for m in np.unique(movers):
                sel = np.flatnonzero(movers == m)
                w_all, f_all, sigma_all, mode_all = self.wedges[int(m)]
                at = anchor[sel]
                w, f, sigma, mode = w_all[at], f_all[at], sigma_all[at], mode_all[at]
                meet = _cones_meet(w, f, sigma, r1[sel], r2[sel])
                here[sel] = np.where(mode == _ALL, True, np.where(mode == _EMPTY, False, meet))
            ok = here if ok is None else ok & here
        assert ok is not None
        return ok

    def hull_lb(self, corners: FloatArray) -> FloatArray:
        """max_j s_j + dist(p_j, hull)/k_j for segments (K, 2, 2) or triangles (K, 3, 2) (s)."""
        k, r = corners.shape[:2]
        p = self.starts[None, :, :]  # (1, N, 2)
        dist = np.full((k, self.n_movers), np.inf)
        for q in range(r if r > 2 else 1):
            c0 = corners[:, q][:, None, :]
            c1 = corners[:, (q + 1) % r][:, None, :]
            e = c1 - c0
            l2 = (e * e).sum(-1)
            t = np.clip(((p - c0) * e).sum(-1) / np.where(l2 > 0, l2, 1.0), 0.0, 1.0)
            near = c0 + e * t[..., None]
            dist = np.minimum(dist, np.hypot(*np.moveaxis(p - near, -1, 0)))
        if r == 3:
            o = [
                (corners[:, (q + 1) % 3, None, 0] - corners[:, q, None, 0])
                * (p[..., 1] - corners[:, q, None, 1])
                - (corners[:, (q + 1) % 3, None, 1] - corners[:, q, None, 1])
                * (p[..., 0] - corners[:, q, None, 0])
                for q in range(3)
            ]
            inside = ((o[0] >= 0) & (o[1] >= 0) & (o[2] >= 0)) | ((o[0] <= 0) & (o[1] <= 0) & (o[2] <= 0))
            dist = np.where(inside, 0.0, dist)
        return np.asarray((self.ready[None, :] + dist / self.speed[None, :]).max(axis=1))

    def _anchor(self, i: IntArray, a: IntArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Points, times and speeds of mover-anchors (mover index, anchor index) arrays."""
        pts = np.empty((len(i), 2))
        times = np.empty(len(i))
        for m in np.unique(i):
            sel = i == m
            pts[sel] = self.sides[m].points[a[sel]]
            times[sel] = self.sides[m].times[a[sel]]
        return pts, times, self.speed[i]

    def _pair_rays(
        self, fi: IntArray, fa: IntArray, fj: IntArray, fb: IntArray, sel: IntArray
    ) -> list[tuple[int | IntArray, IntArray, FloatArray, FloatArray]]:
        """The balance point lies on the segment: each anchor looks straight at the other."""
        i, a, j, b = fi[sel], fa[sel], fj[sel], fb[sel]
        ca, cb = self._anchor(i, a)[0], self._anchor(j, b)[0]
        return [(i, a, cb - ca, cb - ca), (j, b, ca - cb, ca - cb)]

    def _pair_candidates(
        self, i: IntArray, a: IntArray, j: IntArray, b: IntArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        c1, t1, k1 = self._anchor(i, a)
        c2, t2, k2 = self._anchor(j, b)
        d = np.hypot(*(c2 - c1).T)
        value = meet_bound(d, t1, k1, t2, k2)
        along = np.clip(k1 * (value - t1), 0.0, d)
        unit = (c2 - c1) / np.where(d > 0, d, 1.0)[:, None]
        pts = c1 + unit * along[:, None]
        # an apex (one cone reaches the other's apex first) is family A, scored already
        balance = (value > t1) & (value > t2) & (d > 0)
        relaxed = np.where(balance, np.maximum(t1 + along / k1, t2 + (d - along) / k2), np.inf)
        return pts, relaxed, np.stack([c1, c2], axis=1)

    # ------------------------------------------------------------------ edge families

    def _edge_geometry(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        e = self.domain.edges
        e0, e1 = e[:, :2], e[:, 2:]
        length = np.hypot(*(e1 - e0).T)
        unit = (e1 - e0) / np.where(length > 0, length, 1.0)[:, None]
        return e0, unit, length

    def _edge_cone(
        self, c: FloatArray, e0: FloatArray, unit: FloatArray, length: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """For cones at c (..., 2) against edges: foot parameter, height, distance to segment."""
        rel = c - e0
        t = rel[..., 0] * unit[..., 0] + rel[..., 1] * unit[..., 1]
        h = np.abs(rel[..., 0] * unit[..., 1] - rel[..., 1] * unit[..., 0])
        out = np.maximum(np.maximum(-t, t - length), 0.0)
        return np.asarray(t, dtype=np.float64), np.asarray(h, dtype=np.float64), np.hypot(out, h)

    def _edge_lbs(self) -> None:
        """Edge-anchor bounds ``EA_i[e, a]``: the anchor cone's least value on edge e, the edge's
        own bound (every mover's best anchor cone on e) and the anchor bound."""
        e0, unit, length = self._edge_geometry()
        raw = []
        for i, side in enumerate(self.sides):
            _, _, dd = self._edge_cone(
                side.points[None, :, :], e0[:, None, :], unit[:, None, :], length[:, None]
            )
            raw.append(side.times[None, :] + dd / self.speed[i])
        edge_lb = np.max([r.min(axis=1) for r in raw], axis=0)
        self.edge_anchor_lb = [
            np.maximum(np.maximum(r, edge_lb[:, None]), self.anchor_lb[i][None, :]) for i, r in enumerate(raw)
        ]
        self.edge_refined = [np.zeros(r.shape, dtype=bool) for r in raw]

    def refine_edge_anchors(self, i: int, e: IntArray, a: IntArray) -> FloatArray:
        """Tighter edge-anchor bounds: every other mover j reaches the point on e through one of
        its anchors b, so the bound is at least ``min_b max(EA_j[e, b], P_ij[a, b])``."""
        ea: FloatArray = self.edge_anchor_lb[i]
        done = self.edge_refined[i]
        todo = np.flatnonzero(~done[e, a] & (ea[e, a] < self.best_value))
        for lo in range(0, len(todo), _BATCH):
            sel = todo[lo : lo + _BATCH]
            ee, aa = e[sel], a[sel]
            lb = ea[ee, aa]
            for j in range(self.n_movers):
                if j != i:
                    lb = np.maximum(
                        lb, np.maximum(self.edge_anchor_lb[j][ee], self.pair_matrix(i, j)[aa]).min(axis=1)
                    )
            ea[ee, aa] = lb
            done[ee, aa] = True
        return ea[e, a]

    def _edge_singles(self) -> None:
        if len(self.domain.edges) == 0:
            return
        self._edge_lbs()
        fam_e, fam_i, fam_a, fam_lb = [], [], [], []
        for i, lb in enumerate(self.edge_anchor_lb):
            self.total += lb.size
            if self.bounded:
                e, a = np.nonzero(lb < self.best_value)
                value = self.refine_edge_anchors(i, e, a)
            else:
                e, a = np.indices(lb.shape).reshape(2, -1)
                value = lb[e, a]
            fam_e.append(e)
            fam_i.append(np.full(len(e), i))
            fam_a.append(a)
            fam_lb.append(value)
        fe, fi, fa = (np.concatenate(x).astype(np.intp) for x in (fam_e, fam_i, fam_a))
        self._process(
            np.concatenate(fam_lb),
            lambda sel: self._single_candidates(fe[sel], fi[sel], fa[sel]),
            rays=partial(self._foot_rays, fe, fi, fa),
        )

    def _foot_rays(
        self, fe: IntArray, fi: IntArray, fa: IntArray, sel: IntArray
    ) -> list[tuple[int | IntArray, IntArray, FloatArray, FloatArray]]:
        e, i, a = fe[sel], fi[sel], fa[sel]
        pts = self._single_candidates(e, i, a)[0]
        c = self._anchor(i, a)[0]
        return [(i, a, pts - c, pts - c)]

    def _single_candidates(
        self, e: IntArray, i: IntArray, a: IntArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        e0, unit, length = (x[e] for x in self._edge_geometry())
        c, t, k = self._anchor(i, a)
        foot, h, _ = self._edge_cone(c, e0, unit, length)
        interior = (foot > 0) & (foot < length)
        pts = e0 + unit * foot[:, None]
        relaxed = np.where(interior, t + h / k, np.inf)
        return pts, relaxed, c[:, None, :]

    def _edge_pairs(self) -> None:
        if len(self.domain.edges) == 0 or self.n_movers < 2:
            return
        n_edges = len(self.domain.edges)
        for (i, j), plb in self.pair_lb.items():
            ea, eb = self.edge_anchor_lb[i], self.edge_anchor_lb[j]
            self.total += n_edges * plb.size
            if self.bounded:
                a, b = np.nonzero(plb < self.best_value)
                if len(a) == 0:
                    continue
                self.refine_pairs(i, j, a, b)
                keep = plb[a, b] < self.best_value
                a, b = a[keep], b[keep]
                live = (ea[:, a] < self.best_value) & (eb[:, b] < self.best_value)
                e, k = np.nonzero(live)
                fa, fb, fe = a[k], b[k], e
                lb = np.maximum(np.maximum(plb[fa, fb], ea[fe, fa]), eb[fe, fb])
                fi, fj = np.full(len(fe), i), np.full(len(fe), j)
                self._process(
                    lb,
                    partial(self._crossing_candidates, fe, fi, fa, fj, fb),
                    partial(self._between_feet, fe, fi, fa, fj, fb),
                    partial(self._feet_rays, fe, fi, fa, fj, fb),
                )
            else:
                # exhaustive: every edge x pair, one anchor of mover i at a time (bounded memory)
                nb = plb.shape[1]
                for a0 in range(plb.shape[0]):
                    fe = np.repeat(np.arange(n_edges), nb)
                    fb = np.tile(np.arange(nb), n_edges)
                    fa = np.full(len(fe), a0)
                    fi, fj = np.full(len(fe), i), np.full(len(fe), j)
                    self._process(
                        np.zeros(len(fe)),
                        partial(self._crossing_candidates, fe, fi, fa, fj, fb),
                    )

    def _between_feet(
        self, fe: IntArray, fi: IntArray, fa: IntArray, fj: IntArray, fb: IntArray, sel: IntArray
    ) -> FloatArray:
        """The piece of edge e between the two cones' feet, where their crossing must lie."""
        e, i, a, j, b = fe[sel], fi[sel], fa[sel], fj[sel], fb[sel]
        e0, unit, length = (x[e] for x in self._edge_geometry())
        fa_ = self._edge_cone(self._anchor(i, a)[0], e0, unit, length)[0]
        fb_ = self._edge_cone(self._anchor(j, b)[0], e0, unit, length)[0]
        lo = np.clip(np.minimum(fa_, fb_), 0.0, length)
        hi = np.clip(np.maximum(fa_, fb_), 0.0, length)
        return np.stack([e0 + unit * lo[:, None], e0 + unit * hi[:, None]], axis=1)

    def _feet_rays(
        self, fe: IntArray, fi: IntArray, fa: IntArray, fj: IntArray, fb: IntArray, sel: IntArray
    ) -> list[tuple[int | IntArray, IntArray, FloatArray, FloatArray]]:
        """The crossing lies between the feet: each anchor looks into that piece of the edge."""
        piece = self._between_feet(fe, fi, fa, fj, fb, sel)
        i, a, j, b = fi[sel], fa[sel], fj[sel], fb[sel]
        ca, cb = self._anchor(i, a)[0], self._anchor(j, b)[0]
        return [
            (i, a, piece[:, 0] - ca, piece[:, 1] - ca),
            (j, b, piece[:, 0] - cb, piece[:, 1] - cb),
        ]

    def _crossing_candidates(
        self, fe: IntArray, fi: IntArray, fa: IntArray, fj: IntArray, fb: IntArray, sel: IntArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Where two cones are equal between their feet on the line of edge e (family E2)."""
        e, i, a, j, b = fe[sel], fi[sel], fa[sel], fj[sel], fb[sel]
        e0, unit, length = (x[e] for x in self._edge_geometry())
        ca, ta, ka = self._anchor(i, a)
        cb, tb, kb = self._anchor(j, b)
        fa_, ha, _ = self._edge_cone(ca, e0, unit, length)
        fb_, hb, _ = self._edge_cone(cb, e0, unit, length)

        def diff(s: FloatArray) -> FloatArray:
            return np.asarray(ta + np.hypot(s - fa_, ha) / ka - (tb + np.hypot(s - fb_, hb) / kb))

        # a crossing is the line minimum only if each cone is below the other at its own foot
        valid = (diff(fa_) < 0) & (diff(fb_) > 0)
        lo, hi = np.minimum(fa_, fb_), np.maximum(fa_, fb_)
        valid &= (hi > 0) & (lo < length)
        s = np.zeros(len(e))
        idx = np.flatnonzero(valid)
        if len(idx):
            lo, hi = lo[idx], hi[idx]
            rising = (fa_ <= fb_)[idx]  # diff increases from a's foot to b's
            da, db, pa, pb, ka_, kb_ = ta[idx], tb[idx], fa_[idx], fb_[idx], ka[idx], kb[idx]
            qa, qb = ha[idx], hb[idx]
            for _ in range(_BISECT_STEPS):
                mid = (lo + hi) / 2
                dm = da + np.hypot(mid - pa, qa) / ka_ - (db + np.hypot(mid - pb, qb) / kb_)
                go_left = np.where(rising, dm > 0, dm < 0)
                hi = np.where(go_left, mid, hi)
                lo = np.where(go_left, lo, mid)
            s[idx] = (lo + hi) / 2
        valid &= (s > 0) & (s < length)
        pts = e0 + unit * s[:, None]
        value = np.maximum(ta + np.hypot(s - fa_, ha) / ka, tb + np.hypot(s - fb_, hb) / kb)
        return pts, np.where(valid, value, np.inf), np.stack([ca, cb], axis=1)

    # ------------------------------------------------------------------ triples

    def _triples(self) -> None:
        for i, j, k3 in itertools.combinations(range(self.n_movers), 3):
            pij, pil, pjl = self.pair_lb[(i, j)], self.pair_lb[(i, k3)], self.pair_lb[(j, k3)]
            self.total += pij.shape[0] * pij.shape[1] * pil.shape[1]
            if self.bounded:
                a, b = np.nonzero(pij < self.best_value)
                if len(a) == 0:
                    continue
                self.refine_pairs(i, j, a, b)
                keep = pij[a, b] < self.best_value
                a, b = a[keep], b[keep]
                # an anchor no shortest path bends at is never the apex of an interior optimum
                keep = (self.wedges[i][3][a] != _EMPTY) & (self.wedges[j][3][b] != _EMPTY)
                a, b = a[keep], b[keep]
                third_ok = self.wedges[k3][3] != _EMPTY
                live = (pil[a] < self.best_value) & (pjl[b] < self.best_value) & third_ok[None, :]
                k, c = np.nonzero(live)
                fa, fb, fc = a[k], b[k], c
                # every triple's wedge test from per-pair tables, before the sorted enumeration
                keep = self._triangle_wedges(i, fa, j, fb, k3, fc)
                fa, fb, fc = fa[keep], fb[keep], fc[keep]
                lb = np.maximum(np.maximum(pij[fa, fb], pil[fa, fc]), pjl[fb, fc])
                self._process(lb, partial(self._triple_candidates, i, fa, j, fb, k3, fc))
            else:
                nb, nc = pij.shape[1], pil.shape[1]
                for a0 in range(pij.shape[0]):
                    fb = np.repeat(np.arange(nb), nc)
                    fc = np.tile(np.arange(nc), nb)
                    fa = np.full(len(fb), a0)
                    self._process(
                        np.zeros(len(fb)),
                        partial(self._triple_candidates, i, fa, j, fb, k3, fc),
                    )

    def _triangle_wedges(
        self, i: int, fa: IntArray, j: int, fb: IntArray, k3: int, fc: IntArray
    ) -> BoolArray:
        """Whether every member's arrival wedge meets the directions into the triangle of the
        triple's apexes (where its optimum lies): ``wedges_meet`` on the rays to the other two
        apexes, with every per-pair quantity looked up in tables built once per mover triple."""
        members = ((i, fa), (j, fb), (k3, fc))
        tables = {
            (x, y): _direction_table(self.wedges[mx], self.sides[mx].points, self.sides[my].points)
            for x, (mx, _) in enumerate(members)
            for y, (my, _) in enumerate(members)
            if x != y
        }
        ok = np.zeros(len(fa), dtype=bool)
        step = 1 << 18
        for lo in range(0, len(fa), step):
            rows = np.arange(lo, min(lo + step, len(fa)))
            for x, (y, z) in ((0, (1, 2)), (1, (0, 2)), (2, (0, 1))):
                # each member's test only on the triples every earlier member passed
                idx = [anchor[rows] for _, anchor in members]
                pts = [self.sides[members[q][0]].points[idx[q]] for q in (x, y, z)]
                mode = self.wedges[members[x][0]][3][idx[x]]
                turn = _cross(pts[1] - pts[0], pts[2] - pts[0])
                s = np.where(turn >= 0, 1.0, -1.0)
                ty, tz = tables[(x, y)], tables[(x, z)]
                ay, az = (idx[x], idx[y]), (idx[x], idx[z])
                meet = ty.inside[ay] | tz.inside[az]
                # or a wedge boundary (w, then f) lies between the rays to y and to z
                for cy, dy, cz, dz in (
                    (ty.cross_w, ty.dot_w, tz.cross_w, tz.dot_w),
                    (ty.cross_f, ty.dot_f, tz.cross_f, tz.dot_f),
                ):
                    meet |= (
                        (-s * cy[ay] >= -_WEDGE_EPS)
                        & (s * cz[az] >= -_WEDGE_EPS)
                        & (dy[ay] + dz[az] >= -_WEDGE_EPS)
                    )
                rows = rows[(mode == _ALL) | ((mode == _WEDGE) & meet)]
                if len(rows) == 0:
                    break
            ok[rows] = True
        return ok

    def _triple_candidates(
        self, i: int, fa: IntArray, j: int, fb: IntArray, k3: int, fc: IntArray, sel: IntArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        a, b, c = fa[sel], fb[sel], fc[sel]
        A, B, C = self.sides[i], self.sides[j], self.sides[k3]
        cones = (
            (A.points[a], A.times[a], float(self.speed[i])),
            (B.points[b], B.times[b], float(self.speed[j])),
            (C.points[c], C.times[c], float(self.speed[k3])),
        )
        cap = self.best_value if self.bounded else math.inf
        pts, value = apollonius_points(*cones, cap=cap)  # (K, 4, 2), (K, 4)
        anchors = np.stack([cones[0][0], cones[1][0], cones[2][0]], axis=1)
        anchors = np.repeat(anchors, pts.shape[1], axis=0)
        return pts.reshape(-1, 2), value.reshape(-1), anchors


def _arrival_wedges(
    world: World, side: Side, reach: Reach
) -> tuple[FloatArray, FloatArray, FloatArray, IntArray]:
    """Per anchor of a mover, the directions in which a shortest path can leave it.

    A shortest path bends at (or passes) node a only wrapping a's obstacle: it arrives along a
    leg tangent at a from its predecessor u (the start or a bitangent neighbour) and leaves
    turning towards the obstacle, no further than the obstacle's edge.  So the last leg to the
    gathering point lies in the wedge from w = a - u to that edge f (at most 180 degrees).  With
    several tied predecessors any direction is kept; with none tangent the node is only ever an
    endpoint.  Returns unit w, unit f, the turn sign, and the kind (``_ALL`` / ``_WEDGE`` /
    ``_EMPTY``) per anchor of ``side``.
    """
    m = len(side.labels)
    w = np.zeros((m, 2))
    f = np.zeros((m, 2))
    sigma = np.ones(m)
    mode = np.full(m, _ALL, dtype=np.intp)
    n = len(world.nodes)
    if n == 0 or m <= 1:
        return w, f, sigma, mode
    to_node = reach.to_node
    tol = 1e-9 * (1.0 + np.where(np.isfinite(to_node), to_node, 0.0))
    bi, bj, bw = world._bitangent
    u_from = np.concatenate([bi, bj, np.full(len(reach.visible), -1)])
    u_to = np.concatenate([bj, bi, reach.visible])
    via = np.concatenate([to_node[bi] + bw, to_node[bj] + bw, reach.direct])
    tight = via <= to_node[u_to] + tol[u_to]
    count = np.bincount(u_to[tight], minlength=n)
    pred = np.full(n, -2, dtype=np.intp)
    pred[u_to[tight]] = u_from[tight]
    labels = side.labels[1:]
    kinds = np.where(count[labels] == 0, _EMPTY, np.where(count[labels] == 1, _WEDGE, _ALL))
    node_pt = world.nodes[labels]
    prev_pt = np.where((pred[labels] >= 0)[:, None], world.nodes[np.maximum(pred[labels], 0)], side.points[0])
    inc = node_pt - prev_pt
    inc_len = np.hypot(inc[:, 0], inc[:, 1])
    e1 = world._prev[labels] - node_pt
    e2 = world._next[labels] - node_pt
    e1 /= np.maximum(np.hypot(e1[:, 0], e1[:, 1]), 1e-300)[:, None]
    e2 /= np.maximum(np.hypot(e2[:, 0], e2[:, 1]), 1e-300)[:, None]
    wu = inc / np.maximum(inc_len, 1e-300)[:, None]
    side_of = _cross(wu, e1) + _cross(wu, e2)
    first = np.where(((wu * e1).sum(1) >= (wu * e2).sum(1))[:, None], e1, e2)
    degenerate = (inc_len <= 0) | (np.abs(side_of) <= 1e-12)
    kinds = np.where((kinds == _WEDGE) & degenerate, _ALL, kinds)
    w[1:], f[1:], sigma[1:], mode[1:] = wu, first, np.where(side_of >= 0, 1.0, -1.0), kinds
    return w, f, sigma, mode


@dataclass(frozen=True, slots=True)
class _DirectionTable:
    """For anchors a of one mover (rows) and apexes b of another (columns), with u the unit
    direction from a to b: whether u lies in a's arrival wedge, and the cross and dot products
    of the wedge's two boundary directions w and f with u (what ``_cones_meet`` tests)."""

    inside: BoolArray
    cross_w: FloatArray
    dot_w: FloatArray
    cross_f: FloatArray
    dot_f: FloatArray


def _direction_table(
    wedges: tuple[FloatArray, FloatArray, FloatArray, IntArray], rows: FloatArray, cols: FloatArray
) -> _DirectionTable:
    w, f, sigma, _ = wedges
    d = cols[None, :, :] - rows[:, None, :]
    norm = np.hypot(d[..., 0], d[..., 1])
    u = d / np.maximum(norm, 1e-300)[..., None]
    wx, wy, fx, fy = (x[:, None] for x in (w[:, 0], w[:, 1], f[:, 0], f[:, 1]))
    cross_w = wx * u[..., 1] - wy * u[..., 0]
    cross_f = fx * u[..., 1] - fy * u[..., 0]
    dot_w = wx * u[..., 0] + wy * u[..., 1]
    dot_f = fx * u[..., 0] + fy * u[..., 1]
    sg = sigma[:, None]
    # _in_cone(u, w, f, sigma): cross(d, f) = -cross(f, d)
    inside = (
        (sg * cross_w >= -_WEDGE_EPS) & (-sg * cross_f >= -_WEDGE_EPS) & (dot_w + dot_f >= -_WEDGE_EPS)
    ) | (norm == 0)
    return _DirectionTable(inside, cross_w, dot_w, cross_f, dot_f)


def _in_cone(d: FloatArray, w: FloatArray, f: FloatArray, sigma: FloatArray) -> BoolArray:
    """Whether direction d lies in the convex cone turning from unit w by sigma towards unit f."""
    norm = np.hypot(d[:, 0], d[:, 1])
    eps = 1e-9 * norm
    return np.asarray(
        (sigma * _cross(w, d) >= -eps) & (sigma * _cross(d, f) >= -eps) & ((d * (w + f)).sum(1) >= -eps)
        | (norm == 0)
    )


def _cones_meet(w: FloatArray, f: FloatArray, sigma: FloatArray, r1: FloatArray, r2: FloatArray) -> BoolArray:
    """Whether the wedge (w, f, sigma) meets the cone spanned by rays r1 and r2 (< 180 degrees):
    two convex cones at one apex meet iff one holds a boundary ray of the other."""
    n1 = r1 / np.maximum(np.hypot(r1[:, 0], r1[:, 1]), 1e-300)[:, None]
    n2 = r2 / np.maximum(np.hypot(r2[:, 0], r2[:, 1]), 1e-300)[:, None]
    turn = _cross(n1, n2)
    s = np.where(turn >= 0, 1.0, -1.0)
    return np.asarray(
        _in_cone(r1, w, f, sigma)
        | _in_cone(r2, w, f, sigma)
        | _in_cone(w, n1, n2, s)
        | _in_cone(f, n1, n2, s)
    )


def apollonius_points(
    first: tuple[FloatArray, FloatArray, float],
    second: tuple[FloatArray, FloatArray, float],
    third: tuple[FloatArray, FloatArray, float],
    cap: float = math.inf,
) -> tuple[FloatArray, FloatArray]:
    """Points where three cones ``(apex (K, 2), time (K,), speed)`` are equal and their
    gradients positively span the plane (the optimum of family T), up to four per triple.

    With the first apex at the origin and its time at 0, ``|p - q_l|^2 = k_l^2 (T - t_l)^2``
    minus the first equation is linear in p, so p = P2 T^2 + P1 T + P0 and ``|p|^2 = k_1^2 T^2``
    is a quartic in T.  Its real roots are polished by Newton's method on the three equations.
    Returns points (K, 4, 2) and values (K, 4); unused slots have value inf, and so have roots
    clearly at or above ``cap`` (s), which cannot matter to the caller.
    """
    (c1, t1, k1), (c2, t2, k2), (c3, t3, k3) = first, second, third
    n = len(c1)
    out_p = np.zeros((n, 4, 2))
    out_v = np.full((n, 4), np.inf)
    if n == 0:
        return out_p, out_v
    q2, q3 = c2 - c1, c3 - c1
    s2, s3 = t2 - t1, t3 - t1
    det = q2[:, 0] * q3[:, 1] - q2[:, 1] * q3[:, 0]
    scale = 1.0 + np.maximum(np.hypot(*q2.T), np.hypot(*q3.T))
    good = np.abs(det) > 1e-12 * scale * scale  # collinear apexes never need family T
    safe = np.where(good, det, 1.0)

    def solve(r2: FloatArray, r3: FloatArray) -> FloatArray:
        # M p = r with rows q2, q3
        return np.stack(
            [(r2 * q3[:, 1] - r3 * q2[:, 1]) / safe, (q2[:, 0] * r3 - q3[:, 0] * r2) / safe], axis=1
        )

    p2 = solve(np.full(n, -(k2 * k2 - k1 * k1) / 2), np.full(n, -(k3 * k3 - k1 * k1) / 2))
    p1 = solve(k2 * k2 * s2, k3 * k3 * s3)
    p0 = solve(((q2 * q2).sum(1) - k2 * k2 * s2 * s2) / 2, ((q3 * q3).sum(1) - k3 * k3 * s3 * s3) / 2)
    coef = np.stack(
        [
            (p2 * p2).sum(1),
            2 * (p2 * p1).sum(1),
            (p1 * p1).sum(1) + 2 * (p2 * p0).sum(1) - k1 * k1,
            2 * (p1 * p0).sum(1),
            (p0 * p0).sum(1),
        ],
        axis=1,
    )
    roots = _real_roots(coef)  # (K, 4) in relative time, nan where none
    tmin = np.maximum(0.0, np.maximum(s2, s3))
    apex = np.stack([np.zeros_like(q2), q2, q3], axis=1)  # (K, 3, 2)
    times = np.stack([np.zeros(n), s2, s3], axis=1)
    speeds = np.array([k1, k2, k3])
    for slot in range(4):
        T = roots[:, slot]
        live = good & np.isfinite(T)
        slack = 1e-6 * (1.0 + np.abs(T))
        live &= (tmin - slack <= T) & (T + t1 < cap + slack)
        if not live.any():
            continue
        idx = np.flatnonzero(live)
        TT = T[idx]
        p = p2[idx] * TT[:, None] ** 2 + p1[idx] * TT[:, None] + p0[idx]
        ap, tm = apex[idx], times[idx]
        for _ in range(_NEWTON_STEPS):
            rel = p[:, None, :] - ap
            r = np.hypot(rel[..., 0], rel[..., 1])
            g = r - speeds[None, :] * (TT[:, None] - tm)
            jac = np.concatenate(
                [rel / np.where(r > 0, r, 1.0)[..., None], -np.broadcast_to(speeds, r.shape)[..., None]],
                axis=2,
            )
            ok = np.abs(np.linalg.det(jac)) > 1e-14
            step = np.zeros((len(idx), 3))
            if ok.any():
                step[ok] = np.linalg.solve(jac[ok], g[ok][..., None])[..., 0]
            p = p - step[:, :2]
            TT = TT - step[:, 2]
        rel = p[:, None, :] - ap
        r = np.hypot(rel[..., 0], rel[..., 1])
        resid = np.abs(r - speeds[None, :] * (TT[:, None] - tm)).max(axis=1)
        value = (tm + r / speeds[None, :]).max(axis=1)
        okv = (tmin[idx] - 1e-9 * (1 + np.abs(TT)) <= TT) & (resid <= 1e-7 * scale[idx])
        okv &= (r > 1e-12 * scale[idx, None]).all(axis=1)
        # 0 in the hull of the three gradient directions: the three cross products share a sign
        u = rel / np.where(r > 0, r, 1.0)[..., None]
        cr = np.stack([_cross(u[:, 0], u[:, 1]), _cross(u[:, 1], u[:, 2]), _cross(u[:, 2], u[:, 0])], axis=1)
        okv &= (cr >= -1e-9).all(axis=1) | (cr <= 1e-9).all(axis=1)
        out_p[idx, slot] = p + c1[idx]
        out_v[idx, slot] = np.where(okv, value + t1[idx], np.inf)
    return out_p, out_v


def _real_roots(coef: FloatArray) -> FloatArray:
    """Real roots (K, 4) of quartics ``coef`` (K, 5), highest power first; nan pads.

    Leading coefficients negligible against the others (e.g. equal speeds make the T^4 and T^3
    terms vanish) lower the degree; roots come from batched companion-matrix eigenvalues.
    """
    n = len(coef)
    out = np.full((n, 4), np.nan)
    mag = np.abs(coef).max(axis=1)
    lead = np.zeros(n, dtype=np.intp)
    for k in range(4):
        small = (lead == k) & (np.abs(coef[:, k]) <= 1e-13 * mag)
        lead[small] = k + 1
    for k in range(4):
        idx = np.flatnonzero((lead == k) & (mag > 0))
        deg = 4 - k
        if len(idx) == 0:
            continue
        c = coef[idx, k:] / coef[idx, k : k + 1]
        comp = np.zeros((len(idx), deg, deg))
        comp[:, 0, :] = -c[:, 1:]
        if deg > 1:
            comp[:, np.arange(1, deg), np.arange(deg - 1)] = 1.0
        ev = np.linalg.eigvals(comp)
        real = np.abs(ev.imag) <= 1e-6 * (1.0 + np.abs(ev.real))
        out[idx, :deg] = np.where(real, ev.real, np.nan)
    return out


def _cross(u: FloatArray, v: FloatArray) -> FloatArray:
    return np.asarray(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])


__all__ = ["Gathering", "apollonius_points", "gather", "meet_bound"]
