"""The simulator with the real auctioneer and robot agents.

Every run's results are checked by an independent physical checker (``tests/support/sim_check``:
shapely only, nothing from meetpoint or agents): no leg faster than the mover may go, no leg through an
obstacle or closer to it than the clearance, waits as repeated points, boxes moving only when
pushed, and every task accounted for.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from functools import cache
from pathlib import Path
from typing import Any

import pytest

from launch_scripts.drive.sim import SimResult, simulate
from launch_scripts.evaluation.results import validate_results
from launch_scripts.scenario.schema import (
    Scenario,
    bundled_scenario_path,
    load_scenario,
    scenario_from_dict,
)
from tests.support.sim_check import route_problems

REPO = Path(__file__).resolve().parents[2]


def test_the_checker_catches_what_it_should() -> None:
    """The checker is a test oracle: it must flag broken results, not just pass good ones."""
    scenario = load_scenario(bundled_scenario_path("small"))
    good = _run("small").results
    assert route_problems(scenario, good) == []

    def broken(edit: Any) -> list[str]:
        copy = json.loads(json.dumps(good))
        edit(copy)
        return route_problems(scenario, copy)

    def too_fast(r: dict[str, Any]) -> None:
        route = r["robots"][0]["route"]
        route[1][0] = route[0][0] + 1e-3

    def through_obstacle(r: dict[str, Any]) -> None:
        route = r["robots"][0]["route"]
        t = route[-1][0]
        route.extend([[t + 100, 5.0, 3.5], [t + 200, route[-1][1], route[-1][2]]])

    def teleport_box(r: dict[str, Any]) -> None:
        route = next(iter(r["box_routes"].values()))
        route.append([route[-1][0] + 1000.0, 9.0, 1.0])

    def unfinished(r: dict[str, Any]) -> None:
        r["tasks"][0]["status"] = "open"

    assert any("m/s" in p for p in broken(too_fast))
    assert any("obstacle" in p for p in broken(through_obstacle))
    assert any("box" in p for p in broken(teleport_box))
    assert any("not final" in p for p in broken(unfinished))


# ----------------------------------------------------------------------------- runs


@cache
def _run(name: str) -> SimResult:
    return simulate(load_scenario(bundled_scenario_path(name)))


@pytest.mark.parametrize("name", ["small", "corridor", "warehouse", "coalition"])
def test_bundled_scenario_runs_to_the_end_with_physically_valid_routes(name: str) -> None:
    scenario = load_scenario(bundled_scenario_path(name))
    outcome = _run(name)
    assert outcome.finished
    validate_results(outcome.results)
    assert route_problems(scenario, outcome.results) == []
    assert outcome.results["scenario"] == name and outcome.results["seed"] == scenario.seed
    # The bus carried every message as bytes through the codec.
    assert outcome.stats.messages > 0 and outcome.stats.bytes > 0 and outcome.stats.rejected == 0


def test_warehouse_does_all_its_work_with_pairs_and_honours_the_cancellation() -> None:
    results = _run("warehouse").results
    status = {t["id"]: t["status"] for t in results["tasks"]}
    assert status.pop("v5") == "cancelled"
    assert set(status.values()) == {"done"}
    teams = {t["id"]: t["team"] for t in results["tasks"]}
    assert len(teams["b2"]) == 2 and len(teams["b4"]) == 2  # too heavy for one robot
    assert len(teams["m1"]) == 2 and len(teams["m2"]) == 2


def _log_in_subprocess(tmp_path: Path, hashseed: str) -> bytes:
    log = tmp_path / f"log-{hashseed}.jsonl"
    env = {**os.environ, "PYTHONHASHSEED": hashseed}
    proc = subprocess.run(
        [sys.executable, "-m", "launch_scripts.cli", "simulate", "small", "--quiet", "--log", str(log)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert proc.returncode == 0, proc.stderr
    return log.read_bytes()


def test_same_scenario_gives_a_byte_identical_event_log_across_processes(tmp_path: Path) -> None:
    # Different hash seeds: set/dict order of strings differs between the two processes, so any
    # order that leaks from hashing into the log would show.
    first = _log_in_subprocess(tmp_path, "1")
    second = _log_in_subprocess(tmp_path, "4242")
    assert first == second
    in_process = _run("small").log_text.encode()
    assert first == in_process
    lines = first.decode().splitlines()
    kinds = {json.loads(line)["type"] for line in lines}
    assert {"msg", "timer", "log", "peer"} <= kinds


def test_a_robot_that_dies_has_its_work_reauctioned_and_everything_gets_done() -> None:
    base = load_scenario(bundled_scenario_path("small"))
    data = json.loads(
        json.dumps(
            {
                "name": "small-failure",
                "seed": 5,
                "world": base.world_spec.model_dump(),
                "robots": [r.model_dump(exclude_none=True) for r in base.robots]
                + [{"id": "r3", "position": [9.0, 1.0], "speed": 1.0, "fail_at": 2.0}],
                "tasks": [t.model_dump(exclude_none=True) for t in base.tasks]
                + [{"id": "v2", "kind": "visit", "location": [9.0, 3.0]}],
            }
        )
    )
    scenario = scenario_from_dict(data)
    outcome = simulate(scenario)
    results = outcome.results
    assert outcome.finished
    assert route_problems(scenario, results) == []
    assert all(t["status"] == "done" for t in results["tasks"])
    lost = {r["id"]: r.get("lost_at") for r in results["robots"]}
    assert lost["r3"] == 2.0
    moved = {r["task"] for r in results["reauctions"] if r["cause"] == "robot_lost"}
    assert moved, results["reauctions"]
    for task in results["tasks"]:
        if task["id"] in moved:
            assert "r3" not in task["team"]
        if "r3" in task["team"]:
            assert task["finish_time"] <= 2.0  # finished before it died


def _two_robots_one_heavy_box(team_bids: bool) -> Scenario:
    return scenario_from_dict(
        {
            "name": "team-vs-single",
            "seed": 2,
            "world": {
                "bounds": [0, 0, 20, 10],
                "clearance": 0.2,
                "obstacles": [[[8, 0], [9, 0], [9, 4], [8, 4]]],
            },
            "robots": [
                {"id": "r1", "position": [1, 1], "speed": 1.0},
                {"id": "r2", "position": [3, 8], "speed": 1.0},
            ],
            "tasks": [
                {
                    "id": "b1",
                    "kind": "push",
                    "box": [2, 5],
                    "goal": [18, 5],
                    "solo_speed": 0.25,
                    "joint_speed": 0.9,
                },
                {"id": "v1", "kind": "visit", "location": [15, 2]},
            ],
            "market": {"team_bids": team_bids},
        }
    )


def test_team_bids_beat_single_bids_when_one_robot_pushes_slowly() -> None:
    with_teams = simulate(_two_robots_one_heavy_box(True)).results
    singles = simulate(_two_robots_one_heavy_box(False)).results
    for results, scenario in (
        (with_teams, _two_robots_one_heavy_box(True)),
        (singles, _two_robots_one_heavy_box(False)),
    ):
        assert route_problems(scenario, results) == []
        assert all(t["status"] == "done" for t in results["tasks"])
    box = next(t for t in with_teams["tasks"] if t["id"] == "b1")
    assert len(box["team"]) == 2 and box["meet_point"] is not None
    assert all(len(t["team"]) == 1 for t in singles["tasks"])
    # 16 m of box at 0.25 m/s alone is > 64 s; together at 0.9 m/s it is < 18 s.
    assert with_teams["makespan"] < 0.6 * singles["makespan"]


def test_without_team_bids_tasks_that_need_two_robots_fail_with_a_reason() -> None:
    scenario = load_scenario(bundled_scenario_path("small")).with_market(team_bids=False)
    results = simulate(scenario).results
    status = {t["id"]: (t["status"], t["reason"]) for t in results["tasks"]}
    assert status["m1"][0] == "failed" and status["m1"][1]
    assert status["v1"][0] == "done" and status["b1"][0] == "done"
    assert route_problems(scenario, results) == []


def test_combinatorial_clearing_runs_and_is_valid() -> None:
    scenario = load_scenario(bundled_scenario_path("small")).with_market(clearing="combinatorial")
    outcome = simulate(scenario)
    assert outcome.finished and outcome.results["clearing"] == "combinatorial"
    assert route_problems(scenario, outcome.results) == []


def test_simulate_cli_writes_results_log_and_plot(tmp_path: Path) -> None:
    from launch_scripts.cli import main

    out, log, plot = tmp_path / "r.json", tmp_path / "e.jsonl", tmp_path / "p.png"
    code = main(["simulate", "small", "--quiet", "--out", str(out), "--log", str(log), "--plot", str(plot)])
    assert code == 0
    results = json.loads(out.read_text())
    validate_results(results)
    assert results["scenario"] == "small"
    assert log.read_text().count("\n") > 10
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("option", "name", "needle"),
    [
        ("--out", "a-file/r.json", "is a file, not a folder"),
        ("--log", "a-file/e.jsonl", "is a file, not a folder"),
        ("--out", ".", "is a directory"),
        ("--plot", "routes.txt", "'txt' is not an image format"),
    ],
)
def test_simulate_cli_refuses_an_output_it_cannot_write_before_the_run_and_loses_nothing(
    tmp_path: Path, capsys: Any, option: str, name: str, needle: str
) -> None:
    """An output path that cannot be written is one line naming the option and the path, found
    before the run (not as a traceback, or after it with the other outputs unwritten)."""
    from launch_scripts.cli import main

    (tmp_path / "a-file").write_text("not a folder")
    out = tmp_path / "r.json"
    bad = str(tmp_path / name)
    args = ["simulate", "small", "--quiet", option, bad]
    if option != "--out":
        args += ["--out", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and option in err[0] and bad in err[0] and needle in err[0], err
    assert not out.exists()  # refused before the run: nothing half-written
    assert main(["simulate", "small", "--quiet", "--out", str(out)]) == 0  # the same run, writable


def test_simulate_cli_bad_scenario_is_one_line_and_exit_code_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "x"\n[world]\nbounds = [0, 0, 5, 5]\n[[robots]]\nid = "r1"\nposition = [1, 1]\nspeed = -2\n'
    )
    proc = subprocess.run(
        [sys.executable, "-m", "launch_scripts.cli", "simulate", str(bad)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert str(bad) in lines[0] and "robots[0].speed" in lines[0] and "-2" in lines[0]
    assert "Traceback" not in proc.stderr


def test_simulate_exits_3_when_a_task_failed_and_still_writes_results(tmp_path: Path, capsys: Any) -> None:
    from launch_scripts.cli import main
    from launch_scripts.evaluation.results import EXIT_TASKS_FAILED

    scenario = tmp_path / "fails.toml"
    scenario.write_text(
        'name = "fails"\n[world]\nbounds = [0, 0, 10, 10]\n'
        '[[robots]]\nid = "r1"\nposition = [1, 1]\nspeed = 1.0\n'
        '[[robots]]\nid = "r2"\nposition = [9, 1]\nspeed = 1.0\n'
        '[[tasks]]\nid = "v1"\nkind = "visit"\nlocation = [2, 2]\n'
        # a box only two robots can move, in a market without pair bids: it fails
        '[[tasks]]\nid = "b1"\nkind = "push"\nbox = [5, 5]\ngoal = [8, 8]\n'
        "solo_speed = 0.0\njoint_speed = 0.5\n"
        "[market]\nteam_bids = false\n"
    )
    out = tmp_path / "r.json"
    assert main(["simulate", str(scenario), "--out", str(out)]) == EXIT_TASKS_FAILED == 3
    statuses = {t["id"]: t["status"] for t in json.loads(out.read_text())["tasks"]}
    assert statuses == {"v1": "done", "b1": "failed"}
    assert "b1" in capsys.readouterr().out  # the table is printed all the same
