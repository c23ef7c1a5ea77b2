"""Clearing with floors: award a bid only when no robot's unpriced tasks could beat it.

With ``MarketConfig.floors = k`` a call asks each robot that prices to price only its cheapest
single-robot tasks (by its own lower bounds, :mod:`agents.floors`) and to state a *floor*
(``Bids.floor``): a price (s) that none of the tasks it sent no bid for goes below.  The book
then holds, per robot, exact bids for some tasks and one floor for all the rest.

SSI's order is (team objective after award, price, task id, robots), and the first component is
non-decreasing in the price (see :mod:`auctioneer.bid_book`), so a bid that SSI has not seen,
of price ``q >= F``, ranks before an award of price ``p`` only if ``F <= p``.  So
:func:`floor_cut` keeps the awards the walk over the exact bids made (they are a prefix of that
order) while their price is *below every floor* of a robot that takes work, and stops at the
first award a floor reaches (a tie stops too: its unseen bid could name a smaller task id).
What is preserved:

    **the awards of the clearing rule on the full prices** — SSI's, in the same order, one per
    round or many (``multi_award``) — **whenever every floor is honest** (no robot's price of a
    task it did not bid for is below its floor).

The robots whose floor stopped the walk are asked, in the next call, to price more
(``CallForBids.deepen``: their standing bids and floor stand, each prices at least twice as many
of its other tasks); that is the one extra round trip a floor costs.  A round with floors and no
exact bid at all asks every robot with a floor.  Each deepening at least doubles what a robot
prices, so after a few it has priced every task and states no floor: the market always ends.

Floors apply to single-robot tasks only: a call with a team task in it asks every robot to price
every task, as without floors (and drops every floor in the book first).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from auctioneer.clearing import Candidate


def floor_cut(winners: Sequence[Candidate], floors: Mapping[str, float]) -> tuple[list[Candidate], list[str]]:
    """The awards of ``winners`` no floor can beat, and the robots to ask for more prices.

    ``winners``: the clearing rule's awards of the round on the exact bids, in SSI's order;
    ``floors``: robot -> floor (s), for every robot that takes work and stated one.  Returns the
    kept prefix of ``winners`` and, sorted, the robots whose floor stopped it (none when every
    award stands; every robot with a floor when there is no award at all), less those awarded.
    """
    lowest = min(floors.values(), default=float("inf"))
    kept: list[Candidate] = []
    for winner in winners:
        if lowest <= winner.price:
            break
        kept.append(winner)
    if winners and len(kept) == len(winners):
        return kept, []
    limit = winners[len(kept)].price if len(kept) < len(winners) else float("inf")
    busy = {r for w in kept for r in w.robots}
    return kept, sorted(r for r, f in floors.items() if f <= limit and r not in busy)
