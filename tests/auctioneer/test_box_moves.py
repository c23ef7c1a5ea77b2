"""A push withdrawn after its box moved goes back on the market from where the box was left
(auctioneer/box_moves.py): the dying-partner case that once put the box back, a seeded sweep of
robots lost at random times with kicks on and off, and the rules of the module itself."""

from __future__ import annotations

import dataclasses
import json
import math
import random
from collections import Counter

import pytest

from auctioneer.box_moves import join_box_routes, left_at, may_have_reached, moved_task, open_wait
from auctioneer.records import RobotRecord
from launch_scripts.drive.sim import SimResult
from launch_scripts.scenario.generate import generate_scenario
from launch_scripts.scenario.schema import Scenario
from protocol.messages import PlanSummary
from protocol.tasks.push import PushTask
from tests.support.market_runs import run_shuffled
from tests.support.sim_check import route_problems

BOX = PushTask(id="b1", box=(2.0, 2.0), goal=(8.0, 2.0), solo_speed=0.2, joint_speed=0.5)


def _dying(scenario: Scenario, robot: str, at: float, kicks: int) -> Scenario:
    robots = tuple(r.model_copy(update={"fail_at": at}) if r.id == robot else r for r in scenario.robots)
    return dataclasses.replace(scenario, robots=robots).with_market(recreate_kicks=kicks)


def _done_logs(result: SimResult) -> Counter[str]:
    done: Counter[str] = Counter()
    for line in result.log:
        entry = json.loads(line)
        if entry.get("who") == "auctioneer" and entry.get("event") == "task_done":
            done[entry["detail"]["task"]] += 1
    return done


def _check_market(scenario: Scenario, result: SimResult, lost: str, at: float) -> None:
    assert result.finished
    tasks = result.results["tasks"]
    assert sorted(t["id"] for t in tasks) == sorted(t.id for t in scenario.tasks)
    done = _done_logs(result)
    for t in tasks:
        if t["status"] == "done":
            assert done[t["id"]] == 1, t
            assert lost not in t["team"] or t["finish_time"] <= at + 1e-9, t
        else:  # only a box nobody can place is given up
            assert t["status"] == "failed" and t["reason"].startswith("box_unknown"), t
            assert done[t["id"]] == 0, t
    assert route_problems(scenario, result.results) == []


@pytest.mark.parametrize("kicks", [0, 24])
def test_a_partner_lost_while_its_pusher_pushes_alone_leaves_the_box_where_it_was_pushed(kicks: int) -> None:
    # push-heavy 3 x 6 seed 5, r2 lost at 2.0 s: with kicks, r1 has pushed b6 alone since 1.93 s
    scenario = _dying(generate_scenario(5, 3, 6, push_heavy=True), "r2", 2.0, kicks)
    result = run_shuffled(scenario)
    _check_market(scenario, result, "r2", 2.0)
    if kicks:
        box = result.results["box_routes"]["b6"]
        first = next(t for t in scenario.tasks if t.id == "b6")
        assert box[0][1:] == list(first.box)
        cut_end = next(p for p in box if p[0] >= 2.0)  # the box stays where r1 left it
        assert math.dist(cut_end[1:], first.box) > 1e-3
        assert any(e.get("event") == "box_moved" for e in map(json.loads, result.log))


def _cases() -> list[tuple[int, str, float, int]]:
    draw = random.Random(20261222)
    return [
        (draw.randrange(100), f"r{draw.randrange(1, 4)}", round(draw.uniform(0.5, 12.0), 2), kicks)
        for kicks in (0, 24)
        for _ in range(3)
    ]


@pytest.mark.parametrize(("seed", "robot", "at", "kicks"), _cases())
def test_a_robot_lost_at_a_random_time_leaves_every_task_done_once_and_no_box_jumps(
    seed: int, robot: str, at: float, kicks: int
) -> None:
    scenario = _dying(generate_scenario(seed, 3, 5, push_heavy=True), robot, at, kicks)
    _check_market(scenario, run_shuffled(scenario), robot, at)


def test_the_route_check_fails_a_box_that_jumps_back() -> None:
    scenario = _dying(generate_scenario(5, 3, 6, push_heavy=True), "r2", 2.0, 24)
    result = run_shuffled(scenario)
    box = result.results["box_routes"]["b6"]
    first = next(t for t in scenario.tasks if t.id == "b6")
    later = [p for p in box if p[0] > 2.0 + 1e-9]
    # the later push as if it started from the box's first place: a jump back
    jumped = [p for p in box if p[0] <= 2.0 + 1e-9] + [[later[0][0], *first.box], *later[1:]]
    broken = {**result.results, "box_routes": {**result.results["box_routes"], "b6": jumped}}
    assert any("b6" in p and "no robot pushing it" in p for p in route_problems(scenario, broken))
    # and the later push alone, without the attempt cut off: r1's pushing alone is at no speed of its own
    alone = {**result.results, "box_routes": {**result.results["box_routes"], "b6": later}}
    assert route_problems(scenario, alone)


def _plan(*robots: str) -> PlanSummary:
    return PlanSummary(robots=robots, start_time=0.0, finish_time=30.0)


def _robot(rid: str, lost_at: float | None) -> RobotRecord:
    return RobotRecord(
        id=rid, expected=True, joined_at=0.0, start_position=(0.0, 2.0), speed=1.0, lost_at=lost_at
    )


def test_a_lost_pusher_that_cannot_have_reached_the_box_leaves_it_in_place() -> None:
    robots = {"r1": _robot("r1", 1.5), "r2": _robot("r2", None)}
    # r1 set off at 0 s 2 m away at 1 m/s: lost at 1.5 s, it was not at the box yet
    wait = open_wait(BOX, _plan("r1", "r2"), "a1", {"r1": 0.0, "r2": 0.0}, robots, {}, {})
    assert wait is not None and wait.awaited == {"r2"} and not wait.unplaced
    robots["r1"].lost_at = 2.5  # it may have been pushing for 0.5 s
    wait = open_wait(BOX, _plan("r1", "r2"), "a1", {"r1": 0.0, "r2": 0.0}, robots, {}, {})
    assert wait is not None and wait.unplaced.startswith("r1 was lost")
    # where it set off from is where its last reported route ended, not its start
    assert not may_have_reached(robots["r1"], 1.0, BOX.box, [((0.0, 0.0, 2.0), (1.0, -1.0, 2.0))])


def test_a_helper_lost_leaves_its_live_pusher_to_say_where_the_box_is() -> None:
    robots = {"r1": _robot("r1", None), "r2": _robot("r2", 9.0)}
    wait = open_wait(BOX, _plan("r1", "r2"), "a1", {"r1": 0.0, "r2": 0.0}, robots, {}, {})
    assert wait is not None and wait.awaited == {"r1"} and not wait.unplaced
    assert open_wait(BOX, _plan("r1", "r2"), "a1", {}, robots, {}, {}) is None  # nobody started


def test_a_moved_box_is_a_new_site_and_its_path_is_joined() -> None:
    cut = ((3.0, 2.0, 2.0), (4.0, 2.2, 2.0))
    moved = moved_task(BOX, cut)
    assert moved.box == (2.2, 2.0) and moved.id == BOX.id and moved != BOX
    assert moved_task(BOX, ()) is BOX
    assert join_box_routes([cut, ((4.0, 2.2, 2.0), (9.0, 3.0, 2.0))]) == (*cut, (9.0, 3.0, 2.0))


def test_a_box_one_robot_cannot_move_is_placed_by_the_partner_that_met_its_lost_pusher() -> None:
    heavy = BOX.model_copy(update={"solo_speed": 0.0})
    plan = PlanSummary(
        robots=("r1", "r2"), start_time=0.0, finish_time=30.0, meet_point=heavy.box, meet_time=4.0
    )
    robots = {"r1": _robot("r1", 3.0), "r2": _robot("r2", None)}
    wait = open_wait(heavy, plan, "a1", {"r1": 0.0, "r2": 0.0}, robots, {}, {})
    assert wait is not None and not wait.unplaced and wait.reporters == {"r1"}  # lost before the meeting
    robots["r1"].lost_at = 6.0
    wait = open_wait(heavy, plan, "a1", {"r1": 0.0, "r2": 0.0}, robots, {}, {})
    assert wait is not None and not wait.unplaced and wait.reporters == {"r2"} and wait.awaited == {"r2"}
    wait.reports["r2"] = (((0.0, 2.0, 4.0), (4.0, 2.0, 2.0), (6.0, 3.0, 2.0)), ())
    assert left_at(heavy, wait) == ((4.0, 2.0, 2.0), (6.0, 3.0, 2.0))
