"""The hub survives: real processes on loopback, the hub killed with ``kill -9`` and restarted.

- The pieces started by hand (``meetmarket keys`` / ``hub`` / ``auctioneer`` / ``agent``, mTLS):
  the hub is killed mid-run and started again with the same command line; every task is done
  exactly once.
- ``meetmarket run`` (with credentials, and without): it restarts the hub itself, says so, and
  the run completes.
- A robot stopped (SIGSTOP) past its lease and resumed (SIGCONT) rejoins under its id; the tasks
  re-auctioned meanwhile are cancelled on it and done once, by others.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from launch_scripts.testing.processes import Proc, free_tcp_port, meetmarket_argv
from tests.support.scenario_text import robots, visits

pytestmark = pytest.mark.integration

TIME_SCALE = 4.0

# Visits far apart: the run lasts long enough (about 7 wall s of market) to lose the hub in the
# middle, and no task needs a team (team tasks fail now and then on a loaded machine, with or
# without a hub outage).
VISITS = f"""
name = "hub-restart"
seed = 3
[world]
bounds = [0, 0, 30, 20]
clearance = 0.2
obstacles = [[[12, 6], [16, 6], [16, 12], [12, 12]]]
{robots(("r1", (1, 1), 1.0), ("r2", (28, 18), 1.0), ("r3", (1, 18), 1.0))}
{visits(("v1", (8, 2)), ("v2", (22, 16)), ("v3", (4, 14)))}
{visits(("v4", (26, 4)), ("v5", (10, 17)), ("v6", (20, 2)))}
[market]
objective = "makespan"
bid_window = 0.2
"""
TASKS = ("v1", "v2", "v3", "v4", "v5", "v6")


def json_lines(path: Path) -> list[dict[str, Any]]:
    out = []
    if path.exists():
        for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
            try:
                item = json.loads(line)
            except ValueError:
                continue
            if isinstance(item, dict):
                out.append(item)
    return out


def wait_for(condition: Callable[[], bool], what: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def events(path: Path, name: str) -> list[dict[str, Any]]:
    return [line for line in json_lines(path) if line.get("event") == name]


def swarm_results(swarm: Any, timeout: float = 120.0) -> dict[str, Any]:
    """The run's results; on a timeout, the tail of every process's log in the message."""
    try:
        swarm.wait(timeout)
    except subprocess.TimeoutExpired:
        tails = {p.name: p.read_text(errors="replace")[-1500:] for p in sorted(swarm.log_dir.glob("*.log"))}
        pytest.fail(f"the run did not finish in {timeout:g} s:\n{swarm.log()[-1500:]}\n{tails}")
    results: dict[str, Any] = swarm.results(timeout=1)
    return results


def assert_every_task_done_once(results: dict[str, Any], auctioneer_log: Path) -> None:
    statuses = {t["id"]: t["status"] for t in results["tasks"]}
    assert statuses == dict.fromkeys(TASKS, "done"), statuses
    done = Counter(line["task"] for line in events(auctioneer_log, "task_done"))
    assert done == Counter(TASKS), done


def test_pieces_started_by_hand_finish_every_task_once_after_the_hub_is_killed_and_restarted(
    meetmarket_dir: Path, meetmarket_procs: Callable[..., Proc]
) -> None:
    scenario = meetmarket_dir / "visits.toml"
    scenario.write_text(VISITS, encoding="utf-8")
    keys = meetmarket_dir / "keys"
    hub_endpoint = f"tls/127.0.0.1:{free_tcp_port()}"
    made = meetmarket_procs(
        "keys", meetmarket_argv("keys", str(scenario), "--out", str(keys), "--hub", hub_endpoint)
    )
    assert made.wait(60) == 0, made.log()
    hub_argv = meetmarket_argv("hub", "--keys", str(keys))
    hub = meetmarket_procs("hub", hub_argv)
    out = meetmarket_dir / "results.json"
    common = ["--keys", str(keys), "--scenario", str(scenario), "--log-level", "debug"]
    auctioneer = meetmarket_procs(
        "auctioneer",
        meetmarket_argv("auctioneer", *common, "--time-scale", str(TIME_SCALE), "--out", str(out)),
    )
    for robot in ("r1", "r2", "r3"):
        meetmarket_procs(robot, meetmarket_argv("agent", *common, "--id", robot))
    auctioneer_log = auctioneer.log_path
    wait_for(lambda: bool(events(auctioneer_log, "task_done")), "the first task done")
    assert len(events(auctioneer_log, "task_done")) < len(TASKS), "the run ended before the hub died"

    os.kill(hub.process.pid, signal.SIGKILL)
    hub.wait(10)
    wait_for(lambda: bool(events(auctioneer_log, "hub_lost")), "the auctioneer to notice")
    restarted = meetmarket_procs("hub-again", hub_argv)
    wait_for(lambda: bool(events(auctioneer_log, "hub_back")), "the auctioneer to reconnect")

    assert auctioneer.wait(120) == 0, auctioneer.log()[-3000:]
    results = json.loads(out.read_text(encoding="utf-8"))
    assert_every_task_done_once(results, auctioneer_log)
    assert not events(auctioneer_log, "robot_lost")  # a hub outage loses nobody
    assert restarted.process.poll() is None


@pytest.mark.parametrize("credentials", ["mtls", "insecure"])
def test_meetmarket_run_restarts_a_killed_hub_and_completes_every_task_once(
    start_swarm: Callable[..., Any], credentials: str
) -> None:
    swarm = start_swarm(VISITS, time_scale=TIME_SCALE, insecure=credentials == "insecure")
    auctioneer_log = swarm.log_dir / "auctioneer.log"
    wait_for(lambda: bool(events(auctioneer_log, "task_done")), "the first task done")
    assert len(events(auctioneer_log, "task_done")) < len(TASKS), "the run ended before the hub died"
    pids = json.loads((swarm.log_dir / "pids.json").read_text(encoding="utf-8"))
    os.kill(pids["hub"], signal.SIGKILL)

    results = swarm_results(swarm)
    assert_every_task_done_once(results, auctioneer_log)
    assert results["live"]["restarts"] == {"hub": 1}
    assert results["live"]["lost"] == {}
    said = " ".join(swarm.log().split())  # the console wraps long lines
    assert "hub died (killed); restarted it on " in said, said[-2000:]
    assert ("with the same credentials" if credentials == "mtls" else "with no credentials") in said
    for robot in ("r1", "r2", "r3"):
        assert events(swarm.log_dir / f"{robot}.log", "hub_back"), f"{robot} never reconnected"


def test_a_robot_stopped_past_its_lease_rejoins_and_what_was_reauctioned_is_done_once_by_others(
    start_swarm: Callable[..., Any],
) -> None:
    # r2 is stopped as soon as it is mid-task and resumed 3 wall s later (its lease is 1 s).
    # No recreations: once r2 is back, one may award it a task taken from it (a new award, which
    # the market may make); what was re-auctioned while it was away is what this test follows.
    visits = VISITS.replace("[market]\n", "[market]\nrecreate = false\n", 1)
    swarm = start_swarm(visits, time_scale=TIME_SCALE, hang="r2@start+3")
    results = swarm_results(swarm)
    auctioneer_log, r2_log = swarm.log_dir / "auctioneer.log", swarm.log_dir / "r2.log"
    assert_every_task_done_once(results, auctioneer_log)

    (lost,) = [line for line in events(auctioneer_log, "robot_lost") if line["robot"] == "r2"]
    (rejoined,) = [line for line in events(auctioneer_log, "robot_rejoined") if line["robot"] == "r2"]
    taken_back = set(lost["tasks"])
    assert taken_back and set(rejoined["cancelled"]) == taken_back
    # Done once, by others; r2 never claimed any of them done.
    teams = {t["id"]: t["team"] for t in results["tasks"]}
    assert all("r2" not in teams[task] for task in taken_back), teams
    former = [line for line in events(auctioneer_log, "route_from_former_holder") if line["robot"] == "r2"]
    assert all(line["status"] != "done" for line in former), former
    (dropped,) = events(r2_log, "lost_to_swarm")
    assert set(dropped["dropped"]) == taken_back
    # It stayed in the swarm to the end instead of exiting when it woke up.
    (down,) = events(r2_log, "robot_down")
    assert down["reason"] == "market_closed"  # the auctioneer closed the market: a normal end
    assert results["live"]["exit_codes"]["r2"] == 0
