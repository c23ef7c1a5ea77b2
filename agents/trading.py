"""A robot's side of a trade round: what giving up or taking on a task does to its objective.

Pure functions over a :class:`~agents.schedule.Schedule`; nothing here sends a message.  A
robot's *value* (s) is what it contributes to the team objective: ``makespan`` -> its schedule
end time; ``total-time`` -> the sum of the finish times of its unfinished tasks.

Only legs that may move are offered: flexible legs after the schedule's insertion anchor (not
departed, not a pair leg; before a pair leg only when the schedule inserts before meetings).
Removing one re-times the flexible legs after it; a pair leg keeps its meeting time, so its
finish does not change (the robot waits longer).
"""

from __future__ import annotations

import dataclasses

from agents.schedule import Insertion, Job, Schedule, job_duration
from protocol.messages import Objective


def schedule_value(schedule: Schedule, objective: Objective) -> float:
    """The robot's value (s): its schedule end, or the sum of its legs' finish times."""
    if objective == "makespan":
        return schedule.end_time
    return sum(leg.finish_time for leg in schedule.legs)


def releasable(schedule: Schedule, task_id: str, now: float) -> bool:
    """Whether ``task_id`` is a flexible leg not departed by ``now`` (s): one that may move."""
    index = schedule.index_of(task_id)
    if index is None or index <= schedule.insertion_anchor(now):
        return False
    return not schedule.legs[index].job.is_pair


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
    for leg in schedule.legs[index + 1 :]:
        if leg.job.is_pair:
            t, here = leg.finish_time, leg.end_position  # the meeting time does not move
        else:
            duration, here = job_duration(schedule.geometry, leg.job, schedule.speed, here)
            t = max(t, leg.job.not_before) + duration
        finishes.append(t)
    if objective == "makespan":
        return finishes[-1] if finishes else schedule.origin_time
    return sum(finishes)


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
    # its own legs and memo: the trial's changed legs must not churn the real schedule's memo
    trial = dataclasses.replace(
        schedule, legs=list(schedule.legs), started=set(schedule.started), _tail=list(schedule._tail)
    )
    if trial.remove(give, now) is None:
        raise KeyError(f"task {give!r} is not in the schedule")
    insertion = trial.best_insertion(take, objective, now)
    return value_with(trial, insertion, objective), insertion
