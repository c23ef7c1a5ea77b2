"""The agents' side of each task kind: how a robot times and prices it (one hook per kind).

The protocol layer says what a kind *is* (``protocol/tasks``); this says how a robot *does* it:
the role one robot plays alone (if any), how long that takes, how a leg moves the robot (and the
box it pushes), and how a team plans it (the meet-point solver for a pair, the gathering
solver for a team of three or more).  The schedule and
the pricing dispatch through :func:`pricing_for`; the hooks of the built-in kinds live in
``agents/tasks/`` (one module each) and register there.

A kind with no hook here is not priced: robots do not bid for it (every method of the default
:class:`KindPricing` says so), so the auctioneer fails it after its idle rounds; that is the
clean refusal a new kind gets until its pricing exists.

Units: metres, seconds (market clock), metres per second.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, ClassVar, TypeVar

from agents.routes import WAIT_NOISE, Point
from meetpoint import GeometryError

if TYPE_CHECKING:  # the hooks build on these, which dispatch through this module
    from agents.pricing import Availability
    from agents.routes import Geometry, Route, TimedPoint
    from agents.schedule import Job, Leg
    from protocol.messages import PlanSummary
    from protocol.tasks import WireTask


ClockPlan = tuple[tuple[float, ...], Point, float]
"""A solo leg as a plain clock (:meth:`KindPricing.solo_plan`): the seconds of each step of its
walk, where it ends (m), and the seconds it then stays."""


def plan_clock(prev_time: float, not_before: float, plan: ClockPlan) -> float:
    """The finish time (s) of a leg timed by ``plan`` after a leg that finished at
    ``prev_time``, departing no earlier than ``not_before`` (s): a
    :class:`~agents.routes.RouteClock`'s arithmetic, in its order (wait for the departure, add
    each step, stay).  Schedules write it out in their hot loops; this is the reference."""
    steps, _, stay = plan
    t = not_before if not_before > prev_time + WAIT_NOISE else prev_time
    for seconds in steps:
        t += seconds
    done = t + stay
    return done if done > t + WAIT_NOISE else t


_Item = TypeVar("_Item")
_Result = TypeVar("_Result")


class NotPriced(ValueError):
    """A robot cannot time or price this task (no hook for its kind, or not that role)."""


class KindPricing:
    """How robots do one task kind.  Subclass it per kind; the defaults refuse.

    ``kind`` is the wire ``kind`` tag; ``team_roles`` are the roles of robots working as a team
    (their legs are *anchors*: a shared meeting nothing may be inserted before).
    """

    kind: ClassVar[str] = ""
    team_roles: ClassVar[frozenset[str]] = frozenset()

    def solo_role(self, task: WireTask) -> str | None:
        """The role of one robot doing ``task`` alone, or ``None`` if one robot cannot."""
        return None

    def check_job(self, job: Job) -> None:
        """Raise ``ValueError`` if ``job`` cannot be done (beyond its role fitting the kind)."""

    def solo_duration(self, geo: Geometry, job: Job, speed: float, start: Point) -> tuple[float, Point]:
        """Seconds a robot (``speed`` m/s) takes for a solo ``job`` departing ``start``, and where
        it ends."""
        raise NotPriced(f"job for {job.task_id!r} with role {job.role!r} has no free timing")

    def solo_durations(
        self, geo: Geometry, job: Job, speed: float, starts: Sequence[Point]
    ) -> list[tuple[float, Point] | None]:
        """:meth:`solo_duration` from each of ``starts`` (``None`` where it raises
        ``meetpoint.GeometryError``), for a schedule pricing one job at every position; a kind
        may compute them together, to the same values."""
        return _each_or_none(lambda start: self.solo_duration(geo, job, speed, start), starts)

    def durations_from(
        self, geo: Geometry, jobs: Sequence[Job], speed: float, start: Point
    ) -> list[tuple[float, Point] | None]:
        """:meth:`solo_duration` of each of the solo ``jobs`` (of this kind) from ``start``, as
        :meth:`solo_durations` (the legs a new job would delay, from where it ends)."""
        return _each_or_none(lambda job: self.solo_duration(geo, job, speed, start), jobs)

    def solo_end(self, job: Job) -> Point:
        """Where a solo ``job`` leaves the robot (the place :meth:`solo_duration` returns); it
        does not depend on where the robot came from, so schedules memoise the leg after it."""
        raise NotPriced(f"job for {job.task_id!r} with role {job.role!r} has no free timing")

    def solo_clock(
        self, geo: Geometry, job: Job, speed: float, prev_time: float, prev_pos: Point
    ) -> tuple[float, Point]:
        """``(finish time, end)`` of the leg :func:`agents.schedule.build_leg` would build for a
        solo ``job`` after a leg that ended at ``prev_pos`` at ``prev_time``, bit for bit,
        without its route: by default :meth:`walk` on a :class:`~agents.routes.RouteClock` (the
        same moves); a kind may time it more directly, by the same arithmetic in the same order."""
        from agents.routes import RouteClock  # the routes build on this module's hooks

        route = RouteClock(prev_time, prev_pos)
        route.wait_until(max(prev_time, job.not_before))
        self.walk(geo, job, speed, route)
        return route.time, route.position

    def solo_plan(self, geo: Geometry, job: Job, speed: float, start: Point) -> ClockPlan | None:
        """A solo ``job`` departing ``start`` as a plain clock, for kinds whose leg is: wait for
        the departure floor, walk, stay: the seconds of each step of the walk (added in order),
        where it ends, and the seconds it then stays.  :func:`plan_clock` of it is
        :meth:`solo_clock`'s finish to the bit, so a schedule keeps the plan of each leg and
        re-times it without asking the kind again.  ``None`` (the default): no such plan, the
        schedule asks :meth:`solo_clock`."""
        return None

    def walk(self, geo: Geometry, job: Job, speed: float, route: Route) -> tuple[TimedPoint, ...]:
        """Move ``route`` (the robot, at its departure) through ``job``; the box's timed route
        if the robot moves one, else ``()``.  Raises ``agents.schedule.MissedMeeting`` if a team
        leg cannot make its meeting."""
        raise NotPriced(f"role {job.role!r} does not fit task {job.task_id!r}")

    def team_legs(
        self, geo: Geometry, task: WireTask, first: Availability, second: Availability
    ) -> tuple[tuple[str, Leg], ...]:
        """Each robot of the team's plan (plan order) with the leg it would commit.  Raises
        ``agents.pricing.NoBid`` when there is no team plan worth bidding."""
        from agents.pricing import NoBid  # the pricing dispatches through this module

        raise NoBid(f"task {task.id!r} ({task.kind}): robots cannot price a team for this kind")

    def team_role(self, task: WireTask, team: tuple[str, ...], robot: str) -> str:
        """The role of ``robot`` in a team plan for ``task`` (``team`` in plan order)."""
        raise NotPriced(f"task {task.id!r} ({task.kind}) has no pair roles")

    def team_speed(self, task: WireTask, robot_speeds: tuple[float, ...]) -> float | None:
        """The speed (m/s) a team of robots moving at ``robot_speeds`` works at together after
        meeting, carried in each member's :class:`~agents.schedule.Job`; ``None`` (the default)
        for kinds whose teams do not move together."""
        return None

    def partner_estimate(self, task: WireTask, me: Availability, peer: Availability) -> float:
        """A cheap guess of the team's finish (s), to rank partners before the solver runs."""
        return math.inf

    def pair_finish_floor(
        self, geo: Geometry, task: WireTask, first: Availability, second: Availability
    ) -> float:
        """A cheap lower bound (s) on the finish of :meth:`team_legs` for ``first`` and
        ``second``, up to rounding (a computed finish may sit a few rounding steps below it):
        the inviter skips a pair of slots whose price cannot beat the best one so far.
        ``-inf`` (the default): no bound, every pair is priced."""
        return -math.inf

    def coalition_legs(
        self, geo: Geometry, task: WireTask, members: Sequence[Availability]
    ) -> tuple[tuple[str, Leg], ...]:
        """Each robot of a team of three or more (``members``, plan order) with the leg it would
        commit; every leg shares one meeting point and time.  Raises ``agents.pricing.NoBid``."""
        from agents.pricing import NoBid

        raise NoBid(f"task {task.id!r} ({task.kind}): robots cannot price a team of {len(members)}")

    def awarded_team_speed(self, geo: Geometry, task: WireTask, plan: PlanSummary) -> float | None:
        """The speed (m/s) an awarded team of three or more moves at after meeting, read from the
        plan (a member knows only the inviter's speed, so it cannot work it out from the speeds);
        ``None`` for kinds whose teams do not move together.  Raises ``ValueError`` if the plan's
        speed is not one the task allows."""
        return None

    def meeting_place(self, task: WireTask) -> Point | None:
        """The team's meeting point if it does not depend on who comes (a heavy box), so the
        earliest arrivals make the best team (``agents.coalition``); ``None`` otherwise."""
        return None

    def team_end(self, task: WireTask) -> Point | None:
        """Where every member's team leg ends if that is known before the plan is made (a
        push: the goal), so a partner can price the legs it would delay
        (:mod:`agents.pair_insertion`); ``None`` (the default) when it depends on the plan."""
        return None

    def invite_refusal(self, geo: Geometry, task: WireTask, position: Point) -> str:
        """Why a robot ending its work at ``position`` declines to team up ("" if it accepts)."""
        return ""


def _each_or_none(compute: Callable[[_Item], _Result], items: Sequence[_Item]) -> list[_Result | None]:
    """``compute`` of each of ``items``, ``None`` where it raises ``meetpoint.GeometryError``."""
    out: list[_Result | None] = []
    for item in items:
        try:
            out.append(compute(item))
        except GeometryError:
            out.append(None)
    return out


_HOOKS: dict[str, KindPricing] = {}
_NOT_PRICED = KindPricing()


def register(hook: KindPricing) -> KindPricing:
    """Add the agents' hook of one kind (once per kind)."""
    if not hook.kind:
        raise ValueError(f"{type(hook).__name__}.kind is empty")
    if hook.kind in _HOOKS:
        raise ValueError(f"task kind {hook.kind!r} already has agents' pricing")
    _HOOKS[hook.kind] = hook
    return hook


def unregister(kind: str) -> None:
    """Remove a kind's hook (tests that register a toy kind clean up with this)."""
    del _HOOKS[kind]


def pricing_for(kind: str) -> KindPricing:
    """The hook of ``kind``, or the default that refuses to price it."""
    hook = _HOOKS.get(kind)
    if hook is None and not _BUILTINS_LOADED:
        _load_builtin_kinds()
        hook = _HOOKS.get(kind)
    return _NOT_PRICED if hook is None else hook


_BUILTINS_LOADED = False


def _load_builtin_kinds() -> None:
    # Imported on first use, not at the top: the built-in hooks build on agents.schedule and
    # agents.pricing, which import this module.
    global _BUILTINS_LOADED
    import agents.tasks  # noqa: F401

    _BUILTINS_LOADED = True
