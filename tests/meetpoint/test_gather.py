"""``gather``: the earliest gathering of N movers (waiting allowed) against the brute-force oracle.

The oracle never imports meetpoint: it minimises ``max_i s_i + D_i(m)/k_i`` (its own geodesics)
over a dense grid of free points, every free-space vertex and the starts, then polishes the best
ones with Nelder-Mead.  An exact solver can never be worse than that (up to rounding), and its
time must equal the oracle's objective at its own point.  N = 2 must equal ``rendezvous``; the
bounded search must equal the exhaustive one.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon

from meetpoint import (
    GeometryError,
    InvalidRegionError,
    InvalidSpeedError,
    Mover,
    PointBlockedError,
    UnreachableError,
    World,
    rendezvous,
)
from meetpoint.gather import Gathering, apollonius_points, gather
from tests.support.oracle import (
    OMover,
    Oracle,
    WorldSpec,
    at_most,
    brute_minimum,
    check_polyline,
    gather_values,
    random_world,
    rect,
    rel_close,
)

WORLDS = [random_world(700 + s, size=("small", "medium")[s % 2]) for s in range(8)] + [
    random_world(760 + s, clearance=0.12) for s in range(3)
]


def _ids(worlds: list[WorldSpec]) -> list[str]:
    return [f"{i}-{w.kind}-c{w.clearance:g}" for i, w in enumerate(worlds)]


def _movers(oracle: Oracle, rng: np.random.Generator, n: int, margin: float) -> list[OMover]:
    pts = oracle.random_free_points(rng, n, margin)
    ready = rng.uniform(0, 3, n) if rng.random() < 0.7 else np.zeros(n)
    return [
        OMover((float(p[0]), float(p[1])), float(rng.uniform(0.3, 2.5)), float(t))
        for p, t in zip(pts, ready, strict=True)
    ]


def _mover(m: OMover) -> Mover:
    return Mover(position=m.position, speed=m.speed, ready_at=m.ready_at)


def _connected(oracle: Oracle, movers: list[OMover]) -> bool:
    return all(oracle.connected(movers[0].position, m.position) for m in movers[1:])


def _check(oracle: Oracle, g: Gathering, movers: list[OMover]) -> list[str]:
    """Problems with a Gathering (empty when consistent with the oracle)."""
    problems = []
    m = (float(g.point[0]), float(g.point[1]))
    dist = oracle.geodesic([x.position for x in movers], [m], tolerant=True)[:, 0]
    arrivals = [x.ready_at + d / x.speed for x, d in zip(movers, dist, strict=True)]
    if not rel_close(g.time, max(arrivals)):
        problems.append(f"time {g.time!r} != max arrival {max(arrivals)!r} at {m}")
    for i, (x, d, arrival) in enumerate(zip(movers, dist, arrivals, strict=True)):
        if not abs(g.waits[i] - (g.time - arrival)) <= 1e-9 * max(1.0, g.time) or g.waits[i] < -1e-12:
            problems.append(f"wait {i} {g.waits[i]!r} != {g.time - arrival!r}")
        problems += [f"path {i}: {p}" for p in check_polyline(oracle, g.paths[i], x.position, m, d)]
    if min(g.waits) > 1e-9 * max(1.0, g.time):
        problems.append(f"nobody arrives last: waits {g.waits}")
    st = g.stats
    if not 0 < st["candidates_evaluated"] <= st["candidates_total"]:
        problems.append(f"stats: {st}")
    return problems


@pytest.mark.parametrize("spec", WORLDS[:8], ids=_ids(WORLDS[:8]))
def test_two_movers_gather_exactly_where_rendezvous_meets(spec: WorldSpec) -> None:
    oracle = spec.oracle()
    world = World(**spec.kwargs())
    rng = np.random.default_rng(len(spec.obstacles) * 13 + 5)
    checked = 0
    for _ in range(3):
        a, b = _movers(oracle, rng, 2, 1e-3)
        if not _connected(oracle, [a, b]):
            continue
        meeting = rendezvous(world, _mover(a), _mover(b))
        g = gather(world, [_mover(a), _mover(b)])
        assert rel_close(g.time, meeting.time, 1e-12), (a, b, g.time, meeting.time)
        assert not _check(oracle, g, [a, b]), _check(oracle, g, [a, b])
        checked += 1
    x, y = rng.uniform(1, 7, 2)
    region = rect(x, y, x + 2.0, y + 1.5)
    a, b = _movers(oracle, rng, 2, 1e-3)
    try:
        meeting = rendezvous(world, _mover(a), _mover(b), region=region)
    except (InvalidRegionError, UnreachableError) as exc:
        with pytest.raises(type(exc)):
            gather(world, [_mover(a), _mover(b)], region=region)
    else:
        g = gather(world, [_mover(a), _mover(b)], region=region)
        assert rel_close(g.time, meeting.time, 1e-9), (region, g.time, meeting.time)
        checked += 1
    assert checked >= 2


@pytest.mark.parametrize("spec", WORLDS, ids=_ids(WORLDS))
def test_gathering_beats_every_grid_point_and_the_polish(spec: WorldSpec) -> None:
    oracle = spec.oracle()
    world = World(**spec.kwargs())
    seed = len(spec.obstacles) * 29 + int(spec.clearance * 100)
    rng = np.random.default_rng(seed)
    margin = 1e-3 if spec.clearance else 0.0
    n = 2 + seed % 5  # N = 2..6
    movers = _movers(oracle, rng, n, margin)
    if not _connected(oracle, movers):
        with pytest.raises(UnreachableError):
            gather(world, [_mover(m) for m in movers])
        return
    g = gather(world, [_mover(m) for m in movers])
    opt = brute_minimum(
        oracle, lambda x: gather_values(oracle, movers, x), 26, extra_points=[m.position for m in movers]
    )
    assert at_most(g.time, opt.value), (n, g.time, opt.value, opt.point)
    assert not _check(oracle, g, movers), _check(oracle, g, movers)


@pytest.mark.parametrize("spec", WORLDS[:6], ids=_ids(WORLDS[:6]))
def test_gathering_inside_a_region(spec: WorldSpec) -> None:
    oracle = spec.oracle()
    world = World(**spec.kwargs())
    rng = np.random.default_rng(len(spec.obstacles) * 7 + 3)
    movers = _movers(oracle, rng, 3 + len(spec.obstacles) % 2, 0.0)
    cx, cy = rng.uniform(2, 8, 2)
    region = [(cx - 1.4, cy - 1.1), (cx + 1.5, cy - 0.7), (cx + 0.2, cy + 1.6)]
    poly = Polygon(region)
    corners = shapely.get_coordinates(oracle.free.intersection(poly))
    reachable = len(corners) and np.isfinite(gather_values(oracle, movers, corners)).any()
    if not reachable:
        with pytest.raises((InvalidRegionError, UnreachableError)):
            gather(world, [_mover(m) for m in movers], region=region)
        return
    g = gather(world, [_mover(m) for m in movers], region=region)
    opt = brute_minimum(
        oracle, lambda x: gather_values(oracle, movers, x), 26, region=poly, extra_points=corners
    )
    assert poly.buffer(1e-9).covers(Point(g.point))
    assert at_most(g.time, opt.value), (g.time, opt.value, opt.point)
    free = gather(world, [_mover(m) for m in movers])
    assert at_most(free.time, g.time)
    assert not _check(oracle, g, movers), _check(oracle, g, movers)


def test_optimum_on_an_obstacle_edge() -> None:
    # equal movers around a square: the free-plane optimum (its centre) is blocked, the best
    # free point lies on the square's boundary (families E1/E2 or a corner)
    spec = WorldSpec("square", [rect(3.5, 3.0, 6.5, 6.0)])
    oracle, world = spec.oracle(), World(**spec.kwargs())
    movers = [OMover((5.0, 1.0), 1.0), OMover((5.2, 8.0), 1.0), OMover((1.0, 4.4), 1.3, 0.4)]
    g = gather(world, [_mover(m) for m in movers])
    opt = brute_minimum(oracle, lambda x: gather_values(oracle, movers, x), 40)
    assert at_most(g.time, opt.value), (g.time, opt.value, opt.point)
    assert not _check(oracle, g, movers)
    assert oracle.blocked.boundary.distance(Point(g.point)) < 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_bounded_search_equals_exhaustive(seed: int) -> None:
    spec = random_world(800 + seed, size="small", clearance=0.1 if seed == 3 else 0.0)
    oracle, world = spec.oracle(), World(**spec.kwargs())
    rng = np.random.default_rng(seed)
    movers = [_mover(m) for m in _movers(oracle, rng, 3, 1e-3)]
    region = None if seed % 2 == 0 else rect(2.0, 2.0, 7.0, 6.5)
    try:
        exhaustive = gather(world, movers, region=region, search="exhaustive")
    except (InvalidRegionError, UnreachableError) as exc:
        with pytest.raises(type(exc)):
            gather(world, movers, region=region)
        return
    bounded = gather(world, movers, region=region)
    assert rel_close(bounded.time, exhaustive.time, 1e-12), (bounded.time, exhaustive.time)
    assert exhaustive.stats["candidates_evaluated"] == exhaustive.stats["candidates_total"]
    assert bounded.stats["candidates_evaluated"] < exhaustive.stats["candidates_evaluated"]


def test_apollonius_points_recover_a_planted_three_way_tie() -> None:
    rng = np.random.default_rng(3)
    n = 200
    p = rng.uniform(-5, 5, (n, 2))
    # three angular gaps, each below pi: the apexes surround p (the tie is the cones' minimum)
    g1 = rng.uniform(1.3, 2.5, n)
    g2 = rng.uniform(np.maximum(np.pi + 0.3 - g1, 1.0), np.minimum(2 * np.pi - 0.8 - g1, 2.5))
    ang = rng.uniform(0, 2 * np.pi, n)[:, None] + np.stack([np.zeros(n), g1, g1 + g2], axis=1)
    radius = rng.uniform(0.5, 4, (n, 3))
    apex = p[:, None, :] + radius[..., None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    speeds = (1.0, 1.7, 0.6)
    t_star = rng.uniform(5, 10, n)
    cones = [(apex[:, k], t_star - radius[:, k] / speeds[k], speeds[k]) for k in range(3)]
    pts, values = apollonius_points(*cones)
    err = np.hypot(*(pts - p[:, None, :]).transpose(2, 0, 1))
    best = np.where(np.isfinite(values), err, np.inf).min(axis=1)
    assert (best < 1e-9).all(), best.max()
    found = np.take_along_axis(
        values, np.argmin(np.where(np.isfinite(values), err, np.inf), axis=1)[:, None], 1
    )
    assert np.allclose(found[:, 0], t_star, rtol=1e-12, atol=1e-9)
    # equal speeds: the quartic drops to a quadratic
    same = [(apex[:, k], t_star - radius[:, k], 1.0) for k in range(3)]
    pts, values = apollonius_points(*same)
    err = np.hypot(*(pts - p[:, None, :]).transpose(2, 0, 1))
    assert (np.where(np.isfinite(values), err, np.inf).min(axis=1) < 1e-9).all()


def test_one_mover_waits_at_home_or_walks_into_the_region() -> None:
    world = World(obstacles=[rect(4, 1, 6, 9)], bounds=(0, 0, 10, 10))
    g = gather(world, [Mover((1, 5), 2.0, 1.5)])
    assert g.point == (1.0, 5.0) and g.time == 1.5 and g.waits == (0.0,)
    g = gather(world, [Mover((1, 5), 2.0, 1.5)], region=rect(7, 4, 9, 6))
    # the region's nearest corners, around either end of the wall, tie
    length = world.distance((1, 5), (7, 4))
    assert rel_close(g.time, 1.5 + length / 2.0), (g.time, 1.5 + length / 2.0)
    assert g.point in ((7.0, 4.0), (7.0, 6.0))


def test_bad_input_gets_a_clear_error() -> None:
    world = World(obstacles=[rect(4, 1, 6, 9)], bounds=(0, 0, 10, 10))
    ok = Mover((1, 1), 1.0)
    with pytest.raises(GeometryError, match="at least one"):
        gather(world, [])
    with pytest.raises(GeometryError, match=r"movers\[1\] must be a meetpoint.Mover"):
        gather(world, [ok, (2, 2)])  # type: ignore[list-item]
    with pytest.raises(InvalidSpeedError, match=r"movers\[1\].speed"):
        gather(world, [ok, Mover((2, 2), 0.0)])
    with pytest.raises(PointBlockedError, match=r"movers\[1\].position"):
        gather(world, [ok, Mover((5, 5), 1.0)])
    with pytest.raises(InvalidRegionError, match="no free point"):
        gather(world, [ok, Mover((2, 2), 1.0)], region=rect(4.2, 2, 5.8, 3))
    with pytest.raises(GeometryError, match="search must be"):
        gather(world, [ok], search="fast")  # type: ignore[arg-type]
    walls = [rect(3, 3, 7, 3.5), rect(3, 6.5, 7, 7), rect(3, 3, 3.5, 7), rect(6.5, 3, 7, 7)]
    pocket = World(obstacles=walls, bounds=(0, 0, 10, 10))
    with pytest.raises(UnreachableError, match="separate"):
        gather(pocket, [ok, Mover((5, 5), 1.0)])
    assert math.isfinite(gather(world, [ok, Mover((9, 9), 1.0)]).time)
