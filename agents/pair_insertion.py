"""Where a team task fits between a robot's committed work, and what it then costs.

A team leg shares its meeting point and time with its partners, so once committed it is an anchor
(:meth:`agents.schedule.Schedule.anchor`).  A *new* team leg may still go anywhere after the
anchor: at the end of the committed work, or before some of the flexible legs after the anchor,
which it then delays.  Each such position is a *slot*: the robot is free there where and when the
leg before it ends (m, s), and the flexible legs after it are its *tail*.

If the team leg ends at place ``E`` at time ``f`` (s), the tail runs from ``E``: its legs finish
at ``f + c_1, f + c_2, ...`` with ``c_i`` the cumulative durations from ``E``, so the robot's
schedule ends at ``f + tail`` and the sum of its tail's finish times grows by
``tail_legs * f + tail_offset`` with ``tail_offset = sum(c_i) - sum(old finish_i)``.  That holds
exactly when no tail leg waits for its ``not_before`` after ``f``; a slot is offered only when
every tail leg's ``not_before`` is at or before the slot's ready time, which is before ``f``.

For the robot that prices a team bid, ``E`` is where its own leg of the solved plan ends.  A
partner must say what its tail does before the plan exists, so it offers slots with a tail only
for kinds whose team legs end at a place known in advance (:meth:`KindPricing.team_end`: a
push's goal); otherwise it offers the end of its work alone.

The price of a team bid that uses slots (``docs/CONTRACTS.md``): ``makespan`` -> the latest end
of the members' schedules after the insertion (= the task's finish when every member appends);
``total-time`` -> the task's finish plus the delays it causes to every member's tail.

On award every member picks its own position among its slots: the one where its leg makes the
meeting and finishes as planned with the least cost to its own schedule, so it is never worse
than the slot it offered (:func:`best_team_insertion`).  Units: metres, seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

from agents.kinds import pricing_for
from agents.routes import TIME_TOLERANCE, Point
from agents.schedule import Insertion, Job, MissedMeeting, Schedule, Task, job_duration, job_end
from meetpoint import GeometryError
from protocol.messages import Objective


@dataclass(frozen=True, slots=True, kw_only=True)
class Slot:
    """A position ``index`` for a team leg: the robot is free at ``position`` from ``ready_at``.

    ``tail``, ``tail_legs``, ``tail_offset`` describe the delayed legs when the team leg ends at
    ``end`` (module docstring); ``end`` is ``None`` when the tail is empty or not known yet.
    """

    index: int
    position: Point
    ready_at: float
    tail: float = 0.0
    tail_legs: int = 0
    tail_offset: float = 0.0

    def schedule_end(self, finish: float) -> float:
        """The robot's schedule end (s) if its team leg here finishes at ``finish`` (s)."""
        return finish + self.tail

    def added_finish_time(self, finish: float) -> float:
        """How much the sum of the tail's finish times grows (s) for a team ``finish`` (s)."""
        return self.tail_legs * finish + self.tail_offset


def slot_indices(schedule: Schedule, now: float, limit: int) -> list[int]:
    """The positions a new team leg may take at time ``now`` (s): the end of the schedule, and,
    when ``limit > 1``, up to ``limit - 1`` earlier places after the anchor, the earliest
    first (the end last)."""
    positions = list(schedule.insertion_positions(now))
    end = positions[-1]
    earlier = positions[:-1][: max(0, limit - 1)]
    return [*earlier, end]


def tail_from(schedule: Schedule, index: int, end: Point) -> tuple[float, int, float]:
    """(tail seconds, legs, offset) of the legs from ``index`` on, run from ``end`` (m)."""
    legs = schedule.legs[index:]
    here = end
    cum = 0.0
    cums = 0.0
    for leg in legs:
        duration, here = job_duration(schedule.geometry, leg.job, schedule.speed, here)
        cum += duration
        cums += cum
    return cum, len(legs), cums - sum(leg.finish_time for leg in legs)


def slots(
    schedule: Schedule, task: Task, *, not_before: float, now: float, limit: int, known_end: bool
) -> list[Slot]:
    """The slots a robot offers for ``task``: the end of its work, and up to ``limit - 1``
    earlier places (each only if its tail is exact, module docstring).  ``known_end``: price
    the tails from the kind's fixed end place (a partner's offer) — without it earlier slots
    carry no tail yet (the pricing robot fills it in from its own leg of the plan)."""
    end = pricing_for(task.kind).team_end(task)
    out: list[Slot] = []
    for index in slot_indices(schedule, now, limit):
        if index == 0:
            t, here = schedule.origin_time, schedule.origin_position
        else:
            prev = schedule.legs[index - 1]
            t, here = prev.finish_time, prev.end_position
        ready = max(t, not_before)
        tail = schedule.legs[index:]
        if tail and any(leg.job.not_before > ready + TIME_TOLERANCE or leg.job.is_pair for leg in tail):
            continue
        if not tail:
            out.append(Slot(index=index, position=here, ready_at=ready))
        elif not known_end:
            out.append(Slot(index=index, position=here, ready_at=ready, tail_legs=len(tail)))
        elif end is not None:
            try:
                seconds, count, offset = tail_from(schedule, index, end)
            except GeometryError:
                continue
            out.append(
                Slot(
                    index=index,
                    position=here,
                    ready_at=ready,
                    tail=seconds,
                    tail_legs=count,
                    tail_offset=offset,
                )
            )
    return out


def with_tail(schedule: Schedule, slot: Slot, end: Point) -> Slot:
    """``slot`` with its tail run from ``end`` (m), where the robot's team leg ends."""
    if not slot.tail_legs:
        return slot
    seconds, count, offset = tail_from(schedule, slot.index, end)
    return Slot(
        index=slot.index,
        position=slot.position,
        ready_at=slot.ready_at,
        tail=seconds,
        tail_legs=count,
        tail_offset=offset,
    )


def least_tail(schedule: Schedule, slot: Slot, end: Point | None) -> Slot:
    """``slot`` with a tail no costlier than the one :func:`with_tail` gives it wherever the team
    leg ends: run from ``end`` (m) when every team leg ends there (:meth:`KindPricing.team_end`),
    else with its first leg taking no time (the legs after it run from where it ends wherever
    it starts, :func:`agents.schedule.job_end`).  Each sum only drops terms, so it is no larger
    than :func:`tail_from`'s to the bit."""
    if not slot.tail_legs:
        return slot
    if end is not None:
        return with_tail(schedule, slot, end)
    legs = schedule.legs[slot.index :]
    here = job_end(legs[0].job)
    cum = 0.0
    cums = 0.0
    for leg in legs[1:]:
        duration, here = job_duration(schedule.geometry, leg.job, schedule.speed, here)
        cum += duration
        cums += cum
    return Slot(
        index=slot.index,
        position=slot.position,
        ready_at=slot.ready_at,
        tail=cum,
        tail_legs=len(legs),
        tail_offset=cums - sum(leg.finish_time for leg in legs),
    )


def team_price(finish: float, members: list[Slot], objective: Objective) -> float:
    """The price (s) of a team bid whose members take ``members`` slots and finish at
    ``finish`` (s): module docstring."""
    if objective == "makespan":
        return max(slot.schedule_end(finish) for slot in members)
    return finish + sum(slot.added_finish_time(finish) for slot in members)


def best_team_insertion(
    schedule: Schedule,
    job: Job,
    *,
    now: float,
    objective: Objective,
    limit: int,
    finish_by: float,
) -> Insertion:
    """Where the awarded team ``job`` goes: among :func:`slot_indices`, the position whose leg
    makes the meeting and finishes by ``finish_by`` (s) with the least cost to this schedule
    (``makespan``: its end, then the sum of finishes; ``total-time`` the other way round), the
    later position on ties.  Raises :class:`MissedMeeting` when no position fits."""
    best: tuple[tuple[float, float, int], Insertion] | None = None
    reasons: list[str] = []
    for index in slot_indices(schedule, now, limit):
        try:
            insertion = schedule.insertion_at(job, index, now)
        except (MissedMeeting, GeometryError) as exc:
            reasons.append(str(exc))
            continue
        if insertion.leg.finish_time > finish_by + TIME_TOLERANCE:
            reasons.append(f"would finish at {insertion.leg.finish_time:.3f} s, plan says {finish_by:.3f} s")
            continue
        cost = (insertion.makespan, insertion.added_finish_time)
        if objective == "total-time":
            cost = (cost[1], cost[0])
        key = (cost[0], cost[1], -index)
        if best is None or key < best[0]:
            best = (key, insertion)
    if best is None:
        raise MissedMeeting("; ".join(reasons) or "no place in the schedule")
    return best[1]
