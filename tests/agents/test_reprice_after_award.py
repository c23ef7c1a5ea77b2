"""A robot in a call's ``after_awards`` prices there only once it holds the award that named the
call (``Award.reprice_in``), whichever of the two arrives first (they travel on different keys)."""

from __future__ import annotations

from typing import Any

from agents.robot import RobotAgent
from auctioneer.bid_book import BookedBid
from protocol.actions import BROADCAST
from protocol.messages import Award, CallForBids, PushTask, TeamInvite, VisitTask
from tests.support.agents import SPEEDS, STARTS, WORLD, Bus, award_of, call_for_bids

NEAR = VisitTask(id="near", location=(4.0, 4.0))
MID = VisitTask(id="mid", location=(8.0, 2.0))
FAR = VisitTask(id="far", location=(17.0, 17.0))


def _bus(*names: str) -> Bus:
    bus = Bus(robots={n: RobotAgent(n, "s", WORLD, STARTS[n], SPEEDS[n]) for n in names})
    bus.start()
    return bus


def _call(bus: Bus, auction: str, tasks: tuple[Any, ...], **kw: Any) -> CallForBids:
    return call_for_bids(bus, auction, tasks, window=0.0, **kw)


def _award_of(bus: Bus, bid: BookedBid, reprice_in: str | None) -> Award:
    return award_of(bus, bid, reprice_in=reprice_in)


def _won_near(bus: Bus) -> Award:
    """a1 for every task; r1's bid for ``near`` is awarded with the next call named."""
    bus.send(BROADCAST, _call(bus, "a1", (NEAR, MID, FAR)))
    (bid,) = bus.bids(auction_id="a1", task_id="near")
    return _award_of(bus, bid, "a2")


def _kinds_since(bus: Bus, start: int) -> list[str]:
    """What r1 told the auctioneer since ``start``, its state updates aside."""
    return [m.kind for m in bus.to_auctioneer[start:] if m.kind != "robot_state"]


def _reference_prices() -> dict[str, float]:
    """What r1 bids for mid and far once it holds near, priced the one-at-a-time way."""
    bus = _bus("r1")
    award = _won_near(bus)
    bus.send("r1", award.model_copy(update={"reprice_in": None}))
    bus.send(BROADCAST, _call(bus, "a2", (MID, FAR), repricing=("r1",)))
    return {b.task_id: b.price for b in bus.bids(auction_id="a2")}


def test_a_call_that_comes_before_the_award_waits_for_it() -> None:
    bus = _bus("r1")
    award = _won_near(bus)
    start = len(bus.to_auctioneer)
    bus.send(BROADCAST, _call(bus, "a2", (MID, FAR), repricing=("r1",), after_awards=("r1",)))
    assert _kinds_since(bus, start) == []  # no price on the schedule without its new task
    bus.send("r1", award)
    assert _kinds_since(bus, start) == ["award_ack", "bids"]
    prices = {b.task_id: b.price for b in bus.bids(auction_id="a2")}
    assert prices == _reference_prices()


def test_a_call_that_comes_after_the_award_is_priced_at_once() -> None:
    bus = _bus("r1")
    award = _won_near(bus)
    start = len(bus.to_auctioneer)
    bus.send("r1", award)
    assert _kinds_since(bus, start) == ["award_ack"]
    bus.send(BROADCAST, _call(bus, "a2", (MID, FAR), repricing=("r1",), after_awards=("r1",)))
    assert _kinds_since(bus, start) == ["award_ack", "bids"]
    assert {b.task_id: b.price for b in bus.bids(auction_id="a2")} == _reference_prices()


def test_a_robot_not_named_in_after_awards_prices_at_once() -> None:
    bus = _bus("r1", "r2")
    bus.send(BROADCAST, _call(bus, "a1", (NEAR, MID)))
    start = len(bus.to_auctioneer)
    bus.send(BROADCAST, _call(bus, "a2", (MID,), repricing=("r1", "r2"), after_awards=("r1",)))
    senders = [m.sender for m in bus.to_auctioneer[start:] if m.kind == "bids"]
    assert senders == ["r2"]  # r1 waits for its award, r2 has none to wait for


def test_an_invitation_for_a_call_that_waits_is_answered_once_the_award_is_in() -> None:
    bus = _bus("r1", "r2")
    bus.send(BROADCAST, _call(bus, "a1", (NEAR, MID, FAR)))
    (bid,) = bus.bids(auction_id="a1", task_id="near", sender="r2")
    task = PushTask(id="b1", box=(3.0, 9.0), goal=(6.0, 9.0), solo_speed=0.0, joint_speed=1.0)
    bus.send(BROADCAST, _call(bus, "a2", (task,), repricing=("r2",), after_awards=("r2",)))
    invite = TeamInvite(
        swarm="s", sender="r1", msg_id=bus.next_id(), auction_id="a2", tasks=("b1",), partner="r2", speed=1.0
    )
    before = len(bus.sent)
    bus.send("r2", invite)
    assert [m.kind for _, _, m in bus.sent[before:]] == []  # r2 does not know its schedule yet
    bus.send("r2", _award_of(bus, bid, "a2"))
    replies = [m for _, to, m in bus.sent[before:] if m.kind == "team_reply" and to == "r1"]
    assert (
        len(replies) == 1 and replies[0].answers[0].ready_at > 0.0
    )  # after its new task, not from its start
