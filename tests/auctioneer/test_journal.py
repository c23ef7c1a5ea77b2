"""The auctioneer's journal and its restart path, driven by hand (``tests/support/auctioneer``):
write-ahead records, a replay that rebuilds the market, and the resync exchange of a new life."""

from __future__ import annotations

import pytest

from auctioneer.journal import JournalError, entry_of, record_of
from auctioneer.lifecycle import TaskState
from protocol.actions import PeerJoined, PeerLost, Persist, Rejected, Resumed, TimerFired
from protocol.messages import Holding, SyncReport
from tests.support.auctioneer import SWARM, Market, logs, refusals, sends, visit


@pytest.mark.parametrize(
    "event",
    [
        None,
        TimerFired(name="deadline:a1"),
        PeerJoined(robot="r1"),
        PeerLost(robot="r2"),
        Rejected(sender_hint="r1", reason='bad "json"', code="bad_json", count=3),
        Resumed(term=3, alive=("r1",)),
        SyncReport(swarm=SWARM, sender="r1", msg_id="m4", resync_term=2, held=()),
    ],
)
def test_every_event_survives_its_record(event: object) -> None:
    entry = entry_of(record_of(event, 12.345678901234567))  # type: ignore[arg-type]
    assert entry.event == event and entry.at == 12.345678901234567


@pytest.mark.parametrize(
    ("record", "says"),
    [
        ("[1]", "JSON object"),
        ('{"timer":"x"}', "'at'"),
        ('{"at":-1,"timer":"x"}', "'at'"),
        ('{"at":1,"timer":"x","lost":"r1"}', "exactly one event"),
        ('{"at":1,"weather":"fine"}', "'weather'"),
        ('{"at":1,"message":"{}"}', "'message'"),
        ("not json", "not a journal record"),
    ],
)
def test_a_bad_record_is_named(record: str, says: str) -> None:
    with pytest.raises(JournalError, match=says):
        entry_of(record)


def _market() -> Market:
    market = Market([visit("v1"), visit("v2", 7.0, 7.0)], robots=("r1", "r2"), journal=True, multi_award=True)
    market.join("r1", "r2")
    return market


def test_the_record_comes_first_and_is_durable_only_before_something_is_sent() -> None:
    market = _market()
    bid = market.bid("r1", "v1", 3.0)
    assert isinstance(bid[0], Persist) and not bid[0].durable  # a bid changes nothing seen outside
    cleared = market.fire("deadline")
    assert isinstance(cleared[0], Persist) and cleared[0].durable
    assert sends(cleared, "award")
    assert all(not isinstance(a, Persist) for a in cleared[1:])
    assert market.records[0][1]  # the start is committed at once


def _awarded() -> tuple[Market, str]:
    """v1 awarded to r1 (acked), v2 awarded to r2 (not acked when the auctioneer dies)."""
    market = _market()
    market.bid("r1", "v1", 3.0)
    market.bid("r2", "v2", 4.0)
    auction = market.auction
    market.fire("deadline")
    market.ack("r1", "v1", auction=auction)
    return market, auction


def test_a_replay_rebuilds_the_market_as_it_was() -> None:
    market, _ = _awarded()
    before = market.auctioneer
    fresh = type(before)(SWARM, market.tasks, market.config, market.robots)
    armed = fresh.replay([r for r, _ in market.records])
    assert fresh.results() == before.results()
    assert fresh.task_state("v1") is TaskState.COMMITTED and fresh.task_state("v2") is TaskState.AWARDED
    assert {a.name for a in armed} == set(market.timers)
    assert fresh._msg_count == before._msg_count


def test_a_new_life_asks_every_robot_to_resync_before_it_starts_anything() -> None:
    market, _ = _awarded()
    count = market.auctioneer._msg_count
    out = market.restart(term=2)
    (resync,) = sends(out, "resync")
    assert resync.message.term == 2 and resync.message.msg_id == f"m{count + 1}"  # ids go on
    assert logs(out, "market_resumed")
    assert market.auctioneer.term == 2
    assert "resync" in market.timers
    assert not sends(out, "call_for_bids")


def _report(market: Market, robot: str, *held: Holding, term: int = 2) -> list[object]:
    return market.deliver(  # type: ignore[return-value]
        SyncReport(swarm=SWARM, sender=robot, msg_id=market.msg_id(), resync_term=term, held=held)
    )


def test_reports_ack_what_robots_hold_cancel_what_they_should_not_and_reauction_the_rest() -> None:
    market, auction = _awarded()
    market.restart(term=2)
    # r1 holds v1 (acked before the crash) and, from some older award, v2: not its own
    out = _report(
        market,
        "r1",
        Holding(task_id="v1", auction_id=auction, status="started"),
        Holding(task_id="v2", auction_id="a0", status="committed"),
    )
    assert [s.message.task_id for s in sends(out, "cancel")] == ["v2"]
    assert sends(out, "cancel")[0].to == "r1"
    assert not sends(out, "call_for_bids")  # r2 has not answered yet
    # r2 never got its award of v2 (the award left as the auctioneer died)
    out = _report(market, "r2")
    assert market.auctioneer.task_state("v2") is TaskState.OPEN
    (call,) = sends(out, "call_for_bids")
    assert [t.id for t in call.message.tasks] == ["v2"] and call.message.term == 2
    assert market.auctioneer.task_state("v1") is TaskState.COMMITTED


def test_a_report_of_an_award_whose_ack_was_lost_counts_as_the_ack() -> None:
    market, auction = _awarded()
    market.restart(term=2)
    _report(market, "r1", Holding(task_id="v1", auction_id=auction, status="committed"))
    _report(market, "r2", Holding(task_id="v2", auction_id=auction, status="committed"))
    assert market.auctioneer.task_state("v2") is TaskState.COMMITTED


def test_a_report_for_another_term_is_refused() -> None:
    market, _ = _awarded()
    market.restart(term=2)
    assert refusals(_report(market, "r1", term=1)) == ["stale_sync"]


def test_a_report_lost_in_the_restart_is_taken_from_its_copy_and_a_second_copy_is_dropped() -> None:
    market, auction = _awarded()
    market.progress("r1", "v1", "started", auction_id=auction)  # sent nothing: not yet durable
    market.restart(term=2)
    _report(market, "r1", Holding(task_id="v1", auction_id=auction, status="started"))
    out = market.progress("r1", "v1", "started", auction_id=auction, resent=True)
    assert not refusals(out) and market.auctioneer.task_state("v1") is TaskState.IN_PROGRESS
    out = market.progress("r1", "v1", "started", auction_id=auction, resent=True)
    assert not refusals(out) and logs(out, "resent_report_dropped")


def test_the_round_collecting_bids_ends_idle_for_nobody_and_a_fresh_call_follows_the_resync() -> None:
    market = _market()
    market.bid("r1", "v1", 3.0)
    auction = market.auction
    market.restart(term=2)
    assert market.auctioneer.round_state is not None and market.auctioneer.round_state.value == "closed"
    assert "deadline:" + auction not in market.timers
    _report(market, "r1")
    out = _report(market, "r2")
    (call,) = sends(out, "call_for_bids")
    assert call.message.auction_id != auction and {t.id for t in call.message.tasks} == {"v1", "v2"}
    assert market.auctioneer._tasks["v1"].idle_rounds == 0


def test_a_robot_whose_token_is_gone_after_the_restart_is_lost_and_its_work_reauctioned() -> None:
    market, _ = _awarded()
    out = market.restart(term=2, alive=("r1",))
    assert logs(out, "robot_lost") and market.auctioneer.task_state("v2") is TaskState.OPEN
    assert [s.to for s in sends(out, "resync")] == ["*"]


def test_the_term_only_moves_forward() -> None:
    market, _ = _awarded()
    market.restart(term=2)
    assert refusals(market.event(Resumed(term=2, alive=("r1", "r2")))) == ["stale_term"]
