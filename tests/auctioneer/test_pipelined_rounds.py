"""Pipelined rounds (``pipeline_rounds``): the next call goes out with the awards, message by message.

One SSI step costs one round trip to the winners: the call for the next round is sent right
after the awards of this one (``Award.reprice_in`` names it, ``CallForBids.after_awards`` lists
the winners, who price once they hold their award), and the next round clears only once every
award of this one was acknowledged or withdrawn.  A refused ack or a robot lost in between
puts the task back on the market for the round after.
"""

from __future__ import annotations

from typing import Any

from protocol.actions import CancelTimer, PeerLost
from protocol.messages import Award, CallForBids, Holding, SyncReport
from tests.support.auctioneer import SWARM, Market, logs, push, sends, visit

PIPELINED = {"standing_bids": True, "multi_award": True, "pipeline_rounds": True}


def _market(**kw: Any) -> Market:
    m = Market([visit("v1", 1.0, 1.0), visit("v2", 8.0, 8.0), visit("v3", 9.0, 1.0)], **{**PIPELINED, **kw})
    m.join("r1", "r2")
    return m


def _first_round(m: Market) -> list[Any]:
    """a1: r1 wins v1, r2 wins v2; r1's bid for v3 (stale once r1 has v1) stops the walk."""
    for robot, prices in (("r1", (1.0, 5.0, 6.0)), ("r2", (2.0, 3.0, 7.0))):
        for task, price in zip(("v1", "v2", "v3"), prices, strict=True):
            m.bid(robot, task, price)
    m.bids_done("r1", 3)
    return m.bids_done("r2", 3)


def _cleared(actions: list[Any], auction: str) -> list[Any]:
    return [
        log.detail["awards"] for log in logs(actions, "round_cleared") if log.detail["auction"] == auction
    ]


def test_the_next_call_goes_out_with_the_awards() -> None:
    m = _market()
    out = _first_round(m)
    sent = sends(out)
    kinds = [s.message.kind for s in sent]
    assert kinds == ["award", "award", "call_for_bids"]  # the call after the awards, before any ack
    awards = [s.message for s in sent[:2]]
    assert all(isinstance(a, Award) and a.reprice_in == "a2" for a in awards)
    assert [(a.task_id, s.to) for a, s in zip(awards, sent[:2], strict=True)] == [("v1", "r1"), ("v2", "r2")]
    call = sent[2].message
    assert isinstance(call, CallForBids) and call.auction_id == "a2"
    assert [t.id for t in call.tasks] == ["v3"]
    assert call.repricing == ("r1", "r2") and call.after_awards == ("r1", "r2")
    assert m.auctioneer.current_auction == "a2" and m.auctioneer.deliberation == "a2"


def test_without_the_option_the_call_waits_for_the_acks() -> None:
    m = _market(pipeline_rounds=False)
    out = _first_round(m)
    assert [s.message.kind for s in sends(out)] == ["award", "award"]
    assert all(s.message.reprice_in is None for s in sends(out))
    m.ack("r1", "v1", auction="a1")
    call = sends(m.ack("r2", "v2", auction="a1"), "call_for_bids")
    assert [c.message.after_awards for c in call] == [()]


def test_a_pipelined_round_clears_only_once_the_awards_before_it_are_settled() -> None:
    m = _market()
    _first_round(m)
    m.bid("r1", "v3", 9.0)
    m.bid("r2", "v3", 8.0)
    m.bids_done("r1", 1)
    assert sends(m.bids_done("r2", 1), "award") == []  # every bid is in, but a1's acks are not
    assert sends(m.ack("r1", "v1", auction="a1"), "award") == []
    out = m.ack("r2", "v2", auction="a1")  # a1 settles: a2 clears at once
    assert [(s.message.task_id, s.to) for s in sends(out, "award")] == [("v3", "r2")]
    assert _cleared(out, "a2") == [[["v3", ["r2"], 8.0]]]
    assert sends(out, "award")[0].message.reprice_in is None  # no task left open: no next call


def test_a_deadline_that_passes_while_the_round_before_settles_clears_once_it_has() -> None:
    m = _market()
    _first_round(m)
    m.bid("r1", "v3", 9.0)
    assert sends(m.fire("deadline"), "award") == []  # a1 is not settled: the round waits
    m.ack("r1", "v1", auction="a1")
    out = m.ack("r2", "v2", auction="a1")
    assert [(s.message.task_id, s.to) for s in sends(out, "award")] == [("v3", "r1")]


def test_a_refused_ack_puts_the_task_back_in_the_round_after_the_pipelined_one() -> None:
    m = _market()
    _first_round(m)
    m.ack("r1", "v1", auction="a1")
    out = m.ack("r2", "v2", accepted=False, auction="a1", reason="schedule changed")
    assert [log.detail["cause"] for log in logs(out, "reauction")] == ["refused"]
    assert sends(out, "award") == []  # a2 has not heard from its bidders yet
    # r2 priced a2 on its schedule without v2 (it refused), r1 with v1: both bids stand
    m.bid("r1", "v3", 9.0)
    m.bid("r2", "v3", 4.0)
    m.bids_done("r1", 1)
    out = m.bids_done("r2", 1)
    assert _cleared(out, "a2") == [[["v3", ["r2"], 4.0]]]
    # v2 was not in a2's call: it comes back in a3, a full call (the book lost its bids)
    calls = [s.message for s in sends(out, "call_for_bids")]
    assert [(c.auction_id, [t.id for t in c.tasks], c.repricing) for c in calls] == [("a3", ["v2"], ())]
    assert calls[0].after_awards == ("r2",)  # r2 prices there once it holds v3


def test_a_robot_lost_between_its_award_and_its_new_prices() -> None:
    m = _market()
    _first_round(m)
    m.ack("r1", "v1", auction="a1")
    out = m.event(PeerLost(robot="r2"))  # it got v2 and the call for a2, and died before pricing
    assert [log.detail["cause"] for log in logs(out, "reauction")] == ["robot_lost"]
    assert any(isinstance(a, CancelTimer) and a.name == "acks:a1" for a in out)  # a1 settled
    m.bid("r1", "v3", 9.0)
    out = m.bids_done("r1", 1)  # a2 does not wait for the lost robot
    assert [(s.message.task_id, s.to) for s in sends(out, "award")] == [("v3", "r1")]
    calls = [s.message for s in sends(out, "call_for_bids")]
    assert [(c.auction_id, [t.id for t in c.tasks], c.robots) for c in calls] == [("a3", ["v2"], ("r1",))]


def test_an_ack_timeout_settles_the_round_before_and_lets_the_pipelined_one_clear() -> None:
    m = _market()
    _first_round(m)
    m.ack("r1", "v1", auction="a1")
    m.bid("r1", "v3", 9.0)
    m.bids_done("r1", 1)
    m.bid("r2", "v3", 8.0)
    assert sends(m.bids_done("r2", 1), "award") == []
    out = m.fire("acks")  # r2 never acknowledged v2
    assert [log.detail["cause"] for log in logs(out, "reauction")] == ["ack_timeout"]
    assert [(s.message.task_id, s.to) for s in sends(out, "award")] == [("v3", "r2")]
    assert [s.message.auction_id for s in sends(out, "call_for_bids")] == ["a3"]


def test_combinatorial_clearing_pipelines_its_packing_too() -> None:
    m = _market(clearing="combinatorial")
    out = _first_round(m)  # the packing: v1 to r1, v2 to r2 (disjoint robots, one award each)
    assert sorted((s.message.task_id, s.to) for s in sends(out, "award")) == [("v1", "r1"), ("v2", "r2")]
    assert [(c.message.auction_id, c.message.after_awards) for c in sends(out, "call_for_bids")] == [
        ("a2", ("r1", "r2"))
    ]


def test_no_call_goes_out_with_the_awards_while_a_team_may_bid_for_an_open_task() -> None:
    # partners are picked by the robots' states, and the winners' new states come after the call
    m = Market([visit("v1"), visit("v2"), push("b1", solo_speed=0.5)], **PIPELINED)
    m.join("r1", "r2")
    m.bid("r1", "v1", 1.0)
    m.bid("r1", "v2", 2.0)  # stale once r1 has v1: b1 stays open
    m.bid("r2", "b1", 9.0)
    m.bids_done("r1", 2)
    out = m.bids_done("r2", 1)
    assert [(s.message.task_id, s.message.reprice_in) for s in sends(out, "award")] == [("v1", None)]
    assert sends(out, "call_for_bids") == []


def test_a_restart_between_the_awards_and_the_next_clearing_settles_the_awards_and_calls_afresh() -> None:
    """The auctioneer dies with a1's awards out (r1's acked, r2's not) and a2 collecting bids.
    The new life closes a2 (its bids are lost), waits for a1's acks again, takes the robots'
    reports of v1 and v2 as their acks (r1's ack changed nothing sent, so the journal need not
    have kept it), and once every robot has reported calls every robot for v3 afresh."""
    m = _market(journal=True)
    _first_round(m)
    m.ack("r1", "v1", auction="a1")
    out = m.restart(term=2)
    auctioneer = m.auctioneer
    assert auctioneer.round_state is not None and auctioneer.round_state.value == "closed"
    assert "acks:a1" in m.timers and "deadline:a2" not in m.timers
    assert not sends(out, "call_for_bids")
    for robot, task in (("r1", "v1"), ("r2", "v2")):
        out = m.deliver(
            SyncReport(
                swarm=SWARM,
                sender=robot,
                msg_id=m.msg_id(),
                resync_term=2,
                held=(Holding(task_id=task, auction_id="a1", status="committed"),),
            )
        )
    assert auctioneer.task_state("v1").value == "committed"
    assert auctioneer.task_state("v2").value == "committed"
    (call,) = sends(out, "call_for_bids")
    assert call.message.auction_id not in ("a1", "a2") and [t.id for t in call.message.tasks] == ["v3"]
    assert call.message.repricing == () and call.message.after_awards == ()
    assert call.message.term == 2
