"""The names of the auctioneer's timers: one per kind of wait, the id of what it waits for after
the colon (``deadline:a3``), so that a fired timer names what it ends and a stale one is known."""

from __future__ import annotations

JOIN_TIMER = "join"
RESYNC_TIMER = "resync"


def deadline_timer(auction_id: str) -> str:
    return f"deadline:{auction_id}"


def ack_timer(auction_id: str) -> str:
    return f"acks:{auction_id}"


def trade_timer(trade_id: str) -> str:
    return f"trade:{trade_id}"


def trade_ack_timer(trade_id: str) -> str:
    return f"tacks:{trade_id}"


def team_trade_timer(trade_id: str) -> str:
    return f"pairs:{trade_id}"


def team_ack_timer(trade_id: str) -> str:
    return f"packs:{trade_id}"


def release_timer(task_id: str) -> str:
    return f"release:{task_id}"


def cancel_timer(task_id: str) -> str:
    return f"cancel:{task_id}"
