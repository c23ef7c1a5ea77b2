"""A trade round driven by hand: a market whose allocation a trade improves, and quotes."""

from __future__ import annotations

from typing import Any

from protocol.messages import SwapPrice, TradePrice, TradeQuote
from tests.support.auctioneer import SWARM, Market, visit

TRADING = {"standing_bids": True, "multi_award": True, "trading": True, "bid_window": 0.0}


def market_with_a_bad_allocation(**market: Any) -> Market:
    """r1 holds v1 and v2 (ends at 10 s), r2 holds nothing: moving v2 to r2 halves the makespan."""
    m = Market([visit("v1"), visit("v2")], **{**TRADING, **market})
    m.join("r1", "r2")
    for task, price in (("v1", 4.0), ("v2", 10.0)):
        m.bid("r1", task, price)
        if task == "v1":
            m.bid("r1", "v2", 8.0)  # r2 does not bid: r1 gets both
        auction = m.auction
        m.fire("deadline")
        m.ack("r1", task, auction=auction)
    assert m.auctioneer.task_team("v1") == ("r1",) and m.auctioneer.task_team("v2") == ("r1",)
    return m


def quote(
    m: Market, robot: str, trade: str, value: float, floor: float | None = None, **prices: Any
) -> list[Any]:
    """``robot``'s ``TradeQuote`` in ``trade``: ``release=`` / ``insert=`` task -> value (s),
    ``swap=`` (task given, task taken) -> value (s)."""

    def entries(kind: str) -> tuple[TradePrice, ...]:
        return tuple(
            TradePrice(task_id=t, value=v, start_time=0.0, finish_time=v)
            for t, v in prices.get(kind, {}).items()
        )

    swaps = tuple(
        SwapPrice(give=give, take=take, value=v, start_time=0.0, finish_time=v)
        for (give, take), v in prices.get("swap", {}).items()
    )

    return m.deliver(
        TradeQuote(
            swarm=SWARM,
            sender=robot,
            msg_id=m.msg_id(),
            trade_id=trade,
            value=value,
            release=entries("release"),
            insert=entries("insert"),
            swap=swaps,
            floor=floor,
        )
    )
