"""A live swarm (hub, auctioneer, robot processes over real zenoh) with 10 % of the frames every
piece sends dropped and 10 % duplicated (``meetmarket run --faults``): every task is still done,
exactly once, by one team."""

from __future__ import annotations

import json
from typing import Any

import pytest

from launch_scripts.scenario.schema import bundled_scenario_path
from tests.support.delivery_check import robot_log_problems

pytestmark = pytest.mark.integration

FAULTS = "drop=0.1,duplicate=0.1,seed=7"


def scenario_text() -> str:
    """The bundled ``small`` scenario (a visit, a push, a rendezvous) with a bid window that
    leaves room for a re-sent invitation, reply and bid (0.5 wall s; a loaded 2-core machine
    takes tens of ms per round trip)."""
    text = bundled_scenario_path("small").read_text(encoding="utf-8")
    assert "bid_window = 0.1" in text
    return text.replace("bid_window = 0.1", "bid_window = 0.5")


def delivery_sections(swarm: Any, robots: list[str]) -> list[dict[str, Any]]:
    sections = []
    for name in ["auctioneer", *robots]:
        for line in swarm.process_log(name).splitlines():
            if '"robot_down"' in line or '"auctioneer_down"' in line:
                sections.append(json.loads(line)["stats"]["delivery"])
    return sections


@pytest.mark.timeout(240)
def test_ten_percent_drops_and_duplicates_live_every_task_done_exactly_once(start_swarm: Any) -> None:
    swarm = start_swarm(scenario_text(), time_scale=10, faults=FAULTS)
    results = swarm.results(timeout=180)
    assert {t["id"]: t["status"] for t in results["tasks"]} == {"v1": "done", "b1": "done", "m1": "done"}
    robots = results["live"]["robots"]
    logs = {robot: swarm.process_log(robot) for robot in robots}
    assert robot_log_problems(logs, results) == []
    sections = delivery_sections(swarm, robots)
    assert len(sections) == 1 + len(robots)
    assert sum(s["dropped"] for s in sections) > 0 and sum(s["duplicated"] for s in sections) > 0
    assert sum(s["resent"] for s in sections) > 0 and sum(s["duplicates"] for s in sections) > 0
    assert all(s["abandoned"] == 0 for s in sections)
    assert results["delivery"]["faults"].startswith("drop=0.1,duplicate=0.1")
    # copies are counted as such, never as attacks
    assert "duplicate" not in results["refusals"] and "replayed" not in results["refusals"]
    for refusals in results["live"]["robot_refusals"].values():
        assert "replayed" not in refusals
