"""Re-ordering the unstarted, flexible part of a robot's schedule (robot-local route improvement).

Insertion builds a schedule one task at a time, so the order of its flexible legs can be far from
the best order of the same tasks.  Only the *tail* after the last anchor moves
(:meth:`agents.schedule.Schedule.anchor`: a started leg or a pair leg with a shared meeting), so
no partner's plan and no departed leg is touched.

The cost of an order is the robot's objective over its legs, lexicographically: ``makespan`` ->
(schedule end, sum of finish times); ``total-time`` -> (sum of finish times, schedule end), in
seconds.  The tail of up to :data:`EXACT_LEGS` legs is ordered exactly (every permutation);
longer tails by local search to a local optimum of two neighbourhoods: *or-opt* (move a run of
1-3 consecutive legs elsewhere) and *2-opt* (reverse a run).  The new order is adopted only if it
is better by more than float noise, so a schedule never gets worse.

Timing is the schedule's own: a flexible leg departs at ``max(previous finish, not_before)`` and
takes :func:`agents.schedule.job_duration` from where the previous leg ended; the adopted legs
are rebuilt with :func:`agents.schedule.build_leg` (shortest paths, the robot's speed).

References: Lin, "Computer solutions of the traveling salesman problem", 1965 (2-opt); Or,
"Traveling salesman-type combinatorial problems", 1976 (or-opt).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

from agents.schedule import Job, Schedule, build_leg, job_duration
from protocol.messages import Objective

EXACT_LEGS = 6
"""Tails up to this many legs are ordered by trying every permutation (720 at most)."""

_MAX_PASSES = 50
_NOISE = 1e-9

Cost = tuple[float, float]


class _Tail:
    """The flexible tail as numbers: departure floor, durations between consecutive jobs."""

    def __init__(self, schedule: Schedule, start: int) -> None:
        jobs = [leg.job for leg in schedule.legs[start:]]
        if start == 0:
            t0, p0 = schedule.origin_time, schedule.origin_position
        else:
            prev = schedule.legs[start - 1]
            t0, p0 = prev.finish_time, prev.end_position
        self.jobs = jobs
        self.t0 = t0
        geo, speed = schedule.geometry, schedule.speed
        from_start = [job_duration(geo, job, speed, p0) for job in jobs]
        ends = [end for _, end in from_start]
        self.first = [seconds for seconds, _ in from_start]
        # after[i][j]: seconds job j takes when it departs from where job i ends
        self.after = [[job_duration(geo, job, speed, end)[0] for job in jobs] for end in ends]
        self.not_before = [job.not_before for job in jobs]

    def cost(self, order: Sequence[int], objective: Objective) -> Cost:
        t = self.t0
        total = 0.0
        prev = -1
        for j in order:
            step = self.first[j] if prev < 0 else self.after[prev][j]
            t = max(t, self.not_before[j]) + step
            total += t
            prev = j
        return (t, total) if objective == "makespan" else (total, t)

    def cost_within(self, order: Sequence[int], objective: Objective, limit: float) -> Cost | None:
        """:meth:`cost` of ``order``, or ``None`` once its first component is certain to come out
        above ``limit`` (s): the same sums in the same order, stopped early.  Every job takes
        >= 0 s, so the clock never goes back, and the sum of finish times never falls once the
        clock is >= 0."""
        t = self.t0
        total = 0.0
        prev = -1
        first, after, not_before = self.first, self.after, self.not_before
        makespan = objective == "makespan"
        for j in order:
            t = max(t, not_before[j]) + (first[j] if prev < 0 else after[prev][j])
            total += t
            prev = j
            if (t > limit) if makespan else (total > limit and t >= 0.0):
                return None
        return (t, total) if makespan else (total, t)


def improve_route(schedule: Schedule, objective: Objective, now: float) -> bool:
    """Re-order the flexible tail of ``schedule`` (legs not departed by ``now``, s) for
    ``objective``; returns whether the schedule changed (it never gets worse)."""
    start = schedule.anchor(now) + 1
    if len(schedule.legs) - start < 2:
        return False
    tail = _Tail(schedule, start)
    n = len(tail.jobs)
    identity = list(range(n))
    current = tail.cost(identity, objective)
    if n <= EXACT_LEGS:
        order = _best_permutation(tail, identity, objective)
    else:
        order = _local_search(tail, identity, objective)
    if not _better(tail.cost(order, objective), current):
        return False
    _adopt(schedule, start, [tail.jobs[i] for i in order])
    return True


def _better(a: Cost, b: Cost) -> bool:
    return a[0] < b[0] - _NOISE or (a[0] <= b[0] + _NOISE and a[1] < b[1] - _NOISE)


def _best_permutation(tail: _Tail, identity: list[int], objective: Objective) -> list[int]:
    """The first order of least cost in :func:`itertools.permutations` order (what ``min``
    by cost gives): an order whose cost is certain to exceed the best so far is not summed out."""
    orders = itertools.permutations(identity)
    best = next(orders)
    least = tail.cost(best, objective)
    for order in orders:
        cost = tail.cost_within(order, objective, least[0])
        if cost is not None and cost < least:
            best, least = order, cost
    return list(best)


def _local_search(tail: _Tail, order: list[int], objective: Objective) -> list[int]:
    best = tail.cost(order, objective)
    n = len(order)
    for _ in range(_MAX_PASSES):
        improved = False
        # or-opt: move a run of 1-3 legs to another place
        for length in (1, 2, 3):
            for i in range(n - length + 1):
                run = order[i : i + length]
                rest = order[:i] + order[i + length :]
                for k in range(len(rest) + 1):
                    if k == i:
                        continue
                    candidate = rest[:k] + run + rest[k:]
                    cost = tail.cost_within(candidate, objective, best[0] + _NOISE)
                    if cost is not None and _better(cost, best):
                        order, best, improved = candidate, cost, True
                        break
                if improved:
                    break
            if improved:
                break
        if improved:
            continue
        # 2-opt: reverse a run
        for i in range(n - 1):
            for k in range(i + 2, n + 1):
                candidate = order[:i] + order[i:k][::-1] + order[k:]
                cost = tail.cost_within(candidate, objective, best[0] + _NOISE)
                if cost is not None and _better(cost, best):
                    order, best, improved = candidate, cost, True
                    break
            if improved:
                break
        if not improved:
            return order
    return order


def _adopt(schedule: Schedule, start: int, jobs: list[Job]) -> None:
    """Rebuild the legs from ``start`` in the order of ``jobs``."""
    if start == 0:
        t, here = schedule.origin_time, schedule.origin_position
    else:
        prev = schedule.legs[start - 1]
        t, here = prev.finish_time, prev.end_position
    legs = []
    for job in jobs:
        leg = build_leg(schedule.geometry, job, schedule.speed, t, here)
        legs.append(leg)
        t, here = leg.finish_time, leg.end_position
    schedule.legs[start:] = legs
    schedule.version += 1
