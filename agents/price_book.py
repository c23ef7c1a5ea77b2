"""Insertion prices a robot found in trade calls, by what the schedule priced holds, across calls.

A robot is asked again only after its schedule changed, so the trade memo
(:mod:`agents.trade_memo`, by schedule version) does not carry prices from one call to the
next.  Yet the schedules priced often recur: the schedule without a task it gave up in a swap
quote is its schedule in the next call once the task is gone; its schedule after taking a task
is, without that task, the one it priced inserts on before.  :meth:`Schedule.best_insertion`
reads of a schedule only its origin, started legs, whether it inserts before meetings, and per
leg the job (the same object), its start and finish times and where it ends, besides the job
inserted, the objective and the instant; so a price found for a schedule with the same
:data:`Contents` is the price a fresh computation finds, to the bit.
"""

from __future__ import annotations

from agents.routes import Point, TimedPoint
from agents.schedule import Job, Schedule
from agents.trading import value_with_insertion
from meetpoint import GeometryError
from protocol.messages import Objective

Price = tuple[float, float, float] | None
"""A robot's value (s) after the best insertion, and the new leg's start and finish (s);
``None``: the task cannot be reached from the schedule."""

_SCHEDULES = 64
"""Schedules a book remembers prices for; past that, the one priced first is forgotten."""


Contents = tuple[float, float, Point, bool, frozenset[str], tuple[tuple[float, float, TimedPoint], ...]]
"""What pricing reads of a schedule at an instant, but its jobs, compared by value: the instant,
the origin (s, m), whether it inserts before meetings, its started legs, and per leg its start
and finish times (s) and the last point of its route (where it ends).  The jobs are compared by
identity (:meth:`PriceBook.page`), since a job's task is compared field by field otherwise."""

_NONE_STARTED: frozenset[str] = frozenset()


def contents(schedule: Schedule, now: float) -> Contents:
    """:data:`Contents` of ``schedule`` at ``now`` (s)."""
    started = frozenset(schedule.started) if schedule.started else _NONE_STARTED
    legs = tuple((leg.start_time, leg.finish_time, leg.route[-1]) for leg in schedule.legs)
    return (now, schedule.origin_time, schedule.origin_position, schedule.before_meetings, started, legs)


class Page:
    """The prices found for schedules with one :class:`Contents` and the same jobs."""

    def __init__(self) -> None:
        self._prices: dict[tuple[str, Objective], tuple[Job, Price]] = {}

    def find(self, job: Job, objective: Objective) -> tuple[bool, Price]:
        """``(True, price)`` if this page has the price of this very ``job`` under ``objective``,
        else ``(False, None)``."""
        known = self._prices.get((job.task_id, objective))
        if known is None or known[0] is not job:
            return False, None
        return True, known[1]

    def price(self, schedule: Schedule, job: Job, objective: Objective, now: float) -> Price:
        """:data:`Price` of the best insertion of ``job`` into ``schedule`` at ``now`` (s), one
        of this page's schedules: the one on the page, else computed and written down."""
        known, found = self.find(job, objective)
        if known:
            return found
        try:
            value, insertion = value_with_insertion(schedule, job, objective, now)
        except GeometryError:
            found = None
        else:
            found = (value, insertion.start_time, insertion.finish_time)
        self._prices[(job.task_id, objective)] = (job, found)
        return found


class PriceBook:
    """One robot's prices by schedule contents (module docstring); one robot's schedules share
    geometry and speed, so they are not part of what is compared."""

    def __init__(self) -> None:
        self._pages: dict[Contents, tuple[tuple[Job, ...], Page]] = {}

    def page(self, schedule: Schedule, now: float) -> Page:
        """The page of the schedules with the contents and jobs ``schedule`` has at ``now`` (s):
        a new one if there is none."""
        key = contents(schedule, now)
        jobs = tuple(leg.job for leg in schedule.legs)
        found = self._pages.get(key)
        if found is not None and all(a is b for a, b in zip(found[0], jobs, strict=True)):
            return found[1]
        page = Page()
        self._pages[key] = (jobs, page)
        if len(self._pages) > _SCHEDULES:
            del self._pages[next(iter(self._pages))]  # the one written first
        return page
