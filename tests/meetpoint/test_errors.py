"""Bad input raises one error family (``GeometryError``, a ``ValueError``) naming what was wrong."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import pytest

from meetpoint import (
    GeometryError,
    InvalidObstacleError,
    InvalidPointError,
    InvalidRegionError,
    InvalidSpeedError,
    Mover,
    PointBlockedError,
    UnreachableError,
    World,
    box_push,
    meet_points,
    meet_window,
    rendezvous,
)
from tests.support.oracle import rect

NAN, INF = math.nan, math.inf
SQUARE = World(obstacles=[rect(4, 4, 6, 6)], bounds=(0, 0, 10, 10))
ROOM = World(  # a closed ring of walls: its inside (5, 5) is an enclosed pocket
    obstacles=[rect(3, 3, 7, 3.5), rect(3, 6.5, 7, 7), rect(3, 3, 3.5, 7), rect(6.5, 3, 7, 7)],
    bounds=(0, 0, 10, 10),
)
OK_A, OK_B = Mover((1, 1), 1.0), Mover((2, 1), 1.0)


def _raises(kind: type[Exception], call: Callable[[], Any], *names: str) -> str:
    with pytest.raises(kind) as info:
        call()
    message = str(info.value)
    assert isinstance(info.value, ValueError)
    for name in names:
        assert name in message, (name, message)
    return message


@pytest.mark.parametrize(
    ("obstacles", "names"),
    [
        ([rect(0, 0, 1, 1), [(0, 0), (2, 2), (2, 0), (0, 1)]], ["obstacles[1]"]),  # bowtie
        ([[(0, 0), (4, 0), (4, 4), (1, 4), (1, -1), (0, -1)]], ["obstacles[0]"]),  # crossing
        ([[(0, 0), (1, 1), (1, 0), (0, 1)]], ["obstacles[0]"]),  # bowtie of zero signed area
        ([[(0, 0), (1, 1)]], ["obstacles[0]"]),  # two points
        ([[(0, 0), (1, 1), (2, 2)]], ["obstacles[0]"]),  # collinear: zero area
        ([[(0, 0), (0, 0), (1, 1)]], ["obstacles[0]"]),  # repeated vertex
        ([rect(0, 0, 1, 1), [(0, 0), (1, NAN), (1, 1)]], ["obstacles[1]"]),
        ([[(0, 0), (1, INF), (1, 1)]], ["obstacles[0]"]),
        ([[(0, 0), ("a", 1), (1, 1)]], ["obstacles[0]"]),
        ([5], ["obstacles[0]"]),
    ],
    ids=[
        "bowtie",
        "crossing",
        "zero-area-bowtie",
        "2-points",
        "collinear",
        "repeated",
        "nan",
        "inf",
        "text",
        "not-a-polygon",
    ],
)
def test_bad_obstacles_name_the_obstacle(obstacles: list[Any], names: list[str]) -> None:
    _raises(InvalidObstacleError, lambda: World(obstacles=obstacles, bounds=(-5, -5, 5, 5)), *names)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"bounds": (0, 0, NAN, 10)}, "bounds"),
        ({"bounds": (10, 0, 0, 10)}, "bounds"),
        ({"bounds": (0, 0, 10)}, "bounds"),
        ({"bounds": (0, 0, 10, 10), "clearance": -1.0}, "clearance"),
        ({"bounds": (0, 0, 10, 10), "clearance": NAN}, "clearance"),
        ({"bounds": (0, 0, 10, 10), "clearance": 6.0}, "clearance"),
    ],
)
def test_bad_bounds_or_clearance(kwargs: dict[str, Any], name: str) -> None:
    _raises(GeometryError, lambda: World(**kwargs), name)


@pytest.mark.parametrize(
    ("call", "kind", "names"),
    [
        (lambda: SQUARE.distance((NAN, 0), (1, 1)), InvalidPointError, ["a", "nan"]),
        (lambda: SQUARE.distance((1, 1), (1, INF)), InvalidPointError, ["b", "inf"]),
        (lambda: SQUARE.distance((1,), (1, 1)), InvalidPointError, ["a"]),
        (lambda: SQUARE.path((1, 1), ("x", 1)), InvalidPointError, ["b"]),
        (lambda: SQUARE.is_free((NAN, 0)), InvalidPointError, ["nan"]),
        (lambda: SQUARE.visible((NAN, 0), (1, 1)), InvalidPointError, ["a"]),
        (lambda: SQUARE.distance((5, 5), (1, 1)), PointBlockedError, ["a", "(5.0, 5.0)"]),
        (lambda: SQUARE.path((1, 1), (5, 5)), PointBlockedError, ["b", "(5.0, 5.0)"]),
        (lambda: SQUARE.distance((11, 5), (1, 1)), PointBlockedError, ["(11.0, 5.0)", "bounds"]),
        (lambda: ROOM.distance((5, 5), (1, 1)), UnreachableError, ["(5.0, 5.0)", "(1.0, 1.0)"]),
        (lambda: ROOM.path((1, 1), (5, 5)), UnreachableError, ["(5.0, 5.0)"]),
    ],
)
def test_world_queries_reject_bad_points(
    call: Callable[[], Any], kind: type[Exception], names: list[str]
) -> None:
    _raises(kind, call, *names)


def test_points_off_the_free_space_are_simply_not_free() -> None:
    assert not SQUARE.is_free((11, 0)) and not SQUARE.is_free((5, 5))
    assert not SQUARE.visible((5, 5), (1, 1))


@pytest.mark.parametrize(
    ("call", "kind", "names"),
    [
        (lambda: Mover((1, 1), -1.0), InvalidSpeedError, ["speed", "-1"]),
        (lambda: Mover((1, 1), NAN), InvalidSpeedError, ["speed"]),
        (lambda: Mover((NAN, 1), 1.0), InvalidPointError, ["position"]),
        (lambda: Mover((1, 1), 1.0, INF), GeometryError, ["ready_at"]),
        (lambda: rendezvous(SQUARE, Mover((5, 5), 1), OK_B), PointBlockedError, ["a", "(5.0, 5.0)"]),
        (lambda: rendezvous(SQUARE, OK_A, Mover((-1, 1), 1)), PointBlockedError, ["b", "bounds"]),
        (lambda: rendezvous(SQUARE, Mover((1, 1), 0.0), OK_B), InvalidSpeedError, ["a.speed"]),
        (lambda: rendezvous(SQUARE, OK_A, Mover((2, 1), 0.0)), InvalidSpeedError, ["b.speed"]),
        (lambda: rendezvous(ROOM, Mover((5, 5), 1), OK_A), UnreachableError, ["(5.0, 5.0)"]),
    ],
)
def test_rendezvous_rejects_bad_movers(
    call: Callable[[], Any], kind: type[Exception], names: list[str]
) -> None:
    _raises(kind, call, *names)


@pytest.mark.parametrize(
    ("world", "region", "kind"),
    [
        (SQUARE, [(0, 0), (1, 1)], InvalidRegionError),  # two points
        (SQUARE, [(0, 0), (1, 1), (2, 2)], InvalidRegionError),  # zero area
        (SQUARE, [(0, 0), (1, 1), (1, 0), (0, 1)], InvalidRegionError),  # bowtie
        (SQUARE, [(0, 0), (1, NAN), (0, 1)], GeometryError),
        (SQUARE, rect(4.5, 4.5, 5.5, 5.5), InvalidRegionError),  # inside the obstacle
        (SQUARE, rect(20, 20, 21, 21), InvalidRegionError),  # outside the bounds
        (ROOM, rect(4.5, 4.5, 5.5, 5.5), InvalidRegionError),  # in the enclosed pocket
    ],
    ids=["2-points", "zero-area", "bowtie", "nan", "in-obstacle", "outside", "pocket"],
)
def test_rendezvous_rejects_bad_regions(world: World, region: Any, kind: type[Exception]) -> None:
    _raises(kind, lambda: rendezvous(world, OK_A, OK_B, region=region), "region")


@pytest.mark.parametrize(
    ("call", "kind", "names"),
    [
        (lambda: box_push(ROOM, OK_A, OK_B, (5, 5), 2.0), UnreachableError, ["goal", "(5.0, 5.0)"]),
        (lambda: box_push(ROOM, Mover((5, 5), 1), OK_B, (1, 5), 2.0), UnreachableError, ["goal"]),
        (lambda: box_push(SQUARE, OK_A, OK_B, (5, 5), 2.0), PointBlockedError, ["goal", "(5.0, 5.0)"]),
        (lambda: box_push(SQUARE, OK_A, OK_B, (NAN, 5), 2.0), InvalidPointError, ["goal"]),
        (lambda: box_push(SQUARE, Mover((5, 5), 1), OK_B, (1, 5), 2.0), PointBlockedError, ["box"]),
        (lambda: box_push(SQUARE, OK_A, Mover((5, 5), 1), (1, 5), 2.0), PointBlockedError, ["helper"]),
        (lambda: box_push(SQUARE, OK_A, OK_B, (1, 5), 0.0), InvalidSpeedError, ["joint_speed"]),
        (lambda: box_push(SQUARE, OK_A, OK_B, (1, 5), -1.0), InvalidSpeedError, ["joint_speed"]),
        (lambda: box_push(SQUARE, OK_A, OK_B, (1, 5), NAN), InvalidSpeedError, ["joint_speed"]),
        (lambda: box_push(SQUARE, OK_A, OK_B, (1, 5), INF), InvalidSpeedError, ["joint_speed"]),
        (
            lambda: box_push(SQUARE, OK_A, Mover((2, 1), 0.0), (1, 5), 2.0),
            InvalidSpeedError,
            ["helper.speed"],
        ),
        (lambda: box_push(SQUARE, OK_A, OK_B, (1, 5), 2.0, search="fast"), ValueError, ["search", "fast"]),  # type: ignore[arg-type]
    ],
)
def test_box_push_rejects_bad_input(call: Callable[[], Any], kind: type[Exception], names: list[str]) -> None:
    _raises(kind, call, *names)


def test_helper_in_an_enclosed_pocket_means_no_team_plan() -> None:
    plan = box_push(ROOM, OK_A, Mover((5, 5), 1.0), (1, 5), 2.0)
    assert plan.meet is None and plan.team_finish_time == math.inf
    assert plan.finish_time == pytest.approx(4.0) and not plan.uses_team


@pytest.mark.parametrize(
    ("call", "kind", "name"),
    [
        (lambda: meet_window(-1.0, 1.0, 1.0, 0.0), GeometryError, "d"),
        (lambda: meet_window(INF, 1.0, 1.0, 0.0), GeometryError, "d"),
        (lambda: meet_window(1.0, 0.0, 1.0, 0.0), InvalidSpeedError, "k1"),
        (lambda: meet_window(1.0, 1.0, -1.0, 0.0), InvalidSpeedError, "k2"),
        (lambda: meet_window(1.0, 1.0, 1.0, NAN), GeometryError, "dt"),
        (lambda: meet_points((NAN, 0), (1, 0), 1.0, 1.0, 0.0, 1.0), InvalidPointError, "p1"),
        (lambda: meet_points((0, 0), (1, 0), 0.0, 1.0, 0.0, 1.0), InvalidSpeedError, "k1"),
        (lambda: meet_points((0, 0), (1, 0), 1.0, 1.0, 0.0, NAN), GeometryError, "t"),
    ],
)
def test_locus_rejects_bad_numbers(call: Callable[[], Any], kind: type[Exception], name: str) -> None:
    _raises(kind, call, name)


def test_immovable_box_and_unreachable_helper_promise_no_route_to_the_goal() -> None:
    """k_solo = 0 and the helper sealed off: the box never moves, so it has no route to the goal.

    Either an UnreachableError naming the helper, or a plan whose times are inf and whose
    box_route stays at the box (a route ending at the goal would claim a delivery).
    """
    try:
        plan = box_push(ROOM, Mover((1, 1), 0.0), Mover((5, 5), 1.0), (1, 5), 2.0)
    except UnreachableError as err:
        assert "helper" in str(err)
        return
    assert plan.finish_time == math.inf and plan.meet is None
    assert tuple(map(tuple, plan.box_route)) == ((1.0, 1.0),), plan.box_route
