"""Capped trade quotes: the robots price only the insertions that could make a move.

In a trade round under ``makespan`` (:mod:`auctioneer.trading`), :func:`choose_moves` makes a
move only if the team objective ``(max(baseline, values), sum of values)`` improves, which needs
its first component not to rise (``trade_threshold >= 0``).  A move to buyer ``B`` sets ``B``'s
value to its insert quote ``q`` (a swap: both robots' values to their swap quotes), so the new
first component is at least ``q``; and that component never rises from one move of a round to
the next.  So **no insert or swap quote above the round's first makespan ``M``** (the first
component before its first move) **can be in a move**, whatever the other quotes are: such a
quote is never part of an improving trial, and only improving trials compete for the best.

So the call carries a cap (``TradeCall.insert_cap``, :func:`insert_cap`): the auctioneer's
estimate of ``M`` when it opens the round.  A robot leaves out each insert and swap quote whose
value is certainly above the cap (:mod:`agents.insertion_bound`) and states the least of those
bounds, its *floor* (``TradeQuote.floor``).  In a round with swaps its insert quotes also rank
the tasks it quotes swaps for (the ``swap_candidates`` least): it prices, least bound first, the
tasks above the cap that ranking needs, until that many values lie below the next bound, so the
ranking is the one of the full quotes.  At clearing the auctioneer has ``M`` exactly: if every
floor is above it (:func:`short_floors` finds none), every quote left out is above ``M`` too,
could not have been in a move, and :func:`choose_moves` on the cut quotes makes the moves it
makes on the full ones: the same moves, in the same order, with the same quotes.  A standing
quote keeps its floor and ``M`` is the clearing's, so the test covers standing quotes too.

The estimate is each robot's value after the last round's moves, by their quotes, raised by
every award since (its price and plan finish), and the finished work's latest finish.  It can be
short (a robot's value grew past what the auctioneer knew): then some floor is at or below
``M``, and the round makes no move on the cut quotes; those robots are asked again, and every
later trade call of the market is uncapped (``trade_cap_short`` in the log).  That costs a
round; it never makes a move the full quotes would not.

``total-time`` is not capped: a move there must lower the sum, so an insert quote matters up to
the seller's saving, which a seller quoting in the same round has not told yet.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from auctioneer.trading import Move
from protocol.messages import Objective


def insert_cap(objective: Objective, known: Iterable[float]) -> float | None:
    """The ``TradeCall.insert_cap`` of a round (``None``: uncapped): the largest of ``known``,
    the values (s) the auctioneer expects the robots' schedules to end by, and the finished
    work's latest finish, under ``makespan``."""
    if objective != "makespan":
        return None
    return max(known, default=0.0)


def short_floors(
    values: Mapping[str, float], floors: Mapping[str, float], objective: Objective, baseline: float
) -> list[str]:
    """The robots (sorted) whose floor (s) is not above the round's first makespan: the
    ``max(baseline, values)`` of :func:`~auctioneer.trading.team_objective`.  None: every quote
    a robot left out is above it, and choosing on the cut quotes is exact."""
    if not floors:
        return []
    if objective != "makespan":
        return sorted(floors)  # a cap is only sent under makespan: a floor here is no proof
    first = max([baseline, *values.values()])
    return sorted(r for r, floor in floors.items() if not floor > first)


def values_after(
    values: Mapping[str, float], release: Mapping[tuple[str, str], float], moves: Iterable[Move]
) -> dict[str, float]:
    """The robots' values (s) once ``moves`` are made, by their quotes: a seller's its release
    quote (a swap's seller buys the other half: its swap quote), a buyer's its insert quote."""
    after = dict(values)
    moves = list(moves)
    for move in moves:
        if move.swap_with is None:
            after[move.seller] = release[(move.seller, move.task_id)]
    for move in moves:
        after[move.buyer] = move.quote.value
    return after
