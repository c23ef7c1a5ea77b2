"""Scenario files: the bundled ones load, and every kind of mistake is one ScenarioError that
names the file, the field path and the offending value."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from auctioneer.config import MarketConfig
from launch_scripts.drive.build import market_config
from launch_scripts.scenario.schema import (
    PushSpec,
    RendezvousSpec,
    Scenario,
    ScenarioError,
    VisitSpec,
    bundled_scenario_path,
    bundled_scenarios,
    default_scenario_path,
    load_scenario,
    resolve_scenario_path,
)
from meetpoint import World
from protocol.tasks import TASK_KINDS

BASE = """\
name = "t"
seed = 3
[world]
bounds = [0, 0, 10, 10]
clearance = 0.2
obstacles = [[[4, 4], [6, 4], [6, 6], [4, 6]]]
{world_extra}
[[robots]]
id = "r1"
position = [1, 1]
speed = 1.0
{robot_extra}
[[robots]]
id = "r2"
position = [9, 9]
speed = 1.0

[[tasks]]
id = "v1"
kind = "visit"
location = [8, 2]
{task_extra}
[[tasks]]
id = "b1"
kind = "push"
box = [2, 8]
goal = [8, 8]
solo_speed = 0.3
joint_speed = 0.8

[[tasks]]
id = "m1"
kind = "rendezvous"
{tail}
"""


def _write(tmp_path: Path, text: str, name: str = "scenario.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _base(**parts: str) -> str:
    fields = {"world_extra": "", "robot_extra": "", "task_extra": "", "tail": ""}
    fields.update(parts)
    return BASE.format(**fields)


def _error(tmp_path: Path, text: str) -> ScenarioError:
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    assert str(path) in str(err), str(err)
    assert err.path == str(path)
    assert "\n" not in str(err)
    return err


def _assert_names(err: ScenarioError, field: str, *fragments: str) -> None:
    text = str(err)
    assert err.field == field, text
    assert f": {field}: " in text, text
    for fragment in fragments:
        assert fragment in text, text


# ----------------------------------------------------------------------------- good files


@pytest.mark.parametrize("name", ["warehouse", "small", "push_heavy", "corridor"])
def test_bundled_scenario_loads_and_builds_its_world(name: str) -> None:
    scenario = load_scenario(bundled_scenario_path(name))
    assert scenario.name == name
    assert isinstance(scenario.build_world(), World)
    assert len(scenario.protocol_tasks()) == len(scenario.tasks)


def test_default_scenario_is_the_warehouse_with_mixed_work() -> None:
    assert default_scenario_path().name == "warehouse.toml"
    assert resolve_scenario_path(None) == default_scenario_path()
    assert resolve_scenario_path("small") == bundled_scenario_path("small")
    s = load_scenario(default_scenario_path())
    assert 4 <= len(s.robots) <= 6 and 8 <= len(s.tasks) <= 12
    kinds = {t.kind for t in s.tasks}
    assert kinds == {"visit", "push", "rendezvous"}
    assert any(isinstance(t, PushSpec) and t.solo_speed == 0 for t in s.tasks)
    assert s.world_spec.obstacles
    assert {"warehouse", "small", "push_heavy", "corridor"} <= set(bundled_scenarios())


def test_the_issue_example_shape_loads_with_its_fields(tmp_path: Path) -> None:
    text = """
name = "warehouse"
seed = 7
[world]
bounds = [0, 0, 30, 20]
clearance = 0.3
obstacles = [[[5, 5], [9, 5], [9, 8], [5, 8]]]
[[robots]]
id = "r1"
position = [1, 1]
speed = 1.0
[[robots]]
id = "r2"
position = [1, 18]
speed = 1.0
[[tasks]]
id = "v1"
kind = "visit"
location = [12, 3]
service_time = 0.0
[[tasks]]
id = "b1"
kind = "push"
box = [10, 12]
goal = [25, 15]
solo_speed = 0.3
joint_speed = 0.8
release_at = 0.0
[[tasks]]
id = "m1"
kind = "rendezvous"
region = [[14, 2], [18, 2], [18, 6], [14, 6]]
[market]
objective = "makespan"
clearing = "sequential"
team_bids = true
bid_window = 0.2
"""
    s = load_scenario(_write(tmp_path, text))
    v, b, m = s.tasks
    assert isinstance(v, VisitSpec) and v.location == (12.0, 3.0)
    assert isinstance(b, PushSpec) and (b.solo_speed, b.joint_speed) == (0.3, 0.8)
    assert isinstance(m, RendezvousSpec) and m.region is not None and len(m.region) == 4
    assert s.market.bid_window == 0.2 and s.market.team_bids
    assert s.seed == 7 and s.world_spec.clearance == 0.3


def test_optional_keys_cancel_at_fail_at_and_sim(tmp_path: Path) -> None:
    text = _base(
        robot_extra="fail_at = 4.0",
        task_extra="release_at = 1.0\ncancel_at = 2.5",
        tail="[sim]\nbid_window = 0.0\nack_timeout = 0.5\nhorizon = 500.0",
    )
    s = load_scenario(_write(tmp_path, text))
    assert s.cancellations == {"v1": 2.5}
    assert s.robot("r1").fail_at == 4.0
    assert s.sim.ack_timeout == 0.5 and s.sim.horizon == 500.0


def test_to_toml_round_trips(tmp_path: Path) -> None:
    s = load_scenario(default_scenario_path())
    again = load_scenario(_write(tmp_path, s.to_toml(), "again.toml"))
    assert again.robots == s.robots and again.tasks == s.tasks
    assert again.world_spec == s.world_spec and again.market == s.market


# ----------------------------------------------------------------------------- bad files


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.toml"
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(path)


def test_bad_toml_names_line_and_column(tmp_path: Path) -> None:
    err = _error(tmp_path, 'name = "t"\nseed = = 1\n[world]\n')
    assert "invalid TOML" in str(err) and "line" in str(err) and "column" in str(err)


def test_unknown_top_level_key(tmp_path: Path) -> None:
    err = _error(tmp_path, 'colour = "red"\n' + _base())
    _assert_names(err, "colour", "unknown key", "'red'")


def test_unknown_key_inside_a_task(tmp_path: Path) -> None:
    err = _error(tmp_path, _base(task_extra="weight = 12"))
    _assert_names(err, "tasks[0].weight", "unknown key", "12")


def test_unknown_key_in_world(tmp_path: Path) -> None:
    err = _error(tmp_path, _base(world_extra="gravity = 9.8"))
    _assert_names(err, "world.gravity", "unknown key", "9.8")


def test_wrong_type_names_field_and_value(tmp_path: Path) -> None:
    text = _base().replace("position = [1, 1]\nspeed = 1.0", 'position = [1, 1]\nspeed = "fast"')
    err = _error(tmp_path, text)
    _assert_names(err, "robots[0].speed", "'fast'")


def test_a_string_number_is_a_wrong_type_not_converted(tmp_path: Path) -> None:
    text = _base().replace("location = [8, 2]", 'location = [8, "2"]')
    err = _error(tmp_path, text)
    _assert_names(err, "tasks[0].location[1]", "'2'")


def test_negative_robot_speed(tmp_path: Path) -> None:
    text = _base().replace("position = [9, 9]\nspeed = 1.0", "position = [9, 9]\nspeed = -1.5")
    err = _error(tmp_path, text)
    _assert_names(err, "robots[1].speed", "greater than or equal to 0.001", "-1.5")


def test_negative_solo_speed(tmp_path: Path) -> None:
    err = _error(tmp_path, _base().replace("solo_speed = 0.3", "solo_speed = -0.5"))
    _assert_names(err, "tasks[1].solo_speed", "greater than or equal to 0", "-0.5")


def test_nan_speed(tmp_path: Path) -> None:
    err = _error(tmp_path, _base().replace("joint_speed = 0.8", "joint_speed = nan"))
    _assert_names(err, "tasks[1].joint_speed", "nan")


def test_unknown_task_kind(tmp_path: Path) -> None:
    err = _error(tmp_path, _base().replace('kind = "rendezvous"', 'kind = "fly"'))
    # every registered kind is offered, not a list written once by hand
    kinds = ", ".join(repr(name) for name in TASK_KINDS.names())
    assert "gather" in kinds
    _assert_names(err, "tasks[2].kind", f"kind must be one of {kinds}", "'fly'")


def test_missing_task_kind(tmp_path: Path) -> None:
    err = _error(tmp_path, _base().replace('kind = "rendezvous"\n', ""))
    _assert_names(err, "tasks[2]", "missing key 'kind'", " | ".join(TASK_KINDS.names()))


def test_missing_required_field(tmp_path: Path) -> None:
    err = _error(tmp_path, _base().replace("location = [8, 2]\n", ""))
    _assert_names(err, "tasks[0].location", "missing required key")


def test_point_with_three_coordinates(tmp_path: Path) -> None:
    err = _error(tmp_path, _base().replace("box = [2, 8]", "box = [2, 8, 1]"))
    _assert_names(err, "tasks[1].box", "[2, 8, 1]")


def test_bad_bounds(tmp_path: Path) -> None:
    err = _error(tmp_path, _base().replace("bounds = [0, 0, 10, 10]", "bounds = [0, 0, -10, 10]"))
    _assert_names(err, "world.bounds", "xmin < xmax", "-10")


def test_bad_objective(tmp_path: Path) -> None:
    err = _error(tmp_path, _base(tail='[market]\nobjective = "fastest"'))
    _assert_names(err, "market.objective", "'fastest'")


def test_market_is_the_auctioneers_config_model_strictly_typed(tmp_path: Path) -> None:
    s = load_scenario(_write(tmp_path, _base(tail="[market]\nbid_window = 0.5\nmax_idle_rounds = 4")))
    assert isinstance(s.market, MarketConfig)
    assert (s.market.bid_window, s.market.max_idle_rounds, s.market.ack_timeout) == (0.5, 4, 1.0)
    err = _error(tmp_path, _base(tail='[market]\nteam_bids = "yes"'))
    _assert_names(err, "market.team_bids", "'yes'")
    err = _error(tmp_path, _base(tail="[market]\nbid_window = 0.0"))
    _assert_names(err, "market.bid_window", "greater than 0", "0.0")


def test_live_and_simulated_market_configs_follow_one_rule(tmp_path: Path) -> None:
    s = load_scenario(
        _write(
            tmp_path, _base(tail="[market]\nbid_window = 0.25\nack_timeout = 0.5\n[sim]\nack_timeout = 2.0")
        )
    )
    sim = market_config(s)
    assert (sim.bid_window, sim.ack_timeout, sim.join_timeout) == (0.0, 2.0, 5.0)
    live = market_config(s, time_scale=8.0)
    assert (live.bid_window, live.ack_timeout, live.join_timeout) == (2.0, 4.0, 40.0)
    assert (live.objective, live.clearing, live.team_bids) == (s.market.objective, s.market.clearing, True)


def test_duplicate_robot_id(tmp_path: Path) -> None:
    err = _error(tmp_path, _base().replace('id = "r2"', 'id = "r1"'))
    _assert_names(err, "robots[1].id", "duplicate robot id", "robots[0]", "'r1'")


def test_duplicate_task_id(tmp_path: Path) -> None:
    err = _error(tmp_path, _base().replace('id = "m1"', 'id = "v1"'))
    _assert_names(err, "tasks[2].id", "duplicate task id", "tasks[0]", "'v1'")


def test_robot_id_reserved_for_the_auctioneer(tmp_path: Path) -> None:
    err = _error(tmp_path, _base().replace('id = "r2"', 'id = "auctioneer"'))
    _assert_names(err, "robots[1].id", "reserved", "'auctioneer'")


def test_bad_id_characters(tmp_path: Path) -> None:
    err = _error(tmp_path, _base().replace('id = "r2"', 'id = "robot two"'))
    _assert_names(err, "robots[1].id", "'robot two'")


def test_self_intersecting_obstacle(tmp_path: Path) -> None:
    text = _base().replace(
        "obstacles = [[[4, 4], [6, 4], [6, 6], [4, 6]]]",
        "obstacles = [[[4, 4], [6, 4], [6, 6], [4, 6]], [[0, 3], [2, 5], [2, 3], [0, 5]]]",
    )
    err = _error(tmp_path, text)
    _assert_names(err, "world.obstacles[1]", "not a simple polygon")


def test_robot_inside_an_obstacle(tmp_path: Path) -> None:
    text = _base().replace("position = [1, 1]", "position = [5, 5.5]")
    err = _error(tmp_path, text)
    _assert_names(err, "robots[0].position", "robot 'r1'", "inside obstacles[0]", "[5.0, 5.5]")


def test_robot_within_clearance_of_an_obstacle(tmp_path: Path) -> None:
    text = _base().replace("position = [1, 1]", "position = [3.9, 5]")
    err = _error(tmp_path, text)
    _assert_names(err, "robots[0].position", "robot 'r1'", "within clearance 0.2 m", "[3.9, 5.0]")


def test_robot_outside_bounds(tmp_path: Path) -> None:
    text = _base().replace("position = [9, 9]", "position = [12, 9]")
    err = _error(tmp_path, text)
    _assert_names(err, "robots[1].position", "robot 'r2'", "outside the world bounds", "[12.0, 9.0]")


def test_robot_on_the_edge_closer_than_its_clearance(tmp_path: Path) -> None:
    text = _base().replace("position = [9, 9]", "position = [9.9, 9]")
    err = _error(tmp_path, text)
    _assert_names(err, "robots[1].position", "robot 'r2'", "edge", "[9.9, 9.0]")


def test_visit_location_inside_an_obstacle(tmp_path: Path) -> None:
    err = _error(tmp_path, _base().replace("location = [8, 2]", "location = [4.5, 5]"))
    _assert_names(err, "tasks[0].location", "visit task 'v1'", "[4.5, 5.0]")


def test_push_goal_inside_an_obstacle(tmp_path: Path) -> None:
    err = _error(tmp_path, _base().replace("goal = [8, 8]", "goal = [5, 5]"))
    _assert_names(err, "tasks[1].goal", "push task 'b1': goal", "[5.0, 5.0]")


RING = (
    "obstacles = [[[2, 2], [8, 2], [8, 3], [2, 3]], [[2, 7], [8, 7], [8, 8], [2, 8]], "
    "[[2, 3], [3, 3], [3, 7], [2, 7]], [[7, 3], [8, 3], [8, 7], [7, 7]]]"
)


def _ring_base() -> str:
    return (
        _base()
        .replace("obstacles = [[[4, 4], [6, 4], [6, 6], [4, 6]]]", RING)
        .replace("box = [2, 8]", "box = [1, 9]")
        .replace("goal = [8, 8]", "goal = [9, 9.5]")
        .replace("position = [9, 9]", "position = [9, 1]")
        .replace("location = [8, 2]", "location = [9, 5]")
    )


def test_ring_world_base_is_valid(tmp_path: Path) -> None:
    load_scenario(_write(tmp_path, _ring_base()))


def test_push_goal_in_an_enclosed_pocket(tmp_path: Path) -> None:
    err = _error(tmp_path, _ring_base().replace("goal = [9, 9.5]", "goal = [5, 5]"))
    _assert_names(err, "tasks[1].goal", "push task 'b1'", "enclosed pocket", "[5.0, 5.0]")


def test_visit_in_an_enclosed_pocket(tmp_path: Path) -> None:
    err = _error(tmp_path, _ring_base().replace("location = [9, 5]", "location = [5, 4]"))
    _assert_names(err, "tasks[0].location", "visit task 'v1'", "enclosed pocket", "[5.0, 4.0]")


def test_heavy_box_with_only_one_robot_able_to_reach_it(tmp_path: Path) -> None:
    text = (
        _ring_base()
        .replace("solo_speed = 0.3", "solo_speed = 0.0")
        .replace("position = [9, 1]", "position = [5, 5]")  # r2 locked inside the ring
        .replace('kind = "rendezvous"', 'kind = "visit"\nlocation = [1, 5]')
    )
    err = _error(tmp_path, text)
    _assert_names(err, "tasks[1].solo_speed", "needs two robots", "only one robot", "0.0")


def test_rendezvous_needs_two_robots_that_can_meet(tmp_path: Path) -> None:
    text = _ring_base().replace("position = [9, 1]", "position = [5, 5]")
    err = _error(tmp_path, text)
    _assert_names(err, "tasks[2]", "rendezvous task 'm1'", "needs two robots")


def test_rendezvous_region_without_a_free_point(tmp_path: Path) -> None:
    text = _base().replace(
        'kind = "rendezvous"', 'kind = "rendezvous"\nregion = [[4.5, 4.5], [5.5, 4.5], [5, 5.5]]'
    )
    err = _error(tmp_path, text)
    _assert_names(err, "tasks[2].region", "rendezvous task 'm1'", "no free point", "4.5")


def test_gathering_needs_its_team_in_one_piece_of_free_space(tmp_path: Path) -> None:
    """Two robots, but one locked inside the ring: a gathering of two can never happen, and is
    refused at load time as a rendezvous is (it used to fail at run time, exit code 3)."""
    text = (
        _ring_base()
        .replace("position = [9, 1]", "position = [5, 5]")
        .replace('kind = "rendezvous"', 'kind = "gather"\nteam_size = 2')
    )
    err = _error(tmp_path, text)
    _assert_names(err, "tasks[2].team_size", "gather task 'm1'", "2 robots that can reach each other")


@pytest.mark.parametrize(
    "region",
    ["[[4.5, 4.5], [5.5, 4.5], [5, 5.5]]", "[[20, 20], [30, 20], [30, 30]]"],
    ids=["inside-the-obstacle", "outside-the-world"],
)
def test_gathering_region_without_a_free_point(tmp_path: Path, region: str) -> None:
    text = _base().replace('kind = "rendezvous"', f'kind = "gather"\nteam_size = 2\nregion = {region}')
    err = _error(tmp_path, text)
    _assert_names(err, "tasks[2].region", "gather task 'm1'", "no free point of the region")


def test_gathering_region_in_the_teams_piece_is_accepted(tmp_path: Path) -> None:
    text = _base().replace(
        'kind = "rendezvous"', 'kind = "gather"\nteam_size = 2\nregion = [[1, 4], [3, 4], [3, 6]]'
    )
    assert load_scenario(_write(tmp_path, text)).tasks[2].kind == "gather"


def test_cancel_before_release(tmp_path: Path) -> None:
    err = _error(tmp_path, _base(task_extra="release_at = 5.0\ncancel_at = 2.0"))
    _assert_names(err, "tasks[0].cancel_at", "task 'v1'", "before it is released", "2.0")


def test_negative_release_time(tmp_path: Path) -> None:
    err = _error(tmp_path, _base(task_extra="release_at = -1"))
    _assert_names(err, "tasks[0].release_at", "-1")


def test_no_robots(tmp_path: Path) -> None:
    text = 'name = "t"\n[world]\nbounds = [0, 0, 5, 5]\nrobots = []\n'
    err = _error(tmp_path, text)
    assert "robots" in str(err)


def test_scenario_object_helpers() -> None:
    s: Scenario = load_scenario(bundled_scenario_path("small"))
    assert s.robot_ids == ("r1", "r2")
    assert s.task("b1").kind == "push"
    changed = s.with_market(team_bids=False, clearing="combinatorial")
    assert not changed.market.team_bids and changed.market.clearing == "combinatorial"
    assert s.market.team_bids  # the original is untouched
    assert math.isfinite(s.world.distance((1, 1), (8, 1)))
