"""``Schedule.best_insertion`` under ``makespan`` stops re-timing a position once its clock is
above the chosen position's makespan by more than the tie margin: it chooses what re-timing
every position out chooses, and every position it stops is one that could not have won.

Schedules of visits (some that wait for a later start) built by best insertion on generated
worlds with obstacles; the probes wait for their start too, so the departure floors bite.
"""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from agents.routes import Geometry
from agents.schedule import Schedule, single_job
from tests.support.market_runs import visit_only

_SCENARIOS = [visit_only(seed, 2, 18) for seed in (4, 9)]
_GEOMETRY = [Geometry(s.world) for s in _SCENARIOS]


@settings(max_examples=40)
@given(
    which=st.integers(0, len(_SCENARIOS) - 1),
    order=st.permutations(range(18)),
    committed=st.integers(2, 14),
    waits=st.lists(st.sampled_from([0.0, 0.0, 0.0, 5.0, 30.0, 90.0]), min_size=18, max_size=18),
    now=st.sampled_from([0.0, 0.0, 6.0]),
)
def test_a_stopped_position_could_not_win_and_the_choice_is_the_same(
    which: int, order: list[int], committed: int, waits: list[float], now: float
) -> None:
    scenario, geometry = _SCENARIOS[which], _GEOMETRY[which]
    spec = scenario.robots[0]
    tasks = [t.to_task() for t in scenario.tasks]
    schedule = Schedule(geometry=geometry, speed=spec.speed, origin_position=tuple(spec.position))
    for k in order[:committed]:
        job = single_job(tasks[k], spec.id, waits[k])
        assert job is not None
        schedule.commit(schedule.best_insertion(job, "makespan", 0.0))
    positions = schedule.insertion_positions(now)
    for k in order[committed:]:
        probe = single_job(tasks[k], spec.id, now + waits[k])
        assert probe is not None
        full = schedule._position_costs(probe, positions)
        pruned = schedule._position_costs(probe, positions, choosing_makespan=True)
        assert full == [schedule._cheap_costs(probe, i) for i in positions]
        keys = [(m, a, i) for i, (m, a) in zip(positions, full, strict=True)]
        best = min(keys)  # no meetings here: the least makespan wins, up to ties
        for key, got in zip(keys, pruned, strict=True):
            if got != (key[0], key[1]):
                assert got == (math.inf, math.inf) and key[0] > best[0], (key, best)
        chosen = schedule.best_insertion(probe, "makespan", now)
        plain_best = keys[0]
        for key in keys[1:]:
            if key[0] < plain_best[0] - 1e-9 or (key[0] <= plain_best[0] + 1e-9 and key[1:] < plain_best[1:]):
                plain_best = key
        assert chosen.index == plain_best[2]
        plain = schedule._insertion(probe, plain_best[2])
        assert (chosen.makespan, chosen.added_finish_time, chosen.start_time, chosen.finish_time) == (
            plain.makespan,
            plain.added_finish_time,
            plain.start_time,
            plain.finish_time,
        )
