"""Team trades at the auctioneer, message by message: a held team task is re-auctioned
(``CallForBids.held_by``), moved only when the team objective improves, every holder releases
before the new team is awarded, and an interrupted move (refused release, lost robot, refused
award) never leaves the task with two teams."""

from __future__ import annotations

from typing import Any

from auctioneer.lifecycle import TaskState
from protocol.actions import PeerLost
from protocol.messages import TeamAnswer, TeamReply, TradePrice, TradeQuote
from tests.support.auctioneer import SWARM, Market, logs, one_bid, refusals, rendezvous, sends

TEAM_TRADING = {
    "standing_bids": True,
    "multi_award": True,
    "trading": True,
    "team_trading": True,
    "bid_window": 0.0,
}


def market_with_a_held_pair_task() -> tuple[Market, list[Any]]:
    """r1 and r2 hold rendezvous m1 (both end at 10 s); r3 is idle.  Returns the actions after
    the last ack (the re-auction's call)."""
    m = Market([rendezvous("m1")], robots=("r1", "r2", "r3"), **TEAM_TRADING)
    m.join("r1", "r2", "r3")
    auction = m.auction
    m.reply("r2", "r1", "m1")
    m.bid("r1", "m1", 10.0, team=("r1", "r2"))
    for robot in ("r1", "r2", "r3"):
        m.bids_done(robot, int(robot == "r1"), auction=auction)
    m.ack("r1", "m1", auction=auction)
    out = m.ack("r2", "m1", auction=auction)
    assert m.auctioneer.task_team("m1") == ("r1", "r2")
    assert m.auctioneer.task_state("m1") is TaskState.COMMITTED
    return m, out


def quote(m: Market, robot: str, value: float, release: float | None = None) -> list[Any]:
    prices = (
        ()
        if release is None
        else (TradePrice(task_id="m1", value=release, start_time=1.0, finish_time=10.0),)
    )
    return m.deliver(
        TradeQuote(swarm=SWARM, sender=robot, msg_id=m.msg_id(), trade_id="p1", value=value, release=prices)
    )


def team_bid(m: Market, sender: str, team: tuple[str, ...], values: tuple[float, ...]) -> list[Any]:
    bid = one_bid(sender, "m1", max(values), team=team, values=values)
    return m.deliver(m.bids_frame(sender, [bid], auction="p1"))


def consent(m: Market, partner: str, inviter: str) -> list[Any]:
    return m.deliver(
        TeamReply(
            swarm=SWARM,
            sender=partner,
            msg_id=m.msg_id(),
            auction_id="p1",
            inviter=inviter,
            speed=1.0,
            answers=(TeamAnswer(task_id="m1", consent=True, position=(1.0, 1.0), ready_at=0.0, value=0.0),),
        )
    )


def done(m: Market, robot: str, bids: int) -> list[Any]:
    return m.bids_done(robot, bids, auction="p1")


def priced(m: Market, values: tuple[float, float] = (4.0, 4.0)) -> list[Any]:
    """Everyone prices re-auction p1: r1, r2 end at 0 s without m1; r2 + r3 would end at
    ``values``."""
    out = quote(m, "r1", 10.0, release=0.0) + quote(m, "r2", 10.0, release=0.0) + quote(m, "r3", 0.0)
    out += consent(m, "r3", "r2") + team_bid(m, "r2", ("r2", "r3"), values)
    return out + done(m, "r1", 0) + done(m, "r3", 0) + done(m, "r2", 1)


def release_ack(m: Market, robot: str, accepted: bool = True) -> list[Any]:
    return m.release_ack(robot, "p1", "m1", accepted)


def test_a_held_team_task_is_re_auctioned_with_its_team() -> None:
    _, out = market_with_a_held_pair_task()
    (call,) = sends(out, "call_for_bids")
    assert call.message.auction_id == "p1" and [t.id for t in call.message.tasks] == ["m1"]
    assert call.message.held_by == (("r1", "r2"),)
    assert logs(out, "team_trade_open")


def test_a_move_is_both_releases_then_the_award_then_every_ack() -> None:
    m, _ = market_with_a_held_pair_task()
    out = priced(m)
    releases = sends(out, "release")
    assert sorted(r.to for r in releases) == ["r1", "r2"] and sends(out, "award") == []
    assert m.auctioneer.task_team("m1") == ("r1", "r2")  # held by its team until both let go
    assert sends(release_ack(m, "r1"), "award") == []
    awards = sends(release_ack(m, "r2"), "award")
    assert sorted(a.to for a in awards) == ["r2", "r3"] and awards[0].message.auction_id == "p1"
    assert m.auctioneer.task_team("m1") == ("r2", "r3")
    m.ack("r2", "m1", auction="p1")
    assert m.auctioneer.task_state("m1") is TaskState.AWARDED  # every member consents
    out = m.ack("r3", "m1", auction="p1")
    assert m.auctioneer.task_state("m1") is TaskState.COMMITTED
    (trade,) = m.auctioneer.results()["trades"]
    assert (trade["task"], trade["from"], trade["to"], trade["trade"]) == ("m1", "r1+r2", "r2+r3", "p1")
    assert logs(out, "traded")


def test_no_move_when_the_team_objective_does_not_improve() -> None:
    m, _ = market_with_a_held_pair_task()
    out = priced(m, values=(10.0, 11.0))  # r3 would end later than the team does now
    assert sends(out, "release") == []
    assert m.auctioneer.task_team("m1") == ("r1", "r2") and m.auctioneer.results()["trades"] == []
    (cleared,) = logs(out, "team_trade_cleared")
    assert cleared.detail["move"] is None


def test_a_team_bid_without_every_members_consent_does_not_move_the_task() -> None:
    m, _ = market_with_a_held_pair_task()
    out = quote(m, "r1", 10.0, release=0.0) + quote(m, "r2", 10.0, release=0.0) + quote(m, "r3", 0.0)
    out += team_bid(m, "r2", ("r2", "r3"), (4.0, 4.0))  # r3 never consented
    out += done(m, "r1", 0) + done(m, "r3", 0) + done(m, "r2", 1)
    out += m.fire("pairs")
    assert sends(out, "release") == []
    assert m.auctioneer.task_team("m1") == ("r1", "r2")


def test_a_team_bid_without_member_values_is_refused() -> None:
    m, _ = market_with_a_held_pair_task()
    bid = one_bid("r2", "m1", 4.0, team=("r2", "r3"))
    assert refusals(m.deliver(m.bids_frame("r2", [bid], auction="p1"))) == ["missing_values"]


def test_a_refused_release_puts_the_task_back_on_the_market_held_by_no_team() -> None:
    m, _ = market_with_a_held_pair_task()
    priced(m)
    release_ack(m, "r1")
    out = release_ack(m, "r2", accepted=False)
    assert sends(out, "award") == []
    assert m.auctioneer.task_state("m1") is TaskState.OPEN and m.auctioneer.task_team("m1") == ()
    assert sorted(c.to for c in sends(out, "cancel")) == ["r1", "r2"]  # r2 drops its leg too
    # re-auctioned in an ordinary round: exactly one team gets it
    (call,) = sends(out, "call_for_bids")
    assert call.message.held_by == ()
    m.reply("r3", "r1", "m1")
    m.bid("r1", "m1", 6.0, team=("r1", "r3"))
    m.fire("deadline")
    assert m.auctioneer.task_team("m1") == ("r1", "r3")


def test_a_new_member_lost_before_the_releases_end_never_gets_the_task() -> None:
    m, _ = market_with_a_held_pair_task()
    priced(m)
    release_ack(m, "r1")
    m.event(PeerLost(robot="r3"))
    out = release_ack(m, "r2")
    assert sends(out, "award") == []
    assert m.auctioneer.task_state("m1") is TaskState.OPEN and m.auctioneer.task_team("m1") == ()


def test_a_holder_lost_during_the_releases_leaves_the_task_to_the_market() -> None:
    m, _ = market_with_a_held_pair_task()
    priced(m)
    release_ack(m, "r1")
    m.event(PeerLost(robot="r2"))
    assert m.auctioneer.task_state("m1") is TaskState.OPEN and m.auctioneer.task_team("m1") == ()
    assert refusals(release_ack(m, "r2")) == ["sender_not_alive"]


def test_a_refused_award_by_a_new_member_puts_the_task_back_on_the_market() -> None:
    m, _ = market_with_a_held_pair_task()
    priced(m)
    release_ack(m, "r1")
    release_ack(m, "r2")
    m.ack("r2", "m1", auction="p1")
    out = m.ack("r3", "m1", auction="p1", accepted=False, reason="schedule changed")
    assert m.auctioneer.task_state("m1") is TaskState.OPEN and m.auctioneer.task_team("m1") == ()
    assert [c.to for c in sends(out, "cancel")] == ["r2", "r3"]
    assert m.auctioneer.results()["trades"] == []


def test_missing_release_acks_are_withdrawn_at_the_timeout() -> None:
    m, _ = market_with_a_held_pair_task()
    priced(m)
    release_ack(m, "r1")
    out = m.fire("packs")
    assert m.auctioneer.task_state("m1") is TaskState.OPEN and m.auctioneer.task_team("m1") == ()
    assert sends(out, "award") == []


def test_a_started_team_task_is_not_re_auctioned() -> None:
    m = Market([rendezvous("m1")], robots=("r1", "r2", "r3"), **TEAM_TRADING)
    m.join("r1", "r2", "r3")
    auction = m.auction
    m.reply("r2", "r1", "m1")
    m.bid("r1", "m1", 10.0, team=("r1", "r2"))
    m.fire("deadline")
    m.ack("r1", "m1", auction=auction)
    m.progress("r1", "m1", "started")  # r1 left for the meeting before r2's ack came
    out = m.ack("r2", "m1", auction=auction)
    assert m.auctioneer.task_state("m1") is TaskState.IN_PROGRESS
    assert sends(out, "call_for_bids") == []
