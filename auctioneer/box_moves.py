"""Where a withdrawn push left its box, and when the market may offer the push again.

A push taken back after one of its robots started may have moved its box: the robot that reached
it pushed it along its plan until it stopped.  The market offers the task again only from where
the box was left (a copy of the task, same id, whose ``box`` is that place), and only once it
knows that place:

- every holder still in the swarm that reported ``started`` is sent ``CancelTask`` and answers
  ``failed`` with its route and box route cut where it stopped (docs/CONTRACTS.md); the task waits
  off the market (``PENDING``) for those reports, at most the market's ``ack_timeout`` (s);
- a lost holder sends nothing.  The box is known not to have moved if it could not have moved
  without that robot: a team of three or more (or a box one robot cannot move) lost a member
  before the meeting, or a push's first robot (it reaches the box first and pushes it alone to
  the meeting) could not have reached it before it was lost -- it set off from where its last
  reported route ended, at the earliest when it reported ``started``, at most at its speed along
  a straight line (no path is shorter).  A partner that met a lost first robot at a box one
  robot cannot move pushed it on from the meeting: its route from there is the box's.
  Otherwise, with no report from a holder that was with the box, nobody knows where the box is,
  and the task fails (``box_unknown``) rather than be done from a place the box may not be.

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
    plan: PlanSummary
    awaited: set[str]
    """Holders in the swarm that started and have not reported yet."""
    reporters: frozenset[str]
    """The robots whose report places the box (those with it whenever it may have moved)."""
    reports: dict[str, Report] = field(default_factory=dict)
    """Robot -> the route and box route of its report (empty: it did not move the box)."""
    unplaced: str = ""
    """Why the box may have moved with no report to say where (empty: no such worry)."""


Report = tuple[tuple[TimedPoint, ...], tuple[TimedPoint, ...]]
"""A holder's reported (route, box route) of the attempt cut off."""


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


def _lost_at(robot: RobotRecord | None) -> float:
    """When ``robot`` was lost (s; infinity if it was not, or is unknown)."""
    return math.inf if robot is None or robot.lost_at is None else robot.lost_at


def _lost_before(robot: RobotRecord | None, t: float | None) -> bool:
    return robot is not None and robot.lost_at is not None and t is not None and robot.lost_at <= t


def open_wait(
    task: WireTask,
    plan: PlanSummary,
    auction_id: str,
    started: Mapping[str, float],
    robots: Mapping[str, RobotRecord],
    segments: Mapping[str, Sequence[tuple[TimedPoint, ...]]],
    reported: Mapping[str, Report],
) -> BoxWait | None:
    """The wait of a push withdrawn from ``plan`` (award ``auction_id``; ``started``: holder ->
    when it reported started; ``reported``: the reports already in hand), or ``None`` if no
    robot of the plan started (the box is where it was).

    Who can say where the box is: for a team of three or more, any member (the box moves only
    with the whole team, every member reports its route); for one robot or a pair, the first
    (it reaches the box first and pushes it, alone, to the meeting), or, when it is lost, a
    partner that met it (a box one robot cannot move never left the meeting point before then,
    and moves on with the partner)."""
    if not isinstance(task, PushTask) or not started:
        return None
    alive = {r for r in plan.robots if (rec := robots.get(r)) is not None and rec.alive}
    wait = BoxWait(
        auction_id=auction_id,
        plan=plan,
        awaited={r for r in started if r not in reported and r in alive},
        reporters=frozenset(),
        reports=dict(reported),
    )
    first = plan.robots[0]
    if len(plan.robots) >= 3:
        wait.reporters = frozenset(plan.robots)
        if any(r in wait.awaited or r in reported for r in plan.robots):
            return wait
        lost_first = min(plan.robots, key=lambda r: _lost_at(robots.get(r)))
        if not _lost_before(robots.get(lost_first), plan.meet_time):
            wait.unplaced = f"every member of the team was lost after {plan.meet_time} s, when it could push"
        return wait
    wait.reporters = frozenset({first})
    if first not in started or first in alive or first in reported:
        return wait  # the box is where it was, or the first robot says where it is
    lost = robots.get(first)
    partner = plan.robots[1] if len(plan.robots) == 2 else None
    if task.solo_speed <= 0.0 and partner is not None:
        if _lost_before(lost, plan.meet_time):
            return wait  # the box waits for both at the meeting: it never moved
        if partner in started and (partner in alive or partner in reported):
            wait.reporters = frozenset({partner})  # after the meeting the box is where it is
            return wait
    elif lost is not None and not may_have_reached(lost, started[first], task.box, segments.get(first, ())):
        return wait
    when = "at an unknown time" if lost is None else f"at {lost.lost_at:.6g} s"
    wait.unplaced = (
        f"{first} was lost {when}, after it set off to push it (started {started[first]:.6g} s): "
        "the box may have moved and no report says where"
    )
    return wait


def left_at(task: PushTask, wait: BoxWait) -> tuple[TimedPoint, ...]:
    """The box route of the attempt cut off, or empty if the box did not move: the
    latest-ending box route of the reports (every robot with the box reports the same), or,
    when only the partner of a lost first robot can tell, the partner's route from the meeting
    on (it pushes with the box from there)."""
    cuts = [box for robot, (_, box) in wait.reports.items() if box and robot in wait.reporters]
    plan = wait.plan
    if not cuts and plan.meet_time is not None and plan.meet_point is not None:
        for robot, (route, _) in wait.reports.items():
            if robot in wait.reporters and robot != plan.robots[0]:
                after = [p for p in route if p[0] > plan.meet_time]
                if after:
                    cuts.append(((plan.meet_time, *plan.meet_point), *after))
    return max(cuts, key=lambda route: (route[-1][0], len(route)), default=())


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
