"""Worlds no bundled or generated scenario has, through the whole simulated market: obstacles
that touch, overlap or are degenerate, tasks and robots on obstacle boundaries and vertices,
zero-length pushes, everyone on one spot, the largest coordinates a scenario accepts.

Each either runs to the end with every task done by exactly one team on drivable routes (the
independent route checker: speeds, obstacles grown by the clearance, bounds), or is refused when
loaded with one line naming the field, the entry and the value."""

from __future__ import annotations

from pathlib import Path

import pytest

from launch_scripts.drive.sim import simulate
from launch_scripts.evaluation.route_check import route_violations
from launch_scripts.scenario.schema import ScenarioError, load_scenario

SQUARE = "[[5, 5], [10, 5], [10, 10], [5, 10]]"


def two_robots_a_visit_and_a_push(
    *,
    obstacles: str = f"{SQUARE}, [[10, 5], [15, 5], [15, 10], [10, 10]]",
    r1: str = "[1, 1]",
    visit: str = "[12, 12]",
    box: str = "[3, 12]",
    goal: str = "[17, 3]",
    clearance: float = 0.0,
) -> str:
    return f"""
name = "held-out"
seed = 1
[world]
bounds = [0, 0, 20, 20]
clearance = {clearance}
obstacles = [{obstacles}]
[[robots]]
id = "r1"
position = {r1}
speed = 1.0
[[robots]]
id = "r2"
position = [19, 19]
speed = 1.0
[[tasks]]
id = "v1"
kind = "visit"
location = {visit}
[[tasks]]
id = "b1"
kind = "push"
box = {box}
goal = {goal}
solo_speed = 0.3
joint_speed = 0.8
"""


EVERYONE_ON_ONE_SPOT = """
name = "one-spot"
seed = 1
[world]
bounds = [0, 0, 10, 10]
[[robots]]
id = "r1"
position = [5, 5]
speed = 1.0
[[robots]]
id = "r2"
position = [5, 5]
speed = 1.0
[[tasks]]
id = "v1"
kind = "visit"
location = [5, 5]
[[tasks]]
id = "b1"
kind = "push"
box = [5, 5]
goal = [5, 5]
solo_speed = 0.0
joint_speed = 1.0
[[tasks]]
id = "g1"
kind = "gather"
team_size = 2
"""

LARGEST_WORLD = """
name = "largest"
seed = 1
[world]
bounds = [-1000000, -1000000, 1000000, 1000000]
obstacles = [[[-500000, -500000], [500000, -500000], [500000, 500000], [-500000, 500000]]]
[[robots]]
id = "r1"
position = [-999999, -999999]
speed = 1000.0
[[robots]]
id = "r2"
position = [999999, 999999]
speed = 1000.0
[[tasks]]
id = "v1"
kind = "visit"
location = [999999, -999999]
[[tasks]]
id = "b1"
kind = "push"
box = [-999000, 999000]
goal = [999000, -999000]
solo_speed = 0.0
joint_speed = 1000.0
"""

RUNS = {
    "touching obstacles": two_robots_a_visit_and_a_push(),
    "overlapping obstacles": two_robots_a_visit_and_a_push(
        obstacles=f"{SQUARE}, [[8, 7], [15, 7], [15, 12], [8, 12]]"
    ),
    "a visit on an obstacle's edge": two_robots_a_visit_and_a_push(visit="[12, 10]"),
    "a robot starting on an obstacle's edge": two_robots_a_visit_and_a_push(r1="[5, 7]"),
    "a visit, a box and a goal on obstacle vertices": two_robots_a_visit_and_a_push(
        obstacles="[[0, 9], [9.6, 9], [9.6, 11], [0, 11]], [[10.4, 9], [20, 9], [20, 11], [10.4, 11]]",
        visit="[9.6, 9]",
        box="[10.4, 9]",
        goal="[10.4, 11]",
    ),
    "a zero-length push": two_robots_a_visit_and_a_push(goal="[3, 12]"),
    "everyone on one spot": EVERYONE_ON_ONE_SPOT,
    "the largest world": LARGEST_WORLD,
}

REFUSED = {
    "a self-intersecting obstacle": (
        two_robots_a_visit_and_a_push(obstacles=f"{SQUARE}, [[11, 1], [15, 4], [15, 1], [11, 4]]"),
        ("world.obstacles[1]", "not a simple polygon"),
    ),
    "an obstacle of no area": (
        two_robots_a_visit_and_a_push(obstacles=f"{SQUARE}, [[12, 12], [14, 14], [16, 16]]"),
        ("world.obstacles[1]", "not a simple polygon"),
    ),
    "a visit on the edge two obstacles share": (
        two_robots_a_visit_and_a_push(visit="[10, 7]"),
        ("tasks[0].location", "visit task 'v1'", "inside an obstacle", "[10.0, 7.0]"),
    ),
    "a robot inside an obstacle": (
        two_robots_a_visit_and_a_push(r1="[7, 7]"),
        ("robots[0].position", "robot 'r1'", "inside obstacles[0]", "[7.0, 7.0]"),
    ),
    "a goal inside an obstacle": (
        two_robots_a_visit_and_a_push(goal="[12, 7]"),
        ("tasks[1].goal", "push task 'b1'", "inside obstacles[1]", "[12.0, 7.0]"),
    ),
    "a visit within the clearance of an obstacle": (
        two_robots_a_visit_and_a_push(visit="[7, 4.8]", clearance=0.5),
        ("tasks[0].location", "visit task 'v1'", "within clearance 0.5 m", "[7.0, 4.8]"),
    ),
    "a gap the clearance closes": (
        two_robots_a_visit_and_a_push(
            obstacles="[[0, 9], [9.6, 9], [9.6, 11], [0, 11]], [[10.4, 9], [20, 9], [20, 11], [10.4, 11]]",
            visit="[10, 1]",
            box="[3, 3]",
            goal="[3, 15]",
            clearance=0.5,
        ),
        ("tasks[1].goal", "push task 'b1'", "enclosed pocket", "[3.0, 15.0]"),
    ),
}


@pytest.mark.parametrize("text", RUNS.values(), ids=RUNS.keys())
def test_a_held_out_world_runs_to_the_end_on_drivable_routes(tmp_path: Path, text: str) -> None:
    path = tmp_path / "world.toml"
    path.write_text(text)
    scenario = load_scenario(path)
    run = simulate(scenario)
    assert run.finished
    tasks = run.results["tasks"]
    assert [(t["id"], t["status"]) for t in tasks] == [(t.id, "done") for t in scenario.tasks]
    for task in tasks:
        assert len(task["team"]) == len(set(task["team"])) >= 1, task
    assert [str(v) for v in route_violations(run.results, scenario)] == []
    assert run.results["refusals"] == {}


@pytest.mark.parametrize(("text", "named"), REFUSED.values(), ids=REFUSED.keys())
def test_a_held_out_world_that_cannot_be_is_refused_in_one_line(
    tmp_path: Path, text: str, named: tuple[str, ...]
) -> None:
    path = tmp_path / "world.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: {named[0]}: "), message
    for fragment in named[1:]:
        assert fragment in message, message
