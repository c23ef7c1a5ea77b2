"""What a robot remembers of a call for bids (an auction round, or a re-auction of held team
tasks): its tasks, deadline, objective and earliest start, for the invitations, answers and
awards that refer to it later.  Times are market seconds."""

from __future__ import annotations

from dataclasses import dataclass, field

from agents.schedule import Schedule, Task
from protocol.messages import REMEMBERED_CALLS, Objective

KEEP_AUCTIONS = REMEMBERED_CALLS
"""Auctions remembered (to answer late invitations and awards); older ones are forgotten."""


@dataclass(slots=True)
class Auction:
    auction_id: str
    tasks: dict[str, Task]
    deadline: float
    objective: Objective
    earliest_start: float
    robots: frozenset[str] = frozenset()
    """The swarm's robots as the call listed them (empty: the call did not say)."""
    held: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """A re-auction (``CallForBids.held_by``): task id -> the team holding it."""
    recreate: bool = False
    """A recreate step (``CallForBids.placed``, or a joint re-auction that could be one)."""
    trials: dict[str, Schedule | None] = field(default_factory=dict)
    """In a re-auction, task id -> my schedule without that task, for each task my team holds
    (``None``: my leg of it may not move any more)."""
    pair_floors: bool = False
    """``CallForBids.pair_floors``: I may bound a pair instead of pricing it."""
