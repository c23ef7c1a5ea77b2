"""The accepted ranges of a scenario file: everything outside is refused at load time with one line
naming the file, the field and the value; inside, the market never refuses a bid for its size."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from launch_scripts.drive.sim import simulate
from launch_scripts.scenario import limits
from launch_scripts.scenario.robot_count import scenario_with_robot_count
from launch_scripts.scenario.schema import ScenarioError, bundled_scenario_path, load_scenario

REPO = Path(__file__).resolve().parents[2]
SMALL = bundled_scenario_path("small").read_text()


def refusal(tmp_path: Path, text: str) -> ScenarioError:
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    assert err.path == str(path) and str(path) in str(err)
    assert "\n" not in str(err)
    return err


def nested(depth: int) -> str:
    return 'name = "n"\nx = ' + "[" * depth + "]" * depth + "\n"


def test_a_1kb_file_nested_500_deep_is_refused_before_parsing(tmp_path: Path) -> None:
    text = nested(500)
    assert len(text) < 1100
    err = refusal(tmp_path, text)
    assert err.field == "" and err.value == 500 and "nested too deeply" in str(err)


def test_nesting_counts_brackets_outside_strings_and_comments() -> None:
    assert limits.nesting_depth(SMALL) == 3  # obstacles = [[[4, 2], ...]]
    quoted = 'description = "' + "[" * 50 + '"\n# ' + "{" * 50 + "\nx = '''" + "[" * 50 + "'''\n"
    assert limits.nesting_depth(quoted) == 0
    assert limits.nesting_depth(nested(limits.MAX_NESTING)) == limits.MAX_NESTING


def test_nesting_at_the_limit_gets_to_the_schema(tmp_path: Path) -> None:
    err = refusal(tmp_path, nested(limits.MAX_NESTING))
    assert "nested" not in err.reason and err.field == "world"  # the first schema problem


def test_a_50_mb_file_with_1_1_million_tasks_is_refused_for_its_size(tmp_path: Path) -> None:
    head = SMALL.split("[[tasks]]")[0]
    task = '[[tasks]]\nid = "v{}"\nkind = "visit"\nlocation = [8, 1]\n'
    text = head + "".join(task.format(i) for i in range(1_100_000))
    assert len(text) > 50_000_000
    err = refusal(tmp_path, text)
    assert err.field == "" and err.value == len(text) and "too large" in str(err)


def test_too_many_tasks_in_a_small_file_are_counted_before_validation(tmp_path: Path) -> None:
    head = SMALL.split("[[tasks]]")[0]
    text = head + "".join(f'[[tasks]]\nid = "v{i}"\nkind = "visit"\nlocation = [8, 1]\n' for i in range(1001))
    assert len(text.encode()) < limits.MAX_FILE_BYTES
    err = refusal(tmp_path, text)
    assert (err.field, err.value) == ("tasks", 1001) and "at most 1000" in str(err)


def test_too_many_obstacle_vertices(tmp_path: Path) -> None:
    square = "[[{0}, 0.1], [{1}, 0.1], [{1}, 0.2], [{0}, 0.2]]"
    polys = ", ".join(square.format(0.001 * i, 0.001 * i + 0.0005) for i in range(251))
    text = SMALL.replace("obstacles = [[[4, 2], [6, 2], [6, 5], [4, 5]]]", f"obstacles = [{polys}]")
    err = refusal(tmp_path, text)
    assert (err.field, err.value) == ("world.obstacles", 1004)


@pytest.mark.parametrize(
    ("old", "new", "field", "value"),
    [
        ("bounds = [0, 0, 10, 8]", "bounds = [0, 0, 1e300, 8]", "world.bounds[2]", 1e300),
        ("location = [8, 1]", "location = [1e12, 1]", "tasks[0].location[0]", 1e12),
        ("service_time = 0.5", "service_time = 1e12", "tasks[0].service_time", 1e12),
        ("speed = 1.0", "speed = 1e-300", "robots[0].speed", 1e-300),
        ("service_time = 0.5", "service_time = 0.5\nrelease_at = 1e12", "tasks[0].release_at", 1e12),
        ("solo_speed = 0.25", "solo_speed = 1e-9", "tasks[1].solo_speed", 1e-9),
        ("joint_speed = 0.8", "joint_speed = 1e9", "tasks[1].joint_speed", 1e9),
        ("clearance = 0.2", "clearance = 1e6", "world.clearance", 1e6),
        ("bid_window = 0.1", "bid_window = 1e7", "market.bid_window", 1e7),
        ("bounds = [0, 0, 10, 8]", "bounds = [0, 0, 10, 8.00000001]\nclearance = 0.0", "world.bounds", None),
    ],
)
def test_values_outside_the_accepted_ranges_name_file_field_and_value(
    tmp_path: Path, old: str, new: str, field: str, value: float | None
) -> None:
    assert old in SMALL
    text = SMALL.replace(old, new, 1)
    if field == "world.bounds":  # a world 1e-8 m high: below the smallest accepted side
        text = SMALL.replace(old, "bounds = [0, 0, 10, 1e-8]", 1)
    err = refusal(tmp_path, text)
    assert err.field == field, str(err)
    if value is not None:
        assert err.value == value


def test_a_world_too_slow_to_finish_within_the_markets_limit_is_refused_naming_the_speed(
    tmp_path: Path,
) -> None:
    # Every value is inside its range, but 1e5 m at 1e-3 m/s is 1e8 s a crossing.
    text = (
        SMALL.replace("bounds = [0, 0, 10, 8]", "bounds = [0, 0, 1e5, 1e5]")
        .replace("speed = 1.0", "speed = 0.001", 1)
        .replace("location = [8, 1]", "location = [9e4, 9e4]")
    )
    err = refusal(tmp_path, text)
    assert (err.field, err.value) == ("robots[0].speed", 0.001)
    assert "beyond the market's limit of 1e+09 s" in str(err)


def test_a_slow_scenario_inside_the_limits_never_has_a_bid_refused_for_its_price(tmp_path: Path) -> None:
    # Slow robots in a large world: plans run to ~1e6 s, beyond the simulator's old horizon, and
    # the load-time check keeps them inside the auctioneer's 1e9 s limit.
    text = (
        SMALL.replace("bounds = [0, 0, 10, 8]", "bounds = [0, 0, 1e4, 8e3]")
        .replace(
            "obstacles = [[[4, 2], [6, 2], [6, 5], [4, 5]]]",
            "obstacles = [[[4e3, 2e3], [6e3, 2e3], [6e3, 5e3], [4e3, 5e3]]]",
        )
        .replace("speed = 1.0", "speed = 0.01")
        .replace("location = [8, 1]", "location = [8e3, 1e3]")
        .replace("box = [2, 6]", "box = [2e3, 6e3]")
        .replace("goal = [8, 4]", "goal = [8e3, 4e3]")
        .replace("position = [1, 1]", "position = [1e3, 1e3]")
        .replace("position = [9, 7]", "position = [9e3, 7e3]")
        .replace("solo_speed = 0.25", "solo_speed = 0.0025")
        .replace("joint_speed = 0.8", "joint_speed = 0.008")
    )
    path = tmp_path / "slow.toml"
    path.write_text(text)
    scenario = load_scenario(path)
    outcome = simulate(scenario)
    assert outcome.finished
    assert outcome.results["makespan"] > 1e6
    assert "price_out_of_range" not in outcome.results["refusals"]
    assert all(t["status"] == "done" for t in outcome.results["tasks"])


def test_the_load_time_limit_is_the_auctioneers() -> None:
    from auctioneer.auctioneer import MAX_PLAN_SECONDS

    assert limits.MAX_PLAN_SECONDS == MAX_PLAN_SECONDS


def test_the_scenario_ranges_lie_inside_the_meet_point_solvers() -> None:
    # Every valid scenario hands the solver numbers it accepts: a coordinate range equal to its
    # own, speeds and times strictly inside (the market's clock needs the narrower ones).
    from meetpoint import limits as solver

    assert limits.MAX_COORDINATE == solver.COORDINATE_MAX
    assert solver.SPEED_MIN <= limits.MIN_SPEED < limits.MAX_SPEED <= solver.SPEED_MAX
    assert limits.MAX_TIME <= limits.MAX_HORIZON <= solver.TIME_MAX
    assert limits.MAX_WORLD_SIDE <= 2 * solver.COORDINATE_MAX


def test_the_market_windows_are_limited_by_the_market_config() -> None:
    from pydantic import ValidationError

    from auctioneer.config import MarketConfig

    assert MarketConfig(bid_window=limits.MAX_WINDOW).bid_window == limits.MAX_WINDOW
    for key in ("bid_window", "ack_timeout"):
        with pytest.raises(ValidationError, match=key):
            MarketConfig.model_validate({key: limits.MAX_WINDOW * 1.01})


def test_more_robots_than_accepted_are_refused_by_robots_n() -> None:
    scenario = load_scenario(bundled_scenario_path("small"))
    with pytest.raises(ValueError, match="at most 200"):
        scenario_with_robot_count(scenario, limits.MAX_ROBOTS + 1)


@pytest.mark.parametrize("command", ["simulate", "run"])
def test_simulate_and_run_refuse_a_deeply_nested_file_in_one_line(tmp_path: Path, command: str) -> None:
    bad = tmp_path / "deep.toml"
    bad.write_text(nested(500))
    proc = subprocess.run(
        [sys.executable, "-m", "launch_scripts.cli", command, str(bad)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert str(bad) in lines[0] and "nested too deeply" in lines[0]
