"""A plain reference for :meth:`agents.schedule.Schedule.best_insertion`: no memo, no pruning.

Every position is re-timed from scratch (:func:`agents.schedule.job_duration` of each leg from
where the one before it ends, ``max(t, not_before) + duration``, a pair leg kept at its meeting),
the positions are chosen among in order by the tie rule of the schedule, and the chosen one is
timed as a commit would build its legs.  The fast path must give the same numbers to the bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from agents.schedule import Job, MissedMeeting, Schedule, build_leg, job_duration, leg_timing
from meetpoint import GeometryError
from protocol.messages import Objective

TIE = 1e-9
"""The schedule's tie margin (s): within it the earlier position, then the other cost, wins."""


def retimed(sched: Schedule, job: Job, index: int) -> tuple[float, float]:
    """(makespan, added finish time) of ``job`` at ``index``: each later leg re-timed as
    ``max(t, not_before) + duration`` up to the first pair leg, which keeps its meeting
    (``inf`` if the robot would then miss it)."""
    t, here = (
        (sched.origin_time, sched.origin_position)
        if index == 0
        else (sched.legs[index - 1].finish_time, sched.legs[index - 1].end_position)
    )
    duration, here = job_duration(sched.geometry, job, sched.speed, here)
    t = max(t, job.not_before) + duration
    added = t
    for leg in sched.legs[index:]:
        if leg.job.is_pair:
            try:
                build_leg(sched.geometry, leg.job, sched.speed, t, here)
            except (MissedMeeting, GeometryError):
                return (math.inf, math.inf)
            return (sched.legs[-1].finish_time, added)
        duration, here = job_duration(sched.geometry, leg.job, sched.speed, here)
        t = max(t, leg.job.not_before) + duration
        added += t - leg.finish_time
    return (t, added)


@dataclass(frozen=True)
class PlainInsertion:
    """What the reference chose: the position and the insertion's times (s)."""

    index: int
    makespan: float
    added_finish_time: float
    start_time: float
    finish_time: float


def _beats(key: tuple[float, float, int], best: tuple[float, float, int]) -> bool:
    return key[0] < best[0] - TIE or (key[0] <= best[0] + TIE and key[1:] < best[1:])


def plain_timed_at(sched: Schedule, job: Job, index: int) -> PlainInsertion:
    """``job`` at ``index`` timed as :meth:`Schedule.commit` builds the legs (raises
    :class:`MissedMeeting` where a pair leg would be late)."""
    if index == 0:
        t0, here0 = sched.origin_time, sched.origin_position
    else:
        t0, here0 = sched.legs[index - 1].finish_time, sched.legs[index - 1].end_position
    first = build_leg(sched.geometry, job, sched.speed, t0, here0)
    t, here = first.finish_time, first.end_position
    finishes = [t]
    for later in sched.legs[index:]:
        if later.job.is_pair:
            leg = build_leg(sched.geometry, later.job, sched.speed, t, here)
            t, here = leg.finish_time, leg.end_position
        else:
            t, here = leg_timing(sched.geometry, later.job, sched.speed, t, here)
        finishes.append(t)
    added = sum(finishes) - sum(leg.finish_time for leg in sched.legs[index:])
    return PlainInsertion(index, finishes[-1], added, first.start_time, first.finish_time)


def plain_best_insertion(sched: Schedule, job: Job, objective: Objective, now: float) -> PlainInsertion:
    """The insertion :meth:`Schedule.best_insertion` must choose, computed the plain way."""
    keys = []
    for index in sched.insertion_positions(now):
        makespan, added = retimed(sched, job, index)
        keys.append((makespan, added, index) if objective == "makespan" else (added, makespan, index))
    best = keys[0]
    for key in keys[1:]:
        if _beats(key, best):
            best = key
    try:
        return plain_timed_at(sched, job, best[2])
    except MissedMeeting:
        for key in sorted(k for k in keys if k != best and math.isfinite(k[0])):
            try:
                return plain_timed_at(sched, job, key[2])
            except MissedMeeting:
                continue
        raise
