"""New work between committed work: before a pair leg's meeting, and team legs between flexible legs.

Each schedule the code builds is checked against the same schedule re-timed leg by leg from
scratch with :func:`agents.schedule.build_leg` (which refuses a late meeting), and every choice
of position against trying every position.
"""

from __future__ import annotations

import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.pair_insertion import best_team_insertion, slots, team_price, with_tail
from agents.routes import Geometry
from agents.schedule import Job, Leg, MissedMeeting, Schedule, build_leg, single_job
from meetpoint import World
from protocol.messages import PushTask, RendezvousTask, VisitTask

GEOMETRY = Geometry(World(bounds=(-50, -50, 50, 50)))


def schedule(*, before_meetings: bool, speed: float = 1.0) -> Schedule:
    return Schedule(
        geometry=GEOMETRY, speed=speed, origin_position=(0.0, 0.0), before_meetings=before_meetings
    )


def visit(task_id: str, x: float, y: float = 0.0) -> Job:
    job = single_job(VisitTask(id=task_id, location=(x, y)), "r1", 0.0)
    assert job is not None
    return job


def meet(task_id: str, point: tuple[float, float], at: float) -> Job:
    return Job(
        task=RendezvousTask(id=task_id), role="meet", team=("r1", "r2"), meet_point=point, meet_time=at
    )


def helper(task_id: str, box: tuple[float, float], goal: tuple[float, float], at: float) -> Job:
    task = PushTask(id=task_id, box=box, goal=goal, solo_speed=0.0, joint_speed=0.5)
    return Job(task=task, role="helper", team=("r2", "r1"), meet_point=box, meet_time=at, team_speed=0.5)


def rebuilt(sched: Schedule) -> list[Leg]:
    """Every leg timed again from the origin (raises MissedMeeting if a meeting is late)."""
    t, here = sched.origin_time, sched.origin_position
    legs = []
    for leg in sched.legs:
        new = build_leg(sched.geometry, leg.job, sched.speed, t, here)
        legs.append(new)
        t, here = new.finish_time, new.end_position
    return legs


def test_a_task_goes_before_a_pair_leg_whose_meeting_it_still_makes() -> None:
    # (A pair leg departs when the leg before it ends, so the first leg here is a visit: a pair
    # leg already on its way is never overtaken.)
    for before, index in ((False, 2), (True, 1)):
        sched = schedule(before_meetings=before)
        sched.commit(sched.best_insertion(visit("v", 0.0, 2.0), "makespan", 0.0))
        sched.legs.append(sched.plan_pair_leg(meet("m", (6.0, 8.0), 20.0)))  # 8.5 s walk from v
        best = sched.best_insertion(visit("w", 0.0, 4.0), "makespan", 0.0)
        assert best.index == index
        sched.commit(best)
        assert sched.leg("m") is not None and sched.leg("m").finish_time == 20.0  # type: ignore[union-attr]
        assert [leg.finish_time for leg in rebuilt(sched)] == [leg.finish_time for leg in sched.legs]


def test_a_place_that_would_miss_the_meeting_is_not_taken() -> None:
    sched = schedule(before_meetings=True)
    sched.commit(sched.best_insertion(visit("v", 0.0, 2.0), "makespan", 0.0))
    sched.legs.append(sched.plan_pair_leg(meet("m", (6.0, 8.0), 12.0)))  # 8.5 s walk, 1.5 s slack
    best = sched.best_insertion(visit("w", -10.0, 0.0), "makespan", 0.0)
    assert best.index == 2
    with pytest.raises(MissedMeeting):
        sched.insertion_at(visit("w", -10.0, 0.0), 1, 0.0)  # (v has left: 0 is no place)


@st.composite
def day_with_a_meeting(draw: st.DrawFn) -> tuple[Schedule, Job]:
    rng = random.Random(draw(st.integers(0, 10_000)))
    sched = schedule(before_meetings=True)
    for k in range(rng.randint(0, 3)):
        job = visit(f"v{k}", rng.uniform(-20, 20), rng.uniform(-20, 20))
        sched.commit(sched.best_insertion(job, "makespan", 0.0))
    point = (rng.uniform(-20, 20), rng.uniform(-20, 20))
    arrival = sched.end_time + GEOMETRY.distance(sched.end_position, point)
    sched.legs.append(sched.plan_pair_leg(meet("m", point, arrival + rng.uniform(0.0, 30.0))))
    for k in range(rng.randint(0, 2)):
        sched.commit(sched.best_insertion(visit(f"after{k}", rng.uniform(-20, 20)), "makespan", 0.0))
    return sched, visit("new", rng.uniform(-20, 20), rng.uniform(-20, 20))


@settings(max_examples=80, deadline=None)
@given(day_with_a_meeting(), st.sampled_from(["makespan", "total-time"]))
def test_inserting_before_meetings_is_the_best_feasible_place_and_keeps_every_meeting(
    case: tuple[Schedule, Job], objective: str
) -> None:
    sched, job = case
    meeting = sched.leg("m")
    assert meeting is not None
    feasible = []
    for index in sched.insertion_positions(0.0):
        try:
            trial = sched.insertion_at(job, index, 0.0)
        except MissedMeeting:
            continue
        feasible.append(trial.cost(objective))  # type: ignore[arg-type]
    best = sched.best_insertion(job, objective, 0.0)  # type: ignore[arg-type]
    assert best.cost(objective) <= min(feasible) + 1e-6  # type: ignore[arg-type]
    sched.commit(best)
    again = rebuilt(sched)  # no meeting missed
    assert [leg.finish_time for leg in again] == pytest.approx([leg.finish_time for leg in sched.legs])
    assert sched.leg("m").finish_time == meeting.finish_time  # type: ignore[union-attr]


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from(["makespan", "total-time"]))
def test_a_partners_slot_says_exactly_what_the_team_leg_does_to_its_schedule(
    seed: int, objective: str
) -> None:
    rng = random.Random(seed)
    sched = schedule(before_meetings=True)
    for k in range(rng.randint(1, 4)):
        sched.commit(
            sched.best_insertion(visit(f"v{k}", rng.uniform(-20, 20), rng.uniform(-20, 20)), "makespan", 0.0)
        )
    box, goal = (rng.uniform(-20, 20), rng.uniform(-20, 20)), (rng.uniform(-20, 20), rng.uniform(-20, 20))
    task = helper("b", box, goal, 0.0).task
    offered = slots(sched, task, not_before=0.0, now=0.0, limit=9, known_end=True)
    assert offered[-1].index == len(sched.legs) and offered[-1].tail_legs == 0
    for slot in offered:
        at = slot.ready_at + GEOMETRY.distance(slot.position, box) + rng.uniform(0.0, 5.0)
        job = helper("b", box, goal, at)
        insertion = sched.insertion_at(job, slot.index, 0.0)
        finish = insertion.leg.finish_time
        assert slot.schedule_end(finish) == pytest.approx(insertion.makespan)
        assert finish + slot.added_finish_time(finish) == pytest.approx(insertion.added_finish_time)
        # the robot pricing a bid fills in its own tail from where its leg ends: the same numbers
        mine = slots(sched, task, not_before=0.0, now=0.0, limit=9, known_end=False)
        same = with_tail(sched, next(s for s in mine if s.index == slot.index), goal)
        assert (same.tail, same.tail_legs, same.tail_offset) == pytest.approx(
            (slot.tail, slot.tail_legs, slot.tail_offset)
        )
        expected = insertion.makespan if objective == "makespan" else insertion.added_finish_time
        assert team_price(finish, [slot], objective) == pytest.approx(expected)  # type: ignore[arg-type]
        # on award the robot takes a place no worse than the one it offered
        chosen = best_team_insertion(sched, job, now=0.0, objective=objective, limit=9, finish_by=finish)  # type: ignore[arg-type]
        assert chosen.cost(objective) <= insertion.cost(objective) + 1e-9  # type: ignore[arg-type]


def test_with_one_slot_a_team_leg_only_goes_at_the_end() -> None:
    sched = schedule(before_meetings=True)
    sched.commit(sched.best_insertion(visit("v", 5.0), "makespan", 0.0))
    task = helper("b", (1.0, 0.0), (1.0, 5.0), 0.0).task
    assert [s.index for s in slots(sched, task, not_before=0.0, now=0.0, limit=1, known_end=True)] == [1]
    job = helper("b", (1.0, 0.0), (1.0, 5.0), 30.0)
    assert best_team_insertion(sched, job, now=0.0, objective="makespan", limit=1, finish_by=100.0).index == 1
