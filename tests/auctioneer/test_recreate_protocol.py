"""Recreations at the auctioneer, message by message: held tasks are recreated through calls
with ``held_jointly`` and ``placed``, only the team of the last placement prices each later
step, the best recreation is made as every release then every award in the order placed, and
an interrupted move (a refused release, a lost holder) leaves every task with one team or none
(back on the market), never with two."""

from __future__ import annotations

from collections import Counter
from typing import Any

import auctioneer.auctioneer as auctioneer_module
from auctioneer.lifecycle import TaskState
from auctioneer.recreate import Recreation
from protocol.actions import PeerLost
from protocol.messages import CallForBids, TradePrice, TradeQuote
from tests.support.auctioneer import SWARM, Market, logs, one_bid, refusals, rendezvous, sends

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


def recreate(m: Market, out: list[Any], steps: int = 3) -> list[Any]:
    """Answer every step of the recreation (``steps`` calls); the actions after the last."""
    calls = 0
    while call := [s.message for s in sends(out, "call_for_bids") if s.message.held_jointly]:
        assert call[0].held_by == (HELD["m1"], HELD["m2"])
        out = answer(m, call[0])
        calls += 1
    # by default the first step, then one step per first award: both orders start from it, and
    # the step both reach is priced once
    assert calls == steps
    return out


def release_ack(m: Market, robot: str, task: str, accepted: bool = True) -> list[Any]:
    trade = sends(m.history, "release")[-1].message.trade_id
    return m.release_ack(robot, trade, task, accepted)


def test_later_steps_are_priced_by_the_team_of_the_last_placement_only() -> None:
    m, out = market_with_two_held_meetings()
    (first,) = sends(out, "call_for_bids")
    assert first.message.held_jointly and first.message.placed == () and first.message.repricing == ()
    second = sends(answer(m, first.message), "call_for_bids")[0].message
    assert [p.task_id for p in second.placed] == ["m1"] and second.repricing == ("r1", "r3")


def quote(m: Market, robot: str, call: CallForBids) -> list[Any]:
    return m.deliver(
        TradeQuote(swarm=SWARM, sender=robot, msg_id=m.msg_id(), trade_id=call.auction_id, value=NOW[robot])
    )


def test_later_steps_take_bids_without_quotes_and_refuse_one() -> None:
    m, out = market_with_two_held_meetings()
    (first,) = sends(out, "call_for_bids")
    assert first.message.quoted
    second = sends(answer(m, first.message), "call_for_bids")[0].message
    assert second.placed and not second.quoted
    # the market has every value from the first step: a quote here is one it did not ask for
    assert refusals(quote(m, "r1", second)) == ["quote_not_asked"]
    # and the step clears on the bids alone: the next call goes out
    third = [s.message for s in sends(answer(m, second), "call_for_bids") if s.message.held_jointly]
    assert third and third[0].auction_id != second.auction_id


def test_the_best_recreation_is_every_release_then_every_award_in_order() -> None:
    m, out = market_with_two_held_meetings()
    out = recreate(m, out)
    releases = sends(out, "release")
    assert sorted((r.to, r.message.task_id) for r in releases) == [
        ("r1", "m1"),
        ("r2", "m1"),
        ("r2", "m2"),
        ("r3", "m2"),
    ]
    (closed,) = logs(out, "recreation_closed")
    assert closed.detail["moved"] == [["m1", ["r1", "r3"]], ["m2", ["r2", "r3"]]]
    for robot, task in (("r1", "m1"), ("r2", "m1"), ("r2", "m2")):
        assert sends(release_ack(m, robot, task), "award") == []  # every release first
        assert {t: m.auctioneer.task_team(t) for t in HELD} == HELD
    awards = sends(release_ack(m, "r3", "m2"), "award")
    assert [(a.to, a.message.task_id) for a in awards] == [
        ("r1", "m1"),
        ("r3", "m1"),
        ("r2", "m2"),
        ("r3", "m2"),
    ]
    trade = awards[0].message.auction_id
    for robot, task in (("r1", "m1"), ("r3", "m1"), ("r2", "m2"), ("r3", "m2")):
        m.ack(robot, task, auction=trade)
    assert m.auctioneer.task_team("m1") == ("r1", "r3") and m.auctioneer.task_team("m2") == ("r2", "r3")
    assert all(m.auctioneer.task_state(t) is TaskState.COMMITTED for t in HELD)
    assert [(t["task"], t["from"], t["to"]) for t in m.auctioneer.results()["trades"]] == [
        ("m1", "r1+r2", "r1+r3"),
        ("m2", "r2+r3", "r2+r3"),
    ]


def test_a_refused_release_puts_every_task_of_the_move_back_on_the_market() -> None:
    m, out = market_with_two_held_meetings()
    recreate(m, out)
    release_ack(m, "r1", "m1")
    out = release_ack(m, "r2", "m2", accepted=False)
    assert sends(out, "award") == []
    for task in HELD:
        assert m.auctioneer.task_state(task) is TaskState.OPEN and m.auctioneer.task_team(task) == ()
    assert sorted((c.to, c.message.task_id) for c in sends(out, "cancel")) == [
        ("r1", "m1"),
        ("r2", "m1"),
        ("r2", "m2"),
        ("r3", "m2"),
    ]


def test_a_holder_lost_during_the_releases_leaves_its_tasks_to_the_market() -> None:
    m, out = market_with_two_held_meetings()
    recreate(m, out)
    release_ack(m, "r1", "m1")
    out = m.event(PeerLost(robot="r2"))
    assert sends(out, "award") == []
    for task in HELD:
        assert m.auctioneer.task_team(task) == ()  # r2 held both: both back on the market


def test_a_recreation_that_does_not_improve_moves_nothing() -> None:
    m, out = market_with_two_held_meetings()
    AFTER[("m1", ("r1", "r3"))] = 30.0
    try:
        # m1 alone already ends past the plan's makespan: no rollout can beat it, none is priced
        out = recreate(m, out, steps=1)
    finally:
        AFTER[("m1", ("r1", "r3"))] = 5.0
    assert sends(out, "release") == []
    assert {t: m.auctioneer.task_team(t) for t in HELD} == HELD


def test_a_recreation_is_one_trade_round_of_its_quiet_spell() -> None:
    """``max_trade_rounds`` bounds the rounds of a quiet spell; a recreation is one of them
    (its steps are bounded by its own search): with room for one round only, its three steps
    are priced and its move is made, not cut after the first."""
    m, out = market_with_two_held_meetings(max_trade_rounds=1)
    out = recreate(m, out)
    (closed,) = logs(out, "recreation_closed")
    assert closed.detail["moved"] == [["m1", ["r1", "r3"]], ["m2", ["r2", "r3"]]]


def _spied_recreations(monkeypatch: Any, max_frames: int | None = None) -> list[Recreation]:
    """Every recreation the auctioneer opens, in order (``max_frames`` set on each, if given)."""
    made: list[Recreation] = []

    def spy(**fields: Any) -> Recreation:
        recreation = Recreation(**fields)
        if max_frames is not None:
            recreation.max_frames = max_frames
        made.append(recreation)
        return recreation

    monkeypatch.setattr(auctioneer_module, "Recreation", spy)
    return made


def _frames_sent(m: Market, call: CallForBids) -> tuple[list[Any], Counter[str]]:
    """Every robot asked answers ``call`` (:func:`answer`); the actions and each robot's frames."""
    sent: Counter[str] = Counter()
    deliver = m.deliver

    def counting(message: Any, at: float | None = None) -> list[Any]:
        sent[message.sender] += 1
        return deliver(message, at)

    m.deliver = counting  # type: ignore[method-assign]
    try:
        return answer(m, call), sent
    finally:
        m.deliver = deliver  # type: ignore[method-assign]


def test_the_recreation_counts_every_frame_each_robot_sent_its_calls(monkeypatch: Any) -> None:
    """What the gate's burst per sender pays for: each quote, invitation answer and bids frame a
    robot sends a recreation's calls counts once for it, step after step."""
    made = _spied_recreations(monkeypatch)
    m, out = market_with_two_held_meetings()
    total: Counter[str] = Counter()
    steps = 0
    while call := [s.message for s in sends(out, "call_for_bids") if s.message.held_jointly]:
        out, sent = _frames_sent(m, call[0])
        total += sent
        steps += 1
        assert len(made) == 1 and made[0].frames == total, steps
    assert steps == 3 and set(total) == {"r1", "r2", "r3"}


def test_a_robot_that_sent_the_frame_cap_stops_the_search(monkeypatch: Any) -> None:
    """Once a robot sent a recreation ``max_frames`` frames, no further step is asked: with the
    cap at what the first step costs its busiest robot, the recreation prices one step, finds
    no whole plan and moves nothing (without the cap it prices three,
    :func:`test_the_recreation_counts_every_frame_each_robot_sent_its_calls`)."""
    _spied_recreations(monkeypatch)
    m, out = market_with_two_held_meetings()
    (first,) = [s.message for s in sends(out, "call_for_bids") if s.message.held_jointly]
    _, sent = _frames_sent(m, first)
    busiest = max(sent.values())
    made = _spied_recreations(monkeypatch, max_frames=busiest)
    m, out = market_with_two_held_meetings()
    (first,) = [s.message for s in sends(out, "call_for_bids") if s.message.held_jointly]
    out, _ = _frames_sent(m, first)
    assert len(made) == 1 and max(made[0].frames.values()) == busiest
    assert not [s for s in sends(out, "call_for_bids") if s.message.held_jointly]
    assert not sends(out, "release")
    closed = logs(m.history, "recreation_closed")
    assert closed and closed[-1].detail["moved"] == []
