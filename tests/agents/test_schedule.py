"""A robot's schedule: best insertion against brute force, marginal costs, anchors, removal.

The brute force re-times every candidate order from scratch with the independent geometry oracle
(``tests/support/oracle.py``, no :mod:`meetpoint`), so the schedule's incremental timing and its choice of
position are both checked.
"""

from __future__ import annotations

import math
import random
from functools import cache

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.routes import Geometry
from agents.schedule import Job, MissedMeeting, Schedule, StaleInsertion, single_job
from meetpoint import World
from protocol.messages import Objective, PushTask, RendezvousTask, VisitTask
from tests.support.agents import Phase, route_problems
from tests.support.oracle import Oracle, rect

WORLDS = {
    "free": {"obstacles": [], "bounds": (0.0, 0.0, 20.0, 20.0), "clearance": 0.0},
    "one_obstacle": {
        "obstacles": [rect(6.0, 6.0, 14.0, 12.0)],
        "bounds": (0.0, 0.0, 20.0, 20.0),
        "clearance": 0.25,
    },
}


@cache
def world(name: str) -> World:
    return World(**WORLDS[name])


@cache
def oracle(name: str) -> Oracle:
    spec = WORLDS[name]
    return Oracle(spec["obstacles"], spec["bounds"], spec["clearance"])


def free_point(rng: random.Random, name: str) -> tuple[float, float]:
    while True:
        p = (round(rng.uniform(0.5, 19.5), 3), round(rng.uniform(0.5, 19.5), 3))
        if world(name).is_free(p) and oracle(name).is_free([p])[0]:
            return p


def random_task(rng: random.Random, name: str, task_id: str) -> VisitTask | PushTask:
    if rng.random() < 0.6:
        return VisitTask(id=task_id, location=free_point(rng, name), service_time=rng.choice([0.0, 1.5]))
    return PushTask(
        id=task_id,
        box=free_point(rng, name),
        goal=free_point(rng, name),
        solo_speed=rng.uniform(0.2, 1.5),
        joint_speed=2.0,
    )


# --------------------------------------------------------------------------- oracle timing


def end_place(job: Job) -> tuple[float, float]:
    task = job.task
    if job.is_pair:
        assert job.meet_point is not None
        return task.goal if isinstance(task, PushTask) else job.meet_point
    return task.location if isinstance(task, VisitTask) else task.goal


def oracle_finishes(
    name: str, speed: float, t: float, here: tuple[float, float], jobs: list[Job]
) -> list[float]:
    """Finish time of each job done in this order, re-timed from scratch (oracle distances)."""
    o = oracle(name)
    out = []
    for job in jobs:
        task = job.task
        t = max(t, job.not_before)
        if job.role == "meet":
            assert job.meet_point is not None and job.meet_time is not None
            arrive = t + o.distance(here, job.meet_point) / speed
            t = job.meet_time if arrive <= job.meet_time + 1e-6 else math.inf  # missed
        elif isinstance(task, VisitTask):
            t += o.distance(here, task.location) / speed + task.service_time
        else:
            assert isinstance(task, PushTask)
            # a robot pushes alone no faster than itself
            t += o.distance(here, task.box) / speed + o.distance(task.box, task.goal) / min(
                task.solo_speed, speed
            )
        here = end_place(job)
        out.append(t)
    return out


def make_instance(rng: random.Random, name: str) -> tuple[Schedule, float, Job, int]:
    """A random schedule (some flexible legs, maybe a started leg or a pair leg in front), the
    time ``now``, a new job, and the index of the anchor (-1: none)."""
    speed = rng.uniform(0.5, 2.0)
    sched = Schedule(
        geometry=Geometry(world(name)),
        speed=speed,
        origin_position=free_point(rng, name),
        origin_time=rng.uniform(0.0, 5.0),
    )
    now = sched.origin_time
    mode = rng.choice(["none", "started", "pair"])
    n_before = rng.randint(0, 2)
    for i in range(n_before):
        job = single_job(random_task(rng, name, f"p{i}"), "r1", now + 1.0)
        assert job is not None
        sched.commit(sched.insertion_at(job, rng.randint(0, len(sched.legs)), now))
    anchor = -1
    if mode == "pair":
        here, ready = sched.end_position, sched.end_time
        meet = free_point(rng, name)
        arrive = ready + oracle(name).distance(here, meet) / speed
        job = Job(
            task=RendezvousTask(id="m"),
            role="meet",
            team=("r1", "r2"),
            not_before=now,
            meet_point=meet,
            meet_time=arrive + rng.uniform(0.0, 5.0),
        )
        sched.append_pair(job)
        anchor = len(sched.legs) - 1
    for i in range(rng.randint(0, 3)):
        job = single_job(random_task(rng, name, f"q{i}"), "r1", now + 1.0)
        assert job is not None
        positions = sched.insertion_positions(now)
        sched.commit(sched.insertion_at(job, rng.choice(list(positions)), now))
    if mode == "started" and sched.legs:
        # The robot is on its way to its first leg: nothing may go in front of it.
        first = sched.legs[0]
        now = first.start_time + 0.5 * (first.finish_time - first.start_time) + 1e-3
        anchor = max(anchor, 0)
    new = single_job(random_task(rng, name, "new"), "r1", now + rng.choice([0.0, 3.0]))
    assert new is not None
    return sched, now, new, anchor


@pytest.mark.parametrize("name", list(WORLDS))
@pytest.mark.parametrize("objective", ["makespan", "total-time"])
@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_best_insertion_is_the_brute_force_optimum(name: str, objective: Objective, seed: int) -> None:
    rng = random.Random(seed)
    sched, now, new, anchor = make_instance(rng, name)
    assert sched.anchor(now) == anchor
    jobs = [leg.job for leg in sched.legs]
    start = (sched.origin_time, sched.origin_position)
    old = oracle_finishes(name, sched.speed, *start, jobs)
    assert [leg.finish_time for leg in sched.legs] == pytest.approx(old, abs=1e-6)
    costs = {}
    for index in range(len(jobs) + 1):  # every position, allowed or not
        order = [*jobs[:index], new, *jobs[index:]]
        finishes = oracle_finishes(name, sched.speed, *start, order)
        makespan, added = finishes[-1], sum(finishes) - sum(old)
        costs[index] = makespan if objective == "makespan" else added
    allowed = [i for i in costs if i > anchor]
    best = sched.best_insertion(new, objective, now)
    assert best.index > anchor, "inserted in front of an anchor"
    assert best.cost(objective) == pytest.approx(min(costs[i] for i in allowed), abs=1e-6)
    assert best.cost(objective) == pytest.approx(costs[best.index], abs=1e-6)
    # The committed legs are the re-timed order, joined end to start, physically valid.
    sched.commit(best)
    order = [leg.job for leg in sched.legs]
    finishes = oracle_finishes(name, sched.speed, *start, order)
    assert [leg.finish_time for leg in sched.legs] == pytest.approx(finishes, abs=1e-6)
    spec = WORLDS[name]
    for a, b in zip(sched.legs, sched.legs[1:], strict=False):
        assert b.route[0] == a.route[-1]
    for leg in sched.legs:
        phases = [Phase(-math.inf, sched.speed)]
        if leg.box_route:
            task = leg.job.task
            assert isinstance(task, PushTask)
            phases.append(Phase(leg.box_route[0][0], task.solo_speed))
        assert not route_problems(leg.route, phases, spec["obstacles"], spec["clearance"])


def free_schedule(speed: float = 1.0, start: tuple[float, float] = (0.0, 0.0)) -> Schedule:
    return Schedule(geometry=Geometry(World(bounds=(-50, -50, 50, 50))), speed=speed, origin_position=start)


def visit(task_id: str, x: float, y: float = 0.0, not_before: float = 0.0) -> Job:
    job = single_job(VisitTask(id=task_id, location=(x, y)), "r1", not_before)
    assert job is not None
    return job


def test_makespan_and_total_time_choose_different_positions() -> None:
    # Three visits at x=10, leaving at t=1 (each done at t=11).  A new visit at x=-5: first, it
    # delays the three by 9 s each but ends the day at 20 s; last, it ends the day at 26 s but
    # delays nobody.
    sched = free_schedule()
    for i in range(3):
        sched.commit(sched.insertion_at(visit(f"a{i}", 10.0, not_before=1.0), i, 0.0))
    new = visit("b", -5.0)
    mini_max = sched.best_insertion(new, "makespan", 0.0)
    assert (mini_max.index, mini_max.cost("makespan")) == (0, pytest.approx(20.0))
    assert mini_max.cost("total-time") == pytest.approx(5.0 + 3 * 9.0)
    mini_sum = sched.best_insertion(new, "total-time", 0.0)
    assert (mini_sum.index, mini_sum.cost("total-time")) == (3, pytest.approx(26.0))
    assert mini_sum.cost("makespan") == pytest.approx(26.0)


def test_marginal_cost_of_a_solo_push_counts_walking_and_pushing() -> None:
    sched = free_schedule(speed=2.0)
    job = single_job(
        PushTask(id="b", box=(4.0, 0.0), goal=(4.0, 3.0), solo_speed=0.5, joint_speed=1.0), "r1", 1.0
    )
    assert job is not None
    ins = sched.best_insertion(job, "makespan", 0.0)
    # leaves at 1 (not_before), walks 4 m at 2 m/s, pushes 3 m at 0.5 m/s
    assert ins.leg.start_time == 1.0
    assert ins.cost("makespan") == pytest.approx(1.0 + 2.0 + 6.0)
    assert ins.leg.box_route[0] == pytest.approx((3.0, 4.0, 0.0))
    assert ins.leg.box_route[-1] == pytest.approx((9.0, 4.0, 3.0))
    assert ins.leg.route[:2] == ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0)), "an idle robot waits in place"


def test_a_task_never_starts_before_its_release() -> None:
    sched = free_schedule()
    job = single_job(VisitTask(id="v", location=(3.0, 0.0), release_at=8.0), "r1", 2.0)
    assert job is not None and job.not_before == 8.0
    assert sched.best_insertion(job, "makespan", 2.0).leg.finish_time == 11.0


def test_one_robot_cannot_take_a_box_that_needs_two() -> None:
    task = PushTask(id="b", box=(1.0, 0.0), goal=(2.0, 0.0), solo_speed=0.0, joint_speed=1.0)
    assert single_job(task, "r1", 0.0) is None
    assert single_job(RendezvousTask(id="m"), "r1", 0.0) is None


def test_nothing_is_inserted_before_a_started_leg() -> None:
    sched = free_schedule()
    sched.commit(sched.insertion_at(visit("far", 10.0, not_before=1.0), 0, 0.0))
    near = visit("near", 1.0)
    assert sched.best_insertion(near, "makespan", 0.5).index == 0  # not left yet: in front
    assert sched.best_insertion(near, "makespan", 1.0).index == 1  # leaving now: behind
    assert sched.best_insertion(near, "makespan", 2.0).index == 1  # on its way: behind
    sched.mark_started("far")
    assert sched.insertion_positions(0.0) == range(1, 2)
    with pytest.raises(ValueError, match="allowed"):
        sched.insertion_at(near, 0, 0.0)


def meet_job(task_id: str, point: tuple[float, float], at: float) -> Job:
    return Job(
        task=RendezvousTask(id=task_id), role="meet", team=("r1", "r2"), meet_point=point, meet_time=at
    )


def test_a_pair_leg_is_an_anchor_and_keeps_its_meeting_when_earlier_work_is_cancelled() -> None:
    sched = free_schedule()
    sched.commit(sched.insertion_at(visit("v", 0.0, 8.0), 0, 0.0))  # done at 8 at (0, 8)
    leg = sched.append_pair(meet_job("m", (6.0, 8.0), 20.0))  # arrives at 14, waits to 20
    assert (leg.start_time, leg.finish_time) == (8.0, 20.0)
    assert leg.route[-2:] == ((14.0, 6.0, 8.0), (20.0, 6.0, 8.0))
    assert sched.best_insertion(visit("w", 0.0, 1.0), "makespan", 0.0).index == 2
    removal = sched.remove("v", 0.0)
    assert removal is not None and not removal.was_started and not removal.missed
    (retimed,) = removal.retimed
    assert retimed.start_time == 0.0 and retimed.finish_time == 20.0
    assert retimed.route[1] == (10.0, 6.0, 8.0), "goes straight to the meeting, waits longer"


def test_a_pair_leg_that_cannot_make_its_meeting_after_retiming_is_reported_missed() -> None:
    # Planned at 5 m/s, the robot would reach the meeting from its visit at (20, 0); once it is
    # down to 1 m/s (a slowed robot), walking there from the start takes too long.  (At one
    # constant speed removing work never makes a robot later: shortest paths obey the triangle
    # inequality.)
    sched = free_schedule(speed=5.0)
    sched.commit(sched.insertion_at(visit("fast", 20.0), 0, 0.0))  # at (20, 0) at t=4
    sched.append_pair(meet_job("m", (21.0, 0.0), 6.0))
    with pytest.raises(MissedMeeting):
        sched.plan_pair_leg(meet_job("m2", (40.0, 0.0), 6.5))
    sched.speed = 1.0
    removal = sched.remove("fast", 0.0)
    assert removal is not None
    assert [leg.task_id for leg, _ in removal.missed] == ["m"]
    assert "after the agreed meeting time" in removal.missed[0][1]
    assert sched.legs == []


def test_cancelling_a_started_leg_stops_the_robot_where_it_is() -> None:
    sched = free_schedule()
    sched.commit(sched.insertion_at(visit("a", 10.0), 0, 0.0))
    sched.commit(sched.insertion_at(visit("b", 10.0, 5.0), 1, 0.0))
    removal = sched.remove("a", 4.0)
    assert removal is not None and removal.was_started
    assert removal.removed.route[-1] == pytest.approx((4.0, 4.0, 0.0))
    (b,) = removal.retimed
    assert b.route[0] == pytest.approx((4.0, 4.0, 0.0))
    assert b.finish_time == pytest.approx(4.0 + math.hypot(6.0, 5.0))
    assert (sched.origin_time, sched.origin_position) == (4.0, pytest.approx((4.0, 0.0)))


def test_cancelling_a_waiting_leg_in_the_middle_moves_the_rest_earlier() -> None:
    sched = free_schedule()
    for i, x in enumerate((5.0, 10.0, 15.0)):
        sched.commit(sched.insertion_at(visit(f"v{i}", x), i, -1.0))
    removal = sched.remove("v1", 1.0)
    assert removal is not None and not removal.was_started
    assert [leg.finish_time for leg in sched.legs] == [5.0, 15.0]
    assert sched.remove("nope", 1.0) is None


def test_a_stale_insertion_is_refused() -> None:
    sched = free_schedule()
    ins = sched.best_insertion(visit("a", 1.0), "makespan", 0.0)
    sched.commit(sched.insertion_at(visit("b", 2.0), 0, 0.0))
    with pytest.raises(StaleInsertion, match="version"):
        sched.commit(ins)


def test_completing_a_leg_moves_the_origin() -> None:
    sched = free_schedule()
    sched.commit(sched.insertion_at(visit("a", 3.0), 0, 0.0))
    sched.commit(sched.insertion_at(visit("b", 3.0, 4.0), 1, 0.0))
    done = sched.complete("b")  # finishing b finishes a too (they run in order)
    assert [leg.task_id for leg in done] == ["a", "b"]
    assert (sched.origin_time, sched.origin_position) == (7.0, (3.0, 4.0))
    assert sched.availability(10.0) == ((3.0, 4.0), 10.0)
