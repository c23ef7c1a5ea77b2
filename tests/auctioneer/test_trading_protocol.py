"""Trade rounds at the auctioneer, message by message: a move is release -> award -> ack, and an
interrupted one (refused release, lost robot, refused or missing ack) never leaves a task with
two holders; the auctioneer's record of who holds what stays single."""

from __future__ import annotations

from typing import Any

from auctioneer.lifecycle import TaskState
from protocol.actions import PeerLost
from tests.support.auctioneer import Market, logs, refusals, rendezvous, sends, visit
from tests.support.trading import TRADING, market_with_a_bad_allocation, quote


def release_ack(m: Market, robot: str, trade: str, task: str, accepted: bool = True) -> list[Any]:
    return m.release_ack(robot, trade, task, accepted)


def quoted(m: Market) -> list[Any]:
    """Both robots quote trade t1: r1 without v2 ends at 4 s, r2 with it at 6 s."""
    out = quote(m, "r1", "t1", 10.0, release={"v1": 6.0, "v2": 4.0})
    return out + quote(m, "r2", "t1", 0.0, insert={"v1": 5.0, "v2": 6.0})


def test_a_trade_round_follows_the_allocation_and_asks_everyone() -> None:
    m = market_with_a_bad_allocation()
    calls = sends(m.history, "trade_call")
    assert sorted(c.to for c in calls) == ["r1", "r2"]
    assert [t.id for t in calls[0].message.tasks] == ["v1", "v2"]
    assert calls[0].message.holders == ("r1", "r1")


def test_a_successful_move_is_release_then_award_then_ack() -> None:
    m = market_with_a_bad_allocation()
    out = quoted(m)
    (release,) = sends(out, "release")
    assert release.to == "r1" and release.message.task_id == "v2" and release.message.buyer == "r2"
    assert m.auctioneer.task_team("v2") == ("r1",)  # held by the seller until it lets go
    out = release_ack(m, "r1", "t1", "v2")
    (award,) = sends(out, "award")
    assert award.to == "r2" and award.message.auction_id == "t1"
    assert m.auctioneer.task_state("v2") is TaskState.AWARDED and m.auctioneer.task_team("v2") == ("r2",)
    out = m.ack("r2", "v2", auction="t1")
    assert m.auctioneer.task_state("v2") is TaskState.COMMITTED and m.auctioneer.task_team("v2") == ("r2",)
    assert [e["task"] for e in m.auctioneer.results()["trades"]] == ["v2"]
    assert logs(out, "traded")


def test_a_refused_release_keeps_the_task_with_its_holder() -> None:
    m = market_with_a_bad_allocation()
    quoted(m)
    out = release_ack(m, "r1", "t1", "v2", accepted=False)
    assert sends(out, "award") == []
    assert m.auctioneer.task_team("v2") == ("r1",) and m.auctioneer.task_state("v2") is TaskState.COMMITTED
    assert m.auctioneer.results()["trades"] == []


def test_a_buyer_lost_after_the_release_puts_the_task_back_on_the_market() -> None:
    m = market_with_a_bad_allocation()
    quoted(m)
    release_ack(m, "r1", "t1", "v2")
    out = m.event(PeerLost(robot="r2"))
    assert m.auctioneer.task_state("v2") is TaskState.OPEN
    # re-auctioned at once: the only robot left bids again and gets it back
    (call,) = sends(out, "call_for_bids")
    assert m.call_task_ids(call) == ["v2"]
    assert m.auctioneer.task_team("v2") == ()
    m.bid("r1", "v2", 10.0)
    m.fire("deadline")
    assert m.auctioneer.task_team("v2") == ("r1",)


def test_a_buyer_lost_before_the_release_ack_never_gets_the_task() -> None:
    m = market_with_a_bad_allocation()
    quoted(m)
    m.event(PeerLost(robot="r2"))
    out = release_ack(m, "r1", "t1", "v2")
    assert sends(out, "award") == []
    assert m.auctioneer.task_state("v2") is TaskState.OPEN  # the seller let go: re-auctioned
    assert m.auctioneer.task_team("v2") == ()


def test_a_seller_lost_during_the_trade_leaves_its_tasks_to_the_market() -> None:
    m = market_with_a_bad_allocation()
    quoted(m)
    m.event(PeerLost(robot="r1"))
    assert m.auctioneer.task_state("v2") is TaskState.OPEN and m.auctioneer.task_team("v2") == ()
    assert refusals(release_ack(m, "r1", "t1", "v2")) == ["sender_not_alive"]


def test_a_refused_trade_award_is_re_auctioned_without_counting_as_a_failed_attempt() -> None:
    m = market_with_a_bad_allocation()
    quoted(m)
    release_ack(m, "r1", "t1", "v2")
    out = m.ack("r2", "v2", accepted=False, auction="t1", reason="changed my mind")
    assert m.auctioneer.task_state("v2") is TaskState.OPEN
    assert sends(out, "call_for_bids")
    (entry,) = m.auctioneer.results()["reauctions"]
    assert entry["cause"] == "refused" and entry["task"] == "v2"


def test_a_missing_trade_ack_is_withdrawn_at_the_timeout() -> None:
    m = market_with_a_bad_allocation()
    quoted(m)
    release_ack(m, "r1", "t1", "v2")
    m.fire("tacks")
    assert m.auctioneer.task_state("v2") is TaskState.OPEN
    assert refusals(m.ack("r2", "v2", auction="t1")) == ["award_withdrawn"]


def test_a_release_unanswered_at_the_timeout_puts_the_task_back_on_the_market() -> None:
    # the seller may have let go and its ack be lost (or it stopped answering): kept as the
    # seller's, the task was done by nobody and the market waited for it for ever
    m = market_with_a_bad_allocation()
    quoted(m)
    out = m.fire("tacks")
    assert m.auctioneer.task_state("v2") is TaskState.OPEN and m.auctioneer.task_team("v2") == ()
    (cancel,) = sends(out, "cancel")
    assert cancel.to == "r1" and cancel.message.task_id == "v2"  # whatever r1 did, it drops v2
    (entry,) = m.auctioneer.results()["reauctions"]
    assert entry["cause"] == "ack_timeout" and entry["robots"] == ["r1"]
    assert refusals(release_ack(m, "r1", "t1", "v2")) == ["late_release_ack"]
    assert m.auctioneer.task_state("v2") is TaskState.OPEN  # and nobody holds it until re-awarded


def test_quotes_are_checked() -> None:
    m = market_with_a_bad_allocation()
    assert refusals(quote(m, "r1", "t9", 1.0)) == ["unknown_trade"]
    quote(m, "r1", "t1", 10.0)
    assert refusals(quote(m, "r1", "t1", 10.0)) == ["duplicate_quote"]


def test_no_trade_when_nothing_improves() -> None:
    m = market_with_a_bad_allocation()
    out = quote(m, "r1", "t1", 10.0, release={"v2": 9.5})
    out += quote(m, "r2", "t1", 0.0, insert={"v2": 12.0})
    assert sends(out, "release") == []
    assert logs(out, "trade_cleared")[0].detail["moves"] == []


def stalled(m: Market, trade: str) -> list[Any]:
    """Both robots quote ``trade`` with nothing that improves."""
    out = quote(m, "r1", trade, 10.0, release={"v2": 9.5})
    return out + quote(m, "r2", trade, 0.0, insert={"v2": 12.0})


def test_above_the_swap_limit_a_stalled_trade_round_asks_everybody_again_for_swaps() -> None:
    m = market_with_a_bad_allocation(swap_limit=1)  # two tradable tasks: no swaps at first
    (first, _) = sends(m.history, "trade_call")
    assert not first.message.swaps
    out = stalled(m, "t1")
    calls = sends(out, "trade_call")
    assert sorted(c.to for c in calls) == ["r1", "r2"]  # every quote is asked again
    assert all(c.message.trade_id == "t2" and c.message.swaps for c in calls)
    assert all(c.message.repricing == () for c in calls)
    assert logs(out, "trade_swaps_on")[0].detail == {"trade": "t1"}
    # the swap round finds nothing either: trading stops, nobody is asked a third time
    assert sends(stalled(m, "t2"), "trade_call") == []


def test_without_swaps_after_stall_trading_stops_at_the_first_stalled_round() -> None:
    m = market_with_a_bad_allocation(swap_limit=1, swaps_after_stall=False)
    out = stalled(m, "t1")
    assert sends(out, "trade_call") == [] and logs(out, "trade_swaps_on") == []


def test_within_the_swap_limit_the_first_round_already_has_swaps() -> None:
    m = market_with_a_bad_allocation()
    assert all(c.message.swaps for c in sends(m.history, "trade_call"))
    out = stalled(m, "t1")
    assert sends(out, "trade_call") == [] and logs(out, "trade_swaps_on") == []


# --------------------------------------------------------------------------- early clearing


def bids_done(m: Market, robot: str, bids: int = 1) -> list[Any]:
    return m.bids_done(robot, bids)


def test_a_round_clears_once_every_robot_asked_sent_its_bids() -> None:
    m = Market([visit("v1")], bid_window=5.0)
    m.join("r1", "r2")
    m.bid("r1", "v1", 4.0)
    assert sends(bids_done(m, "r1"), "award") == []  # r2 may still bid
    m.bid("r2", "v1", 3.0)
    out = bids_done(m, "r2")
    (award,) = sends(out, "award")
    assert award.to == "r2" and m.now == 0.0  # long before the 5 s deadline
    assert "deadline" not in " ".join(m.timers)


def test_no_early_clearing_while_a_pair_bid_waits_for_its_consent() -> None:
    m = Market([rendezvous("m1")], bid_window=5.0)
    m.join("r1", "r2")
    m.bid("r1", "m1", 4.0, team=("r1", "r2"))
    bids_done(m, "r1")
    assert sends(bids_done(m, "r2", bids=0), "award") == []  # r2's consent has not arrived
    out = m.reply("r2", "r1", "m1")
    assert sorted(s.to for s in sends(out, "award")) == ["r1", "r2"]


def test_a_done_that_overtook_its_bids_waits_for_them() -> None:
    m = Market([visit("v1")], bid_window=5.0)
    m.join("r1", "r2")
    bids_done(m, "r2", bids=0)
    assert sends(bids_done(m, "r1", bids=2), "award") == []  # r1's two bids are still on the way
    m.bid("r1", "v1", 4.0)
    (award,) = sends(m.bid("r1", "v1", 5.0), "award")  # the second (a refused duplicate) counts too
    assert award.to == "r1"


def test_a_lost_robot_does_not_hold_up_early_clearing() -> None:
    m = Market([visit("v1")], bid_window=5.0)
    m.join("r1", "r2")
    m.bid("r1", "v1", 4.0)
    bids_done(m, "r1")
    out = m.event(PeerLost(robot="r2"))
    assert [s.to for s in sends(out, "award")] == ["r1"]


def test_a_standing_pair_bid_whose_meeting_would_be_past_is_priced_again() -> None:
    tasks = [visit("v1"), visit("v2"), rendezvous("m1")]
    m = Market(tasks, robots=("r1", "r2", "r3"), **{**TRADING, "bid_window": 1.0})
    m.join("r1", "r2", "r3")
    m.bid("r1", "v1", 1.0)
    m.bid("r1", "v2", 2.0)  # stale once r1 has v1: the round stops there
    m.bid("r2", "m1", 5.0, team=("r2", "r3"), start=1.5)  # its meeting plan starts at 1.5 s
    m.reply("r3", "r2", "m1")
    auction = m.auction
    m.fire("deadline")  # at 1 s: v1 to r1; the pair bid of r2 and r3 stands
    (call,) = sends(m.ack("r1", "v1", auction=auction), "call_for_bids")
    # the next round clears at 2 s, after the pair's plan would have started: r2 and r3 re-price
    assert call.message.repricing == ("r1", "r2", "r3")


def test_a_task_back_on_the_market_is_priced_by_everyone_again() -> None:
    m = Market([visit("v1"), visit("v2")], **TRADING)
    m.join("r1", "r2")
    m.bid("r1", "v1", 1.0)
    m.bid("r1", "v2", 2.0)
    m.bid("r2", "v1", 3.0)  # dropped from the book once v1 is awarded
    auction = m.auction
    m.fire("deadline")
    (call,) = sends(m.ack("r1", "v1", accepted=False, auction=auction, reason="no"), "call_for_bids")
    assert call.message.repricing == ()  # a full call: r2's bid for v1 is gone
    assert set(m.call_task_ids(call)) == {"v1", "v2"}


def test_a_late_bidder_prices_again_in_the_next_round() -> None:
    m = Market([visit("v1"), visit("v2")], **{**TRADING, "bid_window": 1.0})
    m.join("r1", "r2")
    m.bid("r1", "v1", 1.0)
    m.bid("r1", "v2", 2.0)
    auction = m.auction
    m.fire("deadline")
    assert refusals(m.bid("r2", "v2", 1.5, auction=auction, at=1.5)) == ["late_bid"]
    (call,) = sends(m.ack("r1", "v1", auction=auction), "call_for_bids")
    assert call.message.repricing == ("r1", "r2")  # r2's bid never made it into the book


def test_a_task_without_a_valid_bid_gets_a_full_call() -> None:
    m = Market([visit("v1"), visit("v2")], **{**TRADING, "bid_window": 1.0})
    m.join("r1", "r2")
    m.bid("r1", "v1", 1.0)  # nobody bids for v2
    auction = m.auction
    m.fire("deadline")
    (call,) = sends(m.ack("r1", "v1", auction=auction), "call_for_bids")
    assert call.message.repricing == ()
