"""Teams of three: a gathering of three robots and a box only three can move, end to end.

The routes are checked by the independent physical checker (``tests/support/sim_check``); the
gathering's time against the brute-force oracle (``tests/support/oracle.py``, no meetpoint).
"""

from __future__ import annotations

import json
import math
from typing import Any

import pytest

from agents.coalition import best_team, quote_team
from agents.pricing import Availability, NoBid
from agents.routes import Geometry
from launch_scripts.drive.sim import simulate
from launch_scripts.evaluation.offline import exhaustive_optimum
from launch_scripts.evaluation.route_check import route_violations
from launch_scripts.scenario.schema import (
    ScenarioError,
    bundled_scenario_path,
    load_scenario,
    scenario_from_dict,
)
from meetpoint import World
from protocol.codec import decode, encode
from protocol.messages import CallForBids
from protocol.tasks.gather import GatherTask
from protocol.tasks.push import PushTask
from tests.support.oracle import OMover, Oracle, brute_minimum, gather_values
from tests.support.sim_check import route_problems


def _open_scenario(tasks: list[dict[str, Any]], robots: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "name": "teams",
        "seed": 1,
        "world": {"bounds": [0, 0, 20, 20], "clearance": 0.0, "obstacles": []},
        "robots": robots,
        "tasks": tasks,
        "market": {"objective": "makespan", "clearing": "sequential", "team_bids": True},
    }


FOUR = [
    {"id": "r1", "position": [1.0, 1.0], "speed": 1.0},
    {"id": "r2", "position": [1.0, 19.0], "speed": 1.0},
    {"id": "r3", "position": [19.0, 1.0], "speed": 1.0},
    {"id": "r4", "position": [19.0, 19.0], "speed": 0.5},
]


def test_the_bundled_coalition_scenario_does_every_task_with_teams_of_three() -> None:
    scenario = load_scenario(bundled_scenario_path("coalition"))
    outcome = simulate(scenario)
    assert outcome.finished
    results = outcome.results
    assert route_problems(scenario, results) == []
    assert route_violations(results, scenario) == []  # the package's own checker agrees
    tasks = {t["id"]: t for t in results["tasks"]}
    assert {t["status"] for t in tasks.values()} == {"done"}
    assert len(tasks["g1"]["team"]) == 3 and len(tasks["heavy"]["team"]) == 3
    assert tasks["heavy"]["meet_point"] == [5.0, 7.0]  # a team of three gathers at the box
    # The gathering is only a meeting: it goes after the other work (meetings_last).
    assert tasks["g1"]["start_time"] > 0.0
    # Awarded first instead, it starts at once from the robots' start positions: its time is the
    # oracle's earliest gathering of those three (brute force over free space, an upper bound on
    # the optimum), and every member can be at the reported point by then.
    early = simulate(scenario.with_market(meetings_last=False))
    assert route_problems(scenario, early.results) == []
    g1 = {t["id"]: t for t in early.results["tasks"]}["g1"]
    assert g1["start_time"] == 0.0 and len(g1["team"]) == 3
    spec = scenario.world_spec
    oracle = Oracle(spec.obstacles, spec.bounds, spec.clearance)
    movers = [OMover(tuple(scenario.robot(r).position), scenario.robot(r).speed, 0.0) for r in g1["team"]]
    best = brute_minimum(oracle, lambda pts: gather_values(oracle, movers, pts), grid_n=60)
    assert g1["finish_time"] <= best.value + 1e-6
    at_point = float(gather_values(oracle, movers, [g1["meet_point"]])[0])
    assert at_point == pytest.approx(g1["finish_time"], abs=1e-5)
    # Combinatorial clearing packs the same teams.
    combinatorial = simulate(scenario.with_market(clearing="combinatorial"))
    assert route_problems(scenario, combinatorial.results) == []
    assert {len(t["team"]) for t in combinatorial.results["tasks"] if t["id"] in ("g1", "heavy")} == {3}


def test_a_box_that_needs_three_waits_for_the_third() -> None:
    # r1 and r2 are 4 m from the box, r3 12 m: the box leaves when r3 arrives (t = 12 s) and
    # travels 6 m at 0.5 m/s: done at 24 s; r4 (0.5 m/s, 15.8 m away) would arrive later.
    task = {"id": "h", "kind": "push", "box": [5.0, 5.0], "goal": [11.0, 5.0], "speeds": {"3": 0.5}}
    robots = [
        {"id": "r1", "position": [1.0, 5.0], "speed": 1.0},
        {"id": "r2", "position": [5.0, 9.0], "speed": 1.0},
        {"id": "r3", "position": [17.0, 5.0], "speed": 1.0},
        {"id": "r4", "position": [19.0, 19.0], "speed": 0.5},
    ]
    scenario = scenario_from_dict(_open_scenario([task], robots))
    results = simulate(scenario).results
    assert route_problems(scenario, results) == []
    (done,) = results["tasks"]
    assert done["status"] == "done" and sorted(done["team"]) == ["r1", "r2", "r3"]
    assert done["finish_time"] == pytest.approx(12.0 + 6.0 / 0.5, abs=1e-9)
    box_route = results["box_routes"]["h"]
    assert box_route[0][1:] == [5.0, 5.0] and box_route[-1][1:] == [11.0, 5.0]
    assert min(p[0] for p in box_route if p[1] > 5.0 + 1e-9) >= 12.0 - 1e-9  # no move before r3
    # The exact optimum agrees (one task: the three earliest arrivals).
    assert exhaustive_optimum(scenario).makespan == pytest.approx(24.0, abs=1e-9)


def test_a_members_death_re_auctions_the_task_and_releases_the_others() -> None:
    tasks = [{"id": "g", "kind": "gather", "team_size": 3}]
    first = simulate(scenario_from_dict(_open_scenario(tasks, FOUR))).results["tasks"][0]
    assert first["status"] == "done" and len(first["team"]) == 3
    victim = sorted(first["team"])[1]
    survivors = sorted(r for r in first["team"] if r != victim)
    robots = [dict(r, fail_at=2.0) if r["id"] == victim else r for r in FOUR]
    scenario = scenario_from_dict(_open_scenario(tasks, robots))
    outcome = simulate(scenario)
    assert outcome.finished
    (done,) = outcome.results["tasks"]
    assert done["status"] == "done" and victim not in done["team"] and len(done["team"]) == 3
    assert done["finish_time"] > 2.0
    assert route_problems(scenario, outcome.results) == []
    # The victim's partners got the task taken back when it died, and stopped (no partial team
    # goes on to the meeting): each reports its leg failed at that instant.
    messages = [json.loads(line) for line in outcome.log if '"type":"msg"' in line]
    told = {
        m["to"] for m in messages if m["kind"] == "cancel" and m["t"] == 2.0 and m["msg"]["task_id"] == "g"
    }
    assert told == set(survivors)
    stopped = {
        m["from"]
        for m in messages
        if m["kind"] == "task_progress" and m["msg"]["status"] == "failed" and m["msg"]["time"] == 2.0
    }
    assert stopped == set(survivors)


def test_the_fixed_meeting_team_is_the_earliest_arrivals() -> None:
    world = World(obstacles=[], bounds=(0, 0, 20, 20), clearance=0.0)
    geo = Geometry(world)
    task = PushTask(
        id="h", box=(5.0, 5.0), goal=(11.0, 5.0), solo_speed=0.0, joint_speed=0.0, team_speeds=(0.5,)
    )
    me = Availability(robot="r1", position=(1.0, 5.0), speed=1.0, ready_at=0.0)
    peers = {
        "r2": Availability(robot="r2", position=(5.0, 15.0), speed=1.0, ready_at=0.0),  # at the box at 10
        "r3": Availability(robot="r3", position=(5.0, 8.0), speed=1.0, ready_at=5.0),  # 8
        "r4": Availability(robot="r4", position=(9.0, 5.0), speed=0.5, ready_at=0.0),  # 8
        "r5": Availability(robot="r5", position=(17.0, 5.0), speed=1.0, ready_at=0.0),  # 12
    }
    chosen = best_team(geo, task, me, peers, 3)
    # Brute force over every pair of partners: the finish is the last arrival plus 12 s of push.
    every = {
        pair: quote_team(geo, task, (me, peers[pair[0]], peers[pair[1]])).finish_time
        for pair in [("r2", "r3"), ("r2", "r4"), ("r2", "r5"), ("r3", "r4"), ("r3", "r5"), ("r4", "r5")]
    }
    assert chosen.finish_time == pytest.approx(min(every.values()), abs=1e-12) == pytest.approx(8.0 + 12.0)
    assert sorted(chosen.plan.robots) == ["r1", "r3", "r4"]
    with pytest.raises(NoBid, match="does not take a team of 2"):
        quote_team(geo, task, (me, peers["r2"]))
    with pytest.raises(NoBid, match="a team of 3 needs 2"):
        best_team(geo, task, me, {"r2": peers["r2"]}, 3)


def test_a_gathering_team_is_the_best_subset_of_the_consenting_peers() -> None:
    world = World(obstacles=[], bounds=(0, 0, 20, 20), clearance=0.0)
    geo = Geometry(world)
    task = GatherTask(id="g", team_size=3)
    me = Availability(robot="r1", position=(0.0, 0.0), speed=1.0, ready_at=0.0)
    peers = {
        "r2": Availability(robot="r2", position=(4.0, 0.0), speed=1.0, ready_at=0.0),
        "r3": Availability(robot="r3", position=(0.0, 4.0), speed=1.0, ready_at=0.0),
        "r4": Availability(robot="r4", position=(20.0, 20.0), speed=1.0, ready_at=0.0),
    }
    chosen = best_team(geo, task, me, peers, 3)
    assert sorted(chosen.plan.robots) == ["r1", "r2", "r3"]
    # Three at (0,0), (4,0), (0,4): the circumcentre (2, 2) is 2 * sqrt(2) m from each.
    assert chosen.finish_time == pytest.approx(2.0 * math.sqrt(2.0), abs=1e-9)
    assert chosen.plan.meet_point == pytest.approx((2.0, 2.0), abs=1e-9)


def test_a_push_speeds_table_travels_and_an_old_push_frame_does_not_change() -> None:
    heavy = PushTask(
        id="h", box=(1.0, 1.0), goal=(5.0, 1.0), solo_speed=0.0, joint_speed=0.0, team_speeds=(0.9,)
    )
    old = PushTask(id="b", box=(1.0, 1.0), goal=(5.0, 1.0), solo_speed=0.3, joint_speed=0.8)
    cfb = CallForBids(
        swarm="s", sender="auctioneer", msg_id="m1", auction_id="a1", round=1, deadline=1.0,
        objective="makespan", tasks=(heavy, old, GatherTask(id="g", team_size=4)),
    )  # fmt: skip
    frame = encode(cfb)
    assert decode(frame) == cfb
    pushes = [t for t in json.loads(frame)["tasks"] if t["kind"] == "push"]
    assert pushes[0]["team_speeds"] == [0.9] and "team_speeds" not in pushes[1]
    assert heavy.team_sizes() == {3} and old.team_sizes() == {1, 2}
    assert heavy.speed_for(3) == 0.9 and heavy.speed_for(4) == 0.0


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ({"speeds": {"3": 0.5}, "solo_speed": 0.2}, "either a speeds table or solo_speed/joint_speed"),
        ({"speeds": {"nine": 0.5}}, "team size 'nine' must be an integer 1..8"),
        ({"speeds": {"1": 0.0, "2": 0.0}}, "no team size moves the box"),
        ({"solo_speed": 0.2}, "give solo_speed and joint_speed, or a speeds table"),
        ({"speeds": {"5": 0.5}}, "needs 5 robots to move its box but only 4 robots can reach it"),
    ],
)
def test_a_bad_speeds_table_is_refused_in_one_line(entry: dict[str, Any], message: str) -> None:
    task = {"id": "h", "kind": "push", "box": [5.0, 5.0], "goal": [11.0, 5.0], **entry}
    with pytest.raises(ScenarioError, match=message) as err:
        scenario_from_dict(_open_scenario([task], FOUR))
    assert "\n" not in str(err.value) and "tasks[0]" in str(err.value)


def test_a_gathering_larger_than_the_swarm_is_refused() -> None:
    with pytest.raises(ScenarioError, match=r"tasks\[0\]\.team_size: gather task 'g' needs 5 robots"):
        scenario_from_dict(_open_scenario([{"id": "g", "kind": "gather", "team_size": 5}], FOUR))


def test_a_coalition_scenario_written_as_toml_loads_back_the_same(tmp_path: Any) -> None:
    scenario = load_scenario(bundled_scenario_path("coalition"))
    path = tmp_path / "again.toml"
    path.write_text(scenario.to_toml(), encoding="utf-8")
    again = load_scenario(path)
    assert [t.to_task() for t in again.tasks] == [t.to_task() for t in scenario.tasks]
    heavy = again.task("heavy").to_task()
    assert isinstance(heavy, PushTask) and heavy.team_sizes() == {3} and heavy.speed_for(3) == 0.6
