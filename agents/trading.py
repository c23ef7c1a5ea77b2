"""A robot's side of a trade round: what giving up or taking on a task does to its objective.

Pure functions over a :class:`~agents.schedule.Schedule`; nothing here sends a message.  A
robot's *value* (s) is what it contributes to the team objective: ``makespan`` -> its schedule
end time; ``total-time`` -> the sum of the finish times of its unfinished tasks, a team task's
shared among its team (each member counts ``finish / team size``), so the robots' values add
up to the market's total time and a team task moved to one robot is not counted as saved.

Only legs that may move are offered: flexible legs after the schedule's insertion anchor (not
departed, not a pair leg; before a pair leg only when the schedule inserts before meetings).
Removing one re-times the flexible legs after it; a pair leg keeps its meeting time, so its
finish does not change (the robot waits longer).

A team task moves by a re-auction (a team trade, ``CallForBids.held_by``): each member of the
holding team prices on :func:`schedule_without` its leg, which it may give up while it has not
left for it (:func:`team_releasable`); the others of the team leave for their own legs no
earlier, so a team leg none of whose robots has left is one no robot has started.
"""

from __future__ import annotations

import dataclasses

from agents.routes import TIME_TOLERANCE
from agents.schedule import Insertion, Job, Schedule, job_duration
from protocol.messages import Objective


def schedule_value(schedule: Schedule, objective: Objective) -> float:
    """The robot's value (s): its schedule end, or the sum of its legs' finish times."""
    if objective == "makespan":
        return schedule.end_time
    return sum(leg.finish_time * share(leg.job) for leg in schedule.legs)


def share(job: Job) -> float:
    """The part of a leg's finish time its robot counts under ``total-time``: 1 / team size."""
    return 1.0 / len(job.team) if job.is_pair and job.team else 1.0


def releasable(schedule: Schedule, task_id: str, now: float) -> bool:
    """Whether ``task_id`` is a flexible leg not departed by ``now`` (s): one that may move."""
    index = schedule.index_of(task_id)
    if index is None or index <= schedule.insertion_anchor(now):
        return False
    return not schedule.legs[index].job.is_pair


def team_releasable(schedule: Schedule, task_id: str, now: float) -> bool:
    """Whether ``task_id`` is a team leg the robot has not left for by ``now`` (s)."""
    leg = schedule.leg(task_id)
    if leg is None or not leg.job.is_pair:
        return False
    return not schedule.is_started(leg, now) and leg.start_time > now + TIME_TOLERANCE


def trial_copy(schedule: Schedule) -> Schedule:
    """A copy of ``schedule`` to try changes on: its own legs and memo, so the trial's changed
    legs do not churn the real schedule's memo."""
    return dataclasses.replace(
        schedule, legs=list(schedule.legs), started=set(schedule.started), _tail=list(schedule._tail)
    )


def schedule_without(schedule: Schedule, task_id: str, now: float) -> Schedule:
    """A copy of ``schedule`` without the leg of ``task_id`` (removed at ``now``, s), the legs after
    it re-timed as a real release would (raises ``KeyError`` if the task is not in it)."""
    index = schedule.index_of(task_id)
    trial = trial_copy(schedule)
    if index is None or trial.remove(task_id, now) is None:
        raise KeyError(f"task {task_id!r} is not in the schedule")
    # the remembered durations of each leg after its predecessor (entry k: leg k after k - 1,
    # checked against both jobs when read) move with the legs: only the leg now after the gap
    # has a new predecessor
    tail = trial._tail
    trial._tail = [*tail[:index], None, *tail[index + 2 :]] if len(tail) > index + 1 else tail[:index]
    return trial


def value_without(schedule: Schedule, task_id: str, objective: Objective) -> float:
    """The robot's value (s) if the flexible leg of ``task_id`` were removed."""
    index = schedule.index_of(task_id)
    if index is None:
        raise KeyError(f"task {task_id!r} is not in the schedule")
    if index == 0:
        t, here = schedule.origin_time, schedule.origin_position
    else:
        prev = schedule.legs[index - 1]
        t, here = prev.finish_time, prev.end_position
    finishes = [leg.finish_time for leg in schedule.legs[:index]]
    shares = [share(leg.job) for leg in schedule.legs[:index]]
    for leg in schedule.legs[index + 1 :]:
        if leg.job.is_pair:
            t, here = leg.finish_time, leg.end_position  # the meeting time does not move
        else:
            duration, here = job_duration(schedule.geometry, leg.job, schedule.speed, here)
            t = max(t, leg.job.not_before) + duration
        finishes.append(t)
        shares.append(share(leg.job))
    if objective == "makespan":
        return finishes[-1] if finishes else schedule.origin_time
    return sum(f * w for f, w in zip(finishes, shares, strict=True))


def value_with(schedule: Schedule, insertion: Insertion, objective: Objective) -> float:
    """The robot's value (s) after ``insertion``."""
    if objective == "makespan":
        return insertion.makespan
    return schedule_value(schedule, objective) + insertion.added_finish_time


def value_with_swap(
    schedule: Schedule, give: str, take: Job, objective: Objective, now: float
) -> tuple[float, Insertion]:
    """The robot's value (s) if it gave up the flexible leg of ``give`` and then took on
    ``take`` at its best place, with that insertion (computed on a copy of the schedule, in the
    order the trade would run: release first, then the award)."""
    return value_with_insertion(schedule_without(schedule, give, now), take, objective, now)


def value_with_insertion(
    schedule: Schedule, take: Job, objective: Objective, now: float
) -> tuple[float, Insertion]:
    """The robot's value (s) after taking on ``take`` at its best place in ``schedule``, with
    that insertion (raises ``meetpoint.GeometryError`` if it cannot reach the task)."""
    insertion = schedule.best_insertion(take, objective, now)
    return value_with(schedule, insertion, objective), insertion
