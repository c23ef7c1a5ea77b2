"""``screen_swaps``: one screen of every exchange of a swap round decides, for each task given up
and each task taken, what ``MakespanBound.screen`` of that schedule decides, and states the same
least bound above the cap, to the bit.

Caps are drawn at, a rounding above and below, and around the exact bounds themselves, so the
decisions that need the exact bound are made often.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents import swap_screen
from agents.insertion_bound import MakespanBound
from agents.routes import Geometry
from agents.schedule import Job, single_job
from agents.swap_screen import screen_swaps
from agents.trading import releasable, schedule_without
from tests.support import schedules
from tests.support.market_runs import visit_only

_SCENARIOS = [visit_only(seed, 3, 16) for seed in (2, 7)]
_GEOMETRY = [Geometry(s.world) for s in _SCENARIOS]

_CASES = given(
    which=st.integers(0, len(_SCENARIOS) - 1),
    robot=st.integers(0, 2),
    committed=st.lists(st.integers(0, 15), min_size=1, max_size=8, unique=True),
    now=st.sampled_from([0.0, 4.0, 15.0]),
    waits=st.lists(st.sampled_from([0.0, 0.0, 3.0, 40.0]), min_size=16, max_size=16),
    pick=st.integers(0, 10**6),
    nudge=st.sampled_from([0.0, 1e-15, -1e-15, 1e-12, -1e-12, 0.5, -0.5, 1e-9, -1e-9, 3e-9, -3e-9]),
)


def _round(
    which: int, robot: int, committed: list[int], now: float, waits: list[float]
) -> tuple[list[MakespanBound], list[Job]]:
    """The bounds of a schedule without each task it may give up, and the jobs it could take."""
    scenario, geometry = _SCENARIOS[which], _GEOMETRY[which]
    spec = scenario.robots[robot]
    tasks = [t.to_task() for t in scenario.tasks]
    schedule = schedules.committed(scenario, geometry, robot, tasks, committed)
    gives = [tasks[k].id for k in committed if releasable(schedule, tasks[k].id, now)]
    bounds = [MakespanBound(schedule_without(schedule, give, now), now) for give in gives]
    jobs = [
        job
        for k, task in enumerate(tasks)
        if k not in committed and (job := single_job(task, spec.id, now + waits[k])) is not None
    ]
    return bounds, jobs


@settings(max_examples=80)
@_CASES
def test_one_screen_of_every_exchange_decides_as_each_bound_and_floors_at_their_least(
    which: int, robot: int, committed: list[int], now: float, waits: list[float], pick: int, nudge: float
) -> None:
    bounds, jobs = _round(which, robot, committed, now, waits)
    if not bounds or not jobs:
        return
    exact = [[bound.of(job) for job in jobs] for bound in bounds]
    finite = sorted(b for row in exact for b in row if math.isfinite(b))
    cap = (finite[pick % len(finite)] if finite else 0.0) + nudge
    screened = screen_swaps(bounds, jobs, cap)
    assert [[s is None for s in row] for row in screened] == [[b <= cap for b in row] for row in exact]
    above = [s for row in screened for s in row if s is not None]
    for s in above:
        assert s > cap
    assert min(above, default=None) == min((b for row in exact for b in row if b > cap), default=None)


def test_a_screen_without_its_slack_decides_wrongly_somewhere(monkeypatch: pytest.MonkeyPatch) -> None:
    """The check above can fail: with no slack the estimate alone decides, and it leaves out the
    bound's rounding margin, so an exchange whose bound is just at the cap is left out."""
    monkeypatch.setattr(swap_screen, "_SLACK", 0.0)
    wrong = 0
    for which in range(len(_SCENARIOS)):
        for robot in range(3):
            bounds, jobs = _round(which, robot, [0, 3, 5, 9], 0.0, [0.0] * 16)
            for bound in bounds:
                for job in jobs:
                    cap = bound.of(job)
                    if not math.isfinite(cap):
                        continue
                    screened = screen_swaps([bound], [job], cap)
                    wrong += screened[0][0] is not None
    assert wrong > 0
