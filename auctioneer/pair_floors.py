"""Clearing with pair floors: award a bid only when no unpriced pair could beat it.

With ``MarketConfig.pair_floors`` an inviter may answer a partner's consent with a *pair floor*
(``Bids.pair_floors``): a price (s) its pair bid for that task would not go below, and the plan's
start (s), instead of the bid.  Most pair questions (a box-push meeting point, a rendezvous) never
matter: at 10 robots x 40 mixed tasks about one pair bid in ten ranks, while it stands, before the
point where a round's walk stops.  The book then holds exact bids and, per (task, pair), at most
one floor.

SSI's order is (team objective after award, price, task id, robots), non-decreasing in the price
(:mod:`auctioneer.bid_book`), so an unpriced pair bid of price ``q >= F`` ranks no earlier than
its floor's place ``(F, task, robots)`` would.  :func:`pair_floor_walk` walks the bids and the
floors together in that order, as :func:`auctioneer.bid_book.standing_walk` walks bids (a floor
taken as a bid of its price).  A floor it reads, of a task it had not awarded by then, could
stand for a bid that changes the round (wins, or stops the walk earlier): then the round awards
nothing and the next call asks for every floor the walk read (``CallForBids.price_pairs``: each
inviter prices its pair as in the call it stated the floor in, so the bid is the one it would
have sent there).  A walk that reads no such floor reads only bids up to its end, and every
unpriced bid ranks after that end, so its awards are the round's.  What is preserved:

    **every round that awards, awards what it would on the full prices, whenever every pair
    floor is honest** (no pair's price is below its floor): the same book up to the walk's end,
    so the same walk.  The rounds that only ask for pairs award nothing and change no schedule,
    so the rounds that award are those of the market without pair floors, in the same order.

Each round that asks prices at least one floor, so the market always ends.  A floor stands as a
bid stands: until one of its robots' schedules changes, its task is no longer open, or its plan's
start passes.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterable, Iterator, Sequence
from dataclasses import dataclass

from auctioneer.bid_book import BookKey
from auctioneer.clearing import Candidate


@dataclass(frozen=True, slots=True)
class StandingPairFloor:
    """A pair floor in the book: ``inviter``'s pair with ``partner`` for ``task_id`` costs at
    least ``floor`` (s), its plan starts at ``start_time`` (s); stated in ``auction_id``."""

    task_id: str
    inviter: str
    partner: str
    floor: float
    start_time: float
    auction_id: str

    @property
    def key(self) -> BookKey:
        """(task, sorted robots): the identity its bid would have in the book."""
        return self.task_id, tuple(sorted((self.inviter, self.partner)))

    @property
    def candidate(self) -> Candidate:
        """The floor as clearing sees a bid: at its floor's price."""
        return Candidate(task_id=self.task_id, robots=(self.inviter, self.partner), price=self.floor)


class PairFloorBook:
    """The pair floors that stand, by (task, sorted robots)."""

    def __init__(self) -> None:
        self._floors: dict[BookKey, StandingPairFloor] = {}

    def __len__(self) -> int:
        return len(self._floors)

    def __iter__(self) -> Iterator[StandingPairFloor]:
        return iter(self._floors.values())

    def get(self, key: BookKey) -> StandingPairFloor | None:
        """The floor under ``key`` (``None``: none stands)."""
        return self._floors.get(key)

    @property
    def tasks(self) -> set[str]:
        """The tasks with a floor in the book."""
        return {key[0] for key in self._floors}

    def add(self, floor: StandingPairFloor) -> None:
        """Book ``floor`` (it replaces the one of the same pair and task)."""
        self._floors[floor.key] = floor

    def pop(self, key: BookKey) -> StandingPairFloor | None:
        """Take the floor under ``key`` out (``None``: there was none)."""
        return self._floors.pop(key, None)

    def clear(self) -> None:
        """Drop every floor."""
        self._floors.clear()

    def drop_robots(self, robots: Collection[str]) -> None:
        """Drop every floor that names one of ``robots``."""
        self._floors = {k: f for k, f in self._floors.items() if not set(k[1]).intersection(robots)}

    def settle(
        self, now: float, auction_id: str, working: Collection[str], is_open: Callable[[str], bool]
    ) -> None:
        """Drop every floor whose bid could no longer win (at ``now``, s, in ``auction_id``), as
        :meth:`auctioneer.bid_book.StandingBook.settle` drops bids: its task is not open, one of
        its robots takes no work, or it is of an earlier round and its plan starts before ``now``."""
        self._floors = {
            k: f
            for k, f in self._floors.items()
            if is_open(f.task_id)
            and f.inviter in working
            and f.partner in working
            and not (f.auction_id != auction_id and f.start_time < now - 1e-6)
        }


def pair_floor_walk(
    exact: Iterable[Candidate], floors: Sequence[StandingPairFloor], *, multi_award: bool
) -> tuple[list[Candidate], list[StandingPairFloor]]:
    """The awards of the round if no pair floor could change them, else none and the floors to
    ask for.

    ``exact``: the round's candidate bids (after the clearing filters); ``floors``: the pair
    floors among the same candidates; ``multi_award``: many awards per round (the standing walk)
    or one.  The walk reads the bids and the floors in SSI's order, a floor as if it were a bid
    of its price, and stops at a stale one (a robot awarded earlier in the walk) or, one award
    per round, after the first award.  If it read no floor of a task still open there, its
    awards are the round's, exactly those of the full prices (see the module docstring); else
    the round awards nothing and every floor it read is asked for (returned)."""
    bounded = {f.key: f for f in floors}
    order = sorted([*exact, *(f.candidate for f in floors)], key=lambda c: (c.price, c.task_id, c.team))
    awarded: set[str] = set()
    busy: set[str] = set()
    winners: list[Candidate] = []
    asked: list[StandingPairFloor] = []
    for candidate in order:
        if candidate.task_id in awarded:
            continue  # its bid ranks after its task's award, whatever it is
        pair_floor = bounded.get((candidate.task_id, candidate.team))
        if pair_floor is not None:
            asked.append(pair_floor)  # its bid could rank here
        if busy.intersection(candidate.robots):
            break  # a stale bid: SSI would re-price this robot before going on
        if pair_floor is None:
            winners.append(candidate)
        # a floor goes on as if it won (its bid is likely near it), so the walk reads about as
        # far as it will once that bid is in
        awarded.add(candidate.task_id)
        busy.update(candidate.robots)
        if not multi_award:
            break
    if asked:
        return [], asked
    return winners, []
