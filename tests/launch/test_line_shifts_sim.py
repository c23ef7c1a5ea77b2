"""Line shifts in the simulator (``line_shifts``, :mod:`auctioneer.line_shifts`): on a plan that
leaves robots idle, once no trade and no string ruin helps, the market moves blocks of work
along a line of robots from the makespan robot to an idle one, a recreation seeded with that
plan, made only if the robots' prices say the team objective improves.  On the held-out
``corridors`` world of ``bench.market`` 10 x 100 visit-only seed 609 (a tuning seed) that is the
move that the trades after it take from 65.02 s to 58.29 s; no task lost or doubled, every
route valid."""

from __future__ import annotations

import json

from launch_scripts.bench.world_families import family_scenario
from launch_scripts.drive.sim import SimResult, simulate
from launch_scripts.scenario.schema import Scenario
from tests.support.sim_check import route_problems


def corridors(seed: int) -> Scenario:
    """The instances of ``bench.market --sizes 10x100-visit --family corridors``."""
    return family_scenario("corridors", seed, 10, 100, mix="visit", obstacles=30)


def shifts_made(result: SimResult) -> int:
    """How many line shifts the market made (a ``recreation_closed`` that moved tasks right
    after a ``line_shift``)."""
    made, open_shift = 0, False
    for line in result.log:
        event = json.loads(line)
        if event["type"] != "log":
            continue
        if event["event"] == "line_shift":
            open_shift = True
        elif event["event"] == "recreation_closed" and open_shift:
            made += bool(event["detail"].get("moved"))
            open_shift = False
    return made


def test_corridors_seed_609_is_shortened_by_a_line_shift_soundly() -> None:
    scenario = corridors(609)
    result = simulate(scenario)
    assert result.finished
    tasks = result.results["tasks"]
    assert sorted(t["id"] for t in tasks) == sorted(t.id for t in scenario.tasks)
    assert all(t["status"] == "done" and len(t["team"]) == 1 for t in tasks)
    assert route_problems(scenario, result.results) == []
    assert shifts_made(result) >= 1
    # measured: 65.019 s with line_shifts = 0 (the same plan as before line shifts), 58.289 s
    assert result.results["makespan"] < 60.0


def test_without_line_shifts_none_is_tried() -> None:
    result = simulate(corridors(609).with_market(line_shifts=0))
    assert shifts_made(result) == 0
    assert not any('"line_shift"' in line for line in result.log)
    assert result.results["makespan"] > 64.0
