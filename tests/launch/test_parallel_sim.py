"""``simulate(..., workers=N)`` runs the robots in worker processes and gives the serial run to
the byte: the results JSON, the event log and the counters, on the bundled scenarios, generated
mixed and visit-only instances (trading on, team trading too), under injected faults, with an
auctioneer crash, with robots that die, forked and spawned.  A robot that raises in a worker, and
a worker that dies, are one clear :class:`SimulationError`; no worker outlives its run."""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import os
import sys
import types
from typing import Any

import pytest

from agents.robot import RobotAgent
from auctioneer.auctioneer import Auctioneer
from launch_scripts.cli import main as cli_main
from launch_scripts.drive import parallel
from launch_scripts.drive.faults import parse_faults
from launch_scripts.drive.sim import SimResult, SimulationError, simulate
from launch_scripts.scenario.generate import generate_scenario
from launch_scripts.scenario.schema import Scenario, bundled_scenario_path, bundled_scenarios, load_scenario
from protocol.actions import Event
from protocol.messages import CallForBids


def _same_run(serial: SimResult, other: SimResult) -> None:
    assert json.dumps(other.results, sort_keys=True) == json.dumps(serial.results, sort_keys=True)
    assert other.log_text == serial.log_text
    assert other.stats == serial.stats
    assert (other.finished, other.end_time, other.delivery) == (
        serial.finished,
        serial.end_time,
        serial.delivery,
    )


def _no_workers_left() -> None:
    assert multiprocessing.active_children() == []


@pytest.fixture
def forked(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fork the workers (this test process opens no zenoh session, though a test module of the
    suite imports zenoh): they inherit what the test patched."""
    monkeypatch.setattr(parallel, "start_method", lambda: "fork")


@pytest.mark.parametrize(
    ("name", "method"),
    [*((name, "fork") for name in bundled_scenarios()), ("coalition", "spawn")],
)
def test_bundled_scenarios_run_in_parallel_to_the_byte(
    name: str, method: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    scenario = load_scenario(bundled_scenario_path(name))
    serial = simulate(scenario)
    monkeypatch.setattr(parallel, "start_method", lambda: method)
    split = simulate(scenario, workers=2)
    _same_run(serial, split)
    assert serial.rounds == 0 < split.rounds
    _no_workers_left()


@pytest.mark.parametrize(
    ("label", "scenario", "workers"),
    [
        ("3x5 mixed", generate_scenario(0, 3, 5), 2),
        ("4x8 mixed", generate_scenario(1, 4, 8), 3),
        ("5x12 mixed, team trading", generate_scenario(3, 5, 12).with_market(team_trading=True), 2),
        ("8x40 visit-only", generate_scenario(2, 8, 40, visit_only=True), 2),
    ],
)
@pytest.mark.usefixtures("forked")
def test_generated_instances_run_in_parallel_to_the_byte(
    label: str, scenario: Scenario, workers: int
) -> None:
    serial = simulate(scenario)
    assert serial.stats.by_kind.get("trade_call", 0) + serial.stats.by_kind.get("call_for_bids", 0) > 0
    _same_run(serial, simulate(scenario, workers=workers))
    _no_workers_left()


@pytest.mark.usefixtures("forked")
def test_faults_run_in_parallel_to_the_byte() -> None:
    scenario = load_scenario(bundled_scenario_path("small"))
    plan = parse_faults("drop=0.1,duplicate=0.2,delay=0.1:200ms,seed=3")
    serial = simulate(scenario, plan)
    split = simulate(scenario, plan, workers=2)
    _same_run(serial, split)
    assert serial.delivery is not None
    resent = serial.delivery["resent"]
    assert isinstance(resent, int) and resent > 0  # the faults did bite


@pytest.mark.usefixtures("forked")
def test_an_auctioneer_crash_runs_in_parallel_to_the_byte() -> None:
    scenario = load_scenario(bundled_scenario_path("small"))
    serial = simulate(scenario, auctioneer_crash=(1.0, 2.0))
    assert any('"type":"restart"' in line for line in serial.log)
    _same_run(serial, simulate(scenario, auctioneer_crash=(1.0, 2.0), workers=2))


@pytest.mark.usefixtures("forked")
def test_robots_that_die_run_in_parallel_to_the_byte() -> None:
    base = generate_scenario(5, 5, 12)
    robots = [
        robot.model_copy(update={"fail_at": 3.0 + i}) if i < 2 else robot
        for i, robot in enumerate(base.robots)
    ]
    scenario = dataclasses.replace(base, robots=tuple(robots))
    serial = simulate(scenario)
    assert sum('"event":"lost"' in line for line in serial.log) == 2
    _same_run(serial, simulate(scenario, workers=3))


def test_spawned_workers_rebuild_the_same_robots(monkeypatch: pytest.MonkeyPatch) -> None:
    plan = parse_faults("drop=0.1,duplicate=0.1,seed=5")
    scenario = generate_scenario(1, 4, 8)
    serial = simulate(scenario, plan)
    monkeypatch.setattr(parallel, "start_method", lambda: "spawn")
    _same_run(serial, simulate(scenario, plan, workers=3))
    _no_workers_left()


def test_workers_fork_only_without_zenoh(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delitem(sys.modules, "zenoh", raising=False)
    assert parallel.start_method() == "fork"
    monkeypatch.setitem(sys.modules, "zenoh", types.ModuleType("zenoh"))
    assert parallel.start_method() == "spawn"


def test_serial_where_parallel_cannot_help() -> None:
    one_robot = generate_scenario(0, 1, 4)
    assert simulate(one_robot, workers=4).rounds == 0  # a worker needs a robot of its own
    small = load_scenario(bundled_scenario_path("small"))
    assert parallel.auto_workers(small) == 1
    assert simulate(small, workers="auto").rounds == 0
    with pytest.raises(ValueError, match="workers must be an integer >= 1 or 'auto', got 0"):
        simulate(small, workers=0)


def test_auto_runs_workers_for_large_instances_on_an_idle_machine(monkeypatch: pytest.MonkeyPatch) -> None:
    large = generate_scenario(0, 40, 500, visit_only=True)
    teams = load_scenario(bundled_scenario_path("warehouse"))
    small = generate_scenario(0, 20, 200, visit_only=True)
    monkeypatch.setattr(parallel, "idle_cpus", lambda: 2.0)
    assert [parallel.auto_workers(s) for s in (large, teams, small)] == [2, 1, 1]
    monkeypatch.setattr(parallel, "idle_cpus", lambda: 0.5)  # a busy machine: round trips wait
    assert [parallel.auto_workers(s) for s in (large, teams, small)] == [1, 1, 1]


def _raise_in(robot: str, error: BaseException) -> Any:
    handle = RobotAgent.handle

    def broken(self: RobotAgent, event: Event, now: float) -> Any:
        if self.robot_id == robot and isinstance(event, CallForBids):
            if isinstance(error, SystemExit):
                os._exit(int(str(error.code)))  # the worker process dies on the spot
            raise error
        return handle(self, event, now)

    return broken


@pytest.mark.usefixtures("forked")
def test_a_robot_raising_in_a_worker_is_the_serial_error(monkeypatch: pytest.MonkeyPatch) -> None:
    scenario = generate_scenario(1, 4, 8)
    monkeypatch.setattr(RobotAgent, "handle", _raise_in("r2", ValueError("bad call")))
    with pytest.raises(SimulationError) as serial:
        simulate(scenario)
    with pytest.raises(SimulationError) as split:
        simulate(scenario, workers=2)  # r2 runs in the worker
    assert str(split.value) == str(serial.value)
    assert str(split.value).startswith("r2 raised ValueError at t=") and "bad call" in str(split.value)
    _no_workers_left()


def _unknown_action_from(robot: str) -> Any:
    handle = RobotAgent.handle

    def odd(self: RobotAgent, event: Event, now: float) -> Any:
        actions = handle(self, event, now)
        if self.robot_id == robot and isinstance(event, CallForBids):
            return [*actions, "not an action"]  # its sends first: they are performed, then it fails
        return actions

    return odd


@pytest.mark.usefixtures("forked")
def test_an_unknown_action_of_a_robot_here_is_the_serial_error(monkeypatch: pytest.MonkeyPatch) -> None:
    scenario = generate_scenario(1, 4, 8)
    monkeypatch.setattr(RobotAgent, "handle", _unknown_action_from("r1"))
    with pytest.raises(SimulationError) as serial:
        simulate(scenario)
    with pytest.raises(SimulationError) as split:
        simulate(scenario, workers=2)  # r1 runs in this process, its effects recorded in the round
    assert str(split.value) == str(serial.value)
    assert "r1 returned an unknown action 'not an action'" in str(split.value)
    _no_workers_left()


@pytest.mark.usefixtures("forked")
def test_a_worker_that_dies_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(RobotAgent, "handle", _raise_in("r2", SystemExit(7)))
    with pytest.raises(SimulationError, match=r"simulation worker 0 \(pid \d+\) died, exit code 7"):
        simulate(generate_scenario(1, 4, 8), workers=2)
    _no_workers_left()


def test_an_interrupt_stops_the_workers(monkeypatch: pytest.MonkeyPatch) -> None:
    handle = Auctioneer.handle
    calls = {"n": 0}

    def interrupted(self: Auctioneer, event: Event, now: float) -> Any:
        calls["n"] += 1
        if calls["n"] == 40:
            raise KeyboardInterrupt
        return handle(self, event, now)

    monkeypatch.setattr(Auctioneer, "handle", interrupted)
    with pytest.raises(KeyboardInterrupt):
        simulate(generate_scenario(1, 4, 8), workers=3)
    _no_workers_left()


def test_cli_workers_option(tmp_path: Any, capsys: pytest.CaptureFixture[str]) -> None:
    outs = []
    for workers in ("1", "2"):
        out, log = tmp_path / f"r{workers}.json", tmp_path / f"r{workers}.log"
        assert (
            cli_main(
                ["simulate", "small", "--quiet", "--workers", workers, "--out", str(out), "--log", str(log)]
            )
            == 0
        )
        outs.append((out.read_bytes(), log.read_bytes()))
    assert outs[0] == outs[1]
    with pytest.raises(SystemExit) as exit_info:
        cli_main(["simulate", "small", "--workers", "0"])
    assert exit_info.value.code == 2
    assert "--workers must be an integer >= 1 or auto, got '0'" in capsys.readouterr().err
