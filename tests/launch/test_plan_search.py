"""The offline iterated local search: sound plans, never below the exact optimum, better than
where it starts, the same walk for the same seed."""

from __future__ import annotations

import pytest

from launch_scripts.evaluation.offline import TaskTimer, exhaustive_optimum
from launch_scripts.evaluation.plan_search import decode, iterated_local_search, moves, teams_for
from launch_scripts.scenario.generate import generate_scenario
from launch_scripts.scenario.schema import Scenario


def small(seed: int) -> Scenario:
    return generate_scenario(seed, 3, 4, push_heavy=True)


def lone_plan(scenario: Scenario) -> tuple[tuple[str, tuple[str, ...]], ...]:
    """Every task by the first robot alone, in file order: a poor start."""
    first = scenario.robot_ids[0]
    return tuple((t.id, (first,)) for t in scenario.tasks)


def test_every_move_places_every_task_once() -> None:
    scenario = small(3)
    timer = TaskTimer(scenario)
    plan = lone_plan(scenario)
    teams = teams_for(scenario, timer)
    seen = 0
    for neighbour in moves(plan, teams):
        seen += 1
        assert sorted(t for t, _ in neighbour) == sorted(t for t, _ in plan)
        assert all(team in teams[task] or set(team) == {scenario.robot_ids[0]} for task, team in neighbour)
    assert seen > len(plan)


@pytest.mark.parametrize("seed", [1, 4])
def test_the_search_improves_its_start_and_stays_above_the_optimum(seed: int) -> None:
    scenario = small(seed)
    timer = TaskTimer(scenario)
    start = lone_plan(scenario)
    started = decode(scenario, timer, start)
    assert started is not None
    found = iterated_local_search(scenario, [start], timer=timer, evaluations=1500)
    assert sorted(s.task_id for s in found.steps) == sorted(t.id for t in scenario.tasks)
    assert not found.exact
    assert found.makespan < started[0][0] - 1e-6  # the lone robot's plan is far from good
    optimum = exhaustive_optimum(scenario, "makespan", timer=timer)
    assert optimum.exact
    assert found.makespan >= optimum.makespan - 1e-6
    again = iterated_local_search(scenario, [start], evaluations=1500)
    assert [(s.task_id, s.team, s.finish_time) for s in again.steps] == [
        (s.task_id, s.team, s.finish_time) for s in found.steps
    ]


def test_the_decoded_plan_keeps_each_team_busy_in_order() -> None:
    scenario = small(2)
    timer = TaskTimer(scenario)
    found = decode(scenario, timer, lone_plan(scenario))
    assert found is not None
    (makespan, total), steps = found
    finishes = [s.finish_time for s in steps]
    assert finishes == sorted(finishes)  # one robot: one task after another
    assert makespan == max(finishes) and total == pytest.approx(sum(finishes))
