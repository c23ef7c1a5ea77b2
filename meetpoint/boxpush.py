"""Box pushing (Section III, corrected by ERRATA): push alone, or meet a helper and push together.

The box starts at ``box.position`` at ``box.ready_at`` (when the first robot is there) and moves at
``box.speed`` pushed alone (0: one robot cannot move it).  The helper walks at ``helper.speed``
from ``helper.ready_at``.  Together they push at ``joint_speed``.  The team finish for a meeting
point m is ``max(T_box(m), T_helper(m)) + D(m, goal)/joint_speed`` (waiting allowed); the best m
comes from the Section IV node-pair search in :mod:`meetpoint.search`.
"""

from __future__ import annotations

import math
import time
import weakref
from collections.abc import Sequence
from typing import Literal

import numpy as np

from meetpoint._memo import point_key, world_table
from meetpoint.errors import GeometryError, InvalidSpeedError, UnreachableError
from meetpoint.limits import ROUNDING_TOL
from meetpoint.search import (
    FloatArray,
    PushSearch,
    SearchResult,
    Side,
    goal_distances_of,
    make_side,
    trace_pairs_of,
)
from meetpoint.types import Meeting, Mover, Point, PushPlan, as_point, check_speed
from meetpoint.world import Reach, World

Search = Literal["bounded", "exhaustive"]


def box_push(
    world: World,
    box: Mover,
    helper: Mover,
    goal: Sequence[float],
    joint_speed: float,
    search: Search = "bounded",
) -> PushPlan:
    """The fastest way to get the box to ``goal``: alone, or with ``helper`` joining it.

    Returns a :class:`PushPlan` with absolute times (s).  ``search="exhaustive"`` evaluates every
    node pair of Section IV; ``"bounded"`` (default) skips pairs whose admissible lower bound
    cannot beat the best plan so far and returns the same optimum.

    Raises :class:`PointBlockedError` for a box, helper or goal that is not free,
    :class:`UnreachableError` when the goal cannot be reached from the box (e.g. an enclosed
    pocket) and :class:`InvalidSpeedError` for a non-positive helper or joint speed.
    """
    plan, _ = _solve(world, box, helper, goal, joint_speed, search, trace=False)
    return plan


def trace_pairs(
    world: World, box: Mover, helper: Mover, goal: Sequence[float], joint_speed: float
) -> tuple[list[tuple[Point, Point]], list[tuple[Point, Point]]]:
    """Node pairs (box-side point, helper-side point) the bounded search evaluated and pruned."""
    _, traced = _solve(world, box, helper, goal, joint_speed, "bounded", trace=True)
    return traced


def _solve(
    world: World,
    box: Mover,
    helper: Mover,
    goal: Sequence[float],
    joint_speed: float,
    search: str,
    trace: bool,
) -> tuple[PushPlan, tuple[list[tuple[Point, Point]], list[tuple[Point, Point]]]]:
    started = time.perf_counter()
    if search not in ("bounded", "exhaustive"):
        raise GeometryError(f"search must be 'bounded' or 'exhaustive', got {search!r}")
    for name, mover in (("box", box), ("helper", helper)):
        if not isinstance(mover, Mover):
            raise GeometryError(f"{name} must be a meetpoint.Mover, got {type(mover).__name__}")
    kj = check_speed(joint_speed, "joint_speed")
    kb = check_speed(helper.speed, "helper.speed")
    ka = box.speed
    if ka < 0:
        raise InvalidSpeedError(f"box.speed must be >= 0 m/s, got {ka}")
    reach_box = _reach(world, box.position, "box.position")
    reach_help = _reach(world, helper.position, "helper.position")
    reach_goal = _reach(world, goal, "goal")
    pbox, phelp, pgoal = reach_box.point, reach_help.point, reach_goal.point
    try:
        box_goal, solo_path = _connect(world, reach_box, reach_goal)
    except UnreachableError:
        raise UnreachableError(
            f"goal {pgoal} cannot be reached from box {pbox} (separate or enclosed free region)"
        ) from None
    if box_goal == 0.0:
        solo = box.ready_at  # already there: nothing to push, even for a box that cannot move
    else:
        solo = box.ready_at + box_goal / ka if ka > 0 else math.inf
    # a box that cannot move alone promises no route unless a team plan exists
    solo_route = tuple(solo_path) if math.isfinite(solo) else (pbox,)
    empty: tuple[list[tuple[Point, Point]], list[tuple[Point, Point]]] = ([], [])
    try:
        helper_box, _ = _connect(world, reach_help, reach_box)
    except UnreachableError:
        return PushPlan(solo, math.inf, None, solo_route, _stats(0, 0, started)), empty
    if ka == 0:
        # the box waits at its start for the helper, then they push together
        meet = _meeting(world, box.ready_at, 0.0, reach_box, helper.ready_at, kb, reach_help, reach_box)
        team = meet.time + box_goal / kj
        route = solo_route if solo <= team else tuple(solo_path)
        exact = _world_paths(world, (pbox, phelp, pgoal))
        plan = PushPlan(solo, team, meet, route, _stats(1, 1, started), tuple(solo_path), exact)
        return plan, empty

    A = _side(world, reach_box, box.ready_at, ka)
    B = _side(world, reach_help, helper.ready_at, kb)
    G = _side(world, reach_goal, 0.0, 1.0)
    help_goal, _ = _connect(world, reach_help, reach_goal)

    # first incumbent: meeting at a node, a start or the goal (one robot waits there).  Pushing
    # alone is compared only at the end: team_finish_time is the team's own optimum.
    best_value, best_point = math.inf, None
    special = [
        (max(box.ready_at, helper.ready_at + helper_box / kb) + box_goal / kj, pbox),
        (max(box.ready_at + helper_box / ka, helper.ready_at) + help_goal / kj, phelp),
        (max(box.ready_at + box_goal / ka, helper.ready_at + help_goal / kb), pgoal),
    ]
    for value, point in [*_node_values(A, B, G, kj), *special]:
        if value < best_value:
            best_value, best_point = value, point

    gammas = (
        _goal_distances(world, reach_goal, reach_box, A),
        _goal_distances(world, reach_goal, reach_help, B),
    )
    searcher = PushSearch(world, A, B, G, ka, kb, kj, gammas)
    searcher.set_start_goal_distances(box_goal, help_goal)
    result: SearchResult = searcher.run(best_value, bounded=(search == "bounded"), trace=trace)
    if result.point is not None:
        best_point = result.point
    traced = trace_pairs_of(result, A, B) if trace else empty
    stats = _stats(result.pairs_total, result.pairs_evaluated, started)
    assert best_point is not None  # the box's start is always a finite candidate
    reach_meet = world.sight(best_point, "meeting point")
    meet = _meeting(world, box.ready_at, ka, reach_box, helper.ready_at, kb, reach_help, reach_meet)
    meet_goal, push_path = world.connect(reach_meet, reach_goal)
    team = meet.time + meet_goal / kj
    goal_path = tuple(push_path)
    route = solo_route if solo <= team else _concat(meet.path_a, goal_path)
    exact = _world_paths(world, (pbox, phelp, pgoal, reach_meet.point))
    return PushPlan(solo, team, meet, route, stats, goal_path, exact), traced


_REACHES: weakref.WeakKeyDictionary[World, dict[tuple[float, ...], Reach]] = weakref.WeakKeyDictionary()
"""Reaches (distances to every graph node) per world and point: a market asks about the same
task sites and the same robot positions over and over, and a reach only depends on the two."""
_MAX_REACHES = 4096
"""Forget a world's reaches past this many points (about 4 MB at 100 nodes)."""


def _reach(world: World, p: Sequence[float], name: str) -> Reach:
    """``world.reach(p, name)``, remembered per world (the same object for the same point)."""
    pp = as_point(p, name)
    key = point_key(pp)
    table = world_table(_REACHES, world)
    found = table.get(key)
    if found is None:
        found = world.reach(pp, name)
        if len(table) >= _MAX_REACHES:
            table.clear()
        table[key] = found
    return found


_CONNECTS: weakref.WeakKeyDictionary[
    World, dict[tuple[float, ...], tuple[float, tuple[Point, ...]] | UnreachableError]
] = weakref.WeakKeyDictionary()
"""``world.connect`` between two reached points, per world: the box's path to its goal and the
helper's to the box and the goal come back with every question about the same task and robot
position (only the ready times differ)."""
_MAX_CONNECTS = 16384


def _connect(world: World, ra: Reach, rb: Reach) -> tuple[float, tuple[Point, ...]]:
    """``world.connect(ra, rb)`` (the path as a tuple), remembered per world and pair of points:
    a reach is a function of its point (:func:`_reach`), so the answer is too."""
    key = (*point_key(ra.point), *point_key(rb.point))
    table = world_table(_CONNECTS, world)
    found = table.get(key)
    if found is None:
        try:
            length, path = world.connect(ra, rb)
            found = (length, tuple(path))
        except UnreachableError as exc:
            found = exc
        if len(table) >= _MAX_CONNECTS:
            table.clear()
        table[key] = found
    if isinstance(found, UnreachableError):
        raise UnreachableError(str(found))
    return found


_SIDES: weakref.WeakKeyDictionary[World, dict[tuple[float, ...], tuple[Side, FloatArray]]] = (
    weakref.WeakKeyDictionary()
)
"""Per world and reached point: the point's :class:`Side` at time 0 and speed 1 (its points and
labels are the same at every time and speed) and its distances to those nodes (m)."""
_GOAL_DISTANCES: weakref.WeakKeyDictionary[World, dict[tuple[float, ...], FloatArray]] = (
    weakref.WeakKeyDictionary()
)
"""Per world and pair of reached points (goal, side): :func:`goal_distances_of`."""


def _side(world: World, reach: Reach, start_time: float, speed: float) -> Side:
    """``make_side(reach.point, start_time, reach.to_node, speed, world.nodes)``, to the bit:
    the points, labels and distances of a reach are kept per world and point, and only the
    times (``start_time + distance / speed``, the same operations) are computed anew.  The
    arrays are shared between questions and never written."""
    key = point_key(reach.point)
    table = world_table(_SIDES, world)
    found = table.get(key)
    if found is None:
        unit = make_side(reach.point, 0.0, reach.to_node, 1.0, world.nodes)
        found = (unit, reach.to_node[unit.labels[1:]])
        if len(table) >= _MAX_REACHES:
            table.clear()
        table[key] = found
    unit, distance = found
    if start_time == 0.0 and speed == 1.0 and math.copysign(1.0, start_time) > 0:
        return unit
    times = np.concatenate([[start_time], start_time + distance / speed]).astype(np.float64)
    return Side(unit.points, times, unit.labels)


def _goal_distances(world: World, goal: Reach, start: Reach, side: Side) -> FloatArray:
    """A fresh copy of ``goal_distances_of(goal side, side, world)``, kept per world and pair
    of points (the labels of a side are those of its reach)."""
    key = (*point_key(goal.point), *point_key(start.point))
    table = world_table(_GOAL_DISTANCES, world)
    found = table.get(key)
    if found is None:
        found = goal_distances_of(_side(world, goal, 0.0, 1.0), side, world)
        if len(table) >= _MAX_CONNECTS:
            table.clear()
        table[key] = found
    return found.copy()


def _world_paths(world: World, points: Sequence[Point]) -> bool:
    """Whether the plan's paths between ``points`` are :meth:`World.path`'s: every segment test
    among them and the graph's nodes uses the world's own tolerance (coordinates within 100 x
    its scale), so a point's :meth:`~World.reach` sees the nodes its :meth:`~World.sight` sees,
    with the same straight lengths, and :meth:`~World.connect` of the two makes the path
    :meth:`World.path` makes.  Far points of the unbounded plane get a coarser tolerance, which
    depends on the batch of segments tested together; then the plan promises nothing."""
    nodes = world.nodes
    far = max(max(abs(c) for p in points for c in p), float(np.abs(nodes).max()) if len(nodes) else 0.0)
    return ROUNDING_TOL * far <= world._tol


def _node_values(A: Side, B: Side, G: Side, kj: float) -> list[tuple[float, Point]]:
    """The best exact finish time for meeting at a graph node (both sides know their times
    there), as a one-element list (empty when no node is reachable by all three): the first
    node of least value in the goal side's order."""
    n = int(max(A.labels.max(), B.labels.max(), G.labels.max())) + 2  # the last slot: label -1
    ta, tb = np.full(n, np.nan), np.full(n, np.nan)
    ta[A.labels], tb[B.labels] = A.times, B.times
    at = G.labels[G.labels >= 0]
    both = ~(np.isnan(ta[at]) | np.isnan(tb[at]))
    if not both.any():
        return []
    rows = np.flatnonzero(G.labels >= 0)[both]
    values = np.maximum(ta[at[both]], tb[at[both]]) + G.times[rows] / kj
    k = int(np.argmin(values))
    p = G.points[rows[k]]
    return [(float(values[k]), (float(p[0]), float(p[1])))]


def _meeting(
    world: World, sa: float, ka: float, ra: Reach, sb: float, kb: float, rb: Reach, rm: Reach
) -> Meeting:
    """The Meeting at ``rm.point``: each mover's shortest path there, arrival times and waits."""
    da, path_a = world.connect(ra, rm)
    db, path_b = world.connect(rb, rm)
    arrive_a = sa if da == 0 else (sa + da / ka if ka > 0 else math.inf)
    arrive_b = sb if db == 0 else sb + db / kb
    t = max(arrive_a, arrive_b)
    return Meeting(
        point=rm.point,
        time=t,
        path_a=tuple(path_a),
        path_b=tuple(path_b),
        wait_a=t - arrive_a,
        wait_b=t - arrive_b,
    )


def _concat(first: tuple[Point, ...], second: tuple[Point, ...]) -> tuple[Point, ...]:
    if first and second and first[-1] == second[0]:
        return first + second[1:]
    return first + second


def _stats(total: int, evaluated: int, started: float) -> dict[str, float]:
    return {
        "pairs_total": float(total),
        "pairs_evaluated": float(evaluated),
        "pairs_pruned": float(total - evaluated),
        "seconds": time.perf_counter() - started,
    }


__all__ = ["box_push", "trace_pairs"]
