"""The actions a robot produces while handling one event, in order, with the bids, floors and
invitations it gathers on the way: the robot sends them as one ``Bids`` frame per auction and
one ``TeamInvite`` frame per partner and auction once the event is handled."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from protocol.actions import Action, Log
from protocol.messages import Bid, PairFloor


@dataclass(slots=True)
class Outbox:
    """Actions produced while handling one event, in order."""

    actions: list[Action] = field(default_factory=list)
    bids: dict[str, list[Bid]] = field(default_factory=dict)
    """Auction -> bids priced while handling the event, sent together in one ``Bids`` frame."""
    done: dict[str, int] = field(default_factory=dict)
    """Auction -> all the bids sent in it, once the event finished my bidding there."""
    floors: dict[str, float] = field(default_factory=dict)
    """Auction -> my floor there (``Bids.floor``), when I priced it with floors and stopped."""
    pair_floors: dict[str, list[PairFloor]] = field(default_factory=dict)
    """Auction -> the pairs I bounded instead of pricing (``Bids.pair_floors``)."""
    invites: list[tuple[str, str, list[str]]] = field(default_factory=list)
    """(auction, partner, tasks) of the ``TeamInvite`` frames to send, in order."""
    open_invites: dict[tuple[str, str], list[str]] = field(default_factory=dict)
    """(auction, partner) -> the tasks of its frame in :attr:`invites` that more may join."""

    def invite(self, auction_id: str, partner: str, task_id: str, *, alone: bool) -> None:
        """Invite ``partner`` to ``task_id``: in the frame of that partner and auction, or
        (``alone``) in a frame of its own."""
        tasks = None if alone else self.open_invites.get((auction_id, partner))
        if tasks is None:
            tasks = []
            self.invites.append((auction_id, partner, tasks))
            if not alone:
                self.open_invites[(auction_id, partner)] = tasks
        tasks.append(task_id)

    def log(self, level: Literal["debug", "info", "warning", "error"], event: str, **detail: Any) -> None:
        self.actions.append(Log(level=level, event=event, detail=detail))
