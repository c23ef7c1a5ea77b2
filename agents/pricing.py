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
Speeds are capped where they are used, here and in the solver's input: a robot pushes alone no
faster than itself, a team no faster than its slower member (:func:`agents.schedule.solo_push_speed`,
:func:`agents.schedule.team_push_speed`).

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

from agents.routes import Geometry, Point
from agents.schedule import (
    Insertion,
    Job,
    Leg,
    MissedMeeting,
    Role,
    Schedule,
    Task,
    build_leg,
    single_job,
    solo_push_speed,
    team_push_speed,
)
from meetpoint import GeometryError, Mover
from protocol.messages import Objective, PlanSummary, PushTask, RendezvousTask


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

    ``legs`` pairs each bidder (plan order) with the leg it would commit; for a single bid
    ``insertion`` says where in the bidder's schedule it goes.
    """

    task_id: str
    price: float
    finish_time: float
    plan: PlanSummary
    legs: tuple[tuple[str, Leg], ...]
    insertion: Insertion | None = None

    def leg_of(self, robot: str) -> Leg:
        for who, leg in self.legs:
            if who == robot:
                return leg
        raise KeyError(f"robot {robot!r} is not in the plan of {self.task_id!r}")


def is_pair_task(task: Task) -> bool:
    """Tasks a pair can bid for: every push (even one a robot can do alone) and rendezvous."""
    return isinstance(task, PushTask | RendezvousTask)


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
    leg = insertion.leg
    plan = PlanSummary(robots=(robot,), start_time=leg.start_time, finish_time=leg.finish_time)
    return Quote(
        task_id=task.id,
        price=max(0.0, insertion.cost(objective)),
        finish_time=leg.finish_time,
        plan=plan,
        legs=((robot, leg),),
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
    if isinstance(task, PushTask):
        legs = _best_push_order(geo, task, first, second)
    elif isinstance(task, RendezvousTask):
        legs = _rendezvous_legs(geo, task, first, second)
    else:
        raise NoBid(f"task {task.id!r} ({task.kind}) is done by one robot")
    (a, leg_a), (b, leg_b) = legs
    finish = max(leg_a.finish_time, leg_b.finish_time)
    meet_point, meet_time = leg_a.job.meet_point, leg_a.job.meet_time
    plan = PlanSummary(
        robots=(a, b),
        start_time=min(leg_a.start_time, leg_b.start_time),
        finish_time=finish,
        meet_point=meet_point,
        meet_time=meet_time,
    )
    # Under both objectives the price is the task's finish time (module docstring); ``objective``
    # is still taken so single and pair quotes are asked for the same way.
    return Quote(task_id=task.id, price=finish, finish_time=finish, plan=plan, legs=legs)


def solo_push_finish(geo: Geometry, task: PushTask, robot: Availability) -> float:
    """When ``robot`` alone gets the box to the goal from its availability (inf if it cannot)."""
    pushing = solo_push_speed(task, robot.speed)
    if pushing <= 0.0:
        return math.inf
    walk = geo.distance(robot.position, task.box) / robot.speed
    return robot.ready_at + walk + geo.distance(task.box, task.goal) / pushing


def _best_push_order(
    geo: Geometry, task: PushTask, first: Availability, second: Availability
) -> tuple[tuple[str, Leg], tuple[str, Leg]]:
    reasons: list[str] = []
    best: tuple[tuple[float, float], tuple[tuple[str, Leg], tuple[str, Leg]]] | None = None
    try:
        alone = min(solo_push_finish(geo, task, first), solo_push_finish(geo, task, second))
    except GeometryError as exc:
        raise NoBid(f"task {task.id!r}: the box is unreachable: {exc}") from None
    for pusher, helper in ((first, second), (second, first)):
        fastest = max(solo_push_speed(task, pusher.speed), team_push_speed(task, pusher.speed, helper.speed))
        try:
            # A cheap bound first: the box leaves when the pusher gets there and can go no
            # faster than the faster of the two push speeds; no solver call if that loses.
            walk = geo.distance(pusher.position, task.box) / pusher.speed
            bound = pusher.ready_at + walk + geo.distance(task.box, task.goal) / fastest
            if bound >= alone - 1e-9:
                reasons.append(f"{pusher.robot} first: cannot beat pushing alone ({alone:.3f} s)")
                continue
            legs = _push_legs(geo, task, pusher, helper)
        except (GeometryError, MissedMeeting, NoBid) as exc:
            reasons.append(f"{pusher.robot} first: {exc}")
            continue
        finish = max(legs[0][1].finish_time, legs[1][1].finish_time)
        if finish >= alone - 1e-9:
            reasons.append(
                f"{pusher.robot} first: team finishes at {finish:.3f} s, pushing alone at {alone:.3f} s"
            )
            continue
        # Equal finishes (e.g. a box that cannot move alone): the robot at the box first leads.
        at_box = legs[0][1].box_route[0][0]
        if best is None:
            best = ((finish, at_box), legs)
            continue
        best_finish, best_at_box = best[0]
        if finish < best_finish - 1e-9 or (finish <= best_finish + 1e-9 and at_box < best_at_box):
            best = ((finish, at_box), legs)
    if best is None:
        raise NoBid(f"task {task.id!r}: no pair push worth bidding ({'; '.join(reasons)})")
    return best[1]


def _push_legs(
    geo: Geometry, task: PushTask, pusher: Availability, helper: Availability
) -> tuple[tuple[str, Leg], tuple[str, Leg]]:
    at_box = pusher.ready_at + geo.distance(pusher.position, task.box) / pusher.speed
    alone = solo_push_speed(task, pusher.speed)
    together = team_push_speed(task, pusher.speed, helper.speed)
    box = Mover(task.box, alone, at_box)
    meet = geo.push_meeting(box, helper.mover(), task.goal, together)
    if meet is None:
        raise NoBid("the solver found no team plan")
    to_meet = geo.distance(task.box, meet)
    if to_meet > 1e-9 and alone <= 0.0:
        raise NoBid(f"the box cannot move alone, yet the meeting point {meet} is away from it")
    # Meet as soon as both can be there along shortest paths: never later than the solver's time.
    box_there = at_box + (to_meet / alone if to_meet > 1e-9 else 0.0)
    helper_there = helper.ready_at + geo.distance(helper.position, meet) / helper.speed
    meet_time = max(box_there, helper_there)
    team = (pusher.robot, helper.robot)
    return (
        (pusher.robot, _pair_leg(geo, task, "pusher", team, pusher, meet, meet_time, together)),
        (helper.robot, _pair_leg(geo, task, "helper", team, helper, meet, meet_time, together)),
    )


def _rendezvous_legs(
    geo: Geometry, task: RendezvousTask, first: Availability, second: Availability
) -> tuple[tuple[str, Leg], tuple[str, Leg]]:
    try:
        meet = geo.rendezvous_meeting(first.mover(), second.mover(), task.region)
        arrivals = (r.ready_at + geo.distance(r.position, meet) / r.speed for r in (first, second))
        meet_time = max(arrivals)
        team = (first.robot, second.robot)
        return (
            (first.robot, _pair_leg(geo, task, "meet", team, first, meet, meet_time)),
            (second.robot, _pair_leg(geo, task, "meet", team, second, meet, meet_time)),
        )
    except (GeometryError, MissedMeeting) as exc:
        raise NoBid(f"task {task.id!r}: no meeting: {exc}") from None


def _pair_leg(
    geo: Geometry,
    task: PushTask | RendezvousTask,
    role: Role,
    team: tuple[str, str],
    robot: Availability,
    meet: Point,
    meet_time: float,
    team_speed: float | None = None,
) -> Leg:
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
    if isinstance(task, PushTask):
        return "pusher" if team[0] == robot else "helper"
    if isinstance(task, RendezvousTask):
        return "meet"
    raise ValueError(f"task {task.id!r} ({task.kind}) has no pair roles")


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
        if isinstance(task, PushTask):
            arrive = max(r.ready_at + math.dist(r.position, task.box) / r.speed for r in (me, peer))
            return arrive + math.dist(task.box, task.goal) / team_push_speed(task, me.speed, peer.speed)
        if isinstance(task, RendezvousTask):
            gap = math.dist(me.position, peer.position)
            k1, k2, s1, s2 = me.speed, peer.speed, me.ready_at, peer.ready_at
            return max(s1, s2, (gap + k1 * s1 + k2 * s2) / (k1 + k2))
        return math.inf

    ranked = sorted(candidates.items(), key=lambda item: (estimate(item[1]), item[0]))
    return [robot for robot, _ in ranked[: max(0, limit)]]
