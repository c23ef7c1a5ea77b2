"""The earliest meeting of two movers, waiting allowed (ERRATA; Thm 1 when ready times agree).

Without a region the answer is closed-form: with ``L`` the geodesic distance between the starts,
``T* = max(s_a, s_b, (L + k_a s_a + k_b s_b) / (k_a + k_b))``, met on a shortest path at distance
``min(L, k_a (T* - s_a))`` from ``a`` (ERRATA: any meeting point m has D_a(m) + D_b(m) >= L, and a
point on a shortest path is reachable by both exactly when k_a (T - s_a) + k_b (T - s_b) >= L).

With a ``region`` (a polygon) the meeting must lie in ``region`` ∩ free space.  The objective
``max(T_a(m), T_b(m))`` with last nodes (n_a, n_b) is convex in m, so the optimum is the closed-form
meeting of some node pair (when it falls inside the region and sees both nodes), or the minimum of
that convex function along an edge of region ∩ free, or a vertex of region ∩ free.  Pairs are
expanded in increasing order of their free-plane lower bound (Section IV's bounded search).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import Polygon

from meetpoint._memo import remembered_sight
from meetpoint._numeric import GOLDEN
from meetpoint.errors import GeometryError, InvalidRegionError, UnreachableError
from meetpoint.search import make_side
from meetpoint.types import Meeting, Mover, Point, as_point, check_speed
from meetpoint.world import World

FloatArray = npt.NDArray[np.float64]


def rendezvous(world: World, a: Mover, b: Mover, region: Sequence[Sequence[float]] | None = None) -> Meeting:
    """The earliest possible meeting of ``a`` and ``b`` (absolute time, s), inside ``region`` if
    given.  Raises :class:`PointBlockedError`, :class:`UnreachableError`, :class:`InvalidSpeedError`
    or :class:`InvalidRegionError` (a degenerate region, or one with no reachable free point)."""
    for name, mover in (("a", a), ("b", b)):
        if not isinstance(mover, Mover):
            raise GeometryError(f"{name} must be a meetpoint.Mover, got {type(mover).__name__}")
    ka = check_speed(a.speed, "a.speed")
    kb = check_speed(b.speed, "b.speed")
    pa = world.require_free(a.position, "a.position")
    pb = world.require_free(b.position, "b.position")
    # the movers' sights, remembered: a market asks about the same few robot positions
    length, path = world.connect(
        remembered_sight(world, pa, "a.position"), remembered_sight(world, pb, "b.position")
    )
    t_star = max(a.ready_at, b.ready_at, (length + ka * a.ready_at + kb * b.ready_at) / (ka + kb))
    along = min(length, ka * (t_star - a.ready_at))
    head, point = _split(path, along)
    if region is None:
        tail = _split(path[::-1], length - along)[0]
        return _meeting(pa, a.ready_at, ka, head, pb, b.ready_at, kb, tail, length - along)
    poly = _region(region)
    if poly.covers(shapely.Point(point)):
        tail = _split(path[::-1], length - along)[0]
        return _meeting(pa, a.ready_at, ka, head, pb, b.ready_at, kb, tail, length - along)
    return _in_region(world, a, ka, pa, b, kb, pb, poly)


def _region(region: Sequence[Sequence[float]]) -> Polygon:
    try:
        pts = [as_point(p, f"region[{i}]") for i, p in enumerate(region)]
    except TypeError:
        raise InvalidRegionError(f"region must be a list of (x, y) vertices, got {region!r}") from None
    if len(set(pts)) < 3:
        raise InvalidRegionError(f"region needs at least 3 distinct vertices, got {len(set(pts))}")
    poly = Polygon(pts)
    if poly.area <= 0 or not poly.is_valid:
        raise InvalidRegionError(f"region is not a simple polygon: {shapely.is_valid_reason(poly)}")
    return poly


def _in_region(
    world: World, a: Mover, ka: float, pa: Point, b: Mover, kb: float, pb: Point, poly: Polygon
) -> Meeting:
    free = world.free_region
    allowed = poly.intersection(free) if free is not None else poly.difference(world.blocked_region)
    allowed = shapely.normalize(allowed)
    if allowed.is_empty or allowed.area <= 0:
        raise InvalidRegionError("region has no free point (it lies inside obstacles or outside bounds)")
    shapely.prepare(allowed)
    ra, rb = world.reach(pa, "a.position"), world.reach(pb, "b.position")
    A = make_side(pa, a.ready_at, ra.to_node, ka, world.nodes)
    B = make_side(pb, b.ready_at, rb.to_node, kb, world.nodes)

    best_value, best_point = math.inf, None
    # vertices of region ∩ free: exact value from the world's distances
    verts = _vertices(allowed)
    for v in verts:
        rv = world.sight(v, "region vertex")
        try:
            da, db = world.connect(ra, rv)[0], world.connect(rb, rv)[0]
            value = max(a.ready_at + da / ka, b.ready_at + db / kb)
        except UnreachableError:
            continue
        if value < best_value:
            best_value, best_point = value, v
    edges = _edges(allowed)
    # edge minima sit on the boundary up to the interpolation's rounding (relative to the scale)
    near = 1e-9 * max(world.scale, *(abs(c) for c in shapely.bounds(allowed)))

    diff = A.points[:, None, :] - B.points[None, :, :]
    d = np.hypot(diff[..., 0], diff[..., 1])
    ta, tb = A.times[:, None], B.times[None, :]
    lb = np.maximum(np.maximum(ta, tb), (d + ka * ta + kb * tb) / (ka + kb))
    order = np.argsort(lb, axis=None, kind="stable")
    nb = lb.shape[1]
    flat = lb.ravel()
    for start in range(0, len(order), 32):
        batch = order[start : start + 32]
        batch = batch[flat[batch] < best_value]
        if len(batch) == 0:
            break
        ia, ib = batch // nb, batch % nb
        values, points, owner = _pair_candidates(
            A.points[ia], A.times[ia], B.points[ib], B.times[ib], ka, kb, edges
        )
        keep = np.flatnonzero(values < best_value)
        keep = keep[np.argsort(values[keep], kind="stable")]
        for k in keep:
            m = (float(points[k, 0]), float(points[k, 1]))
            if not shapely.dwithin(allowed, shapely.Point(m), near):
                continue
            i, j = ia[owner[k]], ib[owner[k]]
            ends = np.array([A.points[i], B.points[j]])
            if world.visible_from(m, ends).all():
                best_value, best_point = float(values[k]), m
                break
    if best_point is None:
        raise InvalidRegionError("no free point of the region can be reached by both movers")
    rm = world.sight(best_point, "meeting point")
    da, path_a = world.connect(ra, rm)
    db, path_b = world.connect(rb, rm)
    return _meeting(pa, a.ready_at, ka, path_a, pb, b.ready_at, kb, path_b, db, da)


def _pair_candidates(
    pa: FloatArray, sa: FloatArray, pb: FloatArray, sb: FloatArray, ka: float, kb: float, edges: FloatArray
) -> tuple[FloatArray, FloatArray, npt.NDArray[np.intp]]:
    """Per pair: the free-plane meeting, and the minimum along each edge (golden section on a
    convex function).  Returns values, points and the owning pair of each candidate."""
    n = len(pa)
    d = np.hypot(*(pb - pa).T)
    t = np.maximum(np.maximum(sa, sb), (d + ka * sa + kb * sb) / (ka + kb))
    along = np.minimum(d, ka * (t - sa))
    unit = np.where(d[:, None] > 0, (pb - pa) / np.where(d > 0, d, 1)[:, None], 0.0)
    free_pts = pa + unit * along[:, None]
    vals = [t]
    pts = [free_pts]
    owners = [np.arange(n)]
    if len(edges):
        e0 = np.repeat(edges[:, :2][None], n, axis=0)  # (n, E, 2)
        e1 = np.repeat(edges[:, 2:][None], n, axis=0)
        A, B = pa[:, None, :], pb[:, None, :]
        SA, SB = sa[:, None], sb[:, None]

        def g(s: FloatArray) -> FloatArray:
            m = e0 + (e1 - e0) * s[..., None]
            return np.asarray(
                np.maximum(
                    SA + np.hypot(*(m - A).transpose(2, 0, 1)) / ka,
                    SB + np.hypot(*(m - B).transpose(2, 0, 1)) / kb,
                )
            )

        lo = np.zeros(e0.shape[:2])
        hi = np.ones(e0.shape[:2])
        for _ in range(64):
            c = hi - GOLDEN * (hi - lo)
            e = lo + GOLDEN * (hi - lo)
            left = g(c) < g(e)
            hi = np.where(left, e, hi)
            lo = np.where(left, lo, c)
        s = (lo + hi) / 2
        vals.append(g(s).ravel())
        pts.append((e0 + (e1 - e0) * s[..., None]).reshape(-1, 2))
        owners.append(np.repeat(np.arange(n), edges.shape[0]))
    return np.concatenate(vals), np.concatenate(pts), np.concatenate(owners)


def _vertices(geom: shapely.Geometry) -> list[Point]:
    coords = shapely.get_coordinates(shapely.boundary(geom))
    return sorted({(float(x), float(y)) for x, y in coords})


def _edges(geom: shapely.Geometry) -> FloatArray:
    rows = []
    for ring in shapely.get_parts(shapely.boundary(geom)):
        c = shapely.get_coordinates(ring)
        rows.append(np.hstack([c[:-1], c[1:]]))
    return np.concatenate(rows) if rows else np.zeros((0, 4))


def _split(path: Sequence[Point], distance: float) -> tuple[list[Point], Point]:
    """The prefix of ``path`` of length ``distance`` (m) and the point where it ends."""
    out = [path[0]]
    left = distance
    for p, q in itertools.pairwise(path):
        seg = math.dist(p, q)
        if left <= seg:
            if left <= 0:
                return out, out[-1]
            f = left / seg if seg > 0 else 0.0
            end = (p[0] + (q[0] - p[0]) * f, p[1] + (q[1] - p[1]) * f)
            if end != out[-1]:
                out.append(end)
            return out, end
        left -= seg
        out.append(q)
    return out, out[-1]


def _meeting(
    pa: Point,
    sa: float,
    ka: float,
    path_a: Sequence[Point],
    pb: Point,
    sb: float,
    kb: float,
    path_b: Sequence[Point],
    dist_b: float,
    dist_a: float | None = None,
) -> Meeting:
    point = path_a[-1]
    if dist_a is None:
        dist_a = sum(math.dist(p, q) for p, q in itertools.pairwise(path_a))
    arrive_a = sa + dist_a / ka
    arrive_b = sb + dist_b / kb
    t = max(arrive_a, arrive_b)
    path_a, path_b = list(path_a), list(path_b)
    if len(path_a) == 1:
        path_a.append(point)
    if len(path_b) == 1:
        path_b.append(path_b[0])
    if path_b[-1] != point:  # rounding at the split: end both paths at the same point
        path_b[-1] = point
    return Meeting(
        point=point,
        time=t,
        path_a=tuple(path_a),
        path_b=tuple(path_b),
        wait_a=t - arrive_a,
        wait_b=t - arrive_b,
    )


__all__ = ["as_point", "rendezvous"]
