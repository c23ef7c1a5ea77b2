"""Every simulated route is drivable: no leg faster than its robot, none through an obstacle.

The checker (:mod:`launch_scripts.evaluation.route_check`) is shapely on the scenario's own
numbers, independent of meetpoint; its own tests come first, so a checker that passes everything
cannot hide behind the scenario sweep.
"""

from __future__ import annotations

import dataclasses

import pytest

from launch_scripts.drive.sim import simulate
from launch_scripts.evaluation.route_check import route_violations
from launch_scripts.scenario.generate import generate_scenario
from launch_scripts.scenario.schema import (
    Scenario,
    bundled_scenario_path,
    bundled_scenarios,
    load_scenario,
    scenario_from_dict,
)

ONE_WALL = {
    "name": "wall",
    "world": {"bounds": [0, 0, 10, 10], "clearance": 0.5, "obstacles": [[[4, 2], [6, 2], [6, 8], [4, 8]]]},
    "robots": [
        {"id": "r1", "position": [1, 5], "speed": 1.0},
        {"id": "r2", "position": [9, 9], "speed": 0.5},
    ],
    "tasks": [
        {"id": "b1", "kind": "push", "box": [1, 1], "goal": [3, 1], "solo_speed": 0.3, "joint_speed": 0.9}
    ],
}


def results_with(
    robot_route: list[list[float]], box_route: list[list[float]] | None = None
) -> dict[str, object]:
    return {
        "robots": [{"id": "r1", "route": robot_route}],
        "tasks": [{"id": "b1", "kind": "push", "team": ["r1", "r2"]}],
        "box_routes": {} if box_route is None else {"b1": box_route},
    }


def slowed(scenario: Scenario, factor: float) -> Scenario:
    """``scenario`` with every robot ``factor`` times as fast: below the push speeds, so the caps
    on solo and team pushes are what keeps the routes drivable."""
    robots = tuple(r.model_copy(update={"speed": round(r.speed * factor, 3)}) for r in scenario.robots)
    return dataclasses.replace(scenario, robots=robots)


def test_a_leg_at_the_robots_speed_passes_and_a_faster_one_is_named() -> None:
    scenario = scenario_from_dict(ONE_WALL)
    assert route_violations(results_with([[0, 1, 5], [4, 1, 9]]), scenario) == []
    (bad,) = route_violations(results_with([[0, 1, 5], [3.9, 1, 9]]), scenario)
    assert (bad.route, bad.leg, bad.kind) == ("robot r1", 0, "too_fast")
    assert "1.02564 m/s > 1 m/s" in bad.detail


def test_a_jump_in_zero_time_is_too_fast_and_time_may_not_run_backwards() -> None:
    scenario = scenario_from_dict(ONE_WALL)
    kinds = [v.kind for v in route_violations(results_with([[0, 1, 5], [0, 1, 6], [-1, 1, 6]]), scenario)]
    assert kinds == ["too_fast", "time_backwards"]


def test_a_leg_through_the_grown_obstacle_is_refused_one_along_its_margin_is_not() -> None:
    scenario = scenario_from_dict(ONE_WALL)
    (bad,) = route_violations(results_with([[0, 1, 5], [20, 9, 5]]), scenario)
    assert bad.kind == "through_obstacle"
    # 3.6 < 4 - 0.5: inside the clearance margin, though clear of the wall itself
    (grazing,) = route_violations(results_with([[0, 3.6, 1], [10, 3.6, 9]]), scenario)
    assert grazing.kind == "through_obstacle"
    assert route_violations(results_with([[0, 3.5, 1], [10, 3.5, 9]]), scenario) == []


def test_waypoints_outside_the_bounds_shrunk_by_the_clearance_are_refused() -> None:
    scenario = scenario_from_dict(ONE_WALL)
    (bad,) = route_violations(results_with([[0, 1, 5], [1, 0.2, 5]]), scenario)
    assert (bad.kind, bad.leg) == ("out_of_bounds", 1)


def test_a_box_moves_no_faster_than_its_team_can_push_it() -> None:
    scenario = scenario_from_dict(ONE_WALL)
    # alone: min(solo 0.3, r1 1.0) = 0.3; together: min(joint 0.9, r1 1.0, r2 0.5) = 0.5
    assert route_violations(results_with([[0, 1, 5]], [[0, 1, 1], [4, 3, 1]]), scenario) == []
    (bad,) = route_violations(results_with([[0, 1, 5]], [[0, 1, 1], [2.5, 3, 1]]), scenario)
    assert (bad.route, bad.kind) == ("box b1", "too_fast")


BUNDLED = bundled_scenarios()
GENERATED = [(seed, heavy) for seed in range(2) for heavy in (False, True)]


def assert_drivable(scenario: Scenario) -> None:
    result = simulate(scenario)
    assert result.finished
    assert any(t["status"] == "done" for t in result.results["tasks"])
    violations = route_violations(result.results, scenario)
    assert violations == [], "\n".join(map(str, violations))


@pytest.mark.parametrize("name", BUNDLED)
@pytest.mark.parametrize("factor", [1.0, 0.5])
def test_every_bundled_scenario_gives_drivable_routes(name: str, factor: float) -> None:
    assert_drivable(slowed(load_scenario(bundled_scenario_path(name)), factor))


@pytest.mark.parametrize(("seed", "push_heavy"), GENERATED)
@pytest.mark.parametrize("factor", [1.0, 0.4])
def test_generated_scenarios_give_drivable_routes(seed: int, push_heavy: bool, factor: float) -> None:
    assert_drivable(slowed(generate_scenario(seed, 3, 5, push_heavy=push_heavy), factor))
