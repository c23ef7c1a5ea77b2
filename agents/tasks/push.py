"""How robots do a ``push``: one robot alone, or a pusher and a helper that meet (Sec. III).

The robot that reaches the box first pushes it alone towards the meeting point the meet-point
solver picks (:func:`meetpoint.box_push`), the helper walks there, both push on at the joint
speed; both orders are tried.  A pair push is only offered when the team beats either robot
pushing alone (paper, end of Sec. III; ERRATA "Figures").

A team of three or more (a box with a ``team_speeds`` table) gathers at the box: each member
walks there, the team waits for the last, then pushes along the shortest path to the goal at the
speed of its size (the gathered-at-box plan of :mod:`meetpoint.teampush`); the members all
report the box's route.

Speeds are physical: a robot pushing a box alone moves it at ``min(solo_speed, its speed)``, a
team pushes at ``min(its size's speed, every member's speed)`` (a team moves no faster than its slowest
member; :func:`solo_push_speed`, :func:`team_push_speed`), in the legs and in the solver's input,
so no timed route is ever faster than the robot that drives it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from agents.kinds import KindPricing
from agents.pricing import Availability, NoBid, team_leg
from agents.routes import Geometry, Point, Route, TimedPoint
from agents.schedule import MissedMeeting, check_on_time, job_meeting
from meetpoint import GeometryError, Mover
from protocol.tasks.push import PushTask

if TYPE_CHECKING:
    from agents.schedule import Job, Leg
    from protocol.messages import PlanSummary
    from protocol.tasks import WireTask


class PushPricing(KindPricing):
    kind = "push"
    team_roles = frozenset({"pusher", "helper", "team-push"})

    def solo_role(self, task: WireTask) -> str | None:
        assert isinstance(task, PushTask)
        return "solo-push" if task.solo_speed > 0.0 else None

    def check_job(self, job: Job) -> None:
        task = job.task
        assert isinstance(task, PushTask)
        if job.role == "solo-push" and task.solo_speed <= 0.0:
            raise ValueError(f"task {task.id!r}: solo_speed is 0, one robot cannot push it")
        if job.role in self.team_roles and not (job.team_speed is not None and job.team_speed > 0.0):
            raise ValueError(f"role {job.role!r} needs team_speed > 0 m/s, got {job.team_speed!r}")

    def team_speed(self, task: WireTask, robot_speeds: tuple[float, ...]) -> float | None:
        assert isinstance(task, PushTask)
        return team_push_speed(task, *robot_speeds)

    def solo_duration(self, geo: Geometry, job: Job, speed: float, start: Point) -> tuple[float, Point]:
        task = job.task
        assert isinstance(task, PushTask) and job.role == "solo-push"
        walk = geo.distance(start, task.box) / speed
        return walk + geo.distance(task.box, task.goal) / solo_push_speed(task, speed), task.goal

    def solo_end(self, job: Job) -> Point:
        task = job.task
        assert isinstance(task, PushTask) and job.role == "solo-push"
        return task.goal

    def walk(self, geo: Geometry, job: Job, speed: float, route: Route) -> tuple[TimedPoint, ...]:
        task = job.task
        assert isinstance(task, PushTask)
        if job.role == "team-push":
            return _walk_team_push(geo, job, task, speed, route)
        if job.role == "helper":
            meet, meet_time = job_meeting(job)
            route.move_along(geo.path(route.position, meet), speed)
            check_on_time(task.id, job.role, route.time, meet_time)
            route.wait_until(meet_time)
            route.move_along(geo.path(meet, task.goal), _job_team_speed(job, speed))
            return ()
        route.move_along(geo.path(route.position, task.box), speed)
        box = Route(route.time, task.box)
        if job.role == "solo-push":
            for mover in (route, box):
                mover.move_along(geo.path(task.box, task.goal), solo_push_speed(task, speed))
            return box.result()
        meet, meet_time = job_meeting(job)  # the pusher
        to_meet = geo.path(task.box, meet)
        if geo.path_length(task.box, meet) > 1e-9:
            if task.solo_speed <= 0.0:
                raise MissedMeeting(
                    f"task {task.id!r}: the box cannot move alone (solo_speed 0) but the meeting "
                    f"point {meet} is away from the box {task.box}"
                )
            for mover in (route, box):
                mover.move_along(to_meet, solo_push_speed(task, speed))
        check_on_time(task.id, job.role, route.time, meet_time)
        together = _job_team_speed(job, speed)
        for mover in (route, box):
            mover.wait_until(meet_time)
            mover.move_along(geo.path(meet, task.goal), together)
        return box.result()

    def team_legs(
        self, geo: Geometry, task: WireTask, first: Availability, second: Availability
    ) -> tuple[tuple[str, Leg], ...]:
        assert isinstance(task, PushTask)
        return best_push_order(geo, task, first, second)

    def coalition_legs(
        self, geo: Geometry, task: WireTask, members: Sequence[Availability]
    ) -> tuple[tuple[str, Leg], ...]:
        assert isinstance(task, PushTask)
        if task.speed_for(len(members)) <= 0.0:
            raise NoBid(f"task {task.id!r}: a team of {len(members)} cannot move the box")
        together = team_push_speed(task, *(m.speed for m in members))
        try:
            meet_time = max(m.ready_at + geo.distance(m.position, task.box) / m.speed for m in members)
            team = tuple(m.robot for m in members)
            return tuple(
                (m.robot, team_leg(geo, task, "team-push", team, m, task.box, meet_time, together))
                for m in members
            )
        except (GeometryError, MissedMeeting) as exc:
            raise NoBid(f"task {task.id!r}: the team cannot reach the box: {exc}") from None

    def awarded_team_speed(self, geo: Geometry, task: WireTask, plan: PlanSummary) -> float | None:
        # The team gathers at the box at meet_time and finishes at the goal: the plan says how
        # fast it pushes, which must not beat the speed of its size.
        assert isinstance(task, PushTask)
        if plan.meet_time is None or plan.finish_time <= plan.meet_time:
            raise ValueError("a team push plan must finish after its meeting")
        speed = geo.distance(task.box, task.goal) / (plan.finish_time - plan.meet_time)
        allowed = task.speed_for(len(plan.robots))
        if speed > allowed * (1.0 + 1e-9):
            raise ValueError(
                f"the plan pushes at {speed:.6g} m/s, a team of {len(plan.robots)} at most {allowed:g} m/s"
            )
        return min(speed, allowed)

    def meeting_place(self, task: WireTask) -> Point | None:
        assert isinstance(task, PushTask)
        return task.box  # a team of three or more gathers at the box

    def team_end(self, task: WireTask) -> Point | None:
        assert isinstance(task, PushTask)
        return task.goal

    def team_role(self, task: WireTask, team: tuple[str, ...], robot: str) -> str:
        if len(team) >= 3:
            return "team-push"
        return "pusher" if team[0] == robot else "helper"

    def partner_estimate(self, task: WireTask, me: Availability, peer: Availability) -> float:
        # The pair's finish when meeting at the box, in straight lines.
        assert isinstance(task, PushTask)
        arrive = max(r.ready_at + math.dist(r.position, task.box) / r.speed for r in (me, peer))
        # At the fastest team of the box's sizes (a pair, or larger teams).
        fastest = max(min(task.speed_for(k), me.speed, peer.speed) for k in task.team_sizes())
        return arrive + math.dist(task.box, task.goal) / fastest

    def pair_finish_floor(
        self, geo: Geometry, task: WireTask, first: Availability, second: Availability
    ) -> float:
        # Either order finishes no sooner than its bound (best_push_order), whichever it picks;
        # and each robot ends at the goal, along paths no shorter than the shortest, no faster
        # than itself.
        assert isinstance(task, PushTask)
        try:
            order = min(
                push_order_bound(geo, task, first, second), push_order_bound(geo, task, second, first)
            )
            arrive = max(r.ready_at + geo.distance(r.position, task.goal) / r.speed for r in (first, second))
        except GeometryError:
            return -math.inf
        return max(order, arrive)

    def invite_refusal(self, geo: Geometry, task: WireTask, position: Point) -> str:
        assert isinstance(task, PushTask)
        try:
            geo.distance(position, task.box)
        except GeometryError as exc:
            return f"cannot reach the box: {exc}"
        return ""


def solo_push_speed(task: PushTask, robot_speed: float) -> float:
    """How fast (m/s) a robot moving at ``robot_speed`` pushes ``task``'s box alone: at the task's
    ``solo_speed``, but no faster than the robot itself (0: one robot cannot move it)."""
    return min(task.solo_speed, robot_speed)


def team_push_speed(task: PushTask, *robot_speeds: float) -> float:
    """How fast (m/s) robots moving at ``robot_speeds`` push ``task``'s box together: at the
    task's speed for that team size (``joint_speed`` for two), but no faster than the slowest."""
    return min(task.speed_for(len(robot_speeds)), *robot_speeds)


def _walk_team_push(
    geo: Geometry, job: Job, task: PushTask, speed: float, route: Route
) -> tuple[TimedPoint, ...]:
    """A member of a team of three or more: to the box, wait for the team, push to the goal."""
    meet, meet_time = job_meeting(job)
    route.move_along(geo.path(route.position, meet), speed)
    check_on_time(task.id, job.role, route.time, meet_time)
    route.wait_until(meet_time)
    box = Route(meet_time, meet)
    together = _job_team_speed(job, speed)
    for mover in (route, box):
        mover.move_along(geo.path(meet, task.goal), together)
    return box.result()  # every member walks with the box: each reports the same route


def _job_team_speed(job: Job, speed: float) -> float:
    """The team speed (m/s) ``job`` carries, refused if faster than this robot (``speed``)."""
    assert job.team_speed is not None  # checked in check_job
    if job.team_speed > speed * (1.0 + 1e-12):
        raise ValueError(
            f"task {job.task_id!r}: team speed {job.team_speed} m/s is faster than this robot ({speed} m/s)"
        )
    return job.team_speed


def solo_push_finish(geo: Geometry, task: PushTask, robot: Availability) -> float:
    """When ``robot`` alone gets the box to the goal from its availability (inf if it cannot)."""
    pushing = solo_push_speed(task, robot.speed)
    if pushing <= 0.0:
        return math.inf
    walk = geo.distance(robot.position, task.box) / robot.speed
    return robot.ready_at + walk + geo.distance(task.box, task.goal) / pushing


def best_push_order(
    geo: Geometry, task: PushTask, first: Availability, second: Availability
) -> tuple[tuple[str, Leg], tuple[str, Leg]]:
    """The better of the two pair pushes (``first`` pushing with ``second`` helping, and the
    other way round), each robot with the leg it would commit; raises :class:`NoBid` (with the
    reasons of both orders) when neither beats the faster robot pushing alone.

    Each order has a cheap lower bound on its finish (the box leaves when its pusher gets there
    and goes no faster than the faster of its two push speeds): an order whose bound loses to
    pushing alone is not solved, and neither is one whose bound loses to the other order's
    finish, so the more promising order is solved first.  The answer is the one of solving both
    and comparing them in the order ``first``, ``second``.
    """
    orders = ((first, second), (second, first))
    reasons = ["", ""]  # per order, so the refusal lists them in that order whatever ran first
    try:
        alone = min(solo_push_finish(geo, task, first), solo_push_finish(geo, task, second))
    except GeometryError as exc:
        raise NoBid(f"task {task.id!r}: the box is unreachable: {exc}") from None
    hopeful: list[tuple[float, int]] = []  # (bound, order)
    for k, (pusher, helper) in enumerate(orders):
        try:
            bound = push_order_bound(geo, task, pusher, helper)
        except GeometryError as exc:
            reasons[k] = f"{pusher.robot} first: {exc}"
            continue
        if bound >= alone - 1e-9:
            reasons[k] = f"{pusher.robot} first: cannot beat pushing alone ({alone:.3f} s)"
            continue
        hopeful.append((bound, k))
    found: dict[int, tuple[float, float, tuple[tuple[str, Leg], tuple[str, Leg]]]] = {}
    for bound, k in sorted(hopeful):
        if found and _loses(bound, min(f for f, _, _ in found.values())):
            continue  # the order solved already wins whatever this one finds: no solver call
        pusher, helper = orders[k]
        try:
            legs = push_legs(geo, task, pusher, helper)
        except (GeometryError, MissedMeeting, NoBid) as exc:
            reasons[k] = f"{pusher.robot} first: {exc}"
            continue
        finish = max(legs[0][1].finish_time, legs[1][1].finish_time)
        if finish >= alone - 1e-9:
            reasons[k] = (
                f"{pusher.robot} first: team finishes at {finish:.3f} s, pushing alone at {alone:.3f} s"
            )
            continue
        found[k] = (finish, legs[0][1].box_route[0][0], legs)
    best: tuple[float, float, tuple[tuple[str, Leg], tuple[str, Leg]]] | None = None
    for k in sorted(found):
        finish, at_box, legs = found[k]
        # Equal finishes (e.g. a box that cannot move alone): the robot at the box first leads.
        if best is None or finish < best[0] - 1e-9 or (finish <= best[0] + 1e-9 and at_box < best[1]):
            best = found[k]
    if best is None:
        reasons = [r for r in reasons if r]
        raise NoBid(f"task {task.id!r}: no pair push worth bidding ({'; '.join(reasons)})")
    return best[2]


def push_order_bound(geo: Geometry, task: PushTask, pusher: Availability, helper: Availability) -> float:
    """A lower bound (s) on the finish of the pair push with ``pusher`` first, up to rounding:
    the box leaves when its pusher gets there and goes no faster than the faster of its two push
    speeds.  Raises :class:`GeometryError` when the pusher cannot reach the box."""
    fastest = max(solo_push_speed(task, pusher.speed), team_push_speed(task, pusher.speed, helper.speed))
    walk = geo.distance(pusher.position, task.box) / pusher.speed
    return pusher.ready_at + walk + geo.distance(task.box, task.goal) / fastest


def _loses(bound: float, finish: float) -> bool:
    """Whether an order whose finish is at least ``bound`` (s) can be neither faster than
    ``finish`` (s) nor tie with it: more than the 1e-9 s a tie allows, with room for rounding
    (a computed finish sits a few rounding steps off the exact one its bound bounds)."""
    return bound > finish + 2e-9 + 1e-9 * abs(finish)


def push_legs(
    geo: Geometry, task: PushTask, pusher: Availability, helper: Availability
) -> tuple[tuple[str, Leg], tuple[str, Leg]]:
    at_box = pusher.ready_at + geo.distance(pusher.position, task.box) / pusher.speed
    alone = solo_push_speed(task, pusher.speed)
    together = team_push_speed(task, pusher.speed, helper.speed)
    box = Mover(task.box, alone, at_box)
    meet = geo.push_meeting(box, helper.mover(), task.goal, together)
    if meet is None:
        raise NoBid("the solver found no team plan")
    # Lengths to the meeting point from the paths the solver handed over (the same bits as
    # geo.distance, without entering a one-off place into the site table).
    to_meet = geo.path_length(task.box, meet)
    if to_meet > 1e-9 and alone <= 0.0:
        raise NoBid(f"the box cannot move alone, yet the meeting point {meet} is away from it")
    # Meet as soon as both can be there along shortest paths: never later than the solver's time.
    box_there = at_box + (to_meet / alone if to_meet > 1e-9 else 0.0)
    helper_there = helper.ready_at + geo.path_length(helper.position, meet) / helper.speed
    meet_time = max(box_there, helper_there)
    team = (pusher.robot, helper.robot)
    return (
        (pusher.robot, team_leg(geo, task, "pusher", team, pusher, meet, meet_time, together)),
        (helper.robot, team_leg(geo, task, "helper", team, helper, meet, meet_time, together)),
    )
