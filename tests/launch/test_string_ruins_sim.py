"""String ruins in the simulator (``string_ruins``, on in small markets; above
``string_ruin_limit`` held tasks only on a plan that leaves robots idle): once no trade or
recreation helps, the market recreates a task of the makespan robot with the block of another
robot's route it displaces, and makes it only if the robots' prices say the team objective
improves.  On the held-out ``corridors`` world of ``bench.market`` 3 x 8 visit-only seed 504 that
is the move to the exact optimum (a task to the robot whose two tasks go on to a third), which no
move, swap, chain or full recreation makes.  No task is lost or doubled, with frames lost too."""

from __future__ import annotations

import json

import pytest

from launch_scripts.bench.world_families import family_scenario
from launch_scripts.drive.faults import FaultPlan
from launch_scripts.drive.sim import SimResult, simulate
from launch_scripts.evaluation.offline import exhaustive_optimum
from launch_scripts.scenario.schema import Scenario
from tests.support.sim_check import route_problems


def corridors(seed: int) -> Scenario:
    """The instances of ``bench.market --sizes 3x8-visit --family corridors``."""
    return family_scenario("corridors", seed, 3, 8, mix="visit", obstacles=13)


def ruins(result: SimResult) -> list[list[str]]:
    events = (json.loads(line) for line in result.log)
    return [e["detail"]["tasks"] for e in events if e["type"] == "log" and e["event"] == "string_ruin"]


def check_sound(scenario: Scenario, result: SimResult) -> None:
    """Every task done by one team, every route physically valid."""
    assert result.finished
    tasks = result.results["tasks"]
    assert sorted(t["id"] for t in tasks) == sorted(t.id for t in scenario.tasks)
    assert all(t["status"] == "done" and len(t["team"]) == 1 for t in tasks), tasks
    assert route_problems(scenario, result.results) == []


def test_corridors_seed_504_reaches_the_optimum_only_with_string_ruins() -> None:
    scenario = corridors(504)
    without = simulate(scenario.with_market(string_ruins=0))
    ruined = simulate(scenario)
    check_sound(scenario, ruined)
    optimum = exhaustive_optimum(scenario, "makespan")
    assert optimum.exact
    assert without.results["makespan"] > 1.3 * optimum.makespan  # measured: 1.399x
    assert ruined.results["makespan"] == pytest.approx(optimum.makespan, abs=1e-6)
    assert ruins(ruined) and not ruins(without)


def test_string_ruins_give_byte_identical_logs() -> None:
    scenario = corridors(504)
    first, second = simulate(scenario), simulate(scenario)
    assert list(first.log) == list(second.log)


def test_above_the_limit_ruins_run_only_on_a_plan_that_leaves_robots_idle() -> None:
    # 3 x 8 seed 504 over a limit of 7 held tasks: its plan leaves one robot free for most of
    # the makespan, not two (auctioneer.string_ruins.leaves_idle), so no ruin runs
    result = simulate(corridors(504).with_market(string_ruin_limit=7))
    assert ruins(result) == []
    assert result.results["makespan"] > 50.0
    # 5 robots, 10 tasks, seed 702, over a limit of 4: its plan leaves two robots idle (values
    # below 0.55 of the makespan, measured), so the ruins run, unless string_ruin_idle says never
    scenario = family_scenario("corridors", 702, 5, 10, mix="visit", obstacles=13)
    scenario = scenario.with_market(string_ruin_limit=4)
    idle = simulate(scenario)
    never = simulate(scenario.with_market(string_ruin_idle=0.0))
    check_sound(scenario, idle)
    assert ruins(idle) and ruins(never) == []
    assert idle.results["makespan"] <= never.results["makespan"] + 1e-9


@pytest.mark.parametrize("seed", [500, 504, 506])
def test_string_ruins_never_make_things_worse_nor_beat_the_optimum(seed: int) -> None:
    scenario = corridors(seed)
    without = simulate(scenario.with_market(string_ruins=0))
    ruined = simulate(scenario)
    check_sound(scenario, ruined)
    assert ruined.results["makespan"] <= without.results["makespan"] + 1e-9
    assert ruined.results["makespan"] >= exhaustive_optimum(scenario, "makespan").makespan - 1e-6


@pytest.mark.parametrize("fault_seed", [1, 2, 3])
def test_lost_and_repeated_frames_leave_every_task_done_once(fault_seed: int) -> None:
    scenario = corridors(504)
    plan = FaultPlan(drop=0.05, duplicate=0.05, delay=0.1, delay_bound=0.2, seed=fault_seed)
    result = simulate(scenario, faults=plan)
    check_sound(scenario, result)
