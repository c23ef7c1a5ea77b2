"""Standing bids and many SSI awards per round.

A robot's bid stays valid until its schedule changes, and a robot's schedule changes only when
the auctioneer sends it an ``Award``, a ``CancelTask`` or a ``Release`` (or it reports a task
failed).  So the auctioneer keeps every valid bid in a *book*, and after a round asks only the
robots whose schedules changed to price again (``CallForBids.repricing``); the bids of the others
still stand.

:func:`standing_awards` then lets one round do the work of several SSI rounds.  SSI's order is
the ranking key of :func:`auctioneer.clearing.ranking_key`: (team objective after award, price,
task id, robots).  Under both objectives the first component is non-decreasing in the price
(``max(current, price)``, ``current + price``), so the order is the order of (price, task,
robots) whatever ``current`` is: awarding a bid never re-orders the bids of other robots.

Walk the book in that order, award a bid whenever its task is still open, and stop at the first
bid (of a still-open task) that names a robot awarded earlier in the walk.  What is preserved:

    **the same awards, in the same order, as one-at-a-time SSI on the same bids, whenever prices
    are monotone** — i.e. whenever the bids a robot makes after it gained a task rank no earlier
    than the bids of that robot they replace (no price falls, no new team appears).

Proof sketch: one-at-a-time SSI awards the first bid b1; it then drops b1's task and re-prices
b1's robots R1.  The bids not involving R1 are unchanged; the fresh bids involving R1 rank no
earlier than their stale versions, hence no earlier than the first stale bid ``s`` in the order.
So SSI's next pick is the first remaining bid disjoint from R1 if it ranks before ``s`` — the
walk's next award — and otherwise it is not known without re-pricing: the walk stops.

Prices are monotone for insertion-only schedules over shortest-path (triangle-inequality)
distances: adding a task to a schedule never makes inserting another one cheaper, nor a later
availability a pair's plan faster.  They are not monotone where a robot re-plans its whole
schedule (route improvement), which is why robots only re-order their routes in trade rounds,
after the allocation.

References: Koenig, Keskinocak, Tovey, "Progress on agent coordination with cooperative auctions",
AAAI 2010 (SSI); Dias et al., "Market-based multirobot coordination: a survey and analysis",
Proc. IEEE 2006 (bids that persist between auctions).
"""

from __future__ import annotations

import bisect
from collections import Counter
from collections.abc import Callable, Collection, Iterable, Iterator
from dataclasses import dataclass
from typing import ClassVar, Literal

from auctioneer.clearing import Candidate
from protocol.messages import Bid, Bids, Objective, PlanSummary


@dataclass(frozen=True, slots=True)
class BookedBid:
    """One bid as the market keeps it: a ``Bid`` of a ``Bids`` frame, with the frame's sender,
    message id and auction (``price`` and ``values`` in seconds, as on the wire)."""

    kind: ClassVar[Literal["bids"]] = "bids"
    sender: str
    msg_id: str
    auction_id: str
    task_id: str
    price: float
    plan: PlanSummary
    values: tuple[float, ...]

    @classmethod
    def of(cls, frame: Bids, bid: Bid) -> BookedBid:
        """The bid ``bid`` of ``frame``."""
        return cls(frame.sender, frame.msg_id, frame.auction_id, bid.task_id, bid.price, bid.plan, bid.values)


def standing_awards(candidates: Iterable[Candidate], objective: Objective, current: float) -> list[Candidate]:
    """The awards of consecutive SSI rounds that need no re-pricing (see the module docstring).

    ``current`` is the team objective (s) before the round.  The first award is always SSI's
    (:func:`auctioneer.clearing.clear_sequential`); ``[]`` when there is no candidate.
    """
    # the order of ``ranking_key``: its first component is non-decreasing in the price, so
    # (price, task, robots) compares every two candidates alike, without the objective's sums
    return standing_walk(sorted(candidates, key=lambda c: (c.price, c.task_id, c.team)))


def standing_walk(order: Iterable[Candidate]) -> list[Candidate]:
    """:func:`standing_awards` of candidates already in (price, task, sorted robots) order: the
    walk stops at the first stale bid, so it reads only a prefix of ``order``."""
    awarded: set[str] = set()
    busy: set[str] = set()
    winners: list[Candidate] = []
    for candidate in order:
        if candidate.task_id in awarded:
            continue  # SSI drops the bids of a task once it is awarded
        if busy.intersection(candidate.robots):
            break  # a stale bid: SSI would re-price this robot before going on
        winners.append(candidate)
        awarded.add(candidate.task_id)
        busy.update(candidate.robots)
    return winners


BookKey = tuple[str, tuple[str, ...]]
"""(task, sorted robots): a bid's identity in the book."""
_Rank = tuple[float, str, tuple[str, ...]]


@dataclass(frozen=True, slots=True)
class _Entry:
    bid: BookedBid
    auction_id: str
    """The auction the bid answered."""
    candidate: Candidate
    rank: _Rank
    """(price, task, sorted robots): the walk's order."""
    kind: tuple[bool, bool]
    """(a team may do the task, the task is only a meeting): what ``teams_first`` and
    ``meetings_last`` filter on."""


class StandingBook:
    """The book of standing bids, kept so that a round's clearing touches what changed.

    A bid enters when its round clears and then stands until it is dropped: by the robots whose
    schedules changed (:meth:`drop_robots`), when it wins (:meth:`pop`), or when :meth:`settle`
    finds that it no longer may win.  Whether a bid may win changes only with its task's state,
    its robots' availability and (a pair's fixed meeting) the clock, so :meth:`settle` checks the
    bids of the tasks whose state changed since the last check (:meth:`touch`), of the robots
    that stopped taking work since, the pair bids and the bids new since, instead of every bid;
    the result is the same book as checking every bid.  The bids are kept in the walk's order,
    (price, task, sorted robots), so :meth:`walk` reads only the prefix the walk needs.
    """

    def __init__(self) -> None:
        self._entries: dict[BookKey, _Entry] = {}
        self._order: list[_Rank] = []
        self._sorted = True
        self._by_task: dict[str, set[BookKey]] = {}
        self._by_robot: dict[str, set[BookKey]] = {}
        self._pairs: set[BookKey] = set()
        self._new: set[BookKey] = set()
        """Bids added since the last :meth:`settle`: checked in full there."""
        self._touched: set[str] = set()
        self._working: frozenset[str] = frozenset()
        """The robots that took work at the last :meth:`settle`: every bid then named only them."""
        self._kinds: Counter[tuple[bool, bool]] = Counter()

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, key: object) -> bool:
        return key in self._entries

    @property
    def tasks(self) -> Collection[str]:
        """The tasks with a bid in the book."""
        return self._by_task.keys()

    def candidates(self) -> list[Candidate]:
        """Every bid in the book, as clearing sees it (in the order the bids were added)."""
        return [entry.candidate for entry in self._entries.values()]

    def pairs(self) -> Iterator[BookedBid]:
        """The bids of teams (a pair's plan has a fixed meeting)."""
        return (self._entries[key].bid for key in self._pairs)

    def count(self, *, team: bool | None = None, meeting: bool | None = None) -> int:
        """How many bids are for tasks a team may do (``team``) and only meetings (``meeting``)
        (``None``: either)."""
        return sum(
            n
            for (is_team, is_meeting), n in self._kinds.items()
            if (team is None or team == is_team) and (meeting is None or meeting == is_meeting)
        )

    def add(self, key: BookKey, bid: BookedBid, auction_id: str, *, team: bool, meeting: bool) -> None:
        """Book ``bid`` (of ``auction_id``) under ``key``; ``team``, ``meeting``: its task's kind."""
        if key in self._entries:
            self._drop(key)
        candidate = Candidate(task_id=bid.task_id, robots=bid.plan.robots, price=bid.price)
        entry = _Entry(bid, auction_id, candidate, (bid.price, key[0], key[1]), (team, meeting))
        self._entries[key] = entry
        self._order.append(entry.rank)
        self._sorted = False
        self._by_task.setdefault(key[0], set()).add(key)
        for robot in key[1]:
            self._by_robot.setdefault(robot, set()).add(key)
        if len(key[1]) > 1:
            self._pairs.add(key)
        self._new.add(key)
        self._kinds[entry.kind] += 1

    def pop(self, key: BookKey) -> tuple[BookedBid, str]:
        """Take the bid under ``key`` out of the book: (the bid, the auction it answered)."""
        entry = self._entries[key]
        self._drop(key)
        return entry.bid, entry.auction_id

    def drop_robots(self, robots: Collection[str]) -> None:
        """Drop every bid that names one of ``robots``."""
        self._drop_all({key for robot in robots for key in self._by_robot.get(robot, ())})

    def clear(self) -> None:
        """Drop every bid."""
        for store in (self._entries, self._by_task, self._by_robot, self._pairs, self._new, self._kinds):
            store.clear()
        self._order = []
        self._sorted = True
        self._touched.clear()

    def touch(self, task_id: str) -> None:
        """``task_id`` changed state: :meth:`settle` checks its bids again."""
        if task_id in self._by_task:
            self._touched.add(task_id)

    def settle(
        self, now: float, auction_id: str, working: frozenset[str], is_open: Callable[[str], bool]
    ) -> None:
        """Drop every bid that may no longer win (at ``now``, s, in round ``auction_id``): its task
        is not open (``is_open``), one of its robots does not take work (not in ``working``), or
        it is a team's bid of an earlier round whose plan starts before ``now``."""
        doomed = {key for robot in self._working - working for key in self._by_robot.get(robot, ())}
        for task_id in self._touched:
            if not is_open(task_id):
                doomed.update(self._by_task.get(task_id, ()))
        for key in self._new:
            if key in self._entries and not (is_open(key[0]) and working.issuperset(key[1])):
                doomed.add(key)
        for key in self._pairs:
            entry = self._entries[key]
            if entry.auction_id != auction_id and entry.bid.plan.start_time < now - 1e-6:
                doomed.add(key)
        self._drop_all(doomed)
        self._touched.clear()
        self._new.clear()
        self._working = working

    def walk(self) -> Iterator[Candidate]:
        """The bids in (price, task, sorted robots) order."""
        if not self._sorted:
            self._order.sort()  # the sorted prefix and the new tail: a merge
            self._sorted = True
        entries = self._entries
        return (entries[(rank[1], rank[2])].candidate for rank in self._order)

    def _drop_all(self, keys: Collection[BookKey]) -> None:
        if len(keys) * 8 <= len(self._order):  # a search each (and a short move of the rest)
            for key in keys:
                self._drop(key)
            return
        # a large share at once: one pass over the order
        ranks = {rank for key in keys if (rank := self._forget(key)) is not None}
        self._order = [rank for rank in self._order if rank not in ranks]

    def _drop(self, key: BookKey) -> None:
        rank = self._forget(key)
        if rank is None:
            return
        if not self._sorted:
            self._order.sort()
            self._sorted = True
        i = bisect.bisect_left(self._order, rank)
        del self._order[i]

    def _forget(self, key: BookKey) -> _Rank | None:
        """Remove ``key`` from everything but the order; its rank (``None``: not booked)."""
        entry = self._entries.pop(key, None)
        if entry is None:
            return None
        keys = self._by_task[key[0]]
        keys.discard(key)
        if not keys:
            del self._by_task[key[0]]
        for robot in key[1]:
            mine = self._by_robot[robot]
            mine.discard(key)
            if not mine:
                del self._by_robot[robot]
        self._pairs.discard(key)
        self._new.discard(key)
        self._kinds[entry.kind] -= 1
        return entry.rank
