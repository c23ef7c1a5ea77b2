"""A pusher pushing alone when its partner is killed, over real zenoh: the auctioneer waits for
the pusher's ``failed`` report (a frame that comes after the loss, live) and offers the push
again from where the box was left; the results' box path has no jump (auctioneer/box_moves.py)."""

from __future__ import annotations

import tomllib
from collections.abc import Callable

import pytest

from launch_scripts.scenario.schema import scenario_from_dict
from launch_scripts.testing.handles import SwarmHandle
from tests.support.scenario_text import robots, visits
from tests.support.sim_check import route_problems

pytestmark = pytest.mark.integration

# r3 starts at the box and pushes it alone towards its meeting with r2, which is killed when it
# sets off: the box has moved by the time the market hears of the loss; r1 steps in.
MOVED = f"""
name = "live-moved-box"
seed = 3
[world]
bounds = [0, 0, 20, 10]
clearance = 0.2
{robots(("r1", (1, 2), 1.0), ("r2", (2, 8), 1.0), ("r3", (14.5, 5), 1.0))}
[[tasks]]
id = "b1"
kind = "push"
box = [14.5, 5]
goal = [3, 5]
solo_speed = 0.3
joint_speed = 1.0
{visits(("v1", (1, 1)))}
[market]
bid_window = 0.25
ack_timeout = 1.0
"""


@pytest.mark.timeout(180)
def test_a_partner_killed_mid_push_leaves_the_box_where_its_pusher_left_it(
    start_swarm: Callable[..., SwarmHandle],
) -> None:
    scenario = scenario_from_dict(tomllib.loads(MOVED), source="<test>")
    swarm = start_swarm(MOVED, time_scale=10.0, kill="r2@start")
    results = swarm.results(timeout=120)
    tasks = {t["id"]: t for t in results["tasks"]}
    log = swarm.process_log("auctioneer")
    assert {t["status"] for t in tasks.values()} == {"done"}, (tasks, log[-4000:])
    assert "r2" not in tasks["b1"]["team"] and results["live"]["killed"] == ["r2"]
    assert '"box_awaited"' in log  # the failed report came after the loss, and was waited for
    box = results["box_routes"]["b1"]
    assert box[0][1:] == [14.5, 5.0]
    assert route_problems(scenario, results) == []
