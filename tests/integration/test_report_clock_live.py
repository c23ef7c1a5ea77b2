"""A robot with its own valid key wins a task and reports it done at 1e8 s, far beyond the
auctioneer's clock: real processes on loopback (the plugin's hub, a real ``meetmarket
auctioneer``, and r1 a raw zenoh client that plays the protocol by hand).  Before, the results
took that time (one such report made a run's makespan 9.9e8 s); now the auctioneer refuses it
as ``report_in_future`` and the task is done at the time of r1's honest report after it."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from launch_scripts.testing.handles import AuctioneerHandle
from launch_scripts.testing.raw_client import RobotClient
from protocol.messages import AwardAck, Bid, Bids, CallForBids, PlanSummary, RobotState, TaskProgress
from tests.support.scenario_text import robots, visits

pytestmark = pytest.mark.integration

SCENARIO = f"""
name = "reportclock"
seed = 4
[world]
bounds = [0, 0, 10, 10]
{robots(("r1", (1, 1), 1.0))}
{visits(("v1", (2, 1)))}
[market]
team_bids = false
bid_window = 0.5
ack_timeout = 30.0
"""

FAR = 1e8
"""Market seconds r1 claims it finished at: within the well-formed range (1e9 s), years ahead."""


@pytest.mark.timeout(120)
def test_a_done_report_far_beyond_the_market_clock_is_refused_and_left_out_of_the_results(
    meetmarket_dir: Path,
    start_auctioneer: Callable[..., AuctioneerHandle],
    robot_client: Callable[..., RobotClient],
) -> None:
    scenario = meetmarket_dir / "reportclock.toml"
    scenario.write_text(SCENARIO)
    r1 = robot_client("r1", scenario)
    auctioneer = start_auctioneer(scenario, time_scale=1, wait_robots=30)
    clock = r1.clock()
    r1.send(RobotState(**r1.envelope(), robot="r1", position=(1.0, 1.0), speed=1.0, ready_at=0.0))
    call = r1.expect(CallForBids)
    start = call.deadline
    plan = PlanSummary(robots=("r1",), start_time=start, finish_time=start + 1.0)
    bids = (Bid(task_id="v1", price=start + 1.0, plan=plan),)
    r1.send(Bids(**r1.envelope(), auction_id=call.auction_id, bids=bids, more=False, total=1))
    award = r1.expect("award", task_id="v1")
    r1.send(AwardAck(**r1.envelope(), auction_id=award.auction_id, task_id="v1", accepted=True))

    now = clock.now()
    progress = {"auction_id": award.auction_id, "task_id": "v1"}
    r1.send(TaskProgress(**r1.envelope(), **progress, status="started", time=now))
    route = ((now, 1.0, 1.0), (FAR, 2.0, 1.0))
    r1.send(TaskProgress(**r1.envelope(), **progress, status="done", time=FAR, route=route))
    # then the honest report: the market ends with it
    honest = ((now, 1.0, 1.0), (now + 1.0, 2.0, 1.0))
    r1.send(TaskProgress(**r1.envelope(), **progress, status="done", time=now + 1.0, route=honest))

    assert auctioneer.wait(timeout=60) == 0, auctioneer.log()
    results = auctioneer.results()
    (task,) = results["tasks"]
    assert task["status"] == "done"
    assert task["finish_time"] < 1000.0, task
    assert results["makespan"] < 1000.0
    assert results["refusals"].get("report_in_future") == 1, results["refusals"]
    refused = [line for line in auctioneer.refusals() if line["reason"] == "report_in_future"]
    assert len(refused) == 1 and "1e+08" in refused[0]["detail"], refused
