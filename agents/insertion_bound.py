"""A cheap lower bound of a robot's schedule end after taking on a visit, for trade quotes.

A trade call under ``makespan`` may carry ``TradeCall.insert_cap``: no quote of a value above it
can make a move (:mod:`auctioneer.trading`).  A robot then prices only the tasks whose bound
from :class:`MakespanBound` is at most the cap, and states the least bound of the rest as its
``TradeQuote.floor``.

Why it is a lower bound of :meth:`Schedule.best_insertion`'s makespan, at every position ``i``
it may choose (after the insertion anchor), over triangle-inequality (shortest-path) distances,
for a robot that never moves faster than ``speed``:

- the legs before ``i`` do not change; the previous one ends at ``t0`` at ``p`` (or the
  schedule's origin);
- the visit departs no earlier than ``max(t0, not_before)`` and takes at least the straight line
  to its location ``L`` at ``speed``, plus its service time: it ends at ``T >= max(t0,
  not_before) + |p L| / speed + service``;
- the leg ``i`` after it (if any) now departs from ``L``, no earlier than ``T``: if it is a
  visit, it takes at least ``|L l_i| / speed + its service``; any leg takes at least 0 s;
- every later leg ``k`` departs where leg ``k - 1`` ends, as before, so it takes the same
  ``d_k`` seconds as now (``finish_k - max(finish_{k - 1}, not_before_k)``), and departs no
  earlier than leg ``k - 1`` finishes: the end is at least the finish of leg ``i`` plus the sum
  of those ``d_k``;
- if a pair leg is at or after ``i``, its meeting does not move and the end stays where it is
  (the position may also be infeasible): the bound there is the end now;
- and the end never comes earlier than now (an insertion delays no leg over such distances).

The bound is the least over the positions, less a relative and absolute ``1e-9`` for the
rounding of path lengths and of the sums.  Tasks of other kinds have no bound (``-inf``).

A trade call bounds every task it does not hold, and only a few bounds are needed to the bit:
:meth:`MakespanBound.screen` estimates all of them at once (numpy, whose ``hypot`` may differ from
:func:`math.hypot` in the last bit) and computes :meth:`MakespanBound.of` only where the estimate
is too close to the cap to decide, or may be the least of those above it (the floor).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from agents.schedule import Job, Schedule, Task
from protocol.tasks.visit import VisitTask

_ROUNDING = 1e-9
"""Relative (and absolute, s) slack taken off the bound: a path's length, summed segment by
segment, may round below the straight line, and the re-timing adds in another order."""

_ESTIMATE_SLACK = 1e-9
"""Relative (and absolute, s) distance between an estimate of :meth:`MakespanBound.screen` and the
bound beyond which the estimate decides: the two differ by a few units in the last place."""


class MakespanBound:
    """Lower bounds (s) of the schedule end after inserting one visit, for one schedule at ``now``.

    What every task shares (the positions, their departures, the tail durations) is read once
    from the schedule; :meth:`of` then costs two straight lines per position.
    """

    def __init__(self, schedule: Schedule, now: float) -> None:
        legs = schedule.legs
        n = len(legs)
        self.speed = schedule.speed
        self.end = schedule.end_time
        finish = [leg.finish_time for leg in legs]
        # tail[k]: the seconds legs k+1 .. n-1 take after leg k finishes, at least (None: a pair
        # leg at or after k, where nothing from there on moves)
        tail: list[float | None] = [None] * (n + 1)
        tail[n - 1 if n else 0] = 0.0 if n and not legs[-1].job.is_pair else None
        for k in range(n - 2, -1, -1):
            after = tail[k + 1]
            nxt = legs[k + 1]
            if after is None or legs[k].job.is_pair or nxt.job.is_pair:
                tail[k] = None
            else:
                tail[k] = after + (finish[k + 1] - max(finish[k], nxt.job.not_before))
        self.positions: list[tuple[float, float, float, float, tuple[float, float, float] | None]] = []
        """Per position: the previous leg's end (s, x, y), the tail after the leg the new one
        goes before, and that leg's place and service if it is a visit (None otherwise)."""
        self.pinned = False
        """A position with a pair leg at or after it: the bound is the end now."""
        self._arrays: tuple[npt.NDArray[np.float64], ...] | None = None
        for i in schedule.insertion_positions(now):
            if i == 0:
                t0, (x, y) = schedule.origin_time, schedule.origin_position
            else:
                t0, (x, y) = finish[i - 1], legs[i - 1].end_position
            if i == n:
                self.positions.append((t0, x, y, 0.0, None))
                continue
            leg, tail_i = legs[i], tail[i]
            if leg.job.is_pair or tail_i is None:
                self.pinned = True
                continue
            task = leg.job.task
            visit = (*task.location, task.service_time) if isinstance(task, VisitTask) else None
            self.positions.append((t0, x, y, tail_i, visit))

    def of(self, job: Job) -> float:
        """A lower bound (s) of the schedule end after the best insertion of ``job`` (``-inf``
        if it is not a flexible visit)."""
        return -math.inf if job.is_pair else self.of_task(job.task, job.not_before)

    def of_task(self, task: Task, not_before: float) -> float:
        """:meth:`of` the job of doing ``task`` alone, departing no earlier than ``not_before``
        (s; :func:`agents.schedule.single_job`'s ``not_before``)."""
        if self.pinned or not isinstance(task, VisitTask):
            return -math.inf
        lx, ly = task.location
        service, speed, floor = task.service_time, self.speed, not_before
        least = math.inf
        for t0, x, y, tail, nxt in self.positions:
            t = max(t0, floor) + math.hypot(lx - x, ly - y) / speed + service
            if nxt is not None:
                nx, ny, next_service = nxt
                t += math.hypot(nx - lx, ny - ly) / speed + next_service
            t += tail
            if t < least:
                least = t
        bound = max(least, self.end)
        return bound * (1.0 - _ROUNDING) - _ROUNDING

    def screen(self, jobs: Sequence[Job], cap: float, exact: bool = False) -> list[float | None]:
        """Per job: ``None`` if :meth:`of` is at most ``cap``, else a number above ``cap`` that is
        :meth:`of` itself where it may be the least of them (every one with ``exact``) and
        otherwise larger than that least: the least of the numbers is the least bound above the
        cap, to the bit."""
        if any(job.is_pair for job in jobs):
            bounds = [self.of(job) for job in jobs]
            return [None if bound <= cap else bound for bound in bounds]
        return self.screen_tasks([job.task for job in jobs], [job.not_before for job in jobs], cap, exact)

    def screen_tasks(
        self, tasks: Sequence[Task], not_before: Sequence[float], cap: float, exact: bool = False
    ) -> list[float | None]:
        """:meth:`screen` of doing each of ``tasks`` alone, departing no earlier than the
        ``not_before`` (s) at the same position (no job needs to be made for a task left out)."""
        jobs = list(zip(tasks, not_before, strict=True))
        if (
            exact
            or self.pinned
            or not self.positions
            or not jobs
            or not all(isinstance(t, VisitTask) for t in tasks)
        ):
            bounds = [self.of_task(task, floor) for task, floor in jobs]
            return [None if bound <= cap else bound for bound in bounds]
        estimate = self._estimates(tasks, not_before)
        slack = _ESTIMATE_SLACK * (float(np.abs(estimate).max()) + abs(cap) + 1.0)
        out: list[float | None] = [None] * len(jobs)
        # estimates at most cap - slack: certainly at most the cap (None); above cap + slack:
        # certainly above it (the estimate); in between: the bound itself decides
        above = estimate > cap + slack
        for k in np.flatnonzero(~above & ~(estimate <= cap - slack)).tolist():
            bound = self.of_task(*jobs[k])
            out[k] = None if bound <= cap else bound
        guessed = np.flatnonzero(above)
        if len(guessed):
            for k, guess in zip(guessed.tolist(), estimate[guessed].tolist(), strict=True):
                out[k] = guess
            # the least bound is within 2 slack of the least estimate: those get their bound
            least = float(estimate[guessed].min()) + 2.0 * slack
            for k in guessed[estimate[guessed] <= least].tolist():
                out[k] = self.of_task(*jobs[k])
        return out

    def _estimates(self, tasks: Sequence[Task], not_before: Sequence[float]) -> npt.NDArray[np.float64]:
        """:meth:`of_task` of each visit, but with numpy's ``hypot``: within a few units in the
        last place of the bound (the same sums, in the same order)."""
        t0, x, y, tail, nx, ny, nservice, has_next = self._position_arrays()
        places = np.array(
            [(*task.location, task.service_time) for task in tasks],  # type: ignore[attr-defined]
            dtype=np.float64,
        ).reshape(-1, 3)
        lx, ly, service = places[:, 0], places[:, 1], places[:, 2]
        floor = np.array(not_before, dtype=np.float64)
        speed = self.speed
        t = np.maximum(t0[:, None], floor[None, :]) + np.hypot(lx - x[:, None], ly - y[:, None]) / speed
        t = t + service[None, :]
        onward = np.hypot(nx[:, None] - lx, ny[:, None] - ly) / speed + nservice[:, None]
        t = np.where(has_next[:, None], t + onward, t) + tail[:, None]
        least = np.maximum(t.min(axis=0), self.end)
        estimate: npt.NDArray[np.float64] = least * (1.0 - _ROUNDING) - _ROUNDING
        return estimate

    def _position_arrays(self) -> tuple[npt.NDArray[np.float64], ...]:
        arrays = self._arrays
        if arrays is None:
            positions = self.positions
            nxt = [p[4] or (0.0, 0.0, 0.0) for p in positions]
            arrays = self._arrays = (
                np.array([p[0] for p in positions]),
                np.array([p[1] for p in positions]),
                np.array([p[2] for p in positions]),
                np.array([p[3] for p in positions]),
                np.array([n[0] for n in nxt]),
                np.array([n[1] for n in nxt]),
                np.array([n[2] for n in nxt]),
                np.array([p[4] is not None for p in positions]),
            )
        return arrays
