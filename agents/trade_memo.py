"""What a robot already worked out for trade calls, kept while what it depends on is unchanged.

A trade round asks a robot for its value with each task it could take on; the next round often
asks again at the same instant (every round of the allocation's trading runs at one market
time) while the robot's schedule has not changed, e.g. when swaps are switched on and everybody
quotes anew.  Each answer is a pure function of what it is remembered with, so the memo gives
the answer a fresh computation would, to the bit:

- the job of doing a task alone (:func:`agents.schedule.single_job`): of the task, the robot and
  the call's instant;
- an insert price (:meth:`agents.schedule.Schedule.best_insertion`): of the job, the objective
  and the schedule as it is (:class:`ScheduleState`: the same schedule object, version, leg
  objects, origin and started legs);
- that route improvement (:func:`agents.route_improvement.improve_route`) found nothing: of the
  schedule as it is, the objective and the instant.  (One that changed the schedule is not
  remembered: the changed schedule is a new state, and improving it again may find more.)

Nothing here prices; the robot does, and stores what it found.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, TypeVar

from agents.schedule import Job, Leg, Schedule, Task, single_job
from protocol.messages import Objective

Price = TypeVar("Price")


@dataclass(frozen=True, slots=True)
class ScheduleState:
    """A schedule as it is now, to tell later whether it is still the same."""

    schedule: Schedule
    version: int
    legs: tuple[Leg, ...]
    origin: tuple[float, tuple[float, float]]
    started: frozenset[str]

    @staticmethod
    def of(schedule: Schedule) -> ScheduleState:
        return ScheduleState(
            schedule,
            schedule.version,
            tuple(schedule.legs),
            (schedule.origin_time, schedule.origin_position),
            frozenset(schedule.started),
        )

    def holds_for(self, schedule: Schedule) -> bool:
        """Whether ``schedule`` is this very schedule, unchanged (the same leg objects)."""
        legs = schedule.legs
        return (
            schedule is self.schedule
            and schedule.version == self.version
            and len(legs) == len(self.legs)
            and all(a is b for a, b in zip(legs, self.legs, strict=True))
            and (schedule.origin_time, schedule.origin_position) == self.origin
            and schedule.started == self.started
        )


class TradeMemo(Generic[Price]):
    """One robot's memo of trade answers (module docstring); ``Price`` is what it stores per
    insert (a robot stores its ``TradePrice``, or ``None`` for a task it cannot reach)."""

    def __init__(self) -> None:
        self._now: float | None = None
        self._robot = ""
        self._jobs: dict[str, tuple[Task, Job | None]] = {}
        self._state: ScheduleState | None = None
        self._objective: Objective | None = None
        self._inserts: dict[str, tuple[Job, Price]] = {}
        self._settled: tuple[ScheduleState, float, Objective] | None = None

    def job(self, task: Task, robot: str, now: float) -> Job | None:
        """:func:`~agents.schedule.single_job` of ``task`` for ``robot`` at ``now`` (s)."""
        if now != self._now or robot != self._robot:
            self._now, self._robot = now, robot
            self._jobs = {}
            self._inserts, self._state = {}, None
        known = self._jobs.get(task.id)
        if known is not None and known[0] is task:
            return known[1]
        job = single_job(task, robot, now)
        self._jobs[task.id] = (task, job)
        return job

    def price(self, schedule: Schedule, job: Job, objective: Objective) -> tuple[bool, Price | None]:
        """``(True, price)`` if the insert price of ``job`` (made by :meth:`job`, priced at its
        instant) was stored for this schedule as it is and ``objective``, else ``(False, None)``."""
        state = self._state
        if state is None or objective != self._objective or not state.holds_for(schedule):
            self._state, self._objective, self._inserts = ScheduleState.of(schedule), objective, {}
            return False, None
        known = self._inserts.get(job.task_id)
        if known is None or known[0] is not job:
            return False, None
        return True, known[1]

    def store(self, job: Job, price: Price) -> None:
        """Remember ``price`` for ``job`` against the schedule :meth:`price` last looked at."""
        self._inserts[job.task_id] = (job, price)

    def settled(self, schedule: Schedule, objective: Objective, now: float) -> bool:
        """Whether route improvement found nothing for this schedule as it is, ``objective`` and
        ``now`` (s): it would find nothing again."""
        known = self._settled
        return (
            known is not None and known[1] == now and known[2] == objective and known[0].holds_for(schedule)
        )

    def note_settled(self, schedule: Schedule, objective: Objective, now: float) -> None:
        """Route improvement just found nothing for ``schedule`` as it is."""
        self._settled = (ScheduleState.of(schedule), now, objective)
