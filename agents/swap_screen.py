"""The cap screen of a swap round's exchanges, for every task a robot may give up at once.

A robot quoting swaps under a makespan cap bounds each exchange (give up ``g``, take on ``t``)
with :class:`~agents.insertion_bound.MakespanBound` of its schedule without ``g``, and prices
only the exchanges whose bound is at most the cap; the least bound of the rest is its quote's
floor.  :meth:`MakespanBound.screen` does that for one task given up; it costs a dozen numpy
calls on arrays of a few positions, so a round with ten tasks to give paid that overhead ten
times.  :func:`screen_swaps` estimates every exchange of the round in one pass over all the
bounds' positions and computes :meth:`MakespanBound.of` itself only where an estimate is too
close to the cap to decide or may be the least above it, so every decision and the least bound
are :meth:`MakespanBound.of`'s, to the bit.

The estimate is the bound before its final rounding margin (a relative and absolute 1e-9 s
taken off), with numpy's ``hypot`` (within a unit in the last place of :func:`math.hypot`) and
the sums grouped a little differently: it is within :data:`_SLACK` of the bound.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from agents.insertion_bound import MakespanBound
from agents.schedule import Job
from protocol.tasks.visit import VisitTask

_SLACK = 4e-9
"""Relative (and absolute, s) distance between an estimate and the bound it estimates at most:
twice the bound's own rounding margin (1e-9 relative and absolute), which the estimate leaves
out, plus room for the few units in the last place the arithmetic differs by."""


def screen_swaps(
    bounds: Sequence[MakespanBound], jobs: Sequence[Job], cap: float
) -> list[list[float | None]]:
    """Per bound (one per task given up), per job (one per task to take): ``None`` if the bound
    of that exchange is at most ``cap`` (s), else a number above ``cap`` that is the bound itself
    where it may be the least of all the exchanges left out and otherwise larger than that least:
    the least of all the numbers is the least bound above the cap, to the bit.  The same
    decisions as ``[bound.screen(jobs, cap) for bound in bounds]``, and the same least."""
    if not jobs or not bounds:
        return [[None] * len(jobs) for _ in bounds]
    if any(job.is_pair or not isinstance(job.task, VisitTask) for job in jobs) or any(
        bound.pinned or not bound.positions for bound in bounds
    ):
        return [bound.screen(jobs, cap) for bound in bounds]
    estimate = _estimates(bounds, jobs)  # bounds x jobs
    slack = _SLACK * (float(np.abs(estimate).max()) + abs(cap) + 1.0)
    out: list[list[float | None]] = [[None] * len(jobs) for _ in bounds]
    left: list[tuple[int, int, float]] = []  # (bound, job, estimate) of the exchanges left out
    for b, row in enumerate(estimate.tolist()):
        bound, mine = bounds[b], out[b]
        for j, guess in enumerate(row):
            if guess <= cap - slack:
                continue  # certainly at most the cap
            if guess > cap + slack:
                mine[j] = guess
                left.append((b, j, guess))
                continue
            exact = bound.of(jobs[j])
            mine[j] = None if exact <= cap else exact
    if left:
        # the least bound is within 2 slack of the least estimate: those get their bound
        least = min(guess for _, _, guess in left) + 2.0 * slack
        for b, j, guess in left:
            if guess <= least:
                out[b][j] = bounds[b].of(jobs[j])
    return out


def _estimates(bounds: Sequence[MakespanBound], jobs: Sequence[Job]) -> npt.NDArray[np.float64]:
    """Per bound, per job: the least over the bound's positions of the visit's finish plus the
    next leg and the tail (:meth:`MakespanBound.of_task`), at least the schedule end, before the
    rounding margin; numpy's arithmetic, so within :data:`_SLACK` of the bound."""
    rows = [p for bound in bounds for p in bound.positions]
    starts = np.cumsum([0] + [len(bound.positions) for bound in bounds[:-1]])
    t0 = np.array([p[0] for p in rows])
    x = np.array([p[1] for p in rows])
    y = np.array([p[2] for p in rows])
    tail = np.array([p[3] for p in rows])
    nxt = [p[4] or (0.0, 0.0, 0.0) for p in rows]
    nx = np.array([n[0] for n in nxt])
    ny = np.array([n[1] for n in nxt])
    nservice = np.array([n[2] for n in nxt])
    has_next = np.array([p[4] is not None for p in rows])
    speed = np.array([bound.speed for bound in bounds for _ in bound.positions])
    tasks = [job.task for job in jobs]
    lx = np.array([task.location[0] for task in tasks])  # type: ignore[attr-defined]
    ly = np.array([task.location[1] for task in tasks])  # type: ignore[attr-defined]
    service = np.array([task.service_time for task in tasks])  # type: ignore[attr-defined]
    floor = np.array([job.not_before for job in jobs], dtype=np.float64)
    t = np.maximum(t0[:, None], floor[None, :]) + np.hypot(lx - x[:, None], ly - y[:, None]) / speed[:, None]
    t = t + service[None, :]
    onward = np.hypot(nx[:, None] - lx, ny[:, None] - ly) / speed[:, None] + nservice[:, None]
    t = np.where(has_next[:, None], t + onward, t) + tail[:, None]
    least = np.minimum.reduceat(t, starts, axis=0)
    end = np.array([bound.end for bound in bounds])
    result: npt.NDArray[np.float64] = np.maximum(least, end[:, None])
    return result
