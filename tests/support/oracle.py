"""Independent brute-force oracle for the meet-point geometry (tests only).

Written from scratch with shapely, numpy and scipy; it never imports :mod:`meetpoint`, so the
property tests comparing the two are a true second opinion.  Units: metres, seconds, m/s.

* Free space is ``box(bounds) - union(obstacles)`` as a *closed* set (touching an obstacle's edge
  is allowed), obstacles optionally inflated by ``clearance`` with a mitred buffer and the bounds
  shrunk by it.
* Visibility is decided by ``free.covers(segment)`` (exact GEOS predicates), vectorised over
  arrays of segments with shapely 2.
* Geodesic distances come from Dijkstra on the visibility graph over **all** vertices of the free
  region's boundary plus the query points; the distance to any other point ``p`` is
  ``min over nodes v visible from p of dist(v) + |v - p|`` (a shortest path's last bend is a
  node that sees ``p``).
* The objectives of docs/ERRATA.md are evaluated on a dense grid of free points plus every graph
  node, then polished locally (Nelder-Mead on the true objective), giving an upper bound on the
  true optimum that any exact solver must meet.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely
from scipy.optimize import minimize
from scipy.sparse.csgraph import csgraph_from_dense, dijkstra
from shapely.geometry import Polygon, box
from shapely.ops import unary_union

Pt = tuple[float, float]
# shapely's default; test worlds with clearance avoid corners sharper than ~25 deg
MITRE_LIMIT = 5.0


def _as_array(points: Any) -> np.ndarray:
    arr = np.asarray(points, dtype=float)
    if arr.ndim == 1:
        arr = arr.reshape(1, 2)
    return arr.reshape(-1, 2)


@dataclass(frozen=True)
class OMover:
    """The oracle's own mover: position (m), speed (m/s), ready time (s)."""

    position: Pt
    speed: float
    ready_at: float = 0.0


class Oracle:
    """Brute-force geometry of one world (see module docstring)."""

    def __init__(
        self,
        obstacles: Sequence[Sequence[Pt]],
        bounds: tuple[float, float, float, float],
        clearance: float = 0.0,
        mitre_limit: float = MITRE_LIMIT,
    ) -> None:
        self.bounds = tuple(float(b) for b in bounds)
        self.clearance = float(clearance)
        polys = [Polygon(o) for o in obstacles]
        if clearance > 0:
            polys = [p.buffer(clearance, join_style="mitre", mitre_limit=mitre_limit) for p in polys]
        self.obstacles = polys
        self.blocked = unary_union(polys) if polys else Polygon()
        # the robot's radius keeps it off the arena's walls too (World's documented choice)
        xmin, ymin, xmax, ymax = self.bounds
        c = self.clearance
        self.free = box(xmin + c, ymin + c, xmax - c, ymax - c).difference(self.blocked)
        shapely.prepare(self.free)
        self.scale = max(xmax - xmin, ymax - ymin)
        coords = shapely.get_coordinates(self.free)
        self.vertices = np.unique(coords, axis=0) if len(coords) else np.zeros((0, 2))
        self._vv: np.ndarray | None = None
        self._tolerant: Any = None
        self._grown_free: Any = None
        self._fields: dict[tuple[tuple[float, float], ...], DistanceField] = {}

    # ------------------------------------------------------------------ predicates
    def tolerant_free(self, eps: float = 1e-9) -> Any:
        """Free space grown by ``eps * scale``: forgives round-off of computed points."""
        if self._tolerant is None:
            self._tolerant = self.free.buffer(eps * self.scale, join_style="mitre")
            shapely.prepare(self._tolerant)
        return self._tolerant

    def _grown(self) -> Any:
        """Free space grown by 1e-6 * scale: only for the sound pre-rejection of segments."""
        if self._grown_free is None:
            self._grown_free = self.free.buffer(1e-6 * self.scale, join_style="mitre")
            shapely.prepare(self._grown_free)
        return self._grown_free

    def is_free(self, points: Any, tolerant: bool = False) -> np.ndarray:
        pts = _as_array(points)
        region = self.tolerant_free() if tolerant else self.free
        return np.asarray(shapely.covers(region, shapely.points(pts)), dtype=bool)

    def visible_pairs(self, a: Any, b: Any, tolerant: bool = False) -> np.ndarray:
        """Elementwise: does segment a[i]-b[i] stay in free space (closed set)?"""
        a, b = _as_array(a), _as_array(b)
        a, b = np.broadcast_arrays(a, b)
        region = self.tolerant_free() if tolerant else self.free
        out = np.zeros(len(a), dtype=bool)
        same = np.all(a == b, axis=1)
        if same.any():
            out[same] = shapely.covers(region, shapely.points(a[same]))
        # cheap sound rejection first: a segment with a sample point clearly outside the region
        # is not covered (clearly: a rounded sample of a segment along an edge may fall 1e-17
        # inside the obstacle); only the survivors pay for the exact (slower) line predicate
        alive = ~same
        grown = self._grown()
        for frac in (0.5, 0.25, 0.75):
            idx = np.nonzero(alive)[0]
            mid = a[idx] + (b[idx] - a[idx]) * frac
            alive[idx] = shapely.covers(grown, shapely.points(mid))
        idx = np.nonzero(alive)[0]
        if len(idx):
            lines = shapely.linestrings(np.stack([a[idx], b[idx]], axis=1))
            out[idx] = shapely.covers(region, lines)
        return out

    def visible_matrix(self, a: Any, b: Any, tolerant: bool = False) -> np.ndarray:
        a, b = _as_array(a), _as_array(b)
        ia, ib = np.meshgrid(np.arange(len(a)), np.arange(len(b)), indexing="ij")
        return self.visible_pairs(a[ia.ravel()], b[ib.ravel()], tolerant).reshape(len(a), len(b))

    def polyline_is_free(self, path: Sequence[Pt], tolerant: bool = False) -> bool:
        pts = _as_array(path)
        if len(pts) == 1:
            return bool(self.is_free(pts, tolerant)[0])
        return bool(self.visible_pairs(pts[:-1], pts[1:], tolerant).all())

    # ------------------------------------------------------------------ distances
    def _vertex_visibility(self) -> np.ndarray:
        if self._vv is None:
            self._vv = self.visible_matrix(self.vertices, self.vertices)
        return self._vv

    def field(self, sources: Any) -> DistanceField:
        """Geodesic distances from ``sources`` to everywhere (cached per source tuple)."""
        src = _as_array(sources)
        key = tuple(map(tuple, src.tolist()))
        cached = self._fields.get(key)
        if cached is None:
            cached = DistanceField(self, src)
            self._fields[key] = cached
        return cached

    def geodesic(self, sources: Any, targets: Any, tolerant: bool = False) -> np.ndarray:
        """(S, T) exact obstacle-avoiding distances (inf when unreachable or blocked)."""
        return self.field(sources).at(targets, tolerant)

    def distance(self, a: Pt, b: Pt) -> float:
        return float(self.geodesic([a], [b])[0, 0])

    def grid(self, n: int, within: Any = None, margin: float = 0.0) -> np.ndarray:
        """Free points of an n x n lattice over the bounds (shrunk by ``margin``), or over the
        bounding box of ``within`` and inside it."""
        xmin, ymin, xmax, ymax = self.bounds if within is None else within.bounds
        xs = np.linspace(xmin + margin, xmax - margin, n)
        ys = np.linspace(ymin + margin, ymax - margin, n)
        pts = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
        keep = self.is_free(pts)
        if within is not None:
            shapely.prepare(within)
            keep &= shapely.covers(within, shapely.points(pts))
        return pts[keep]

    def random_free_points(self, rng: np.random.Generator, count: int, margin: float = 0.0) -> np.ndarray:
        xmin, ymin, xmax, ymax = self.bounds
        out: list[np.ndarray] = []
        total = 0
        while total < count:
            pts = rng.uniform([xmin + margin, ymin + margin], [xmax - margin, ymax - margin], (4 * count, 2))
            pts = pts[self.is_free(pts)]
            if margin > 0 and len(pts):
                far = shapely.distance(self.blocked, shapely.points(pts)) > margin
                pts = pts[far] if not self.blocked.is_empty else pts
            out.append(pts)
            total += len(pts)
        return np.vstack(out)[:count]

    def connected(self, a: Pt, b: Pt) -> bool:
        return math.isfinite(self.distance(a, b))


class DistanceField:
    """Dijkstra from a few sources over the visibility graph (all free-region vertices + sources).

    ``dist[s, n]`` is the geodesic from source s to node n; :meth:`at` extends it to any point p
    as ``min over nodes v visible from p of dist[s, v] + |v - p|``.
    """

    def __init__(self, oracle: Oracle, sources: np.ndarray) -> None:
        self.oracle = oracle
        self.sources = sources
        verts = oracle.vertices
        nodes = np.vstack([verts, sources])
        nv = len(verts)
        vis = np.zeros((len(nodes), len(nodes)), dtype=bool)
        vis[:nv, :nv] = oracle._vertex_visibility()
        sv = oracle.visible_matrix(sources, nodes)
        vis[nv:, :] = sv
        vis[:, nv:] = sv.T
        lengths = np.hypot(*(nodes[:, None, :] - nodes[None, :, :]).transpose(2, 0, 1))
        weights = np.where(vis, lengths, np.inf)
        np.fill_diagonal(weights, np.inf)
        graph = csgraph_from_dense(weights, null_value=np.inf)
        dist = np.atleast_2d(dijkstra(graph, directed=False, indices=np.arange(nv, len(nodes))))
        dist[~oracle.is_free(sources)] = np.inf  # a blocked source reaches nothing
        self.nodes = nodes
        self.dist = dist

    def at(self, targets: Any, tolerant: bool = False) -> np.ndarray:
        """(S, T) geodesic distances from each source to each target."""
        tgt = _as_array(targets)
        n_src, n_tgt, n_nodes = len(self.sources), len(tgt), len(self.nodes)
        legs = np.hypot(*(tgt[:, None, :] - self.nodes[None, :, :]).transpose(2, 0, 1))
        cand = self.dist[:, None, :] + legs[None, :, :]  # (S, T, N) value if node n sees target t
        order = np.argsort(cand, axis=2, kind="stable")
        ranked = np.take_along_axis(cand, order, axis=2)
        out = np.full((n_src, n_tgt), np.inf)
        seen = np.zeros((n_tgt, n_nodes), dtype=np.int8)  # 0 unknown, 1 visible, -1 hidden
        # Candidates in ascending order: the first one whose node sees the target is the min.
        # Test them in growing batches so most targets resolve after a few segments.
        open_ = np.isfinite(ranked[:, :, 0])
        start, batch = 0, 2
        while open_.any() and start < n_nodes:
            stop = min(n_nodes, start + batch)
            s_idx, t_idx = np.nonzero(open_)
            nodes = order[s_idx, t_idx, start:stop]  # (K, B)
            t_rep = np.repeat(t_idx, stop - start)
            n_flat = nodes.ravel()
            unknown = seen[t_rep, n_flat] == 0
            if unknown.any():
                pairs = np.unique(np.stack([t_rep[unknown], n_flat[unknown]], axis=1), axis=0)
                vis = self.oracle.visible_pairs(tgt[pairs[:, 0]], self.nodes[pairs[:, 1]], tolerant)
                seen[pairs[:, 0], pairs[:, 1]] = np.where(vis, 1, -1)
            ok = (seen[t_rep, n_flat] == 1).reshape(nodes.shape)
            vals = ranked[s_idx, t_idx, start:stop]
            ok &= np.isfinite(vals)
            hit = ok.any(axis=1)
            first = np.argmax(ok, axis=1)
            out[s_idx[hit], t_idx[hit]] = vals[hit, first[hit]]
            done = hit | ~np.isfinite(vals[:, -1])
            open_[s_idx[done], t_idx[done]] = False
            start, batch = stop, batch * 2
        return out

    def at_full(self, targets: Any, tolerant: bool = False) -> np.ndarray:
        """Same as :meth:`at`, testing every target-node segment (slow; cross-checks ``at``)."""
        tgt = _as_array(targets)
        vis = self.oracle.visible_matrix(tgt, self.nodes, tolerant)  # (T, N)
        legs = np.hypot(*(tgt[:, None, :] - self.nodes[None, :, :]).transpose(2, 0, 1))
        legs = np.where(vis, legs, np.inf)
        return np.min(self.dist[:, None, :] + legs[None, :, :], axis=2)


def polyline_length(path: Sequence[Pt]) -> float:
    pts = _as_array(path)
    if len(pts) < 2:
        return 0.0
    return float(np.hypot(*np.diff(pts, axis=0).T).sum())


# ---------------------------------------------------------------------- objectives (ERRATA)
def _arrival(mover: OMover, dist: np.ndarray, points: np.ndarray) -> np.ndarray:
    """T(m) = ready_at + D(position, m) / speed; speed 0: it only 'arrives' where it stands."""
    if mover.speed == 0:
        pos = np.asarray(mover.position)
        here = np.all(np.abs(points - pos) <= 1e-12 * (1 + np.abs(pos)), axis=1)
        return np.where(here, mover.ready_at, np.inf)
    return mover.ready_at + dist / mover.speed


def arrival_times(oracle: Oracle, mover: OMover, points: Any, tolerant: bool = False) -> np.ndarray:
    pts = _as_array(points)
    return _arrival(mover, oracle.geodesic([mover.position], pts, tolerant)[0], pts)


def rendezvous_values(
    oracle: Oracle, a: OMover, b: OMover, points: Any, tolerant: bool = False
) -> np.ndarray:
    """max(T_a(m), T_b(m)) at each point: the earliest meeting there, waiting allowed."""
    pts = _as_array(points)
    dist = oracle.geodesic([a.position, b.position], pts, tolerant)
    return np.maximum(_arrival(a, dist[0], pts), _arrival(b, dist[1], pts))


def rendezvous_closed_form(length: float, a: OMover, b: OMover) -> float:
    """ERRATA: T* = max(s1, s2, (L + k1 s1 + k2 s2) / (k1 + k2)), L = geodesic between starts."""
    k1, k2, s1, s2 = a.speed, b.speed, a.ready_at, b.ready_at
    return max(s1, s2, (length + k1 * s1 + k2 * s2) / (k1 + k2))


def gather_values(
    oracle: Oracle, movers: Sequence[OMover], points: Any, tolerant: bool = False
) -> np.ndarray:
    """max_i T_i(m) at each point: the earliest all movers can be together there, waiting allowed."""
    pts = _as_array(points)
    dist = oracle.geodesic([m.position for m in movers], pts, tolerant)
    return np.max([_arrival(m, dist[i], pts) for i, m in enumerate(movers)], axis=0)


def push_values(
    oracle: Oracle,
    box_mover: OMover,
    helper: OMover,
    goal: Pt,
    joint_speed: float,
    points: Any,
    tolerant: bool = False,
) -> np.ndarray:
    """ERRATA box push: max(T_box(m), T_helper(m)) + D(m, goal) / k_joint at each point."""
    pts = _as_array(points)
    dist = oracle.geodesic([box_mover.position, helper.position, goal], pts, tolerant)
    meet = np.maximum(_arrival(box_mover, dist[0], pts), _arrival(helper, dist[1], pts))
    return meet + dist[2] / joint_speed


def solo_time(oracle: Oracle, box_mover: OMover, goal: Pt) -> float:
    """The box pushed alone: ready_at + D(box, goal) / k_solo (inf when k_solo = 0)."""
    if box_mover.speed == 0:
        return box_mover.ready_at if tuple(box_mover.position) == tuple(goal) else math.inf
    return box_mover.ready_at + oracle.distance(box_mover.position, goal) / box_mover.speed


@dataclass
class Optimum:
    """Best value found by brute force, where, and the candidate set it was taken over."""

    value: float
    point: Pt
    grid_min: float
    candidates: np.ndarray = field(repr=False)
    values: np.ndarray = field(repr=False)


def brute_minimum(
    oracle: Oracle,
    objective: Any,
    grid_n: int,
    extra_points: Iterable[Pt] = (),
    region: Any = None,
    margin: float = 0.0,
    polish: int = 2,
) -> Optimum:
    """Minimise ``objective(points) -> values`` over grid + graph nodes + extras, then polish.

    The polish runs Nelder-Mead from the ``polish`` best candidates on the true objective
    (infeasible points cost inf), so ``value`` is a tight upper bound on the true optimum.
    """
    parts = [oracle.grid(grid_n, region, margin), oracle.vertices]
    extra = list(extra_points)
    if extra:
        parts.append(_as_array(extra))
    cands = np.vstack([p for p in parts if len(p)])
    feasible = oracle.is_free(cands)
    if region is not None:
        shapely.prepare(region)
        feasible &= shapely.covers(region, shapely.points(cands))
    cands = cands[feasible]
    values = objective(cands)
    order = np.argsort(values)
    best_v = float(values[order[0]])
    best_p = tuple(float(c) for c in cands[order[0]])
    grid_min = best_v

    def scalar(x: np.ndarray) -> float:
        if region is not None and not region.covers(shapely.Point(x)):
            return 1e300
        v = float(objective(x.reshape(1, 2))[0])
        return v if math.isfinite(v) else 1e300

    xmin, ymin, xmax, ymax = oracle.bounds
    h = max(xmax - xmin, ymax - ymin) / max(grid_n - 1, 1)
    for idx in order[:polish]:
        if not math.isfinite(values[idx]):
            break
        x0 = cands[idx]
        simplex = np.array([x0, x0 + np.array([h, 0.0]), x0 + np.array([0.0, h])])
        res = minimize(
            scalar,
            x0,
            method="Nelder-Mead",
            options={"xatol": 1e-9, "fatol": 1e-12, "maxiter": 200, "initial_simplex": simplex},
        )
        if res.fun < best_v:
            best_v, best_p = float(res.fun), (float(res.x[0]), float(res.x[1]))
    return Optimum(best_v, best_p, grid_min, cands, values)


# ---------------------------------------------------------------------- Theorem 2 brute force
def circles_meet(d: Any, k1: Any, k2: Any, dt: Any, t: Any, tol: float = 0.0) -> np.ndarray:
    """Do R1's reach circle (centre 0, r1 = k1 t, t >= 0) and R2's (centre d, r2 = k2 (t - dt),
    t >= dt) intersect at time t?  Vectorised; ``tol`` loosens every inequality."""
    d, k1, k2, dt, t = (np.asarray(v, dtype=float) for v in (d, k1, k2, dt, t))
    r1 = k1 * t
    r2 = k2 * (t - dt)
    exists = (t >= -tol) & (t - dt >= -tol)
    return exists & (np.abs(r1 - r2) <= d + tol) & (d <= r1 + r2 + tol)


def circle_intersections(p1: Pt, p2: Pt, r1: float, r2: float) -> list[Pt]:
    """Intersection points of two circles (0, 1 or 2), by the textbook construction."""
    (x1, y1), (x2, y2) = p1, p2
    d = math.hypot(x2 - x1, y2 - y1)
    if d == 0 or d > r1 + r2 or d < abs(r1 - r2):
        return []
    a = (d * d + r1 * r1 - r2 * r2) / (2 * d)
    h = math.sqrt(max(r1 * r1 - a * a, 0.0))
    ux, uy = (x2 - x1) / d, (y2 - y1) / d
    cx, cy = x1 + a * ux, y1 + a * uy
    if h == 0:
        return [(cx, cy)]
    return [(cx - h * uy, cy + h * ux), (cx + h * uy, cy - h * ux)]


# ---------------------------------------------------------------------- random worlds
Bounds = tuple[float, float, float, float]


@dataclass
class WorldSpec:
    """A test world: obstacle polygons, bounds and clearance, plus a label for reports."""

    kind: str
    obstacles: list[list[Pt]]
    bounds: Bounds = (0.0, 0.0, 10.0, 10.0)
    clearance: float = 0.0

    def oracle(self) -> Oracle:
        return Oracle(self.obstacles, self.bounds, self.clearance)

    def kwargs(self) -> dict[str, Any]:
        return {"obstacles": self.obstacles, "bounds": self.bounds, "clearance": self.clearance}


def _round(p: Any) -> Pt:
    # coordinates on a 1/64 lattice: exactly representable, so edges/points-on-edges are exact
    return (round(float(p[0]) * 64) / 64, round(float(p[1]) * 64) / 64)


def rect(x0: float, y0: float, x1: float, y1: float) -> list[Pt]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def _rotated_rect(cx: float, cy: float, length: float, width: float, angle: float) -> list[Pt]:
    c, s = math.cos(angle), math.sin(angle)
    hl, hw = length / 2, width / 2
    corners = [(-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw)]
    return [_round((cx + c * u - s * v, cy + s * u + c * v)) for u, v in corners]


def _triangle(rng: np.random.Generator, cx: float, cy: float, size: float, min_angle: float) -> list[Pt]:
    while True:
        angs = np.sort(rng.uniform(0, 2 * np.pi, 3))
        radii = rng.uniform(0.6, 1.0, 3) * size
        pts = [_round((cx + r * math.cos(a), cy + r * math.sin(a))) for a, r in zip(angs, radii, strict=True)]
        P = np.array(pts)
        ok = True
        for i in range(3):
            u, v = P[(i + 1) % 3] - P[i], P[(i + 2) % 3] - P[i]
            nu, nv = np.linalg.norm(u), np.linalg.norm(v)
            if nu < 1e-9 or nv < 1e-9:
                ok = False
                break
            ang = math.degrees(math.acos(np.clip(u @ v / (nu * nv), -1, 1)))
            ok &= ang >= min_angle
        if ok and Polygon(pts).area > 0.05 * size * size:
            return pts


def _l_shape(x: float, y: float, w: float, h: float, t: float, turn: int) -> list[Pt]:
    pts = [(0, 0), (w, 0), (w, t), (t, t), (t, h), (0, h)]
    return _orient(pts, x, y, w, h, turn)


def _u_shape(x: float, y: float, w: float, h: float, t: float, turn: int) -> list[Pt]:
    pts = [(0, 0), (w, 0), (w, h), (w - t, h), (w - t, t), (t, t), (t, h), (0, h)]
    return _orient(pts, x, y, w, h, turn)


def _orient(pts: list[tuple[float, float]], x: float, y: float, w: float, h: float, turn: int) -> list[Pt]:
    out = []
    for u, v in pts:
        for _ in range(turn % 4):
            u, v = -v, u
        out.append(_round((x + u, y + v)))
    return out


def random_world(
    seed: int, kind: str | None = None, size: str = "small", clearance: float = 0.0
) -> WorldSpec:
    """A seeded random world of one kind (rects, triangles, walls, corridor, concave, mixed).

    ``size`` small/medium/large sets the obstacle count (about 2-4 / 5-8 / 10-16 obstacles).
    Obstacles stay ``2 * clearance + 0.2`` inside the bounds, so whether a solver also shrinks
    the bounds by the clearance cannot change a shortest path.
    """
    rng = np.random.default_rng(seed)
    kinds = ["rects", "triangles", "walls", "corridor", "concave", "mixed"]
    kind = kind or kinds[seed % len(kinds)]
    count = {
        "small": rng.integers(2, 5),
        "medium": rng.integers(5, 9),
        "large": rng.integers(10, 17),
    }[size]
    lo, hi = 2 * clearance + 0.2, 10 - 2 * clearance - 0.2
    obstacles: list[list[Pt]] = []

    def centre(margin: float) -> tuple[float, float]:
        return tuple(rng.uniform(lo + margin, hi - margin, 2))  # type: ignore[return-value]

    def one(k: str) -> list[Pt]:
        if k == "rects":
            w, h = rng.uniform(0.4, 2.5, 2)
            x, y = centre(0)
            x, y = min(x, hi - w), min(y, hi - h)
            return [_round(p) for p in rect(x, y, x + w, y + h)]
        if k == "triangles":
            size_ = rng.uniform(0.5, 1.8)
            return _triangle(rng, *centre(size_), size_, 35.0 if clearance > 0 else 15.0)
        if k == "walls":
            length = rng.uniform(1.5, 5.0)
            cx, cy = centre(length / 2)
            return _rotated_rect(cx, cy, length, rng.uniform(0.03, 0.1), rng.uniform(0, np.pi))
        if k == "concave":
            w, h = rng.uniform(1.2, 3.0, 2)
            t = rng.uniform(0.2, 0.5)
            turn = int(rng.integers(0, 4))
            m = max(w, h)
            x, y = centre(m)
            shape = _l_shape if rng.random() < 0.5 else _u_shape
            return shape(x, y, w, h, t, turn)
        raise AssertionError(k)

    if kind == "corridor":
        # a serpentine: horizontal walls alternately attached to the left and right, with gaps
        n_walls = int(min(count, 4)) + 1
        ys = np.linspace(lo + 1.0, hi - 1.0, n_walls)
        gap = rng.uniform(0.8, 1.6)
        for i, y in enumerate(ys):
            th = rng.uniform(0.1, 0.3)
            if i % 2 == 0:
                obstacles.append([_round(p) for p in rect(lo, y, hi - gap, y + th)])
            else:
                obstacles.append([_round(p) for p in rect(lo + gap, y, hi, y + th)])
    else:
        for _ in range(int(count)):
            k = kind if kind != "mixed" else str(rng.choice(["rects", "triangles", "walls", "concave"]))
            obstacles.append(one(k))
    return WorldSpec(kind, obstacles, (0.0, 0.0, 10.0, 10.0), clearance)


def random_push(
    oracle: Oracle, rng: np.random.Generator, margin: float = 0.0
) -> tuple[OMover, OMover, tuple[float, float], float]:
    """A random box, helper, goal and joint speed in one connected piece of free space."""
    while True:
        p, q, g = (tuple(float(c) for c in x) for x in oracle.random_free_points(rng, 3, margin))
        if oracle.connected(p, g) and oracle.connected(p, q):
            break
    k_solo = 0.0 if rng.random() < 0.2 else float(rng.uniform(0.3, 2.0))
    box = OMover(p, k_solo, float(rng.uniform(0, 2)) if rng.random() < 0.6 else 0.0)
    helper = OMover(q, float(rng.uniform(0.3, 3.0)), float(rng.uniform(0, 3)))
    return box, helper, g, float(rng.uniform(0.5, 4.0))


# ---------------------------------------------------------------------- checks on solver output
def rel_close(x: float, y: float, rel: float = 1e-9, abs_: float = 1e-12) -> bool:
    """|x - y| <= rel * max(|x|, |y|) + abs_, with inf == inf."""
    if math.isinf(x) or math.isinf(y):
        return x == y
    return abs(x - y) <= rel * max(abs(x), abs(y)) + abs_


def at_most(x: float, y: float, rel: float = 1e-9, abs_: float = 1e-12) -> bool:
    """x <= y up to rel * |y| + abs_ (sign-safe: times may be negative)."""
    return x <= y + rel * abs(y) + abs_


def check_polyline(
    oracle: Oracle,
    path: Sequence[Pt],
    start: Pt,
    end: Pt,
    length: float | None = None,
    tolerant: bool = True,
) -> list[str]:
    """Problems with a solver's polyline (empty list when fine): ends, freedom, length."""
    problems: list[str] = []
    pts = _as_array(path)
    if len(pts) == 0:
        return ["empty path"]
    if not np.allclose(pts[0], start, rtol=0, atol=1e-12 * (1 + oracle.scale)):
        problems.append(f"starts at {tuple(pts[0])}, not {start}")
    if not np.allclose(pts[-1], end, rtol=0, atol=1e-9 * (1 + oracle.scale)):
        problems.append(f"ends at {tuple(pts[-1])}, not {end}")
    if not oracle.polyline_is_free(path, tolerant=tolerant):
        problems.append("leaves free space")
    if length is not None and not rel_close(polyline_length(path), length, 1e-9, 1e-9):
        problems.append(f"length {polyline_length(path)!r} != {length!r}")
    return problems


def check_meeting(oracle: Oracle, meeting: Any, a: OMover, b: OMover) -> list[str]:
    """Problems with a solver's ``Meeting`` of a and b (empty list when consistent).

    time = max arrival, waits = time - arrival, paths run from each start to the point through
    free space and are as long as the oracle's geodesic there.
    """
    problems: list[str] = []
    m = (float(meeting.point[0]), float(meeting.point[1]))
    if not oracle.is_free([m], tolerant=True)[0]:
        problems.append(f"point {m} is not free")
    dist = oracle.geodesic([a.position, b.position], [m], tolerant=True)[:, 0]
    arrivals = []
    for mover, dm in zip((a, b), dist, strict=True):
        if mover.speed == 0:
            at_start = math.dist(m, mover.position) <= 1e-12 * (1 + oracle.scale)
            arrivals.append(mover.ready_at if at_start else math.inf)
        else:
            arrivals.append(mover.ready_at + dm / mover.speed)
    time = float(meeting.time)
    tol = 1e-9 * max(1.0, abs(time))
    if not rel_close(time, max(arrivals)):
        problems.append(f"time {time!r} != max arrival {max(arrivals)!r}")
    for name, wait, arrival in (("a", meeting.wait_a, arrivals[0]), ("b", meeting.wait_b, arrivals[1])):
        if not abs(wait - (time - arrival)) <= tol or wait < -tol:
            problems.append(f"wait_{name} {wait!r} != time - arrival {time - arrival!r}")
    for name, path, mover, dm in (
        ("a", meeting.path_a, a, dist[0]),
        ("b", meeting.path_b, b, dist[1]),
    ):
        problems += [f"path_{name}: {p}" for p in check_polyline(oracle, path, mover.position, m, dm)]
    return problems


def check_push_plan(
    oracle: Oracle,
    plan: Any,
    box_mover: OMover,
    helper: OMover,
    goal: Pt,
    joint_speed: float,
    grid_n: int = 30,
) -> tuple[list[str], Optimum]:
    """Problems with a solver's ``PushPlan`` (empty when right), and the brute-force optimum.

    The team finish must be <= the brute-force optimum over grid + nodes (polished), equal the
    true objective at the plan's own meet point, and agree with the meeting's fields; the solo
    time is exact; finish = min; the box route is free, runs box -> goal, and is as long as the
    chosen plan says.
    """
    problems: list[str] = []

    def objective(m: np.ndarray) -> np.ndarray:
        return push_values(oracle, box_mover, helper, goal, joint_speed, m)

    extras = [box_mover.position, helper.position, goal]
    brute = brute_minimum(oracle, objective, grid_n, extras)
    solo = solo_time(oracle, box_mover, goal)
    if not rel_close(plan.solo_finish_time, solo):
        problems.append(f"solo {plan.solo_finish_time!r} != oracle {solo!r}")
    team = float(plan.team_finish_time)
    if not math.isfinite(brute.value):
        if plan.meet is not None or math.isfinite(team):
            problems.append(f"a team plan ({team!r}) where none can exist")
    elif plan.meet is None:
        problems.append(f"no team plan, but the oracle finds {brute.value!r}")
    else:
        if not at_most(team, brute.value):
            problems.append(f"team {team!r} worse than brute force {brute.value!r} at {brute.point}")
        m = (float(plan.meet.point[0]), float(plan.meet.point[1]))
        own = float(push_values(oracle, box_mover, helper, goal, joint_speed, [m], True)[0])
        if not rel_close(team, own):
            problems.append(f"team {team!r} != objective {own!r} at its own point {m}")
        to_goal = float(oracle.geodesic([goal], [m], tolerant=True)[0, 0])
        if not rel_close(team, plan.meet.time + to_goal / joint_speed):
            problems.append(f"team {team!r} != meet.time + D(m, goal)/k_joint")
        problems += [f"meet: {p}" for p in check_meeting(oracle, plan.meet, box_mover, helper)]
    if not rel_close(plan.finish_time, min(plan.solo_finish_time, team)):
        problems.append(f"finish_time {plan.finish_time!r} != min(solo, team)")
    if math.isfinite(plan.finish_time):
        route = plan.box_route
        problems += [
            f"box_route: {p}" for p in check_polyline(oracle, route, box_mover.position, goal, tolerant=True)
        ]
        length = polyline_length(route)
        solo_len = oracle.distance(box_mover.position, goal)
        lengths = []
        if at_most(plan.solo_finish_time, team):
            lengths.append(solo_len)
        if plan.meet is not None and at_most(team, plan.solo_finish_time):
            m = (float(plan.meet.point[0]), float(plan.meet.point[1]))
            dist = oracle.geodesic([box_mover.position, goal], [m], tolerant=True)[:, 0]
            lengths.append(float(dist.sum()))
        if not any(rel_close(length, x, 1e-9, 1e-9) for x in lengths):
            problems.append(f"box_route length {length!r} matches no plan length {lengths}")
    for key in ("pairs_total", "pairs_evaluated", "seconds"):
        if key not in plan.stats:
            problems.append(f"stats lacks {key!r}")
    if plan.stats.get("pairs_evaluated", 0) > plan.stats.get("pairs_total", math.inf):
        problems.append(f"stats: evaluated > total: {plan.stats}")
    return problems, brute
