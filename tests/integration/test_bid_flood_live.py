"""A robot floods the auctioneer with well-formed bids it could never win, on its own keys: real
processes on loopback (the plugin's hub, a real ``meetmarket auctioneer`` and a real r1; r2 is a
raw zenoh client that joins as r2 and then floods on r2's own bid key).  With credentials the hub's
access control lets exactly these puts through (they are r2's own keys), so the application is
the layer under test here.

Each frame is as large as the frame limit allows (6,000 bids for an auction that does not exist:
the gate admits the frame, since it is consistent, and the market refuses every bid).  The
auctioneer must count every refused bid, write a bounded number of log lines per frame (before:
one line per bid, about 7,000 lines and more bytes of log than the frame, so one member within
its byte rate filled the auctioneer's disk at several MB/s), and end the market with every task
done, by r1.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from auctioneer.refusal_lines import LINES_PER_EVENT
from launch_scripts.testing.handles import AuctioneerHandle
from launch_scripts.testing.raw_client import RobotClient
from protocol import keys
from protocol.codec import encode
from protocol.messages import Bid, Bids, PlanSummary, RobotState
from tests.support.scenario_text import two_robot_swarm

pytestmark = pytest.mark.integration

SWARM = "bidflood"
SCENARIO = two_robot_swarm("bidflood", 6)

FRAMES = 3
"""Frames of the flood: their bytes stay within one sender's byte burst (4 MiB)."""
BIDS = 6000
"""Bids per frame (about 0.83 MB: under the 1 MiB frame limit)."""


def flood(r2: RobotClient) -> list[tuple[str, bytes]]:
    plan = PlanSummary(robots=("r2",), start_time=0.0, finish_time=1.0)
    bids = tuple(Bid(task_id=f"x{i}", price=0.0, plan=plan) for i in range(BIDS))
    key = keys.bid_key(SWARM, "a999", "r2")
    return [(key, encode(Bids(**r2.envelope(), auction_id="a999", bids=bids))) for _ in range(FRAMES)]


@pytest.mark.timeout(240)
def test_a_flood_of_bogus_bids_is_counted_in_full_and_logged_in_bounded_lines(
    meetmarket_dir: Path,
    start_auctioneer: Callable[..., AuctioneerHandle],
    start_agent: Callable[..., Any],
    robot_client: Callable[..., RobotClient],
) -> None:
    scenario = meetmarket_dir / "bidflood.toml"
    scenario.write_text(SCENARIO)
    r2 = robot_client("r2", scenario)
    auctioneer = start_auctioneer(scenario, time_scale=1, wait_robots=30)
    start_agent("r1", scenario)
    r2.clock()
    r2.send(RobotState(**r2.envelope(), robot="r2", position=(9.0, 9.0), speed=1.0, ready_at=0.0))
    frames = flood(r2)
    assert all(len(data) < 1 << 20 for _, data in frames)
    r2.peer.put_all(frames)
    results = auctioneer.results(timeout=180)

    assert {t["id"]: (t["status"], t["team"]) for t in results["tasks"]} == {
        v: ("done", ["r1"]) for v in ("v1", "v2", "v3")
    }
    lines = auctioneer.log_lines()
    # every bid, and every frame once more (its end of bidding names the unknown auction too)
    assert results["refusals"].get("unknown_auction") == FRAMES * (BIDS + 1), results["refusals"]
    about_flood = [line for line in lines if line.get("sender") == "r2" and line.get("kind") == "bids"]
    refused = [line for line in about_flood if line.get("event") == "refused"]
    summed = [line for line in about_flood if line.get("event") == "refused_more"]
    assert len(refused) == FRAMES * LINES_PER_EVENT
    assert sum(line["count"] for line in summed) == FRAMES * (BIDS + 1 - LINES_PER_EVENT)
    bad = [line for line in lines if line.get("event") in ("handler_error", "worker_crashed")]
    assert not bad, bad[:2]
