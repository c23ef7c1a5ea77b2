"""A robot that prices a call for bids drops every offer it made before, its trade quotes
included; so the auctioneer must not trade on those quotes afterwards.  When it did, a robot
lost mid-run left its task to be re-auctioned in a full call, and every later trade moved the
task to a robot whose quote no longer stood: refused ("no bid on record for this award"),
re-auctioned, traded again, refused again (a live swarm of 20 made hundreds of rounds so)."""

from __future__ import annotations

import dataclasses

import pytest

from launch_scripts.drive.sim import simulate
from launch_scripts.scenario.generate import generate_scenario
from launch_scripts.scenario.schema import Scenario
from tests.support.sim_check import route_problems


def with_first_robot_failing(scenario: Scenario, at: float) -> Scenario:
    first = scenario.robots[0].model_copy(update={"fail_at": at})
    return dataclasses.replace(scenario, robots=(first, *scenario.robots[1:]))


@pytest.mark.parametrize("seed", [2, 3, 4])
def test_no_trade_lands_on_a_quote_its_robot_dropped(seed: int) -> None:
    scenario = with_first_robot_failing(generate_scenario(seed, 6, 12, visit_only=True), 3.0)
    result = simulate(scenario)
    assert result.finished
    refused = [line for line in result.log if "no bid on record" in line]
    assert refused == []
    tasks = result.results["tasks"]
    assert all(t["status"] == "done" for t in tasks)
    assert all(scenario.robot_ids[0] not in t["team"] for t in tasks if t["finish_time"] > 3.0)
    assert route_problems(scenario, result.results) == []
