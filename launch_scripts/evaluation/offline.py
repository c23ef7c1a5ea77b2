"""Offline planners the market is measured against: the exhaustive optimum and a greedy
nearest-robot baseline.

Both see every task up front and plan in the same physical model as the robots' schedules
(:mod:`agents.schedule`, pairs priced by the agents' own :mod:`agents.pricing`, so through
:mod:`meetpoint` exactly as the robots price their bids):

- a robot does its tasks one after another; a task's work starts no earlier than its
  ``release_at`` (a task is unknown before it is released);
- a visit: walk there at the robot's speed, stay ``service_time``;
- a push alone: walk to the box, push it along the shortest path at ``solo_speed``;
- a push by a pair: the *pusher* walks to the box and pushes it alone towards the meeting point,
  the *helper* walks there; both then push at ``joint_speed`` to the goal
  (:func:`meetpoint.box_push`, both orders tried);
- a rendezvous: the earliest meeting of the two (:func:`meetpoint.rendezvous`);
- a team of three or more (:mod:`agents.coalition`, the robots' own team pricing): a gathering at
  the exact earliest point (:func:`meetpoint.gather`); a heavy box: the team gathers at the box
  and pushes at its size's speed.

A plan is a sequence of steps (a task, its team, its times); every step starts as soon as its team
is free (waiting never helps: every finish time is non-decreasing in the team's ready times).
Times are seconds, distances metres.

The exhaustive search enumerates every assignment of tasks to single robots, pairs or larger
teams (every subset of the robots of an allowed size) and every order, generated in
non-decreasing finish time (each plan once, up to ties), with a branch and
bound whose bound is valid because robots never move faster than their own speed.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

from agents.coalition import coalition_sizes, quote_team
from agents.pricing import Availability, NoBid, quote_pair
from agents.routes import Geometry
from agents.schedule import job_duration, single_job
from launch_scripts.evaluation.tasks.hook import OfflineHook, Start, hook_for
from launch_scripts.scenario.schema import Scenario
from meetpoint import GeometryError
from protocol.messages import Objective
from protocol.tasks import WireTask

Point = tuple[float, float]
ProtocolTask = WireTask

_EPS = 1e-9


@dataclass(frozen=True, slots=True)
class Avail:
    """Where a robot is free (m) and from when (s)."""

    position: Point
    time: float


@dataclass(frozen=True, slots=True)
class Step:
    """One task of a plan: ``team`` (robot ids, the pusher first), its departure ``start_time``,
    ``finish_time`` (s), where each team member is free afterwards (``ends``), and the pair's
    ``meet_point`` (m)."""

    task_id: str
    team: tuple[str, ...]
    start_time: float
    finish_time: float
    ends: tuple[Avail, ...]
    meet_point: Point | None = None


@dataclass(frozen=True)
class OfflinePlan:
    """A complete plan: ``steps`` in the order they were planned; ``failed`` maps the tasks no
    team can do to the reason; ``exact`` is False when a search stopped at its node limit."""

    method: str
    objective: Objective
    steps: tuple[Step, ...]
    failed: dict[str, str] = field(default_factory=dict)
    exact: bool = True
    stats: dict[str, float] = field(default_factory=dict)

    @property
    def makespan(self) -> float:
        """Latest finish time (s) of a planned task (0 with none)."""
        return max((s.finish_time for s in self.steps), default=0.0)

    @property
    def total_time(self) -> float:
        """Sum of the planned tasks' finish times (s)."""
        return math.fsum(s.finish_time for s in self.steps)

    def value(self, objective: Objective | None = None) -> float:
        objective = objective or self.objective
        return self.makespan if objective == "makespan" else self.total_time


class TaskTimer:
    """Times one task for a single robot or a pair, from their availabilities.

    Results are memoised: the searches ask for the same (task, team, availabilities) often.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.world = scenario.world
        self.geometry = Geometry(self.world)
        self.speeds = {r.id: r.speed for r in scenario.robots}
        self.tasks: dict[str, ProtocolTask] = {t.id: t.to_task() for t in scenario.tasks}
        self.hooks: dict[str, OfflineHook] = {}
        for task in self.tasks.values():
            hook = hook_for(task.kind)
            if hook is None:
                raise ValueError(
                    f"{scenario.source}: task {task.id!r}: the offline optimum has no hook for "
                    f"task kind {task.kind!r} (launch_scripts/evaluation/tasks)"
                )
            self.hooks[task.id] = hook
        self._cache: dict[tuple[object, ...], Step | None] = {}
        self.calls = 0

    def speed_consistent(self) -> bool:
        """True when no push moves faster than the slowest robot (the search's bound needs it)."""
        slowest = min(self.speeds.values())
        return all(self.hooks[t.id].fastest_object_speed(t) <= slowest + _EPS for t in self.tasks.values())

    def single(self, task_id: str, robot: str, avail: Avail) -> Step | None:
        """``robot`` does ``task_id`` alone from ``avail``; ``None`` if it cannot."""
        key = (task_id, robot, avail)
        if key in self._cache:
            return self._cache[key]
        task = self.tasks[task_id]
        step: Step | None = None
        job = single_job(task, robot, not_before=task.release_at)
        if job is not None:
            start = max(avail.time, task.release_at)
            try:
                duration, end = job_duration(self.geometry, job, self.speeds[robot], avail.position)
            except GeometryError:
                duration = math.inf
            if math.isfinite(duration):
                finish = start + duration
                step = Step(task_id, (robot,), start, finish, (Avail(end, finish),))
        self.calls += 1
        self._cache[key] = step
        return step

    def pair(self, task_id: str, a: str, b: str, avail_a: Avail, avail_b: Avail) -> Step | None:
        """``a`` and ``b`` do ``task_id`` together (:func:`agents.pricing.quote_pair`, both push
        orders); ``None`` if they cannot, or a push is no faster with the team than alone."""
        key = (task_id, a, b, avail_a, avail_b)
        if key in self._cache:
            return self._cache[key]
        task = self.tasks[task_id]
        step: Step | None = None
        if 2 in task.team_sizes():
            first, second = (
                Availability(
                    robot=rid,
                    position=av.position,
                    speed=self.speeds[rid],
                    ready_at=max(av.time, task.release_at),
                )
                for rid, av in ((a, avail_a), (b, avail_b))
            )
            try:
                quote = quote_pair(self.geometry, task, first, second, "makespan")
            except (NoBid, GeometryError):
                quote = None
            if quote is not None:
                ends = tuple(Avail(leg.end_position, leg.finish_time) for _, leg in quote.legs)
                step = Step(
                    task_id,
                    tuple(rid for rid, _ in quote.legs),
                    quote.plan.start_time,
                    quote.finish_time,
                    ends,
                    quote.plan.meet_point,
                )
        self.calls += 1
        self._cache[key] = step
        return step

    def team(self, task_id: str, members: tuple[str, ...], avails: tuple[Avail, ...]) -> Step | None:
        """``members`` (three or more) do ``task_id`` together (:func:`agents.coalition.quote_team`);
        ``None`` if they cannot.  The plan does not depend on the members' order."""
        key = (task_id, members, avails)
        if key in self._cache:
            return self._cache[key]
        task = self.tasks[task_id]
        step: Step | None = None
        if len(members) in task.team_sizes():
            team = tuple(
                Availability(
                    robot=rid,
                    position=av.position,
                    speed=self.speeds[rid],
                    ready_at=max(av.time, task.release_at),
                )
                for rid, av in zip(members, avails, strict=True)
            )
            try:
                quote = quote_team(self.geometry, task, team)
            except (NoBid, GeometryError):
                quote = None
            if quote is not None:
                ends = tuple(Avail(leg.end_position, leg.finish_time) for _, leg in quote.legs)
                step = Step(
                    task_id,
                    tuple(rid for rid, _ in quote.legs),
                    quote.plan.start_time,
                    quote.finish_time,
                    ends,
                    quote.plan.meet_point,
                )
        self.calls += 1
        self._cache[key] = step
        return step

    def teams(self, task_id: str, robots: Sequence[str], avails: Sequence[Avail]) -> list[Step]:
        """Every team of three or more that can do ``task_id`` next (each subset of ``robots``)."""
        out: list[Step] = []
        for size in coalition_sizes(self.tasks[task_id]):
            for chosen in itertools.combinations(range(len(robots)), size):
                step = self.team(task_id, tuple(robots[i] for i in chosen), tuple(avails[i] for i in chosen))
                if step is not None:
                    out.append(step)
        return out

    def pair_lower_bound(self, task_id: str, a: str, b: str, avail_a: Avail, avail_b: Avail) -> float:
        """A cheap lower bound (s) on :meth:`pair`'s finish time (``inf``: no pair plan).

        The kind's hook gives it (``evaluation/tasks``).
        """
        task = self.tasks[task_id]
        sa, sb = max(avail_a.time, task.release_at), max(avail_b.time, task.release_at)
        first = Start(sa, avail_a.position, self.speeds[a])
        second = Start(sb, avail_b.position, self.speeds[b])
        try:
            return self.hooks[task_id].pair_lower_bound(self.geometry, task, first, second)
        except GeometryError:
            return math.inf

    def options(self, task_id: str, robots: Sequence[str], avails: Sequence[Avail]) -> list[Step]:
        """Every way to do ``task_id`` next: each robot alone, each pair together."""
        out: list[Step] = []
        for i, r in enumerate(robots):
            step = self.single(task_id, r, avails[i])
            if step is not None:
                out.append(step)
        if 2 in self.tasks[task_id].team_sizes():
            for i, j in itertools.combinations(range(len(robots)), 2):
                step = self.pair(task_id, robots[i], robots[j], avails[i], avails[j])
                if step is not None:
                    out.append(step)
        out += self.teams(task_id, robots, avails)
        return out


class _WorkBound:
    """A makespan lower bound from the work left: robot-seconds no plan can avoid.

    Each remaining task needs a robot to get to it from somewhere (its current place, or the end
    of another remaining task) at no more than the fastest speed, plus its own work: the service
    time of a visit; for a push, moving the box ``carry`` metres costs at least
    ``carry * min(1 / solo, 2 / joint)`` robot-seconds (alone, or two robots at once).  Robot
    ``r`` can give at most ``M - ready_r`` seconds before time ``M``, so the makespan ``M`` is at
    least the smallest value with ``sum_r max(0, M - ready_r) >= work`` (water filling).
    Valid under the same condition as the search's other bound (no push faster than a robot).
    """

    def __init__(self, timer: TaskTimer, robots: Sequence[str]) -> None:
        self.timer = timer
        self.top_speed = max(timer.speeds[r] for r in robots)
        self.own: dict[str, float] = {}
        self.start: dict[str, Point | None] = {}
        self.end: dict[str, Point | None] = {}
        for task_id, task in timer.tasks.items():
            own, start, end = timer.hooks[task_id].work(timer.geometry, task)
            self.own[task_id], self.start[task_id], self.end[task_id] = own, start, end

    def _distance(self, a: Point, b: Point) -> float:
        try:
            return self.timer.geometry.distance(a, b)
        except GeometryError:
            return math.inf

    def makespan_bound(self, avails: Sequence[Avail], remaining: Sequence[str]) -> float:
        work = 0.0
        open_ends = any(self.end[t] is None for t in remaining)
        for t in remaining:
            work += self.own[t]
            target = self.start[t]
            if target is None or open_ends:
                continue
            sources = [a.position for a in avails]
            sources += [e for u in remaining if u != t and (e := self.end[u]) is not None]
            work += min(self._distance(p, target) for p in sources) / self.top_speed
        if work <= 0.0 or not math.isfinite(work):
            return 0.0
        ready = sorted(a.time for a in avails)
        # Water filling: raise M past the ready times until the robots can absorb the work.
        filled = 0.0
        for k in range(len(ready)):
            nxt = ready[k + 1] if k + 1 < len(ready) else math.inf
            capacity = (nxt - ready[k]) * (k + 1)
            if filled + capacity >= work:
                return ready[k] + (work - filled) / (k + 1) - _EPS
            filled += capacity
        return 0.0  # pragma: no cover - the last capacity is infinite


def initial_avails(scenario: Scenario) -> list[Avail]:
    return [Avail((float(r.position[0]), float(r.position[1])), 0.0) for r in scenario.robots]


def _apply(step: Step, index: dict[str, int], avails: list[Avail]) -> list[Avail]:
    new = list(avails)
    for rid, end in zip(step.team, step.ends, strict=True):
        new[index[rid]] = end
    return new


def _feasible_tasks(
    timer: TaskTimer, robots: Sequence[str], avails: Sequence[Avail]
) -> tuple[list[str], dict[str, str]]:
    """Tasks some team can do (in file order), and the others with their reason."""
    ok: list[str] = []
    failed: dict[str, str] = {}
    for task_id, task in timer.tasks.items():
        if timer.options(task_id, robots, avails):
            ok.append(task_id)
        elif 1 not in task.team_sizes():
            failed[task_id] = "no pair of robots can do it"
        else:
            failed[task_id] = "no robot can reach it"
    return ok, failed


# ----------------------------------------------------------------------------- exhaustive


def exhaustive_optimum(
    scenario: Scenario,
    objective: Objective = "makespan",
    *,
    timer: TaskTimer | None = None,
    upper_bound: float = math.inf,
    node_limit: int = 2_000_000,
) -> OfflinePlan:
    """The plan minimising ``objective`` over every assignment of tasks to single robots, pairs or
    larger teams and every order (branch and bound; exact unless ``node_limit`` is hit).

    ``upper_bound`` (s) may be the value of a known plan, to prune from the start.
    """
    timer = timer or TaskTimer(scenario)
    robots = list(scenario.robot_ids)
    index = {r: i for i, r in enumerate(robots)}
    start = initial_avails(scenario)
    tasks, failed = _feasible_tasks(timer, robots, start)
    tight_bound = timer.speed_consistent()
    pair_tasks = {t: 2 in timer.tasks[t].team_sizes() for t in tasks}
    work = _WorkBound(timer, robots)
    clock = time.perf_counter()

    greedy = greedy_nearest(scenario, objective, timer=timer)
    best_value = upper_bound
    best_steps: tuple[Step, ...] | None = None
    if not greedy.failed.keys() - failed.keys() and greedy.value() < best_value:
        best_value, best_steps = greedy.value(), greedy.steps
    nodes = 0
    exact = True

    def search(
        avails: list[Avail],
        remaining: tuple[str, ...],
        last: float,
        makespan: float,
        total: float,
        steps: tuple[Step, ...],
    ) -> None:
        nonlocal best_value, best_steps, nodes, exact
        nodes += 1
        if nodes > node_limit:
            exact = False
            return
        if not remaining:
            value = makespan if objective == "makespan" else total
            if value < best_value - _EPS or best_steps is None:
                best_value, best_steps = value, steps
            return
        # Children: (lower bound on finish, task position, team, exact step if known).  Single
        # steps are cheap and exact; pair steps are priced only when the search reaches them.
        children: list[tuple[float, int, tuple[str, ...], Step | None]] = []
        bounds: list[float] = []
        for k, task_id in enumerate(remaining):
            earliest = math.inf
            alone = [math.inf] * len(robots)
            for i, r in enumerate(robots):
                step = timer.single(task_id, r, avails[i])
                if step is not None:
                    alone[i] = step.finish_time
                    earliest = min(earliest, step.finish_time)
                    children.append((step.finish_time, k, step.team, step))
            if pair_tasks[task_id]:
                for i, j in itertools.combinations(range(len(robots)), 2):
                    a, b = robots[i], robots[j]
                    low = timer.pair_lower_bound(task_id, a, b, avails[i], avails[j])
                    if not math.isfinite(low):
                        continue
                    earliest = min(earliest, low)
                    # A pair push is only planned when it beats both pushing alone, so a pair
                    # whose members would finish alone before ``last`` would too: out of order.
                    if min(alone[i], alone[j]) < last - _EPS:
                        continue
                    children.append((low, k, (a, b), None))
            for step in timer.teams(task_id, robots, avails):  # teams of three or more: exact
                earliest = min(earliest, step.finish_time)
                children.append((step.finish_time, k, step.team, step))
            if not math.isfinite(earliest):
                return  # cannot happen for feasible tasks; keeps the search honest
            bounds.append(max(last, earliest) if tight_bound else last)
        if objective == "makespan":
            bound = max(makespan, *bounds)
            if tight_bound and bound < best_value - _EPS:
                bound = max(bound, work.makespan_bound(avails, remaining))
        else:
            bound = total + math.fsum(bounds)
        if bound >= best_value - _EPS:
            return
        children.sort(key=lambda c: (c[0], c[1], c[2]))
        for low, k, team, known in children:
            if objective == "makespan" and max(makespan, low) >= best_value - _EPS:
                break  # sorted by lower bound: every later child is no better
            if objective == "total-time" and total + low * len(remaining) >= best_value - _EPS:
                break  # every remaining task finishes at or after this one
            step = known
            if step is None:
                i, j = index[team[0]], index[team[1]]
                step = timer.pair(remaining[k], team[0], team[1], avails[i], avails[j])
                if step is None:
                    continue
            finish = step.finish_time
            if finish < last - _EPS:
                continue  # steps are generated in non-decreasing finish time: one order per plan
            if objective == "makespan" and max(makespan, finish) >= best_value - _EPS:
                continue
            if objective == "total-time" and total + finish * len(remaining) >= best_value - _EPS:
                continue
            search(
                _apply(step, index, avails),
                remaining[:k] + remaining[k + 1 :],
                finish,
                max(makespan, finish),
                total + finish,
                (*steps, step),
            )

    search(start, tuple(tasks), 0.0, 0.0, 0.0, ())
    steps = best_steps if best_steps is not None else ()
    return OfflinePlan(
        method="optimum",
        objective=objective,
        steps=steps,
        failed=failed,
        exact=exact,
        stats={
            "nodes": nodes,
            "pricings": timer.calls,
            "seconds": time.perf_counter() - clock,
        },
    )


# ----------------------------------------------------------------------------- greedy


def greedy_nearest(
    scenario: Scenario, objective: Objective = "makespan", *, timer: TaskTimer | None = None
) -> OfflinePlan:
    """Each task in release order goes to the nearest robot (geodesic distance from where it will
    be free), or to the nearest two for tasks that need a pair (a box one robot cannot move, a
    rendezvous: the two robots closest to each other), or the nearest ``k`` for a task that
    needs a team of ``k >= 3`` (the ``k`` robots closest to each other for a gathering).
    Ignores time and the objective."""
    timer = timer or TaskTimer(scenario)
    robots = list(scenario.robot_ids)
    index = {r: i for i, r in enumerate(robots)}
    avails = initial_avails(scenario)
    geo = timer.geometry
    steps: list[Step] = []
    failed: dict[str, str] = {}
    order = sorted(range(len(scenario.tasks)), key=lambda i: (scenario.tasks[i].release_at, i))

    def distance(a: Point, b: Point) -> float:
        try:
            return geo.distance(a, b)
        except GeometryError:
            return math.inf

    for i in order:
        task = timer.tasks[scenario.tasks[i].id]
        step: Step | None = None
        target = timer.hooks[task.id].greedy_target(task)
        if target is not None and single_job(task, "x", 0.0) is not None:
            ranked = sorted(robots, key=lambda r: (distance(avails[index[r]].position, target), r))
            for r in ranked:
                step = timer.single(task.id, r, avails[index[r]])
                if step is not None:
                    break
        elif coalition_sizes(task) and 2 not in task.team_sizes():
            size = coalition_sizes(task)[0]
            if target is not None:  # the nearest robots to the target
                ranked = sorted(robots, key=lambda r: (distance(avails[index[r]].position, target), r))
                teams = [tuple(ranked[:size])]
            else:  # the robots closest to each other
                teams = sorted(
                    itertools.combinations(robots, size),
                    key=lambda c: (
                        sum(
                            distance(avails[index[a]].position, avails[index[b]].position)
                            for a, b in itertools.combinations(c, 2)
                        ),
                        c,
                    ),
                )
            for members in teams:
                step = timer.team(task.id, members, tuple(avails[index[r]] for r in members))
                if step is not None:
                    break
        else:
            if target is not None:
                ranked = sorted(robots, key=lambda r: (distance(avails[index[r]].position, target), r))
                pairs = list(itertools.combinations(ranked, 2))  # the nearest two first
            else:
                pairs = sorted(
                    itertools.combinations(robots, 2),
                    key=lambda p: (
                        distance(avails[index[p[0]]].position, avails[index[p[1]]].position),
                        p,
                    ),
                )
            for a, b in pairs:
                step = timer.pair(task.id, a, b, avails[index[a]], avails[index[b]])
                if step is not None:
                    break
        if step is None:
            failed[task.id] = "no robot or pair can do it"
            continue
        steps.append(step)
        avails = _apply(step, index, avails)
    return OfflinePlan(method="greedy", objective=objective, steps=tuple(steps), failed=failed)
