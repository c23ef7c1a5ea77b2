"""The price book: a price it gives for a schedule is the price a fresh best insertion finds on
that schedule, to the bit, whether it was written down for this schedule, an equal copy, or the
schedule a robot priced a swap on before it gave the task up; schedules that price differently
never share a page.

The oracle is :func:`agents.trading.value_with_insertion` on the schedule itself, with nothing
remembered.
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from agents.price_book import Price, PriceBook
from agents.routes import TIME_TOLERANCE, Geometry
from agents.schedule import Job, Schedule, single_job
from agents.trading import releasable, schedule_without, trial_copy, value_with_insertion
from meetpoint import GeometryError
from protocol.messages import Objective
from tests.support import schedules
from tests.support.market_runs import visit_only

_SCENARIO = visit_only(5, 3, 20)
_GEOMETRY = Geometry(_SCENARIO.world)
_TASKS = [t.to_task() for t in _SCENARIO.tasks]
_NOW = -2 * TIME_TOLERANCE  # the instant a trade call at 0 s sees


def _schedule(robot: int, held: list[int]) -> Schedule:
    return schedules.committed(_SCENARIO, _GEOMETRY, robot, _TASKS, held)


def _plain(schedule: Schedule, job: Job, objective: Objective) -> Price:
    fresh = trial_copy(schedule)  # nothing this schedule's pricing remembers is read
    try:
        value, insertion = value_with_insertion(fresh, job, objective, _NOW)
    except GeometryError:
        return None
    return value, insertion.start_time, insertion.finish_time


@settings(max_examples=30, deadline=None)
@given(
    robot=st.integers(0, 2),
    held=st.lists(st.integers(0, 19), min_size=1, max_size=7, unique=True),
    objective=st.sampled_from(["makespan", "total-time"]),
)
def test_the_book_prices_as_a_fresh_insertion_on_every_schedule_with_those_contents(
    robot: int, held: list[int], objective: Objective
) -> None:
    spec = _SCENARIO.robots[robot]
    schedule = _schedule(robot, held)
    jobs = [job for k, t in enumerate(_TASKS) if k not in held and (job := single_job(t, spec.id, _NOW))]
    book = PriceBook()
    gives = [_TASKS[k].id for k in held if releasable(schedule, _TASKS[k].id, _NOW)]
    assert len(gives) == len(held)  # visits, none departed before 0 s: the loop below runs for each
    for give in gives:
        without = schedule_without(schedule, give, _NOW)
        page = book.page(without, _NOW)
        for job in jobs:
            assert page.price(without, job, objective, _NOW) == _plain(without, job, objective)
        copy = trial_copy(without)
        assert book.page(copy, _NOW) is page  # equal contents, the same jobs: the same page
        for job in jobs:
            assert page.find(job, objective) == (True, _plain(copy, job, objective))
    if gives:
        # the robot gives the task up: its schedule is now the one it priced the swap on
        priced = book.page(schedule_without(schedule, gives[-1], _NOW), _NOW)
        schedule.remove(gives[-1], _NOW)
        assert book.page(schedule, _NOW) is priced
        for job in jobs:
            assert priced.price(schedule, job, objective, _NOW) == _plain(schedule, job, objective)


def test_schedules_that_price_differently_do_not_share_a_page() -> None:
    schedule = _schedule(0, [2, 5, 8, 11])
    book = PriceBook()
    page = book.page(schedule, _NOW)
    job = single_job(_TASKS[0], _SCENARIO.robots[0].id, _NOW)
    assert job is not None
    page.price(schedule, job, "makespan", _NOW)
    assert book.page(schedule, _NOW) is page
    assert book.page(schedule, 5.0) is not page  # another instant: another insertion anchor
    started = trial_copy(schedule)
    started.mark_started(schedule.legs[0].task_id)
    assert book.page(started, _NOW) is not book.page(schedule, _NOW)
    moved = trial_copy(schedule)
    moved.origin_time += 1.0
    assert book.page(moved, _NOW) is not book.page(schedule, _NOW)
    assert book.page(_schedule(0, [5, 2, 8, 11]), _NOW) is not book.page(schedule, _NOW)  # other jobs
    before = trial_copy(schedule)
    before.before_meetings = True
    assert book.page(before, _NOW) is not book.page(schedule, _NOW)


def test_a_page_prices_another_job_of_the_same_task_anew() -> None:
    schedule = _schedule(1, [3, 6, 9])
    page = PriceBook().page(schedule, _NOW)
    robot = _SCENARIO.robots[1].id
    now_job, later_job = single_job(_TASKS[0], robot, _NOW), single_job(_TASKS[0], robot, 60.0)
    assert now_job is not None and later_job is not None
    first = page.price(schedule, now_job, "makespan", _NOW)
    assert first == _plain(schedule, now_job, "makespan")
    later = page.price(schedule, later_job, "makespan", _NOW)  # leaves no earlier than 60 s
    assert later == _plain(schedule, later_job, "makespan") != first
    assert page.find(now_job, "makespan") == (False, None)  # the page keeps the last job's
