"""How the auctioneer refuses a message: handlers raise :class:`Refuse` with a stable reason code
and a human detail; the state machine logs and counts it (``Log(event="refused")``)."""

from __future__ import annotations

MISSED_BIDS = frozenset({"late_bid", "closed_auction", "late_team_reply", "pair_without_consent"})
"""Refusals after which the sender's (and its partner's) standing bids are incomplete."""


class Refuse(Exception):
    """Internal: abandon handling a message; it is logged and counted as ``reason``."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(detail)
        self.reason = reason
        self.detail = detail
