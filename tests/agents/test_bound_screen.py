"""``MakespanBound.screen``: the tasks a trade quote prices and the floor it states are those of
bounding every task with ``MakespanBound.of``, to the bit.

The screen estimates every bound at once with numpy (whose ``hypot`` may round differently) and
computes the exact bound only near the cap and near the least bound above it.  Caps are drawn
at, a rounding above and below, and around the bounds themselves, so the decisions that need the
exact bound are made often.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.insertion_bound import MakespanBound
from agents.routes import Geometry
from agents.schedule import Schedule, Task, single_job
from tests.support.market_runs import visit_only


class _Wobbly(MakespanBound):
    """Estimates off by a few units in the last place, up or down per task, as numpy's
    ``hypot`` may be: the screen's answers must not change."""

    wobble = 0

    def _estimates(self, tasks: Sequence[Task], not_before: Sequence[float]) -> npt.NDArray[np.float64]:
        estimate = super()._estimates(tasks, not_before)
        signs = np.array([(-1.0) ** (k + self.wobble) for k in range(len(tasks))])
        return estimate * (1.0 + signs * 4e-16 * (self.wobble % 3))


_SCENARIOS = [visit_only(seed, 3, 16) for seed in (2, 7)]
_GEOMETRY = [Geometry(s.world) for s in _SCENARIOS]


@settings(max_examples=60)
@given(
    which=st.integers(0, len(_SCENARIOS) - 1),
    robot=st.integers(0, 2),
    committed=st.lists(st.integers(0, 15), max_size=8, unique=True),
    now=st.sampled_from([0.0, 4.0, 15.0]),
    waits=st.lists(st.sampled_from([0.0, 0.0, 3.0, 40.0]), min_size=16, max_size=16),
    pick=st.integers(0, 10**6),
    nudge=st.sampled_from([0.0, 1e-15, -1e-15, 1e-12, -1e-12, 0.5, -0.5, 1e-9, -1e-9]),
    wobble=st.integers(0, 5),
)
def test_the_screen_prices_what_the_bounds_price_and_floors_at_their_least(
    which: int,
    robot: int,
    committed: list[int],
    now: float,
    waits: list[float],
    pick: int,
    nudge: float,
    wobble: int,
) -> None:
    scenario, geometry = _SCENARIOS[which], _GEOMETRY[which]
    spec = scenario.robots[robot]
    tasks = [t.to_task() for t in scenario.tasks]
    schedule = Schedule(geometry=geometry, speed=spec.speed, origin_position=tuple(spec.position))
    for k in committed:
        job = single_job(tasks[k], spec.id, 0.0)
        assert job is not None
        schedule.commit(schedule.best_insertion(job, "makespan", 0.0))
    jobs = [
        job
        for k, task in enumerate(tasks)
        if k not in committed and (job := single_job(task, spec.id, now + waits[k])) is not None
    ]
    if not jobs:
        return
    bound = _Wobbly(schedule, now)
    bound.wobble = wobble
    exact = [bound.of(job) for job in jobs]
    finite = sorted(b for b in exact if math.isfinite(b))
    cap = (finite[pick % len(finite)] if finite else 0.0) + nudge
    plain = [None if b <= cap else b for b in exact]
    for exactly in (False, True):
        screened = bound.screen(jobs, cap, exact=exactly)
        assert [s is None for s in screened] == [p is None for p in plain]
        above = [s for s in screened if s is not None]
        assert min(above, default=None) == min((p for p in plain if p is not None), default=None)
        if exactly:
            assert screened == plain
