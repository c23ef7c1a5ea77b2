"""Protocol 14 in the simulator, robot by robot: a robot asked in a re-auction or in a
recreation's first step answers with one ``trade_quote``; asked in a recreation's later step
(``held_jointly`` with ``placed`` or ``wanted``) it sends none, since the market has its values
from the first step; and the auctioneer refuses nothing of it."""

from __future__ import annotations

import json
from typing import Any

import pytest

from launch_scripts.drive.build import build_machines
from launch_scripts.drive.sim import AUCTIONEER_ID, EventLoop
from launch_scripts.scenario.generate import generate_scenario


def _later_step(call: dict[str, Any]) -> bool:
    """A recreation's step after its first, as docs/PROTOCOL.md states it (not the code's rule)."""
    return bool(call["held_jointly"]) and bool(call["placed"] or call["wanted"])


@pytest.mark.parametrize("seed", [0, 3])
def test_robots_quote_the_first_recreate_step_and_no_later_one(seed: int) -> None:
    scenario = generate_scenario(seed, 3, 5)
    built = build_machines(scenario)
    loop = EventLoop({AUCTIONEER_ID: built.auctioneer, **built.robots})
    loop.start(order=[AUCTIONEER_ID, *scenario.robot_ids])
    assert loop.run(until=lambda: bool(built.auctioneer.finished), horizon=scenario.sim.horizon)
    delivered = [e for e in map(json.loads, loop.log) if e["type"] == "msg"]
    quotes: dict[tuple[str, str], int] = {}
    for e in delivered:
        if e["kind"] == "trade_quote":
            key = (e["msg"]["sender"], e["msg"]["trade_id"])
            quotes[key] = quotes.get(key, 0) + 1
    asked = [
        (e["to"], e["msg"])
        for e in delivered
        if e["kind"] == "call_for_bids"
        and e["msg"]["held_by"]
        and (not e["msg"]["repricing"] or e["to"] in e["msg"]["repricing"])
    ]
    later = [(robot, call) for robot, call in asked if _later_step(call)]
    first = [(robot, call) for robot, call in asked if not _later_step(call)]
    assert later and first, "no recreation with later steps on this instance"
    assert all((robot, call["auction_id"]) not in quotes for robot, call in later)
    assert all(quotes.get((robot, call["auction_id"])) == 1 for robot, call in first)
    assert built.auctioneer.results()["refusals"] == {}
