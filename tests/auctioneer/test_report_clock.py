"""A holder's report must lie on the market's clock: not after the auctioneer's present (it
owns the clock) and not before the work was awarded, give or take the clock slack.  Reports
sent again later keep their own, past times and still count."""

from __future__ import annotations

from auctioneer.lifecycle import TaskState
from auctioneer.limits import REPORT_CLOCK_SLACK, live_report_slack
from tests.support.auctioneer import Market, refusals, visit


def held_task(at: float = 0.0, journal: bool = False) -> Market:
    """A market where r1 holds ``v1``, awarded at ``at`` s (and ``v2``, to keep it going)."""
    m = Market(
        [visit("v1"), visit("v2", 7.0, 7.0)],
        robots=("r1", "r2"),
        journal=journal,
        report_slack=REPORT_CLOCK_SLACK,
    )
    m.join("r1", "r2", at=at)
    m.award("v1", "r1")
    return m


def finish_time(m: Market, task: str) -> float:
    return next(float(t["finish_time"]) for t in m.auctioneer.results()["tasks"] if t["id"] == task)


def test_a_done_report_from_the_future_is_refused_and_counted() -> None:
    m = held_task()
    now = m.now
    assert refusals(m.progress("r1", "v1", "done", time=now + 1e8, at=now)) == ["report_in_future"]
    assert m.auctioneer.task_state("v1") is TaskState.COMMITTED
    assert refusals(m.progress("r1", "v1", "started", time=now + 1e8, at=now)) == ["report_in_future"]
    assert m.auctioneer.results()["refusals"] == {"report_in_future": 2}
    # an honest report a little after the auctioneer's present (float noise, skew) counts
    assert refusals(m.progress("r1", "v1", "done", time=now + 0.5 * REPORT_CLOCK_SLACK, at=now)) == []
    assert m.auctioneer.task_state("v1") is TaskState.DONE
    assert finish_time(m, "v1") < 1.0


def test_a_route_waypoint_from_the_future_is_refused() -> None:
    m = held_task()
    now = m.now
    route = ((now, 0.0, 0.0), (now + 2.0 * REPORT_CLOCK_SLACK, 5.0, 5.0))
    assert refusals(m.progress("r1", "v1", "done", time=now, route=route, at=now)) == ["report_in_future"]
    assert m.auctioneer.task_state("v1") is TaskState.COMMITTED


def test_a_report_of_work_done_before_its_award_is_refused() -> None:
    m = held_task(at=100.0)
    for status in ("started", "done"):
        assert refusals(m.progress("r1", "v1", status, time=10.0)) == ["report_before_award"]
    assert m.auctioneer.results()["refusals"] == {"report_before_award": 2}
    assert m.auctioneer.task_state("v1") is TaskState.COMMITTED
    # a route may start before the award (where the robot was); the report's time may not
    done = m.now + 3.0
    route = ((50.0, 0.0, 0.0), (done, 5.0, 5.0))
    assert refusals(m.progress("r1", "v1", "done", time=done, route=route, at=done)) == []
    assert m.auctioneer.task_state("v1") is TaskState.DONE


def test_a_task_awarded_again_is_held_to_its_new_award() -> None:
    m = held_task()
    assert refusals(m.progress("r1", "v1", "failed", time=50.0, at=50.0)) == []  # taken back at 50 s
    m.fire("deadline")  # the round then open did not call for v1; the next one does
    m.award("v1", "r2")
    assert m.now >= 50.0
    assert refusals(m.progress("r2", "v1", "done", time=20.0)) == ["report_before_award"]
    assert refusals(m.progress("r2", "v1", "done", time=m.now + 1.0, at=m.now + 1.0)) == []
    assert m.auctioneer.task_state("v1") is TaskState.DONE


def test_a_report_sent_again_after_a_restart_keeps_its_past_time_and_counts() -> None:
    m = held_task(journal=True)
    m.run_timers_until(40.0)
    m.restart(term=2, at=60.0)
    # done at 5 s while the auctioneer was away, sent again at 60 s
    assert refusals(m.progress("r1", "v1", "done", time=5.0, at=60.0)) == []
    assert m.auctioneer.task_state("v1") is TaskState.DONE
    assert finish_time(m, "v1") == 5.0


def test_a_live_market_allows_its_robots_clock_disagreement() -> None:
    slack = live_report_slack(10.0, 60.0)
    assert slack > 60.0 * 10.0  # a robot that missed a whole hold ran on that long
    assert live_report_slack(1e-9, 60.0) == REPORT_CLOCK_SLACK
    m = held_task()
    m.auctioneer.report_slack = slack
    now = m.now
    assert refusals(m.progress("r1", "v1", "done", time=now + 1e8, at=now)) == ["report_in_future"]
    assert refusals(m.progress("r1", "v1", "done", time=now + 0.9 * slack, at=now)) == []
