"""The pricing kernels' short cuts give the plain answers to the bit, on random visit schedules.

- a visit's clock plan (``VisitPricing.solo_plan`` run by ``agents.kinds.plan_clock``) times a
  leg as :func:`agents.schedule.build_leg` does;
- ``Schedule._insertion`` re-times the legs after a new one by their plans and stops once a leg
  departs as it does now: the same times as the plain re-timing of every leg
  (``tests/support/plain_insertion.py``), and the stop is taken where a floor absorbs the delay;
- a makespan scan started with a limit (``Schedule._scan_positions`` with a finite seed, any seed
  no lower than the clock of the last position) chooses what the scan with no limit chooses, or
  gives up.

Near ties come from visits at the place of a leg of the schedule: the positions just before and
just after that leg then cost the same up to float noise.  Schedules are built by best
insertion on generated worlds with obstacles, with departure floors late enough that some legs
wait (so a delay before them is absorbed).
"""

from __future__ import annotations

import math
import random

from hypothesis import given, settings
from hypothesis import strategies as st

from agents.kinds import plan_clock, pricing_for
from agents.routes import Geometry
from agents.schedule import Schedule, build_leg, single_job
from protocol.messages import VisitTask
from protocol.tasks import WireTask
from tests.support.market_runs import visit_only
from tests.support.plain_insertion import TIE, plain_timed_at, retimed

_SCENARIOS = [visit_only(seed, 2, 24) for seed in (5, 11)]
_GEOMETRY = [Geometry(s.world) for s in _SCENARIOS]
_TASKS = [[t.to_task() for t in s.tasks] for s in _SCENARIOS]


def _bits(*values: float) -> list[str]:
    return [v.hex() for v in values]


def _schedule(which: int, rng: random.Random, committed: int) -> tuple[Schedule, list[WireTask]]:
    """A schedule of ``committed`` visits (some waiting for a late floor), and the tasks left."""
    spec = _SCENARIOS[which].robots[0]
    tasks = list(_TASKS[which])
    rng.shuffle(tasks)
    sched = Schedule(geometry=_GEOMETRY[which], speed=spec.speed, origin_position=tuple(spec.position))
    for task in tasks[:committed]:
        job = single_job(task, spec.id, rng.choice([0.0, 0.0, 0.0, 40.0, 120.0, 300.0]))
        assert job is not None
        sched.commit(sched.best_insertion(job, "makespan", 0.0))
    return sched, tasks[committed:]


@settings(max_examples=30, deadline=None)
@given(which=st.integers(0, 1), seed=st.integers(0, 10_000))
def test_a_visit_plan_times_the_leg_as_build_leg(which: int, seed: int) -> None:
    rng = random.Random(seed)
    geo, spec = _GEOMETRY[which], _SCENARIOS[which].robots[0]
    hook = pricing_for("visit")
    for _ in range(20):
        start, task = rng.sample(_TASKS[which], 2)
        job = single_job(task, spec.id, rng.choice([0.0, 50.0, 100.0 + rng.random()]))
        assert job is not None
        prev = rng.uniform(0.0, 150.0)
        place = start.location  # type: ignore[attr-defined]
        plan = hook.solo_plan(geo, job, spec.speed, place)
        assert plan is not None
        leg = build_leg(geo, job, spec.speed, prev, place)
        assert _bits(plan_clock(prev, job.not_before, plan)) == _bits(leg.finish_time)
        assert plan[1] == leg.end_position
        assert hook.solo_clock(geo, job, spec.speed, prev, place) == (leg.finish_time, plan[1])


@settings(max_examples=40, deadline=None)
@given(which=st.integers(0, 1), seed=st.integers(0, 10_000), committed=st.integers(1, 16))
def test_an_insertion_anywhere_is_the_plain_re_timing(which: int, seed: int, committed: int) -> None:
    rng = random.Random(seed)
    sched, rest = _schedule(which, rng, committed)
    spec = _SCENARIOS[which].robots[0]
    for task in rest[:6]:
        job = single_job(task, spec.id, rng.choice([0.0, 0.0, 60.0]))
        assert job is not None
        for index in range(len(sched.legs) + 1):
            got = sched._insertion(job, index)
            want = plain_timed_at(sched, job, index)
            assert _bits(got.makespan, got.added_finish_time, got.start_time, got.finish_time) == _bits(
                want.makespan, want.added_finish_time, want.start_time, want.finish_time
            ), (index, len(sched.legs))


def test_an_insertion_stops_re_timing_where_a_floor_absorbs_the_delay() -> None:
    spec, tasks = _SCENARIOS[0].robots[0], _TASKS[0]
    sched = Schedule(geometry=_GEOMETRY[0], speed=spec.speed, origin_position=tuple(spec.position))
    floors = [0.0, 5_000.0, 0.0, 0.0]  # the second leg waits long: any delay before it is absorbed
    for task, floor in zip(tasks[:4], floors, strict=True):
        job = single_job(task, spec.id, floor)
        assert job is not None
        sched.commit(sched.insertion_at(job, len(sched.legs), 0.0))
    probe = single_job(tasks[5], spec.id, 0.0)
    assert probe is not None
    got = sched._insertion(probe, 0)
    want = plain_timed_at(sched, probe, 0)
    assert _bits(got.makespan, got.added_finish_time) == _bits(want.makespan, want.added_finish_time)
    assert got.makespan == sched.legs[-1].finish_time  # nothing after the waiting leg moved
    # the legs after the waiting one were read, not re-timed: their plans were never asked
    plans = sched._timing().plans
    assert plans[1] is not None and plans[2] is None and plans[3] is None


@settings(max_examples=40, deadline=None)
@given(
    which=st.integers(0, 1),
    seed=st.integers(0, 10_000),
    committed=st.integers(2, 16),
    offsets=st.lists(st.sampled_from([0.0, 0.3, 0.9, 1.0, 1.1, 2.0, 3.5, 1e3]), min_size=1, max_size=6),
)
def test_a_seeded_scan_chooses_what_the_plain_scan_chooses_or_gives_up(
    which: int, seed: int, committed: int, offsets: list[float]
) -> None:
    rng = random.Random(seed)
    sched, rest = _schedule(which, rng, committed)
    spec = _SCENARIOS[which].robots[0]
    now = rng.choice([0.0, 0.0, 10.0])
    positions = sched.insertion_positions(now)
    # twins: a visit at the place of a leg (the last one, or any), staying less long: the two
    # positions beside that leg then cost the same up to float noise, a near tie
    twins = [
        VisitTask(id=f"twin{k}", location=leg.job.task.location, service_time=0.0)  # type: ignore[attr-defined]
        for k, leg in enumerate([sched.legs[-1], rng.choice(sched.legs)])
    ]
    for task in [*rest[:4], *twins]:
        job = single_job(task, spec.id, now + rng.choice([0.0, 0.0, 30.0, 200.0]))
        assert job is not None
        timed, mine = sched._timing(), sched._memo(job)
        costs = [retimed(sched, job, i) for i in positions]
        plain = sched._scan_positions(job, mine, positions, timed, True, math.inf)
        assert plain is not None
        # the plain choice: the in-order tie rule over every position's cost
        keys = [(m, a, i) for i, (m, a) in zip(positions, costs, strict=True)]
        best = keys[0]
        for key in keys[1:]:
            if key[0] < best[0] - TIE or (key[0] <= best[0] + TIE and key[1:] < best[1:]):
                best = key
        assert plain[1] == best
        # seeds at and just above every position's clock no lower than the last one's, in tie margins
        floor = costs[-1][0]
        for clock in sorted({m for m, _ in costs if m >= floor}):
            for offset in offsets:
                seeded = sched._scan_positions(job, mine, positions, timed, True, clock + offset * TIE)
                assert seeded is None or seeded[1] == best, (clock, offset, seeded[1], best)
        assert sched.best_insertion(job, "makespan", now).index == best[2]
