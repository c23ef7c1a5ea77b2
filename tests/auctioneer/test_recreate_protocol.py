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
from protocol.messages import CallForBids, TradeQuote
from tests.support.auctioneer import SWARM, Market, logs, refusals, sends
from tests.support.recreate_market import AFTER, HELD, NOW, answer, market_with_two_held_meetings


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
