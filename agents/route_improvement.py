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

from collections.abc import Sequence

from agents.schedule import Job, Schedule, build_leg
from protocol.messages import Objective

EXACT_LEGS = 6
"""Tails up to this many legs are ordered by trying every permutation (720 at most)."""

_MAX_PASSES = 50
_NOISE = 1e-9

Cost = tuple[float, float]
State = tuple[float, float, int]
"""A partly summed order: the clock (s), the sum of finish times (s), the last job (-1: none)."""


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
        # the schedule's memo of job_duration: the same values, shared with its insertions
        duration = schedule._duration
        from_start = [duration(job, p0) for job in jobs]
        ends = [end for _, end in from_start]
        self.first = [seconds for seconds, _ in from_start]
        # after[i][j]: seconds job j takes when it departs from where job i ends
        self.after = [[duration(job, end)[0] for job in jobs] for end in ends]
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

    def extend(self, state: State, order: Sequence[int], makespan: bool, limit: float) -> State | None:
        """The clock, the sum of finish times and the last job after ``order`` follows the
        jobs summed into ``state`` (``(t0, 0.0, -1)``: none yet), or ``None`` once the first
        component of the cost is certainly above ``limit`` (s), as :meth:`cost_within` tells.
        Summing a prefix once for every order that shares it adds the same numbers in the same
        order: the same bits."""
        t, total, prev = state
        first, after, not_before = self.first, self.after, self.not_before
        for j in order:
            floor = not_before[j]
            if floor > t:  # max(t, floor), without the call: t unless the floor is later
                t = floor
            t += first[j] if prev < 0 else after[prev][j]
            total += t
            prev = j
            if (t > limit) if makespan else (total > limit and t >= 0.0):
                return None
        return t, total, prev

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
    by cost gives), found depth first in that order: each prefix is summed once for every order
    that starts with it (the same sums in the same order), and a prefix whose cost is certain to
    exceed the best so far is not extended (every order that starts with it would be stopped)."""
    makespan = objective == "makespan"
    first, after, not_before = tail.first, tail.after, tail.not_before
    n = len(identity)
    best = list(identity)
    least = tail.cost(best, objective)
    order = list(identity)
    used = [False] * n

    def down(depth: int, t0: float, total0: float, prev: int) -> None:
        nonlocal best, least
        for j in range(n):
            if used[j]:
                continue
            floor = not_before[j]
            t = floor if floor > t0 else t0
            t += first[j] if prev < 0 else after[prev][j]
            total = total0 + t
            limit = least[0]
            if (t > limit) if makespan else (total > limit and t >= 0.0):
                continue  # stopped: so is every order that starts this way
            order[depth] = j
            if depth == n - 1:
                cost = (t, total) if makespan else (total, t)
                if cost < least:
                    best, least = order.copy(), cost
            else:
                used[j] = True
                down(depth + 1, t, total, j)
                used[j] = False

    down(0, tail.t0, 0.0, -1)
    return best


def _local_search(tail: _Tail, order: list[int], objective: Objective) -> list[int]:
    """Or-opt and 2-opt moves, the first improving one of each pass taken, to a local optimum
    (or :data:`_MAX_PASSES`).  Each candidate's cost is :meth:`_Tail.cost_within`'s, but the
    prefix candidates share (what stays in place before the moved or reversed run) is summed once
    (:meth:`_Tail.extend`: the same bits), and once that prefix alone is stopped so is every
    later candidate that extends it."""
    best = tail.cost(order, objective)
    makespan = objective == "makespan"
    for _ in range(_MAX_PASSES):
        limit = best[0] + _NOISE
        moved = _or_opt(tail, order, best, makespan, limit)
        if moved is None:
            moved = _two_opt(tail, order, best, makespan, limit)
        if moved is None:
            return order
        order, best = moved
    return order


def _finished(state: State | None, makespan: bool) -> Cost | None:
    if state is None:
        return None
    t, total, _ = state
    return (t, total) if makespan else (total, t)


def _or_opt(
    tail: _Tail, order: list[int], best: Cost, makespan: bool, limit: float
) -> tuple[list[int], Cost] | None:
    """The first improving move of a run of 1-3 legs to another place, or ``None``."""
    n = len(order)
    start: State = (tail.t0, 0.0, -1)
    for length in (1, 2, 3):
        for i in range(n - length + 1):
            run = order[i : i + length]
            rest = order[:i] + order[i + length :]
            prefix = start  # rest[:k] summed
            for k in range(len(rest) + 1):
                if k:
                    grown = tail.extend(prefix, rest[k - 1 : k], makespan, limit)
                    if grown is None:
                        break
                    prefix = grown
                if k == i:
                    continue
                moved = tail.extend(prefix, run, makespan, limit)
                cost = _finished(
                    None if moved is None else tail.extend(moved, rest[k:], makespan, limit), makespan
                )
                if cost is not None and _better(cost, best):
                    return rest[:k] + run + rest[k:], cost
    return None


def _two_opt(
    tail: _Tail, order: list[int], best: Cost, makespan: bool, limit: float
) -> tuple[list[int], Cost] | None:
    """The first improving reversal of a run of legs, or ``None``."""
    n = len(order)
    prefix: State = (tail.t0, 0.0, -1)  # order[:i] summed
    for i in range(n - 1):
        if i:
            grown = tail.extend(prefix, order[i - 1 : i], makespan, limit)
            if grown is None:
                return None
            prefix = grown
        for k in range(i + 2, n + 1):
            changed = order[i:k][::-1] + order[k:]
            cost = _finished(tail.extend(prefix, changed, makespan, limit), makespan)
            if cost is not None and _better(cost, best):
                return order[:i] + changed, cost
    return None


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
