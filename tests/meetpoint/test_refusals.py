"""Every public entry point of meetpoint answers exactly or refuses with one clear line.

The first tests are the cases a new user met: a micrometre world gave a wrong distance and a path
through an obstacle, huge coordinates gave a path through an obstacle or (nan, nan), bounds of
1e300 raised a raw GEOS error, and a wrong-typed argument gave a bare ValueError/TypeError without
the argument's name.  The rest walk every entry point with NaN, inf, wrong types and out-of-range
values.  A refusal is a ``GeometryError`` subclass whose message names the argument and its value,
raised without any numpy/shapely warning on the way.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any

import pytest
import shapely
from shapely.geometry import LineString

from meetpoint import (
    GeometryError,
    InvalidObstacleError,
    InvalidPointError,
    InvalidRegionError,
    InvalidSpeedError,
    InvalidTimeError,
    InvalidWorldError,
    Mover,
    World,
    box_push,
    meet_points,
    meet_window,
    rendezvous,
)
from meetpoint.boxpush import trace_pairs
from tests.support.oracle import Oracle, rect

NAN, INF = math.nan, math.inf
TWO_RECTS = [rect(2, 2, 6, 5), rect(4, 3, 8, 7)]  # overlapping: merged into one L-ish obstacle
WORLD = World(obstacles=[rect(4, 4, 6, 6)], bounds=(0, 0, 10, 10))
A, B = Mover((1, 1), 1.0), Mover((9, 9), 1.0)


def _refused(kind: type[GeometryError], call: Callable[[], Any], *names: str) -> str:
    """The call raises ``kind`` naming every one of ``names``, with no warning on the way."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(kind) as info:
            call()
    message = str(info.value)
    assert "\n" not in message, message
    for name in names:
        assert name in message, (name, message)
    return message


def _scaled(obstacles: list[list[tuple[float, float]]], s: float) -> list[list[tuple[float, float]]]:
    return [[(x * s, y * s) for x, y in o] for o in obstacles]


def _inside_length(path: list[tuple[float, float]], blocked: Any) -> float:
    """Length of ``path`` strictly inside the obstacles, measured by shapely alone."""
    return float(shapely.intersection(LineString(path), blocked).length)


# --------------------------------------------------------------------- the cases a user met


@pytest.mark.parametrize("s", [1e-6, 1e-7])
def test_micrometre_world_of_two_overlapping_rectangles_is_exact(s: float) -> None:
    """Was 6.4219e-6 for the true 6.5630e-6 (tolerances had an absolute 1e-10 m floor)."""
    obstacles, bounds = _scaled(TWO_RECTS, s), (0.0, 0.0, 10 * s, 10 * s)
    world = World(obstacles=obstacles, bounds=bounds)
    oracle = Oracle(obstacles, bounds)
    a, b = (1 * s, 1 * s), (9 * s, 9 * s)
    truth = oracle.distance(a, b)
    assert world.distance(a, b) == pytest.approx(truth, rel=1e-9, abs=0)
    path = world.path(a, b)
    assert len(path) > 2  # it has to bend around the obstacle
    blocked = shapely.union_all([shapely.Polygon(o) for o in obstacles])
    assert _inside_length(path, blocked) <= 1e-9 * s
    assert oracle.polyline_is_free(path, tolerant=True)
    unit = World(obstacles=TWO_RECTS, bounds=(0, 0, 10, 10))
    assert world.distance(a, b) == pytest.approx(unit.distance((1, 1), (9, 9)) * s, rel=1e-9, abs=0)


@pytest.mark.parametrize("big", [1e7, 1e154, 1e200])
def test_huge_coordinates_are_refused_not_answered_through_an_obstacle(big: float) -> None:
    """Coordinates of 1e154 and more gave a straight path through the obstacle."""
    _refused(InvalidObstacleError, lambda: World(obstacles=_scaled(TWO_RECTS, big)), "obstacles[0]", "1e+06")
    _refused(
        InvalidWorldError,
        lambda: World(obstacles=TWO_RECTS, bounds=(0, 0, 10 * big, 10 * big)),
        "bounds",
        f"{10 * big!r}",
    )
    _refused(InvalidPointError, lambda: WORLD.distance((1, 1), (big, 1)), "b", f"{big!r}")
    _refused(InvalidPointError, lambda: WORLD.path((big, 1), (1, 1)), "a", f"{big!r}")


def test_meet_points_with_coordinates_of_1e200_is_refused_not_nan() -> None:
    _refused(InvalidPointError, lambda: meet_points((0, 0), (1e200, 1e200), 1, 1, 0, 1e200), "p2", "1e+200")
    _refused(InvalidPointError, lambda: meet_points((1e200, 0), (0, 0), 1, 1, 0, 1.0), "p1", "1e+200")


def test_bounds_of_1e300_are_refused_not_a_geos_exception() -> None:
    for bounds in [(-1e300, -1e300, 1e300, 1e300), (0, 0, 1e300, 10)]:
        _refused(
            InvalidWorldError,
            lambda b=bounds: World(obstacles=[rect(1, 1, 2, 2)], bounds=b),
            "bounds",
            "1e+300",
        )


def test_wrong_types_name_the_field() -> None:
    _refused(InvalidTimeError, lambda: Mover((0, 0), 1.0, ready_at="soon"), "Mover.ready_at", "'soon'")
    _refused(InvalidObstacleError, lambda: World(obstacles=None), "obstacles", "None")  # type: ignore[arg-type]


# --------------------------------------------------------------------- every entry point


@pytest.mark.parametrize(
    ("call", "kind", "names"),
    [
        # World
        (lambda: World(obstacles=5), InvalidObstacleError, ["obstacles", "5"]),
        (lambda: World(obstacles="square"), InvalidObstacleError, ["obstacles", "'square'"]),
        (lambda: World(obstacles=["abc"]), InvalidObstacleError, ["obstacles[0]"]),
        (
            lambda: World(obstacles=[rect(0, 0, 1, 1), rect(0, 0, 1, 2e6)]),
            InvalidObstacleError,
            ["obstacles[1]", "2e+06"],
        ),
        (lambda: World(bounds="0 0 1 1"), InvalidWorldError, ["bounds", "'0 0 1 1'"]),
        (lambda: World(bounds=(0, 0, 1)), InvalidWorldError, ["bounds"]),
        (lambda: World(bounds=(0, 0, "a", 1)), InvalidWorldError, ["bounds", "'a'"]),
        (lambda: World(bounds=(0, 0, NAN, 1)), InvalidWorldError, ["bounds", "nan"]),
        (lambda: World(bounds=(0, 0, INF, 1)), InvalidWorldError, ["bounds", "inf"]),
        (lambda: World(bounds=(0, 0, 2e6, 1)), InvalidWorldError, ["bounds", "2000000.0"]),
        (lambda: World(bounds=(0, 0, 1e-7, 1e-7)), InvalidWorldError, ["scale", "1e-07", "1e-06"]),
        (lambda: World(obstacles=[rect(0, 0, 1e-7, 1e-7)]), InvalidWorldError, ["scale", "1e-07"]),
        (lambda: World(clearance="wide"), InvalidWorldError, ["clearance", "'wide'"]),
        (lambda: World(clearance=2e6), InvalidWorldError, ["clearance", "2000000.0"]),
        (lambda: World(clearance=-1), InvalidWorldError, ["clearance", "-1"]),
        (lambda: World(bounds=(0, 0, 10, 10), clearance=1e-12), InvalidWorldError, ["clearance", "1e-12"]),
        (
            lambda: World(obstacles=[[(0, 0), (1000, 0), (1000, 1e-7), (1000, 1000)]]),
            InvalidObstacleError,
            ["obstacles[0]", "edge", "1e-07"],
        ),
        # World queries
        (lambda: WORLD.distance("ab", (1, 1)), InvalidPointError, ["a", "'ab'"]),
        (lambda: WORLD.distance((1, 1), None), InvalidPointError, ["b", "None"]),
        (lambda: WORLD.path((1, NAN), (1, 1)), InvalidPointError, ["a", "nan"]),
        (lambda: WORLD.is_free((INF, 1)), InvalidPointError, ["point", "inf"]),
        (lambda: WORLD.is_free(("1", "2")), InvalidPointError, ["point", "'1'"]),
        (lambda: WORLD.visible((1, 1), (3e6, 1)), InvalidPointError, ["b", "3000000.0"]),
        (lambda: WORLD.visible_from((1, 1), [(2, 2), (NAN, 1)]), InvalidPointError, ["targets", "nan"]),
        (
            lambda: WORLD.visible_from((1, 1), [(2, 2), (2e6, 1)]),
            InvalidPointError,
            ["targets[1]", "2000000.0"],
        ),
        (lambda: WORLD.visible_from((1, 1), [[1, 2, 3]]), InvalidPointError, ["targets"]),
        # Mover
        (lambda: Mover((1, 1), "fast"), InvalidSpeedError, ["Mover.speed", "'fast'"]),
        (lambda: Mover((1, 1), True), InvalidSpeedError, ["Mover.speed", "True"]),
        (lambda: Mover((1, 1), 2e9), InvalidSpeedError, ["Mover.speed", "2000000000.0"]),
        (lambda: Mover((1, 1), 1e-300), InvalidSpeedError, ["Mover.speed", "1e-300"]),
        (lambda: Mover((1, 1), 1.0, NAN), InvalidTimeError, ["Mover.ready_at", "nan"]),
        (lambda: Mover((1, 1), 1.0, 1e13), InvalidTimeError, ["Mover.ready_at", "10000000000000.0"]),
        (lambda: Mover((1, 1), 1.0, None), InvalidTimeError, ["Mover.ready_at", "None"]),
        (lambda: Mover((2e6, 1), 1.0), InvalidPointError, ["Mover.position", "2000000.0"]),
        (lambda: Mover(None, 1.0), InvalidPointError, ["Mover.position", "None"]),
        # meet_window / meet_points
        (lambda: meet_window("1", 1, 1, 0), InvalidPointError, ["d", "'1'"]),
        (lambda: meet_window(2e9, 1, 1, 0), InvalidPointError, ["d", "2000000000.0"]),
        (lambda: meet_window(-1, 1, 1, 0), InvalidPointError, ["d", "-1"]),
        (lambda: meet_window(1, 1e10, 1, 0), InvalidSpeedError, ["k1", "10000000000.0"]),
        (lambda: meet_window(1, 1, 0, 0), InvalidSpeedError, ["k2", "0"]),
        (lambda: meet_window(1, 1, 1, "later"), InvalidTimeError, ["dt", "'later'"]),
        (lambda: meet_window(1, 1, 1, 1e13), InvalidTimeError, ["dt", "10000000000000.0"]),
        (lambda: meet_points((0, 0), (1, 0), 1, 1, 0, INF), InvalidTimeError, ["t", "inf"]),
        (lambda: meet_points((0, 0), (1, 0), 1, 1, 0, -2e12), InvalidTimeError, ["t", "-2000000000000.0"]),
        (lambda: meet_points((0, 0), (1, 0), 1, NAN, 0, 1), InvalidSpeedError, ["k2", "nan"]),
        (lambda: meet_points((0, 0, 0), (1, 0), 1, 1, 0, 1), InvalidPointError, ["p1"]),
        # rendezvous
        (lambda: rendezvous(WORLD, (1, 1), B), GeometryError, ["a", "Mover"]),  # type: ignore[arg-type]
        (lambda: rendezvous(WORLD, A, "b"), GeometryError, ["b", "Mover"]),  # type: ignore[arg-type]
        (
            lambda: rendezvous(WORLD, A, B, region=[(0, 0), (1, 0), (NAN, 1)]),
            InvalidPointError,
            ["region[2]", "nan"],
        ),
        (
            lambda: rendezvous(WORLD, A, B, region=[(0, 0), (3e6, 0), (1, 1)]),
            InvalidPointError,
            ["region[1]"],
        ),
        (lambda: rendezvous(WORLD, A, B, region=5), InvalidRegionError, ["region", "5"]),
        (lambda: rendezvous(WORLD, A, Mover((5, 5), 1.0)), GeometryError, ["b.position"]),
        # box_push and its search
        (lambda: box_push(WORLD, (1, 1), B, (2, 2), 1.0), GeometryError, ["box", "Mover"]),  # type: ignore[arg-type]
        (lambda: box_push(WORLD, A, None, (2, 2), 1.0), GeometryError, ["helper", "Mover"]),  # type: ignore[arg-type]
        (lambda: box_push(WORLD, A, B, (2, NAN), 1.0), InvalidPointError, ["goal", "nan"]),
        (lambda: box_push(WORLD, A, B, (2, 2e6), 1.0), InvalidPointError, ["goal", "2000000.0"]),
        (lambda: box_push(WORLD, A, B, "home", 1.0), InvalidPointError, ["goal", "'home'"]),
        (lambda: box_push(WORLD, A, B, (2, 2), "quick"), InvalidSpeedError, ["joint_speed", "'quick'"]),
        (lambda: box_push(WORLD, A, B, (2, 2), 5e9), InvalidSpeedError, ["joint_speed", "5000000000.0"]),
        (lambda: box_push(WORLD, A, B, (2, 2), 1.0, search="best"), GeometryError, ["search", "'best'"]),  # type: ignore[arg-type]
        (lambda: box_push(WORLD, A, B, (2, 2), 1.0, search=None), GeometryError, ["search", "None"]),  # type: ignore[arg-type]
        (lambda: trace_pairs(WORLD, A, B, (2, 2), NAN), InvalidSpeedError, ["joint_speed", "nan"]),
        (lambda: trace_pairs(WORLD, A, "helper", (2, 2), 1.0), GeometryError, ["helper"]),  # type: ignore[arg-type]
    ],
)
def test_entry_points_refuse_bad_input_naming_it(
    call: Callable[[], Any], kind: type[GeometryError], names: list[str]
) -> None:
    _refused(kind, call, *names)


def test_values_at_the_edges_of_the_ranges_are_accepted() -> None:
    """The limits themselves are inside the accepted range (no off-by-one refusal)."""
    world = World(obstacles=[rect(-1e6 + 1, -1, 1e6 - 1, 1)], bounds=(-1e6, -1e6, 1e6, 1e6))
    assert world.distance((-1e6, -1e6), (1e6, 1e6)) > 0
    assert world.scale == 1e6
    tiny = World(obstacles=[rect(2e-7, 2e-7, 4e-7, 4e-7)], bounds=(0, 0, 1e-6, 1e-6), clearance=1e-15)
    assert tiny.scale == 1e-6
    Mover((1e6, -1e6), 1e9, -1e12)
    Mover((0, 0), 1e-9, 1e12)
    Mover((0, 0), 0.0)  # a box one robot cannot move
    assert meet_window(1e9, 1e9, 1e-9, -1e12) is not None
