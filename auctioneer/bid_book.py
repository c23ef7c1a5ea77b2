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

from collections.abc import Iterable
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
    order = sorted(candidates, key=lambda c: (c.price, c.task_id, c.team))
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
