"""Bidding with floors: price only the cheapest tasks, bound the rest.

A call with ``CallForBids.floors = k`` lets a robot price its single-robot tasks in the order of
a lower bound of each task's price and stop once ``k`` of the prices it found lie below the
bound of the next task: every task it did not price costs it at least that bound, its *floor*
(``Bids.floor``).  The auctioneer awards a bid only when no floor could beat it
(:mod:`auctioneer.floors`), so the allocation is SSI's on the full prices.

The lower bounds are the robot's own last prices.  A price never falls while the robot's
schedule only gains legs and the award time only moves on: inserting a task into a schedule with
more stops, or later, is never cheaper over shortest-path (triangle-inequality) distances — the
same monotonicity the standing bids rest on (:mod:`auctioneer.bid_book`).  So :class:`PriceBounds`
keeps its prices only while that holds: while the legs it last saw (those not finished since) are
still there, in the same order, the award time has not gone back and the objective is the same;
anything else (a release, a cancellation, a re-ordered route, a trade) forgets them all.

A task never priced (or priced before its bound was forgotten) has a bound from geometry
(:func:`reach_bound`; a visit: the straight line from where the robot's unmovable work ends, at
its top speed, plus the service time; 0 for other kinds): the larger of the two counts.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Collection, Iterable
from dataclasses import dataclass, field

from agents.schedule import Schedule, Task
from protocol.messages import Objective
from protocol.tasks.visit import VisitTask

_ROUNDING = 1e-9
"""Relative (and absolute, s) slack taken off a geometric bound: the shortest path's length,
summed segment by segment, may round below the straight line's."""

Price = Callable[[str], float | None]
"""Prices one task by id (s), ``None`` when the robot cannot bid for it."""


def is_subsequence(short: Iterable[str], long: Iterable[str]) -> bool:
    """Whether ``short`` appears in ``long`` in order (not necessarily contiguously)."""
    rest = iter(long)
    return all(any(item == other for other in rest) for item in short)


@dataclass(slots=True)
class PriceBounds:
    """Lower bounds (s) of a robot's prices, valid while its prices can only rise."""

    bounds: dict[str, float] = field(default_factory=dict)
    legs: tuple[str, ...] = ()
    """The task ids of the schedule's legs when the bounds were last checked, in order."""
    earliest: float = -math.inf
    """The award time (s) the bounds were last priced for."""
    objective: Objective | None = None

    def check(
        self, schedule: Schedule, finished: Collection[str], earliest: float, objective: Objective
    ) -> None:
        """Forget every bound unless prices can only have risen since the last check: the legs
        then (less those ``finished`` since) are still in ``schedule`` in the same order, the
        award time ``earliest`` (s) is no earlier and ``objective`` is the same."""
        legs = tuple(leg.task_id for leg in schedule.legs)
        kept = (t for t in self.legs if t not in finished)
        if objective != self.objective or earliest < self.earliest or not is_subsequence(kept, legs):
            self.bounds.clear()
        self.legs, self.earliest, self.objective = legs, earliest, objective

    def bound(self, task_id: str) -> float:
        """A lower bound (s) of the price of ``task_id`` (0 if it was never priced)."""
        return self.bounds.get(task_id, 0.0)

    def record(self, task_id: str, price: float) -> None:
        self.bounds[task_id] = price


def reach_bound(schedule: Schedule, task: Task, earliest: float, objective: Objective) -> float:
    """A lower bound (s) of the single-robot price of ``task`` in ``schedule`` from geometry alone.

    A new leg goes after the robot's unmovable work (:meth:`Schedule.insertion_anchor` at the
    award time ``earliest``), which ends at time ``t`` at point ``p``: whatever legs it follows,
    the robot reaches a visit's location no sooner than ``t + |p - location| / speed`` (it never
    moves faster than its speed, and a path is never shorter than the straight line), nor before
    the job may start; it finishes ``service_time`` later.  ``makespan``: the schedule's end
    after insertion is at least that finish and at least its end now (an insertion delays no leg
    less than 0 over triangle-inequality distances); ``total-time``: the sum of finish times
    grows by at least the task's own finish.  0 for kinds other than visits.
    """
    return ReachBounds(schedule, earliest, objective).of(task)


class ReachBounds:
    """:func:`reach_bound` of many tasks in one schedule as it is now: where and when its
    unmovable work ends is found once, for every task of a call (the same arithmetic)."""

    __slots__ = ("_earliest", "_end", "_makespan", "_speed", "_t", "_x", "_y")

    def __init__(self, schedule: Schedule, earliest: float, objective: Objective) -> None:
        anchor = schedule.insertion_anchor(earliest)
        if anchor < 0:
            t, (x, y) = schedule.origin_time, schedule.origin_position
        else:
            leg = schedule.legs[anchor]
            t, (x, y) = leg.finish_time, leg.end_position
        self._t, self._x, self._y = t, x, y
        self._speed, self._earliest = schedule.speed, earliest
        self._makespan = objective == "makespan"
        self._end = schedule.end_time

    def of(self, task: Task) -> float:
        """:func:`reach_bound` of ``task`` (s)."""
        return self.of_each((task,))[0]

    def of_each(self, tasks: Iterable[Task]) -> list[float]:
        """:meth:`of` each of ``tasks`` (s), in one loop: a call bounds every task it offers."""
        t, x, y, speed, earliest, end = self._t, self._x, self._y, self._speed, self._earliest, self._end
        makespan, hypot, keep = self._makespan, math.hypot, 1.0 - _ROUNDING
        out: list[float] = []
        for task in tasks:
            if not isinstance(task, VisitTask):
                out.append(0.0)
                continue
            lx, ly = task.location
            reach = max(t + hypot(lx - x, ly - y) / speed, earliest, task.release_at)
            finish = reach + task.service_time
            bound = max(finish, end) if makespan else finish
            out.append(max(0.0, bound * keep - _ROUNDING))
        return out


@dataclass(frozen=True, slots=True)
class Priced:
    """What :func:`price_cheapest` found: ``prices`` (task id -> s) of the tasks it priced and
    could bid for, ``tried`` every task it priced (bids or not), and ``floor`` (s): a lower bound
    of the price of every task it did not price (``None``: it priced them all)."""

    prices: dict[str, float]
    tried: frozenset[str]
    floor: float | None


def price_cheapest(
    task_ids: Iterable[str],
    bounds: PriceBounds,
    price: Price,
    k: int | None,
    lower: Callable[[str], float] | None = None,
) -> Priced:
    """Price ``task_ids`` in the order of their bounds (then id) until ``k`` prices lie below the
    bound of the next task (``None``: price them all); records every price as its new bound.
    ``lower``: another lower bound (s) of each task's price; a task's bound is the larger.

    The floor is the next task's bound: the order makes it the least bound of every task not
    priced, and a bound is never above the price.
    """
    least = dict.fromkeys(task_ids, 0.0)
    known = bounds.bounds
    for task_id in least:
        least[task_id] = max(known.get(task_id, 0.0), lower(task_id) if lower is not None else 0.0)
    # by bound, then id (ids are unique: the same order as sorting by the key (bound, id))
    order = [task_id for _, task_id in sorted(zip(least.values(), least, strict=True))]
    prices: dict[str, float] = {}
    found_sorted: list[float] = []
    for i, task_id in enumerate(order):
        next_bound = least[task_id]
        if k is not None and bisect.bisect_left(found_sorted, next_bound) >= k:
            return Priced(prices, frozenset(order[:i]), next_bound)
        found = price(task_id)
        if found is not None:
            prices[task_id] = found
            bisect.insort(found_sorted, found)
            bounds.record(task_id, found)
    return Priced(prices, frozenset(order), None)


@dataclass(slots=True)
class FloorBidding:
    """A robot's side of bidding with floors: its bounds, and what its standing bids cover.

    ``tried`` are the tasks its standing bids (or its finding that it cannot bid) cover since it
    last priced afresh (the auctioneer keeps those bids until it sends the robot an award, a
    cancellation or a release, and then asks it to price afresh), and ``k`` how many prices
    below its floor it last asked of itself.
    """

    bounds: PriceBounds = field(default_factory=PriceBounds)
    tried: set[str] = field(default_factory=set)
    k: int = 0

    def price(
        self,
        tasks: Iterable[Task],
        price: Price,
        *,
        k: int,
        deepen: bool,
        schedule: Schedule,
        finished: Collection[str],
        earliest: float,
        objective: Objective,
    ) -> Priced:
        """Price the single-robot ``task_ids`` of a call with ``CallForBids.floors = k``
        (``deepen``: named in ``CallForBids.deepen``; my standing bids stand, so I price only
        tasks they do not cover, twice as many below the floor as last time)."""
        self.bounds.check(schedule, finished, earliest, objective)
        by_id = {t.id: t for t in tasks}
        ids = list(by_id)
        if deepen:
            self.k = 2 * max(1, self.k)
            ids = [t for t in ids if t not in self.tried]
        else:
            self.k, self.tried = k, set()
        # every bound is taken before any price
        reach = dict(
            zip(ids, ReachBounds(schedule, earliest, objective).of_each(by_id[t] for t in ids), strict=True)
        )
        out = price_cheapest(
            ids, self.bounds, price, None if self.k >= len(ids) else self.k, reach.__getitem__
        )
        self.tried |= out.tried
        return out
