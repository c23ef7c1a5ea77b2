"""Task reports a holder may lie in (its own tasks, well-formed frames): the numbers the market
keeps from them must leave the results valid, so the run can always end with its results."""

from __future__ import annotations

import pytest

from auctioneer.auctioneer import MAX_PLAN_SECONDS
from auctioneer.lifecycle import TaskState
from auctioneer.results import validate_results
from protocol.fields import ENTRY_MAX_COORDINATE
from protocol.messages import Holding, SyncReport
from tests.support.auctioneer import SWARM, Market, refusals, visit

HUGE = 1.7e308
"""Finite, and so well-formed on the wire; two of them add up to infinity."""


def market_with_two_held_tasks() -> Market:
    m = Market([visit("v1"), visit("v2", 7.0, 7.0)], robots=("r1", "r2"))
    m.join("r1", "r2")
    m.award("v1", "r1")
    m.award("v2", "r1")
    for task in ("v1", "v2"):
        m.progress("r1", task, "started", time=0.2)
    return m


def test_done_reports_at_absurd_times_are_refused_and_the_results_stay_valid() -> None:
    m = market_with_two_held_tasks()
    for task in ("v1", "v2"):
        assert refusals(m.progress("r1", task, "done", time=HUGE)) == ["report_out_of_range"]
        assert m.auctioneer.task_state(task) is TaskState.IN_PROGRESS
    results = m.auctioneer.results()  # before the check: total_time = inf, and this raised
    validate_results({**results, "scenario": "s", "seed": 0})
    assert results["refusals"] == {"report_out_of_range": 2}
    # the holder's honest reports still count
    for task in ("v1", "v2"):
        assert refusals(m.progress("r1", task, "done", time=3.0)) == []
    assert m.auctioneer.finished


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("route", ((0.2, 1.0, 1.0), (HUGE, 2.0, 2.0))),
        ("route", ((0.2, 1.0, 1.0), (2.0, -HUGE, 2.0))),
        ("route", ((0.2, 1.0, 1.0), (2.0, 2.0, 3 * ENTRY_MAX_COORDINATE))),
        ("box_route", ((0.2, 1.0, 1.0), (2.0 * MAX_PLAN_SECONDS, 2.0, 2.0))),
        ("meet_point", (HUGE, 0.0)),
    ],
)
def test_a_report_with_a_waypoint_out_of_any_world_is_refused(field: str, value: object) -> None:
    m = market_with_two_held_tasks()
    assert refusals(m.progress("r1", "v1", "done", time=2.0, **{field: value})) == ["report_out_of_range"]
    assert m.auctioneer.task_state("v1") is TaskState.IN_PROGRESS


def test_a_report_at_the_edge_of_the_largest_world_is_taken() -> None:
    m = market_with_two_held_tasks()
    edge = ENTRY_MAX_COORDINATE
    route = ((0.2, -edge, -edge), (MAX_PLAN_SECONDS, edge, edge))
    assert refusals(m.progress("r1", "v1", "done", time=MAX_PLAN_SECONDS, route=route)) == []
    assert m.auctioneer.task_state("v1") is TaskState.DONE


# --------------------------------------------------------------------------- sync reports


def _sync_report(m: Market, robot: str, *held: Holding, term: int) -> list[object]:
    return m.deliver(  # type: ignore[return-value]
        SyncReport(swarm=SWARM, sender=robot, msg_id=m.msg_id(), resync_term=term, held=held)
    )


def test_a_sync_report_no_resync_asked_for_takes_nothing_back() -> None:
    """A robot's empty report would otherwise withdraw every task awarded to it, and not as a
    failed attempt: bid 0, win, report, and the task comes round again for ever."""
    m = Market([visit("v1")], robots=("r1", "r2"), journal=True)
    m.join("r1", "r2")
    m.award("v1", "r1")
    assert m.auctioneer.task_state("v1") is TaskState.COMMITTED
    assert refusals(_sync_report(m, "r1", term=1)) == ["sync_not_asked"]
    assert m.auctioneer.task_state("v1") is TaskState.COMMITTED


def test_after_a_restart_each_robot_reconciles_once() -> None:
    m = Market([visit("v1"), visit("v2", 7.0, 7.0)], robots=("r1", "r2"), journal=True)
    m.join("r1", "r2")
    m.bid("r1", "v1", 3.0)
    auction = m.auction
    m.fire("deadline")
    m.ack("r1", "v1", auction=auction)
    m.restart(term=2)
    mine = Holding(task_id="v1", auction_id=auction, status="committed")
    assert refusals(_sync_report(m, "r1", mine, term=2)) == []
    m.run_timers_until(m.now + 10.0)  # r2 never answers: the market goes on without it
    assert refusals(_sync_report(m, "r1", term=2)) == ["sync_not_asked"]  # again, now empty
    assert m.auctioneer.task_state("v1") is TaskState.COMMITTED
    assert refusals(_sync_report(m, "r2", term=2)) == []  # late, but asked: it reconciles
