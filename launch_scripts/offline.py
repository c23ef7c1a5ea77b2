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
- a rendezvous: the earliest meeting of the two (:func:`meetpoint.rendezvous`).

A plan is a sequence of steps (a task, its team, its times); every step starts as soon as its team
is free (waiting never helps: every finish time is non-decreasing in the team's ready times).
Times are seconds, distances metres.

The exhaustive search enumerates every assignment of tasks to single robots or pairs and every
order, generated in non-decreasing finish time (each plan once, up to ties), with a branch and
bound whose bound is valid because robots never move faster than their own speed.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

from agents.pricing import Availability, NoBid, quote_pair
from agents.routes import Geometry
from agents.schedule import job_duration, single_job
from launch_scripts.scenario import Scenario
from meetpoint import GeometryError
from protocol.messages import Objective, PushTask, RendezvousTask, VisitTask

Point = tuple[float, float]
ProtocolTask = VisitTask | PushTask | RendezvousTask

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
        self._cache: dict[tuple[object, ...], Step | None] = {}
        self.calls = 0

    def speed_consistent(self) -> bool:
        """True when no push moves faster than the slowest robot (the search's bound needs it)."""
        slowest = min(self.speeds.values())
        return all(
            max(t.solo_speed, t.joint_speed) <= slowest + _EPS
            for t in self.tasks.values()
            if isinstance(t, PushTask)
        )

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
        if not isinstance(task, VisitTask):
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
                ends = tuple(
                    Avail(leg.end_position, leg.finish_time) for _, leg in quote.legs
                )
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

    def options(self, task_id: str, robots: Sequence[str], avails: Sequence[Avail]) -> list[Step]:
        """Every way to do ``task_id`` next: each robot alone, each pair together."""
        out: list[Step] = []
        for i, r in enumerate(robots):
            step = self.single(task_id, r, avails[i])
            if step is not None:
                out.append(step)
        if not isinstance(self.tasks[task_id], VisitTask):
            for i, j in itertools.combinations(range(len(robots)), 2):
                step = self.pair(task_id, robots[i], robots[j], avails[i], avails[j])
                if step is not None:
                    out.append(step)
        return out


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
        elif isinstance(task, RendezvousTask) or (
            isinstance(task, PushTask) and not task.solo_speed
        ):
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
    """The plan minimising ``objective`` over every assignment of tasks to single robots or
    pairs and every order (branch and bound; exact unless ``node_limit`` is hit).

    ``upper_bound`` (s) may be the value of a known plan, to prune from the start.
    """
    timer = timer or TaskTimer(scenario)
    robots = list(scenario.robot_ids)
    index = {r: i for i, r in enumerate(robots)}
    start = initial_avails(scenario)
    tasks, failed = _feasible_tasks(timer, robots, start)
    tight_bound = timer.speed_consistent()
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
        children: list[tuple[float, int, Step]] = []
        bounds: list[float] = []
        for k, task_id in enumerate(remaining):
            options = timer.options(task_id, robots, avails)
            if not options:
                return  # cannot happen for feasible tasks; keeps the search honest
            earliest = min(o.finish_time for o in options)
            bounds.append(max(last, earliest) if tight_bound else last)
            # Steps are generated in non-decreasing finish time: one order per plan.
            children.extend((o.finish_time, k, o) for o in options if o.finish_time >= last - _EPS)
        bound = max(makespan, *bounds) if objective == "makespan" else total + math.fsum(bounds)
        if bound >= best_value - _EPS:
            return
        children.sort(key=lambda c: (c[0], c[1], c[2].team))
        for finish, k, step in children:
            if objective == "makespan" and max(makespan, finish) >= best_value - _EPS:
                break  # sorted by finish: every later child is no better
            if objective == "total-time" and total + finish * len(remaining) >= best_value - _EPS:
                break  # every remaining task finishes at or after this one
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
    rendezvous: the two robots closest to each other).  Ignores time and the objective."""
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
        if isinstance(task, VisitTask | PushTask) and single_job(task, "x", 0.0) is not None:
            target = task.location if isinstance(task, VisitTask) else task.box
            ranked = sorted(robots, key=lambda r: (distance(avails[index[r]].position, target), r))
            for r in ranked:
                step = timer.single(task.id, r, avails[index[r]])
                if step is not None:
                    break
        else:
            if isinstance(task, PushTask):
                box = task.box
                ranked = sorted(robots, key=lambda r: (distance(avails[index[r]].position, box), r))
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
