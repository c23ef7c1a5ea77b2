"""Two held meetings whose recreation through the market improves the makespan, and robots that
answer its calls as real robots would (``tests/auctioneer/test_recreate_protocol.py`` and the
frame counts of ``tests/auctioneer/test_recreation_frames.py``)."""

from __future__ import annotations

from typing import Any

from protocol.messages import CallForBids, TradePrice, TradeQuote
from tests.support.auctioneer import SWARM, Market, one_bid, rendezvous

RECREATE = {"standing_bids": True, "multi_award": True, "trading": True, "recreate": True, "bid_window": 0.0}
HELD = {"m1": ("r1", "r2"), "m2": ("r2", "r3")}
NOW = {"r1": 10.0, "r2": 20.0, "r3": 20.0}
"""The plan: m1 by r1 + r2 (both end at 10 s), then m2 by r2 + r3 (both end at 20 s)."""
AFTER = {("m1", ("r1", "r3")): 5.0, ("m2", ("r2", "r3")): 8.0}
"""What the robots' bids say, on schedules without both: m1 by r1 + r3 ends at 5 s, m2 by r2 +
r3 at 8 s, or 9 s once r3 did m1 first."""


def market_with_two_held_meetings(**market: Any) -> tuple[Market, list[Any]]:
    m = Market([rendezvous("m1"), rendezvous("m2")], robots=("r1", "r2", "r3"), **{**RECREATE, **market})
    m.join("r1", "r2", "r3")
    out: list[Any] = []
    for task, (a, b) in HELD.items():
        auction = m.auction
        m.reply(b, a, task)
        m.bid(a, task, NOW[b], team=(a, b))
        m.fire("deadline")
        m.ack(a, task, auction=auction)
        out = m.ack(b, task, auction=auction)
    assert {t: m.auctioneer.task_team(t) for t in HELD} == HELD
    return m, out


def answer(m: Market, call: CallForBids) -> list[Any]:
    """Every robot asked answers ``call`` as the robots would: its quote (in the first step
    only), then its bids with each partner's consent (the smaller robot of a pair of two
    repricing robots prices it)."""
    placed = [p.task_id for p in call.placed]
    ended = {"r1": 0.0, "r2": 0.0, "r3": 0.0}
    for p in call.placed:
        for robot in p.plan.robots:
            ended[robot] = p.plan.finish_time
    asked = call.repricing or ("r1", "r2", "r3")
    out: list[Any] = []
    for robot in asked if call.quoted else ():
        release = tuple(
            TradePrice(task_id=t, value=0.0, start_time=1.0, finish_time=NOW[robot])
            for t, team in HELD.items()
            if robot in team
        )
        value = NOW[robot]
        out += m.deliver(
            TradeQuote(
                swarm=SWARM,
                sender=robot,
                msg_id=m.msg_id(),
                trade_id=call.auction_id,
                value=value,
                release=release,
            )
        )
    sent = {r: 0 for r in asked}
    for (task, team), finish in AFTER.items():
        if task in placed or not set(team) & set(asked):
            continue
        sender = next(r for r in team if r in asked)
        partner = next(r for r in team if r != sender)
        end = max(ended[r] for r in team) + finish - (4.0 if ended["r3"] else 0.0)
        out += m.reply(partner, sender, task, auction=call.auction_id)
        bid = one_bid(sender, task, end, team=team, values=(end, end))
        out += m.deliver(m.bids_frame(sender, [bid], auction=call.auction_id))
        sent[sender] += 1
    for robot in asked:
        out += m.bids_done(robot, sent[robot], auction=call.auction_id)
    return out
