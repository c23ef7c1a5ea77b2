"""Bids: what doing a task costs, alone or as a pair, and the legs each robot would commit.

Pure functions over a :class:`~agents.schedule.Schedule` or over robots' availabilities; nothing
here sends a message.  Prices are in seconds (see ``docs/CONTRACTS.md``):

- single bid: the marginal cost of inserting the task at its best position in the bidder's
  schedule (``makespan``: the schedule's end time after insertion; ``total-time``: the increase of
  the sum of its tasks' finish times);
- pair bid: the task is appended after both robots' committed work (their promised availability),
  so it delays none of their tasks: ``makespan`` price = the later of the two schedule ends = the
  task's finish time; ``total-time`` price = the task's finish time, counted once (one task, one
  finish time; the team objective counts each task once).

Pair plans come from the meet-point solver: :func:`meetpoint.box_push` (the robot that reaches
the box first pushes it alone towards the meeting point, the helper walks there, both push on at
the joint speed; both orders are tried) and :func:`meetpoint.rendezvous`.  A pair push is only
offered when the team beats either robot pushing alone (paper, end of Sec. III; ERRATA "Figures").
Speeds are capped where they are used, in the legs and in the solver's input: a robot pushes
alone no faster than itself, a team no faster than its slower member
(:func:`agents.tasks.push.solo_push_speed`, :func:`agents.tasks.push.team_push_speed`).

Only the meeting *point* is taken from the solver.  Each robot builds its own leg from the point
along the world's shortest paths (the partner sees nothing but the bid's ``PlanSummary``, so this
is the one construction both sides can repeat exactly), and the meeting time is when the later
of the two gets there: never later than the solver's time, since a shortest path is never slower
than the solver's path to the same point.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from agents.kinds import pricing_for
from agents.routes import Geometry, Point
from agents.schedule import (
    Insertion,
    Job,
    Leg,
    Role,
    Schedule,
    Task,
    build_leg,
    single_job,
)
from meetpoint import GeometryError, Mover
from protocol.messages import Objective, PlanSummary


class NoBid(Exception):
    """The robot (or pair) will not bid for a task; ``str(exc)`` says why."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Availability:
    """A robot free at ``position`` (m) from ``ready_at`` (s), moving at ``speed`` (m/s)."""

    robot: str
    position: Point
    speed: float
    ready_at: float

    def mover(self) -> Mover:
        return Mover(self.position, self.speed, self.ready_at)


@dataclass(frozen=True, slots=True, kw_only=True)
class Quote:
    """A priced offer for one task.

    ``legs`` pairs each bidder of a team bid (plan order) with the leg it would commit; a single
    bid has none there: ``insertion`` says where in the bidder's schedule it goes, and its
    :attr:`~agents.schedule.Insertion.leg` is built only if asked for (:meth:`leg_of`), since
    most single bids are never awarded.
    """

    task_id: str
    price: float
    finish_time: float
    plan: PlanSummary
    legs: tuple[tuple[str, Leg], ...] = ()
    insertion: Insertion | None = None

    def leg_of(self, robot: str) -> Leg:
        for who, leg in self.legs:
            if who == robot:
                return leg
        if self.insertion is not None and self.plan.robots == (robot,):
            return self.insertion.leg
        raise KeyError(f"robot {robot!r} is not in the plan of {self.task_id!r}")


def is_pair_task(task: Task) -> bool:
    """Tasks a team can bid for (its kind allows a team of two or more: every push, even one a
    robot can do alone, and every rendezvous)."""
    return max(task.team_sizes()) > 1


def quote_single(
    schedule: Schedule,
    task: Task,
    robot: str,
    objective: Objective,
    *,
    now: float,
    earliest_start: float,
) -> Quote:
    """The single-robot bid of ``robot`` for ``task``: best insertion in ``schedule``.

    ``earliest_start`` (s) is when the task could start at the soonest (the auction's award time);
    ``now`` (s) decides which legs have departed (anchors): pass the award time when pricing a
    bid, since by then the legs leaving before it are under way.
    Raises :class:`NoBid` if one robot cannot do the task or cannot reach it.
    """
    job = single_job(task, robot, earliest_start)
    if job is None:
        raise NoBid(f"task {task.id!r} ({task.kind}) needs two robots")
    try:
        insertion = schedule.best_insertion(job, objective, now)
    except GeometryError as exc:
        raise NoBid(f"task {task.id!r} is unreachable: {exc}") from None
    # the insertion's times are its leg's to the bit (:class:`~agents.schedule.Insertion`)
    finish = insertion.finish_time
    plan = PlanSummary(robots=(robot,), start_time=insertion.start_time, finish_time=finish)
    return Quote(
        task_id=task.id,
        price=max(0.0, insertion.cost(objective)),
        finish_time=finish,
        plan=plan,
        insertion=insertion,
    )


def quote_pair(
    geo: Geometry, task: Task, first: Availability, second: Availability, objective: Objective
) -> Quote:
    """The pair bid of ``first`` and ``second`` for ``task`` (each free at its availability).

    For a push both orders are tried (which robot reaches the box and pushes first); the plan
    lists the pusher first.  For a rendezvous ``plan.robots == (first, second)``.  Raises
    :class:`NoBid` when there is no pair plan, or a push is no faster with the team.
    """
    if first.robot == second.robot:
        raise NoBid(f"a pair needs two robots, got {first.robot!r} twice")
    if not is_pair_task(task):
        raise NoBid(f"task {task.id!r} ({task.kind}) is done by one robot")
    legs = pricing_for(task.kind).team_legs(geo, task, first, second)
    finish = max(leg.finish_time for _, leg in legs)
    lead = legs[0][1].job
    meet_point, meet_time = lead.meet_point, lead.meet_time
    plan = PlanSummary(
        robots=tuple(robot for robot, _ in legs),
        start_time=min(leg.start_time for _, leg in legs),
        finish_time=finish,
        meet_point=meet_point,
        meet_time=meet_time,
    )
    # Under both objectives the price is the task's finish time (module docstring); ``objective``
    # is still taken so single and pair quotes are asked for the same way.
    return Quote(task_id=task.id, price=finish, finish_time=finish, plan=plan, legs=legs)


def team_leg(
    geo: Geometry,
    task: Task,
    role: Role,
    team: tuple[str, ...],
    robot: Availability,
    meet: Point,
    meet_time: float,
    team_speed: float | None = None,
) -> Leg:
    """The leg ``robot`` commits in ``role`` of a team plan meeting at ``meet`` at ``meet_time``
    (m, s), from its availability; ``team_speed`` (m/s) for a team that moves together after
    meeting."""
    job = Job(
        task=task,
        role=role,
        team=team,
        not_before=robot.ready_at,
        meet_point=meet,
        meet_time=meet_time,
        team_speed=team_speed,
    )
    return build_leg(geo, job, robot.speed, robot.ready_at, robot.position)


def pair_role(task: Task, team: tuple[str, ...], robot: str) -> Role:
    """The role of ``robot`` in a pair plan for ``task`` (the pusher is listed first)."""
    return pricing_for(task.kind).team_role(task, team, robot)


def rank_partners(
    task: Task,
    me: Availability,
    candidates: Mapping[str, Availability | None],
    limit: int,
) -> list[str]:
    """Up to ``limit`` candidate partners for ``task``, the most promising first.

    A cheap straight-line estimate orders them (the pair's finish when meeting at the box, or
    the obstacle-free rendezvous time ``max(s1, s2, (L + k1 s1 + k2 s2)/(k1 + k2))``, ERRATA);
    peers whose availability is unknown come after, by id.  The real price comes from the
    solver once a partner has answered.
    """

    def estimate(peer: Availability | None) -> float:
        if peer is None:
            return math.inf
        return pricing_for(task.kind).partner_estimate(task, me, peer)

    ranked = sorted(candidates.items(), key=lambda item: (estimate(item[1]), item[0]))
    return [robot for robot, _ in ranked[: max(0, limit)]]
