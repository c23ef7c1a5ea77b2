"""Where a withdrawn push left its box, and when the market may offer the push again.

A push taken back after one of its robots started may have moved its box: the robot that reached
it pushed it along its plan until it stopped.  The market offers the task again only from where
the box was left (a copy of the task, same id, whose ``box`` is that place), and only once it
knows that place:

- every holder still in the swarm that reported ``started`` is sent ``CancelTask`` and answers
  ``failed`` with its route and box route cut where it stopped (docs/CONTRACTS.md); the task waits
  off the market (``PENDING``) for those reports, at most the market's ``ack_timeout`` (s);
- a lost holder sends nothing.  The box is known not to have moved if no robot that could move it
  alone (a push's first robot; for a team of three or more, the box moves only with the whole
  team) could have reached it before it was lost: it set off from where its last reported route
  ended, at the earliest when it reported ``started``, at most at its speed along a straight line
  (no path is shorter).  Otherwise, with no report from a holder that was with the box, nobody
  knows where the box is, and the task fails (``box_unknown``) rather than be done from a place
  the box may not be.

What was cut off (:func:`join_box_routes`) comes first in the task's box route in the results:
the whole path of the box, each leg with the robots that pushed it.  Times are market seconds,
places metres.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

from auctioneer.records import Point, RobotRecord, TimedPoint
from protocol.messages import PlanSummary
from protocol.tasks import WireTask
from protocol.tasks.push import PushTask

PLACE_TOLERANCE = 1e-9
"""How far (m) a box may be from where it was and count as not moved."""


@dataclass(slots=True)
class BoxWait:
    """A withdrawn push waiting off the market for its holders' ``failed`` reports."""

    auction_id: str
    """The auction of the withdrawn award (the reports name it)."""
    awaited: set[str]
    """Holders in the swarm that started and have not reported yet."""
    reporters: frozenset[str]
    """The robots whose report places the box (those that would be with it when it moves)."""
    box_routes: dict[str, tuple[TimedPoint, ...]] = field(default_factory=dict)
    """Robot -> the box route its ``failed`` report carried (empty: it did not move the box)."""
    unplaced: str = ""
    """Why the box may have moved with no report to say where (empty: no such worry)."""


def movers(task: WireTask, plan: PlanSummary) -> frozenset[str]:
    """The robots of ``plan`` that move ``task``'s box whenever it moves: for one robot or a pair,
    the first (it reaches the box first and pushes it to the meeting); for a team of three or
    more, every member (the box moves only with the whole team on it)."""
    if not isinstance(task, PushTask):
        return frozenset()
    if len(plan.robots) >= 3:
        return frozenset(plan.robots)
    return frozenset(plan.robots[:1])


def may_have_reached(
    robot: RobotRecord, started_at: float, box: Point, segments: Sequence[tuple[TimedPoint, ...]]
) -> bool:
    """Whether lost ``robot``, which reported its push started at ``started_at`` (s), could have
    been at ``box`` before it was lost: from where its last reported route before then ended (its
    start if none), at its speed, along a straight line.  ``True`` when the market cannot tell."""
    lost_at = robot.lost_at
    if lost_at is None or robot.speed is None or robot.speed <= 0.0:
        return True
    here = robot.start_position
    latest = -math.inf
    for segment in segments:
        for t, x, y in segment:
            if latest <= t <= started_at:
                latest, here = t, (x, y)
    if here is None:
        return True
    earliest = started_at + math.dist(here, box) / robot.speed
    return earliest < lost_at


def open_wait(
    task: WireTask,
    plan: PlanSummary,
    auction_id: str,
    started: Mapping[str, float],
    robots: Mapping[str, RobotRecord],
    segments: Mapping[str, Sequence[tuple[TimedPoint, ...]]],
    reported: Mapping[str, tuple[TimedPoint, ...]],
) -> BoxWait | None:
    """The wait of a push withdrawn from ``plan`` (award ``auction_id``; ``started``: holder ->
    when it reported started; ``reported``: the ``failed`` reports already in hand), or ``None``
    if no robot of the plan started (the box is where it was)."""
    if not isinstance(task, PushTask) or not started:
        return None
    reporters = movers(task, plan)
    wait = BoxWait(
        auction_id=auction_id,
        awaited={
            r for r in started if r not in reported and (rec := robots.get(r)) is not None and rec.alive
        },
        reporters=reporters,
        box_routes=dict(reported),
    )
    lost = sorted(r for r in reporters & set(started) if (rec := robots.get(r)) is None or not rec.alive)
    placed_by_others = any(r in reported or r in wait.awaited for r in reporters)
    for robot_id in lost:
        rec = robots.get(robot_id)
        if placed_by_others:
            break  # a member still with the box tells where it is
        if rec is None or may_have_reached(rec, started[robot_id], task.box, segments.get(robot_id, ())):
            wait.unplaced = (
                f"{robot_id} was lost at {rec.lost_at if rec else None} s while pushing it or on "
                f"its way (started {started[robot_id]:.6g} s): the box may have moved, no report says where"
            )
            break
    return wait


def left_at(task: PushTask, wait: BoxWait) -> tuple[TimedPoint, ...]:
    """The box route of the attempt cut off: the latest-ending one the reports carried (every
    robot with the box reports the same), or empty if the box did not move."""
    cut = max(
        (route for route in wait.box_routes.values() if route),
        key=lambda route: (route[-1][0], len(route)),
        default=(),
    )
    return cut


def moved_task(task: PushTask, cut: Sequence[TimedPoint]) -> PushTask:
    """``task`` with its box where ``cut`` (a box route) left it; ``task`` itself if it did not
    move."""
    if not cut:
        return task
    _, x, y = cut[-1]
    if math.dist((x, y), task.box) <= PLACE_TOLERANCE:
        return task
    return task.model_copy(update={"box": (x, y)})


def join_box_routes(routes: Iterable[Sequence[TimedPoint]]) -> tuple[TimedPoint, ...]:
    """The box's whole path: ``routes`` (the attempts cut off, then the push done) in order, the
    point where one ends and the next begins kept once."""
    out: list[TimedPoint] = []
    for route in routes:
        for point in route:
            p = (float(point[0]), float(point[1]), float(point[2]))
            if out and p == out[-1]:
                continue
            out.append(p)
    return tuple(out)
