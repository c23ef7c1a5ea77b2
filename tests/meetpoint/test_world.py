"""``World`` (distance, path, is_free, visible) against the brute-force oracle.

Worlds: seeded random rectangles, triangles, thin walls, serpentine corridors, L/U-shaped
(concave) obstacles and mixes, in three sizes, with and without clearance; query points are
random free points, obstacle vertices and points exactly on obstacle edges.
"""

from __future__ import annotations

import itertools
import math
import threading

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Polygon

from meetpoint import Mover, UnreachableError, World, box_push, rendezvous
from tests.support.oracle import (
    Oracle,
    WorldSpec,
    check_polyline,
    random_world,
    rect,
    rel_close,
)

SIZES = ("small", "medium", "large")
PLAIN = [random_world(seed, size=SIZES[seed % 3]) for seed in range(18)]
CLEAR = [random_world(100 + seed, clearance=0.1 + 0.05 * (seed % 4)) for seed in range(6)]
HAND = [
    WorldSpec("square", [rect(4, 4, 6, 6)]),
    WorldSpec("thin wall", [rect(4.98, 1, 5.02, 9)]),
    WorldSpec("touching squares", [rect(2, 2, 4, 4), rect(4, 3, 6, 5)]),
    WorldSpec("overlapping", [rect(2, 2, 5, 4), rect(4, 3, 6, 7), rect(3.5, 1, 4.5, 8)]),
    WorldSpec(
        "U pocket",
        [[(3, 3), (7, 3), (7, 7), (6, 7), (6, 4), (4, 4), (4, 7), (3, 7)]],
    ),
    WorldSpec(
        "enclosed room",  # a closed ring: its inside is unreachable from outside
        [rect(3, 3, 7, 3.5), rect(3, 6.5, 7, 7), rect(3, 3, 3.5, 7), rect(6.5, 3, 7, 7)],
    ),
    WorldSpec("corridor", [rect(0, 4, 8, 4.5), rect(2, 5.5, 10, 6)]),
    # a 0.3 m slot between two blocks: closed by a 0.2 m clearance, still open at 0.1 m
    WorldSpec("slot closed", [rect(2, 2, 4.85, 8), rect(5.15, 2, 8, 8)], clearance=0.2),
    WorldSpec("slot open", [rect(2, 2, 4.85, 8), rect(5.15, 2, 8, 8)], clearance=0.1),
]
ALL = PLAIN + CLEAR + HAND


def _ids(worlds: list[WorldSpec]) -> list[str]:
    return [f"{i}-{w.kind}-c{w.clearance:g}" for i, w in enumerate(worlds)]


def query_points(spec: WorldSpec, oracle: Oracle, seed: int, count: int = 5) -> np.ndarray:
    """Random free points, plus (without clearance) obstacle vertices and edge midpoints."""
    rng = np.random.default_rng(seed)
    margin = 1e-3 if spec.clearance else 0.0
    pts = [oracle.random_free_points(rng, count, margin)]
    if spec.clearance == 0:
        verts = np.array([v for poly in spec.obstacles for v in poly], dtype=float)
        on_edge = []
        for poly in spec.obstacles:
            for (x0, y0), (x1, y1) in zip(poly, poly[1:] + poly[:1], strict=True):
                if x0 == x1 or y0 == y1:  # axis-aligned: the midpoint is exactly on the edge
                    on_edge.append(((x0 + x1) / 2, (y0 + y1) / 2))
        for cand in (verts, np.array(on_edge, dtype=float).reshape(-1, 2)):
            cand = cand[oracle.is_free(cand)] if len(cand) else cand
            if len(cand):
                pts.append(cand[rng.choice(len(cand), min(2, len(cand)), replace=False)])
    return np.vstack(pts)


@pytest.mark.parametrize("spec", ALL, ids=_ids(ALL))
def test_distance_and_path_match_the_oracle(spec: WorldSpec) -> None:
    oracle = spec.oracle()
    world = World(**spec.kwargs())
    pts = query_points(spec, oracle, seed=len(spec.obstacles))
    if spec.kind == "enclosed room":
        pts = np.vstack([pts, [(5.0, 5.0)]])  # inside the room
    if spec.kind.startswith("slot"):
        pts = np.vstack([pts, [(5.0, 1.0), (5.0, 9.0)]])  # either end of the slot
    exact = oracle.geodesic(pts, pts)
    checked = 0
    for i in range(len(pts)):
        for j in range(i, len(pts)):
            a, b = tuple(pts[i]), tuple(pts[j])
            if not math.isfinite(exact[i, j]):
                with pytest.raises(UnreachableError):
                    world.distance(a, b)
                continue
            got = world.distance(a, b)
            assert rel_close(got, exact[i, j]), (a, b, got, exact[i, j])
            path = world.path(a, b)
            problems = check_polyline(oracle, path, a, b, exact[i, j], tolerant=spec.clearance > 0)
            assert not problems, (a, b, path, problems)
            checked += 1
    assert checked >= len(pts)


@pytest.mark.parametrize("spec", CLEAR, ids=_ids(CLEAR))
def test_paths_keep_the_clearance_from_every_obstacle(spec: WorldSpec) -> None:
    oracle = spec.oracle()
    world = World(**spec.kwargs())
    raw = shapely.union_all([Polygon(o) for o in spec.obstacles])
    pts = oracle.random_free_points(np.random.default_rng(3), 6, margin=1e-3)
    for a, b in itertools.pairwise(pts):
        if not oracle.connected(tuple(a), tuple(b)):
            continue
        path = world.path(tuple(a), tuple(b))
        gap = raw.distance(LineString(path)) if len(path) > 1 else raw.distance(shapely.Point(a))
        assert gap >= spec.clearance * (1 - 1e-9), (a, b, gap)


@pytest.mark.parametrize("spec", ALL, ids=_ids(ALL))
def test_is_free_agrees_with_shapely(spec: WorldSpec) -> None:
    oracle = spec.oracle()
    world = World(**spec.kwargs())
    rng = np.random.default_rng(11)
    pts = [rng.uniform(-1, 11, (300, 2))]  # some outside the bounds
    if spec.clearance == 0:
        pts.append(np.array([v for poly in spec.obstacles for v in poly], dtype=float))
        pts.append(query_points(spec, oracle, seed=4))
        pts.append(np.array([(0.0, 5.0), (10.0, 10.0), (5.0, 0.0)]))  # on the bounds
    pts_all = np.vstack(pts)
    if spec.clearance:
        # away from the inflated boundary: the buffer's vertices are computed, not given
        boundary = shapely.boundary(oracle.free)
        keep = shapely.distance(boundary, shapely.points(pts_all)) > 1e-7
        pts_all = pts_all[keep]
    expected = oracle.is_free(pts_all)
    got = np.array([world.is_free(tuple(p)) for p in pts_all])
    bad = np.nonzero(got != expected)[0]
    assert len(bad) == 0, [(tuple(pts_all[k]), bool(got[k])) for k in bad[:5]]
    assert expected.any() and not expected.all()


@pytest.mark.parametrize("spec", ALL, ids=_ids(ALL))
def test_visible_agrees_with_shapely(spec: WorldSpec) -> None:
    oracle = spec.oracle()
    world = World(**spec.kwargs())
    rng = np.random.default_rng(12)
    pts = oracle.random_free_points(rng, 24, 1e-3 if spec.clearance else 0.0)
    a, b = pts[:12].repeat(12, axis=0), np.tile(pts[12:], (12, 1))
    if spec.clearance == 0:
        # exact corner cases: vertex to vertex (along edges, grazing corners, across interiors)
        verts = np.unique(np.array([v for poly in spec.obstacles for v in poly], float), axis=0)
        verts = verts[oracle.is_free(verts)][:14]
        ia, ib = np.triu_indices(len(verts), 1)
        a, b = np.vstack([a, verts[ia]]), np.vstack([b, verts[ib]])
        expected = oracle.visible_pairs(a, b)
    else:
        # sandwich: visible with margin => visible; blocked with margin => blocked
        sure = Oracle(spec.obstacles, spec.bounds, spec.clearance + 1e-7).visible_pairs(a, b)
        maybe = Oracle(spec.obstacles, spec.bounds, spec.clearance - 1e-7).visible_pairs(a, b)
        keep = sure | ~maybe
        a, b, expected = a[keep], b[keep], sure[keep]
    got = np.array([world.visible(tuple(p), tuple(q)) for p, q in zip(a, b, strict=True)])
    bad = np.nonzero(got != expected)[0]
    assert len(bad) == 0, [(tuple(a[k]), tuple(b[k]), bool(got[k])) for k in bad[:5]]
    assert expected.any() and not expected.all()


def test_hand_computed_distances() -> None:
    world = World(obstacles=[rect(1, 1, 2, 2)], bounds=(0, 0, 3, 3))
    assert world.distance((0, 1.5), (3, 1.5)) == pytest.approx(1 + 2 * math.hypot(1, 0.5), rel=1e-12)
    assert world.distance((0, 0), (3, 3)) == pytest.approx(2 * math.sqrt(5), rel=1e-12)
    assert world.distance((0, 1), (3, 1)) == pytest.approx(3.0, rel=1e-12)  # along the edge
    assert world.visible((0, 2), (2, 0))  # touches only the corner (1, 1)
    assert not world.visible((0, 1.5), (3, 1.5))
    inflated = World(obstacles=[rect(4, 4, 6, 6)], bounds=(0, 0, 10, 10), clearance=0.5)
    assert inflated.distance((2, 5), (8, 5)) == pytest.approx(2 * math.hypot(1.5, 1.5) + 3)
    assert not inflated.is_free((3.6, 5)) and inflated.is_free((3.4, 5))


def test_zero_length_queries() -> None:
    world = World(obstacles=[rect(1, 1, 2, 2)], bounds=(0, 0, 3, 3))
    assert world.distance((0.5, 0.5), (0.5, 0.5)) == 0.0
    path = world.path((1.0, 1.5), (1.0, 1.5))  # on an edge
    assert path[0] == (1.0, 1.5) and path[-1] == (1.0, 1.5) and len(path) <= 2
    assert world.visible((1.0, 1.5), (1.0, 1.5))


def test_unbounded_plane_is_straight_lines() -> None:
    world = World(obstacles=[], bounds=None)
    assert world.distance((-1e3, 5), (1e3, -5)) == pytest.approx(math.hypot(2e3, 10), rel=1e-12)
    assert world.path((0, 0), (3, 4)) == [(0.0, 0.0), (3.0, 4.0)]


def test_concurrent_queries_give_the_sequential_answers() -> None:
    """Threads querying replicas of one World (its graph shared, its prepared geometries each
    thread's own): the same answers, to the bit, as one thread asking one at a time."""
    spec = PLAIN[4]
    oracle = spec.oracle()
    world = World(**spec.kwargs())
    pts = [tuple(p) for p in oracle.random_free_points(np.random.default_rng(9), 16)]
    pairs = [(pts[i], pts[(i * 7 + 3) % 16]) for i in range(16)]

    def query(k: int, world: World = world) -> tuple[float, float, float]:
        a, b = pairs[k]
        walker, helper = Mover(a, 1.0, 0.5), Mover(b, 1.5)
        return (
            world.distance(a, b),
            rendezvous(world, walker, helper).time,
            box_push(world, walker, helper, pts[(k + 5) % 16], 2.0).finish_time,
        )

    sequential = [query(k) for k in range(16)]
    exact = [oracle.distance(a, b) for a, b in pairs]
    assert all(rel_close(s[0], e) for s, e in zip(sequential, exact, strict=True))
    results: dict[int, list[tuple[float, float, float]]] = {}

    def worker(k: int) -> None:
        own = world.replica()
        order = list(range(k, 16)) + list(range(k))
        results[k] = [query(j, own) for j in order]

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert len(results) == 4
    for k, got in results.items():
        expected = sequential[k:] + sequential[:k]
        assert got == expected, k
