"""The offline routing reference for visit-only scenarios: OR-Tools' min-max vehicle routing.

What a user picks offline for visit-only work (a multi-depot, open vehicle routing problem): each
robot starts where the scenario puts it, visits its share of the tasks and stops at its last one.
The model, as the routing library's own min-max examples build it:

- one vehicle per robot, starting at the robot's position, ending at a dummy node that every
  place reaches at no cost (open routes: a robot does not come back);
- a time dimension whose per-vehicle transit from place ``i`` to place ``j`` is
  ``service_time(i) + distance(i, j) / speed`` (s), the same timing as the robots' schedules
  (:func:`agents.schedule.job_duration`);
- a *global span cost* on that dimension (the latest route end, since every route starts at 0:
  the makespan) plus the summed transit times as the arc cost (a tie-breaker for idle detours);
- guided local search for a fixed time limit (wall time: on a loaded machine the search gets
  less done), from a parallel-cheapest-insertion first solution (path-cheapest-arc strands most
  tasks on a few robots at a few hundred places, and the search does not undo it in 30 s).

Distances are geodesic (obstacle-avoiding, metres) in the scenario's world, the matrix the market
sees; the solver works on times rounded to milliseconds, and the routes it returns are re-timed
with the agents' own distance function (:class:`agents.routes.Geometry`), so the reference value
is on exactly the market's distances.  ``ortools`` is imported only when a plan is asked for (it is
in the ``bench`` extra, not a core dependency).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from agents.routes import Geometry
from launch_scripts.scenario.schema import Scenario
from meetpoint import World
from protocol.messages import VisitTask

Point = tuple[float, float]

_SCALE = 1000.0
"""Solver time units per second (milliseconds: rounding moves a route end by < 1 ms per stop)."""

_SPAN_WEIGHT = 100
"""Global span cost per solver time unit, against 1 per unit of summed transit (makespan first)."""


class ReferenceError(ValueError):
    """The scenario is not one the routing reference can plan (it names what is wrong)."""


@dataclass(frozen=True)
class RoutingPlan:
    """A reference plan: ``routes`` maps each robot id to its visit ids in order.

    ``makespan`` is the latest finish time and ``total_time`` the sum of the visits' finish times
    (s), both timed with the market's own distances; ``seconds`` is the solver's wall time and
    ``status`` the routing status it ended in.
    """

    routes: dict[str, tuple[str, ...]]
    makespan: float
    total_time: float
    seconds: float
    status: str


def geodesic_matrix(world: World, points: Sequence[Point]) -> npt.NDArray[np.float64]:
    """Geodesic distances (m) between every two of ``points``, ``(n, n)``; ``inf``: unreachable.

    One :meth:`World.reach` and one :meth:`World.sight` per point instead of a shortest-path query
    per pair: the path from ``a`` to ``b`` either is the straight segment, or ends with a straight
    leg from a graph node ``b`` sees, so ``d(a, b) = min_v reach(a)[v] + |v b|`` over those nodes.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n = len(pts)
    nodes = len(world.nodes)
    to_node = np.full((n, nodes), np.inf)
    last_leg = np.full((n, nodes), np.inf)  # |v b| for nodes v that b sees (tangent), else inf
    for i, p in enumerate(pts):
        reach = world.reach((float(p[0]), float(p[1])), f"points[{i}]")
        to_node[i] = reach.to_node
        sight = world.sight((float(p[0]), float(p[1])), f"points[{i}]")
        last_leg[i, sight.visible] = sight.direct
    out = np.empty((n, n))
    for i, p in enumerate(pts):
        if nodes:
            bent = np.min(to_node[i][None, :] + last_leg, axis=1)
        else:
            bent = np.full(n, np.inf)
        straight = np.where(
            world.visible_from((float(p[0]), float(p[1])), pts), np.hypot(*(pts - p).T), np.inf
        )
        out[i] = np.minimum(straight, bent)
        out[i, i] = 0.0
    return out


def _visits(scenario: Scenario) -> list[VisitTask]:
    tasks = scenario.protocol_tasks()
    visits = [t for t in tasks if isinstance(t, VisitTask)]
    if len(visits) != len(tasks):
        kinds = sorted({t.kind for t in tasks if not isinstance(t, VisitTask)})
        raise ReferenceError(
            f"scenario {scenario.name!r}: the routing reference plans visit tasks only, "
            f"it has {', '.join(kinds)} tasks too"
        )
    late = [t.id for t in visits if t.release_at > 0.0]
    if late:
        raise ReferenceError(
            f"scenario {scenario.name!r}: the routing reference needs every task released at 0 s, "
            f"{late[0]!r} has release_at > 0"
        )
    return visits


def route_times(
    scenario: Scenario, routes: Mapping[str, Sequence[str]], geometry: Geometry | None = None
) -> tuple[float, float]:
    """(makespan, total time) in seconds of ``routes`` (robot id -> visit ids in order), timed as
    a robot's schedule times them: walk ``distance / speed``, then stay ``service_time``."""
    geometry = geometry or Geometry(scenario.world)
    visits = {t.id: t for t in _visits(scenario)}
    makespan, finishes = 0.0, []
    for robot in scenario.robots:
        t, here = 0.0, (float(robot.position[0]), float(robot.position[1]))
        for task_id in routes.get(robot.id, ()):
            visit = visits[task_id]
            t += geometry.distance(here, visit.location) / robot.speed + visit.service_time
            here = visit.location
            finishes.append(t)
        makespan = max(makespan, t)
    return makespan, math.fsum(finishes)


def _start_nodes(
    scenario: Scenario, routes: Mapping[str, Sequence[str]], index_of: Mapping[str, int]
) -> list[list[int]]:
    """``routes`` as the solver's node lists, one per robot in scenario order (checked: every
    visit exactly once, only the scenario's robots and visits)."""
    robots = {r.id for r in scenario.robots}
    unknown = sorted(set(routes) - robots)
    if unknown:
        raise ReferenceError(f"scenario {scenario.name!r}: the starting plan names robot {unknown[0]!r}")
    order = [task for robot in scenario.robots for task in routes.get(robot.id, ())]
    if sorted(order) != sorted(index_of):
        missing = sorted(set(index_of) - set(order)) or sorted(t for t in order if order.count(t) > 1)
        extra = sorted(set(order) - set(index_of))
        what = f"names unknown visit {extra[0]!r}" if extra else f"does not hold {missing[0]!r} exactly once"
        raise ReferenceError(f"scenario {scenario.name!r}: the starting plan {what}")
    return [[index_of[t] for t in routes.get(robot.id, ())] for robot in scenario.robots]


def plan_visits(
    scenario: Scenario,
    *,
    time_limit: float = 30.0,
    start_from: Mapping[str, Sequence[str]] | None = None,
) -> RoutingPlan:
    """OR-Tools' min-max routing plan for the visit-only ``scenario`` (module docstring).

    ``time_limit`` (s of wall time) bounds the guided local search.  ``start_from`` (robot id ->
    visit ids in order, every visit once) replaces the first-solution heuristic: the search starts
    from that plan (e.g. the market's), so the result is never worse than it and says how much the
    offline tool can still improve it.  Raises :class:`ReferenceError` for a scenario with other
    tasks, a place no robot can reach, or a ``start_from`` that is not a plan of its visits.
    """
    if not (math.isfinite(time_limit) and time_limit > 0.0):
        raise ReferenceError(f"time_limit must be a positive number of seconds, got {time_limit!r}")
    visits = _visits(scenario)
    index_of = {v.id: i for i, v in enumerate(visits)}
    start_nodes = None if start_from is None else _start_nodes(scenario, start_from, index_of)
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    robots = scenario.robots
    n_tasks, n_robots = len(visits), len(robots)
    places: list[Point] = [v.location for v in visits]
    places += [(float(r.position[0]), float(r.position[1])) for r in robots]
    dist = geodesic_matrix(scenario.world, places)
    for i, visit in enumerate(visits):
        if not np.isfinite(dist[n_tasks:, i]).any():
            raise ReferenceError(f"scenario {scenario.name!r}: no robot can reach task {visit.id!r}")
    dist = np.where(np.isfinite(dist), dist, 1e9)  # separate free regions: never chosen
    service = np.zeros(n_tasks + n_robots + 1)
    service[:n_tasks] = [v.service_time for v in visits]
    dummy = n_tasks + n_robots
    starts = [n_tasks + k for k in range(n_robots)]
    manager = pywrapcp.RoutingIndexManager(n_tasks + n_robots + 1, n_robots, starts, [dummy] * n_robots)
    routing = pywrapcp.RoutingModel(manager)

    transits: list[list[list[int]]] = []
    callbacks: list[int] = []
    for robot in robots:
        steps = np.zeros((n_tasks + n_robots + 1, n_tasks + n_robots + 1))
        steps[:dummy, :dummy] = service[:dummy, None] + dist / robot.speed
        table = np.rint(steps * _SCALE).astype(np.int64)
        # Open routes: stopping costs nothing but the last visit's own service time.
        table[:, dummy] = np.rint(service * _SCALE).astype(np.int64)
        transits.append(table.tolist())
        # A matrix the solver reads itself: a Python callback per arc evaluation is so slow that
        # at a few hundred places the search barely leaves its first solution in 30 s.
        callbacks.append(routing.RegisterTransitMatrix(transits[-1]))
    for k, callback in enumerate(callbacks):
        routing.SetArcCostEvaluatorOfVehicle(callback, k)
    horizon = int(sum(max(row) for row in transits[0])) * 2 + 1
    routing.AddDimensionWithVehicleTransits(callbacks, 0, horizon, True, "time")
    routing.GetDimensionOrDie("time").SetGlobalSpanCostCoefficient(_SPAN_WEIGHT)

    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PARALLEL_CHEAPEST_INSERTION
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(int(time_limit * 1000))
    clock = time.perf_counter()
    if start_nodes is None:
        solution = routing.SolveWithParameters(params)
    else:
        # the solver's routes are of variable indices, not node numbers
        initial = routing.ReadAssignmentFromRoutes(
            [[manager.NodeToIndex(n) for n in route] for route in start_nodes], True
        )
        if initial is None:
            raise ReferenceError(f"scenario {scenario.name!r}: OR-Tools refused the starting plan")
        solution = routing.SolveFromAssignmentWithParameters(initial, params)
    seconds = time.perf_counter() - clock
    status_name = routing_enums_pb2.RoutingSearchStatus.Value.Name(routing.status())
    if solution is None:
        raise ReferenceError(f"scenario {scenario.name!r}: OR-Tools found no plan ({status_name})")
    routes: dict[str, tuple[str, ...]] = {}
    for k, robot in enumerate(robots):
        index = routing.Start(k)
        order: list[str] = []
        while not routing.IsEnd(index):
            node = manager.IndexToNode(index)
            if node < n_tasks:
                order.append(visits[node].id)
            index = solution.Value(routing.NextVar(index))
        routes[robot.id] = tuple(order)
    makespan, total = route_times(scenario, dict(routes))
    return RoutingPlan(
        routes=routes, makespan=makespan, total_time=total, seconds=seconds, status=status_name
    )
