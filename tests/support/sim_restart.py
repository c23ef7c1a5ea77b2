"""Helpers of the simulator tests that kill and restart the auctioneer from its journal."""

from __future__ import annotations

import json
from collections import defaultdict

from launch_scripts.drive.sim import EventLoop
from launch_scripts.scenario.schema import Scenario
from protocol.authority import Gate, limits_for


def sim_gate(scenario: Scenario, name: str) -> Gate:
    """Machine ``name``'s gate in a simulation of ``scenario`` (a new one for a restarted life)."""
    return Gate(scenario.name, name, roster=scenario.robot_ids, limits=limits_for(len(scenario.tasks)))


def done_reports(loop: EventLoop) -> dict[str, set[str]]:
    """task -> the robots whose report that they did it reached the auctioneer (a report sent
    while it was down is dropped; its copy sent on resync arrives)."""
    out: dict[str, set[str]] = defaultdict(set)
    for line in loop.log:
        entry = json.loads(line)
        msg = entry.get("msg")
        if entry.get("type") == "msg" and entry.get("kind") == "task_progress" and msg["status"] == "done":
            out[msg["task_id"]].add(msg["sender"])
    return out
