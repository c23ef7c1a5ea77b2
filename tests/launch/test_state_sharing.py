"""Robots share their state with their peers only in a market with team tasks: peers read it
only to choose whom to invite, and in a market without team tasks nobody invites."""

from __future__ import annotations

import json

import pytest

from auctioneer.results import results_document
from launch_scripts.drive.build import build_machines, has_team_tasks
from launch_scripts.drive.sim import AUCTIONEER_ID, EventLoop
from launch_scripts.scenario.generate import generate_scenario
from launch_scripts.scenario.schema import Scenario


def run(scenario: Scenario, share_state: bool | None = None) -> tuple[dict[str, object], list[str]]:
    """Results and the senders of every robot-to-robot ``robot_state`` delivered; with
    ``share_state`` every robot shares its state (or not), whatever the market."""
    built = build_machines(scenario)
    for robot in built.robots.values():
        robot.share_state = robot.share_state if share_state is None else share_state
    loop = EventLoop({AUCTIONEER_ID: built.auctioneer, **built.robots})
    loop.start(order=[AUCTIONEER_ID, *scenario.robot_ids])
    assert loop.run(until=lambda: bool(built.auctioneer.finished), horizon=scenario.sim.horizon)
    entries = [json.loads(line) for line in loop.log]
    shared = [
        e["from"]
        for e in entries
        if e["type"] == "msg" and e["kind"] == "robot_state" and e["to"] != AUCTIONEER_ID
    ]
    document = results_document(built.auctioneer.results(), scenario=scenario.name, seed=scenario.seed)
    return document.to_json(), shared


@pytest.mark.parametrize("seed", [1, 2])
def test_without_team_tasks_no_state_is_shared_and_the_allocation_is_the_same(seed: int) -> None:
    scenario = generate_scenario(seed, 3, 6, visit_only=True)
    assert not has_team_tasks(scenario)
    results, shared = run(scenario)
    assert shared == []
    sharing, shared_anyway = run(scenario, share_state=True)
    assert shared_anyway and sharing == results


def test_with_team_tasks_robots_share_their_state() -> None:
    scenario = generate_scenario(1, 3, 5)  # mixed: pushes and rendezvous
    assert has_team_tasks(scenario)
    assert not has_team_tasks(scenario.with_market(team_bids=False))
    _, shared = run(scenario)
    assert set(shared) == set(scenario.robot_ids)
