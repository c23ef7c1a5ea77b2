"""``meetmarket run`` options that need no processes: robot counts and kill schedules."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from launch_scripts.scenario.robot_count import scenario_with_robot_count
from launch_scripts.scenario.schema import ScenarioError, load_scenario, resolve_scenario_path
from launch_scripts.swarm.launcher import Kill


def test_fewer_robots_keeps_the_first_ones() -> None:
    scenario = load_scenario(resolve_scenario_path("warehouse"))
    three = scenario_with_robot_count(scenario, 3)
    assert three.robot_ids == scenario.robot_ids[:3]
    assert three.robots == scenario.robots[:3]


def test_the_same_count_is_the_same_scenario() -> None:
    scenario = load_scenario(resolve_scenario_path("small"))
    assert scenario_with_robot_count(scenario, len(scenario.robots)) is scenario


def test_extra_robots_are_deterministic_free_reachable_and_apart() -> None:
    scenario = load_scenario(resolve_scenario_path("warehouse"))
    twelve = scenario_with_robot_count(scenario, 12)
    again = scenario_with_robot_count(scenario, 12)
    assert twelve.robots == again.robots  # every process of a swarm draws the same robots
    assert twelve.robots[:5] == scenario.robots
    ids = twelve.robot_ids
    assert len(ids) == 12 and len(set(ids)) == 12
    world = twelve.world
    spacing = max(4 * scenario.world_spec.clearance, 0.5)
    for i, robot in enumerate(twelve.robots):
        assert world.is_free(robot.position)
        assert math.isfinite(world.distance(scenario.robots[0].position, robot.position))
        for other in twelve.robots[:i]:
            assert math.dist(robot.position, other.position) >= spacing - 1e-9
    assert {r.speed for r in twelve.robots[5:]} <= {r.speed for r in scenario.robots}


def test_an_impossible_count_is_refused_clearly() -> None:
    scenario = load_scenario(resolve_scenario_path("small"))
    with pytest.raises(ValueError, match="at least 1"):
        scenario_with_robot_count(scenario, 0)
    with pytest.raises(ValueError, match="too crowded"):
        scenario_with_robot_count(scenario, 200)


def test_too_few_robots_for_a_task_is_refused_naming_the_file_and_the_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """One robot of ``small`` cannot meet anyone: refused as the file would be, naming the
    scenario and ``--robots``, not by each child process refusing a temporary file (``run``
    restarted its auctioneer three times on it and exited 1)."""
    from launch_scripts.cli import main

    scenario = load_scenario(resolve_scenario_path("small"))
    with pytest.raises(ScenarioError, match="rendezvous task 'm1' needs two robots") as info:
        scenario_with_robot_count(scenario, 1)
    assert info.value.path == f"{scenario.source} with --robots 1" and info.value.field == "tasks[2]"
    for command in (
        ["auctioneer", "--insecure", "--scenario", "small"],
        ["keys", "small", "--out", str(tmp_path / "k")],
    ):
        assert main([*command, "--robots", "1"]) == 2
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert "small.toml with --robots 1: tasks[2]: rendezvous task 'm1'" in line
    assert not (tmp_path / "k").exists()


def test_kill_specs_parse_times_and_mid_task() -> None:
    assert Kill.parse("r2@12.5") == Kill("r2", 12.5)
    assert Kill.parse("r2@start") == Kill("r2", None)
    assert Kill.parse("r3@0", hang=True) == Kill("r3", 0.0, hang=True)
    for bad in ("r2", "@3", "r2@soon", "r2@-1", "r2@nan"):
        with pytest.raises(ValueError, match="--kill"):
            Kill.parse(bad)
