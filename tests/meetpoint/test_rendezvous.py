"""``rendezvous``: the earliest meeting (waiting allowed) against the oracle.

Unconstrained, ERRATA's closed form ``T* = max(s1, s2, (L + k1 s1 + k2 s2)/(k1 + k2))`` with the
oracle's geodesic L is exact; the grid of free points is checked too.  With a region there is no
closed form: the answer must beat every free grid point of the region (and a local polish of
the best ones), be no earlier than T*, and equal the true objective at its own point.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from meetpoint import InvalidRegionError, Mover, UnreachableError, World, rendezvous
from tests.support.oracle import (
    OMover,
    Oracle,
    WorldSpec,
    at_most,
    brute_minimum,
    check_meeting,
    random_world,
    rect,
    rel_close,
    rendezvous_closed_form,
    rendezvous_values,
)

SIZES = ("small", "medium", "large")
WORLDS = [random_world(200 + s, size=SIZES[s % 3]) for s in range(12)] + [
    random_world(300 + s, clearance=0.15) for s in range(4)
]


def _ids(worlds: list[WorldSpec]) -> list[str]:
    return [f"{i}-{w.kind}-c{w.clearance:g}" for i, w in enumerate(worlds)]


def _movers(oracle: Oracle, rng: np.random.Generator, margin: float) -> tuple[OMover, OMover]:
    p, q = oracle.random_free_points(rng, 2, margin)
    speeds = rng.uniform(0.3, 3.0, 2)
    if rng.random() < 0.3:
        speeds[1] = speeds[0]
    ready = rng.uniform(0, 3, 2) if rng.random() < 0.7 else np.zeros(2)
    return (
        OMover((float(p[0]), float(p[1])), float(speeds[0]), float(ready[0])),
        OMover((float(q[0]), float(q[1])), float(speeds[1]), float(ready[1])),
    )


def _mover(m: OMover) -> Mover:
    return Mover(position=m.position, speed=m.speed, ready_at=m.ready_at)


@pytest.mark.parametrize("spec", WORLDS, ids=_ids(WORLDS))
def test_earliest_meeting_matches_closed_form_and_beats_the_grid(spec: WorldSpec) -> None:
    oracle = spec.oracle()
    world = World(**spec.kwargs())
    rng = np.random.default_rng(len(spec.obstacles) * 31 + 7)
    margin = 1e-3 if spec.clearance else 0.0
    for _ in range(3):
        a, b = _movers(oracle, rng, margin)
        length = oracle.distance(a.position, b.position)
        if not math.isfinite(length):
            with pytest.raises(UnreachableError):
                rendezvous(world, _mover(a), _mover(b))
            continue
        meeting = rendezvous(world, _mover(a), _mover(b))
        exact = rendezvous_closed_form(length, a, b)
        assert rel_close(meeting.time, exact), (a, b, meeting.time, exact)
        grid = oracle.grid(20)
        values = rendezvous_values(oracle, a, b, np.vstack([grid, oracle.vertices]))
        assert at_most(meeting.time, values.min())
        assert rel_close(
            float(rendezvous_values(oracle, a, b, [meeting.point], tolerant=True)[0]), meeting.time
        )
        assert not check_meeting(oracle, meeting, a, b), check_meeting(oracle, meeting, a, b)


def _regions(rng: np.random.Generator) -> list[list[tuple[float, float]]]:
    x, y = rng.uniform(0.5, 7.5, 2)
    w, h = rng.uniform(0.8, 2.5, 2)
    cx, cy = rng.uniform(1.5, 8.5, 2)
    tri = [(cx - 1.2, cy - 1.0), (cx + 1.3, cy - 0.8), (cx - 0.1, cy + 1.4)]
    return [rect(x, y, x + w, y + h), tri]


@pytest.mark.parametrize("spec", WORLDS[:10], ids=_ids(WORLDS[:10]))
def test_region_constrained_meeting_beats_every_grid_point_of_the_region(spec: WorldSpec) -> None:
    oracle = spec.oracle()
    world = World(**spec.kwargs())
    rng = np.random.default_rng(len(spec.obstacles) * 17 + 1)
    margin = 1e-3 if spec.clearance else 0.0
    a, b = _movers(oracle, rng, margin)
    length = oracle.distance(a.position, b.position)
    assert math.isfinite(length), "these seeds put both starts in one piece of free space"
    unconstrained = rendezvous_closed_form(length, a, b)
    checked = 0
    for region in _regions(rng):
        poly = Polygon(region)
        # every piece of (free space & region) has corners: if none is reachable by both, no
        # point of the region is
        corners = shapely.get_coordinates(oracle.free.intersection(poly))
        if not len(corners) or not np.isfinite(rendezvous_values(oracle, a, b, corners)).any():
            with pytest.raises(InvalidRegionError):
                rendezvous(world, _mover(a), _mover(b), region=region)
            continue
        meeting = rendezvous(world, _mover(a), _mover(b), region=region)
        opt = brute_minimum(
            oracle,
            lambda m, a=a, b=b: rendezvous_values(oracle, a, b, m),
            30,
            region=poly,
            extra_points=corners,
        )
        checked += 1
        assert poly.buffer(1e-9).covers(Point(meeting.point))
        assert at_most(meeting.time, opt.value), (region, meeting, opt.value)
        assert at_most(unconstrained, meeting.time)
        recomputed = float(rendezvous_values(oracle, a, b, [meeting.point], tolerant=True)[0])
        assert rel_close(recomputed, meeting.time), (recomputed, meeting.time)
        assert not check_meeting(oracle, meeting, a, b), check_meeting(oracle, meeting, a, b)
    assert checked >= 1


# ---------------------------------------------------------------------- pinned cases (ERRATA)
PLANE = World(obstacles=[], bounds=(-10, -10, 10, 10))
PLANE_ORACLE = Oracle([], (-10, -10, 10, 10))
UNBOUNDED = World(obstacles=[], bounds=None)


def _meet(a: OMover, b: OMover, world: World = PLANE, oracle: Oracle = PLANE_ORACLE):  # type: ignore[no-untyped-def]
    meeting = rendezvous(world, _mover(a), _mover(b))
    assert not check_meeting(oracle, meeting, a, b), check_meeting(oracle, meeting, a, b)
    return meeting


def test_theorem_1_free_plane_meets_at_the_speed_ratio() -> None:
    m = _meet(OMover((0, 0), 2.0), OMover((3, 0), 1.0))
    assert m.time == pytest.approx(1.0, rel=1e-12)
    assert m.point == pytest.approx((2.0, 0.0), abs=1e-12)
    assert m.wait_a == pytest.approx(0, abs=1e-12) and m.wait_b == pytest.approx(0, abs=1e-12)


def test_later_ready_time_moves_the_meeting_towards_the_late_robot() -> None:
    # T* = max(0, 2, (4 + 0 + 2) / 2) = 3, at 3 m from R1
    m = _meet(OMover((0, 0), 1.0, 0.0), OMover((4, 0), 1.0, 2.0))
    assert m.time == pytest.approx(3.0, rel=1e-12)
    assert m.point == pytest.approx((3.0, 0.0), abs=1e-12)


def test_spurious_meet_case_waits_at_r2s_start() -> None:
    # ERRATA: d=2, k1=k2=1, dt=3 has no meeting at t=0.5; the earliest is t=3 at R2's start
    m = _meet(OMover((0, 0), 1.0, 0.0), OMover((2, 0), 1.0, 3.0))
    assert m.time == pytest.approx(3.0, rel=1e-12)
    assert m.point == pytest.approx((2.0, 0.0), abs=1e-12)
    assert m.wait_a == pytest.approx(1.0, abs=1e-12) and m.wait_b == pytest.approx(0, abs=1e-12)


def test_equal_speeds_meet_halfway() -> None:
    m = _meet(OMover((-2, 1), 1.5), OMover((4, 1), 1.5))
    assert m.time == pytest.approx(2.0, rel=1e-12)
    assert m.point == pytest.approx((1.0, 1.0), abs=1e-12)


@pytest.mark.parametrize(("ready_b", "time", "wait_a"), [(0.0, 0.0, 0.0), (2.0, 2.0, 2.0)])
def test_coincident_starts_meet_where_they_stand(ready_b: float, time: float, wait_a: float) -> None:
    m = _meet(OMover((1, 1), 1.0), OMover((1, 1), 2.0, ready_b))
    assert m.time == pytest.approx(time, abs=1e-12)
    assert m.point == pytest.approx((1.0, 1.0), abs=1e-12)
    assert m.wait_a == pytest.approx(wait_a, abs=1e-12)


@pytest.mark.parametrize(
    ("ready_b", "time", "point"),
    [(1e6, 1e6, (1.0, 0.0)), (-1e6, 0.0, (0.0, 0.0))],
)
def test_huge_ready_time_gap_of_either_sign(ready_b: float, time: float, point: tuple[float, float]) -> None:
    m = _meet(OMover((0, 0), 1.0, 0.0), OMover((1, 0), 1.0, ready_b))
    assert m.time == pytest.approx(time, rel=1e-12, abs=1e-9)
    assert m.point == pytest.approx(point, abs=1e-6)


@pytest.mark.parametrize(("k1", "k2"), [(1.0, 1.0), (2.0, 1.0), (1.0, 3.0)])
def test_closed_form_around_one_wall(k1: float, k2: float) -> None:
    half = 1 / 64
    spec = WorldSpec("wall", [rect(-half, -1, half, 1)], (-3, -3, 3, 3))
    world, oracle = World(**spec.kwargs()), spec.oracle()
    length = 2 * math.hypot(1 - half, 1) + 2 * half  # over the top or bottom end
    assert oracle.distance((-1, 0), (1, 0)) == pytest.approx(length, rel=1e-12)
    a, b = OMover((-1, 0), k1), OMover((1, 0), k2)
    m = _meet(a, b, world, oracle)
    assert m.time == pytest.approx(length / (k1 + k2), rel=1e-12)
    # on a shortest path, k1 * T* from R1
    along = k1 * m.time
    leg = math.hypot(1 - half, 1)
    if along <= leg:
        expected_x = -1 + along * (1 - half) / leg
        assert abs(m.point[0] - expected_x) <= 1e-9 and abs(abs(m.point[1]) - along / leg) <= 1e-9
    elif along <= leg + 2 * half:
        assert abs(abs(m.point[1]) - 1) <= 1e-12
        assert m.point[0] == pytest.approx(-half + along - leg, abs=1e-9)
    else:
        back = length - along
        assert abs(m.point[0] - (1 - back * (1 - half) / leg)) <= 1e-9


def test_meeting_through_a_corridor() -> None:
    spec = WorldSpec("corridor", [rect(0, 4, 8, 4.5), rect(2, 5.5, 10, 6)])
    world, oracle = World(**spec.kwargs()), spec.oracle()
    a, b = OMover((1, 1), 1.0, 0.5), OMover((9, 9), 0.5, 0.0)
    m = _meet(a, b, world, oracle)
    assert m.time == pytest.approx(
        rendezvous_closed_form(oracle.distance(a.position, b.position), a, b), rel=1e-12
    )


# ---------------------------------------------------------------------- Hypothesis: free plane
coord = st.one_of(st.integers(-3, 3).map(float), st.floats(-1e3, 1e3, allow_nan=False))
speed = st.one_of(st.sampled_from([1.0, 2.0]), st.floats(1e-2, 1e2))
ready = st.one_of(st.just(0.0), st.floats(-1e4, 1e4))


@settings(max_examples=200, derandomize=True, deadline=None)
@given(coord, coord, speed, ready, coord, coord, speed, ready)
def test_free_plane_rendezvous_is_errata_closed_form(
    x1: float, y1: float, k1: float, s1: float, x2: float, y2: float, k2: float, s2: float
) -> None:
    a, b = OMover((x1, y1), k1, s1), OMover((x2, y2), k2, s2)
    meeting = rendezvous(UNBOUNDED, _mover(a), _mover(b))
    length = math.dist(a.position, b.position)
    exact = rendezvous_closed_form(length, a, b)
    scale = 1e-9 * (abs(exact) + length / min(k1, k2) + abs(s1) + abs(s2) + 1)
    assert abs(meeting.time - exact) <= scale
    for mover, path, wait in ((a, meeting.path_a, meeting.wait_a), (b, meeting.path_b, meeting.wait_b)):
        arrival = mover.ready_at + math.dist(mover.position, meeting.point) / mover.speed
        assert arrival <= meeting.time + scale  # it gets there in time...
        assert abs(wait - (meeting.time - arrival)) <= scale  # ...and waits the rest
        assert tuple(path[0]) == mover.position
        assert math.dist(path[-1], meeting.point) <= 1e-9 * (1 + length)
    assert min(meeting.wait_a, meeting.wait_b) <= scale  # somebody arrives just in time
