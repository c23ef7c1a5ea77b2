"""``Schedule.best_insertion`` (memoised durations per job and place, pruned positions) chooses
the insertion the plain reference of ``tests/support/plain_insertion.py`` chooses, with the same
times to the bit, over random schedules that live through commits, removals, completions and
started legs while their memos stay warm.

The schedules mix visits, solo pushes and rendezvous legs (with ``before_meetings`` both ways),
departure floors that make legs wait, and probes whose ids come back as new task objects at new
places (a memo must not serve a replaced task).
"""

from __future__ import annotations

import contextlib
import random

from hypothesis import given, settings
from hypothesis import strategies as st

from agents.routes import Geometry
from agents.schedule import Job, Schedule, single_job
from meetpoint import World
from protocol.messages import PushTask, RendezvousTask, VisitTask
from tests.support.oracle import rect
from tests.support.plain_insertion import plain_best_insertion, retimed

_WORLD = World(obstacles=[rect(6.0, 6.0, 14.0, 12.0)], bounds=(0.0, 0.0, 20.0, 20.0), clearance=0.25)
_GEOMETRY = Geometry(_WORLD)


def _point(rng: random.Random) -> tuple[float, float]:
    while True:
        p = (round(rng.uniform(0.5, 19.5), 3), round(rng.uniform(0.5, 19.5), 3))
        if _WORLD.is_free(p):
            return p


def _task(rng: random.Random, task_id: str) -> VisitTask | PushTask:
    if rng.random() < 0.75:
        return VisitTask(id=task_id, location=_point(rng), service_time=rng.choice([0.0, 0.5, 1.5]))
    return PushTask(
        id=task_id,
        box=_point(rng),
        goal=_point(rng),
        solo_speed=round(rng.uniform(0.2, 1.0), 3),
        joint_speed=1.0,
    )


def _bits(*values: float) -> list[str]:
    return [v.hex() for v in values]


def _check(sched: Schedule, job: Job, now: float) -> None:
    positions = sched.insertion_positions(now)
    # the unpruned costs are the plain re-timing of every position, to the bit
    costs = sched._position_costs(job, positions)
    assert [_bits(*c) for c in costs] == [_bits(*retimed(sched, job, i)) for i in positions]
    for objective in ("makespan", "total-time"):
        got = sched.best_insertion(job, objective, now)
        want = plain_best_insertion(sched, job, objective, now)
        assert got.index == want.index, (objective, got.index, want.index)
        assert _bits(got.makespan, got.added_finish_time, got.start_time, got.finish_time) == _bits(
            want.makespan, want.added_finish_time, want.start_time, want.finish_time
        ), objective
        assert (got.leg.start_time, got.leg.finish_time) == (got.start_time, got.finish_time)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 100_000),
    legs=st.integers(0, 9),
    before_meetings=st.booleans(),
    steps=st.integers(1, 12),
)
def test_the_fast_insertion_is_the_plain_one_to_the_bit(
    seed: int, legs: int, before_meetings: bool, steps: int
) -> None:
    rng = random.Random(seed)
    sched = Schedule(
        geometry=_GEOMETRY,
        speed=rng.choice([0.8, 1.1, 1.7]),
        origin_position=_point(rng),
        before_meetings=before_meetings,
    )
    serial = 0
    for i in range(legs):
        if rng.random() < 0.15:  # a meeting far enough ahead that flexible legs may go before it
            task = RendezvousTask(id=f"m{i}", region=None)
            job = Job(
                task=task, role="meet", team=("r1", "r2"), meet_point=_point(rng), meet_time=400.0 + 30.0 * i
            )
            with contextlib.suppress(ValueError):  # a late meeting: left out
                sched.append_pair(job)
            continue
        job = single_job(_task(rng, f"t{i}"), "r1", rng.choice([0.0, 0.0, 20.0, 60.0]))
        assert job is not None
        sched.commit(sched.best_insertion(job, rng.choice(["makespan", "total-time"]), 0.0))
    now = 0.0
    for _ in range(steps):
        # probes: ids from a small pool, so an id priced before comes back at another place
        probe = single_job(_task(rng, f"p{rng.randrange(3)}"), "r1", now + rng.choice([0.0, 0.0, 15.0, 90.0]))
        assert probe is not None
        _check(sched, probe, now)
        action = rng.random()
        if action < 0.35:
            sched.commit(sched.best_insertion(probe, rng.choice(["makespan", "total-time"]), now))
            serial += 1
            # the probe's id is now taken: rename the legs' ids apart from the pool
            if sched.index_of(probe.task_id) is not None:
                sched.remove(probe.task_id, now)
                job = single_job(probe.task.model_copy(update={"id": f"c{serial}"}), "r1", probe.not_before)
                assert job is not None
                sched.commit(sched.best_insertion(job, "makespan", now))
        elif action < 0.5 and sched.legs:
            # a leg under way can only be cut if it is the first
            free = [leg for k, leg in enumerate(sched.legs) if k == 0 or not sched.is_started(leg, now)]
            sched.remove(rng.choice(free).task_id, now)
        elif action < 0.6 and sched.legs:
            done = sched.legs[0]
            now = max(now, done.finish_time)
            sched.complete(done.task_id)
        elif action < 0.75 and sched.legs:
            now = rng.choice([leg.start_time for leg in sched.legs]) + rng.choice([0.0, 1e-7])
            sched.mark_started(sched.legs[0].task_id)
