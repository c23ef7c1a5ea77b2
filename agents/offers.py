"""What a robot promised: the offers behind its bids and trade quotes (what it checks an award
against), and the pairs it bounded with a floor instead of pricing.  Times are market seconds."""

from __future__ import annotations

from dataclasses import dataclass

from agents.pricing import Availability
from protocol.messages import Objective, TeamSlot


@dataclass(frozen=True, slots=True)
class BoundedPair:
    """A pair I stated a floor for (``Bids.pair_floors``) instead of pricing it: what its
    partner answered in auction ``auction_id``, to price it there once the market asks."""

    auction_id: str
    partner: Availability
    slots: tuple[TeamSlot, ...]


@dataclass(frozen=True, slots=True)
class Offer:
    """What the robot promised for an (auction, task, team): its start-time floor and objective,
    and for a pair the partner's top speed (m/s; a pushing team is no faster than its slower
    member)."""

    earliest_start: float
    objective: Objective
    availability: Availability | None = None
    partner_speed: float | None = None
    traded: bool = False
    """A trade quote: legs due to leave at the very instant are not yet under way (see
    :func:`agents.robot._trade_time`)."""


def offer_key(*robots: str) -> tuple[str, ...]:
    """The key of an offer: the bidders' ids, sorted (a pair's order is the solver's choice)."""
    return tuple(sorted(robots))
