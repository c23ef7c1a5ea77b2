"""The auctioneer survives: real processes on loopback (a hub on a private socket, ``meetmarket
agent`` robots, ``meetmarket auctioneer --state``).  A ``kill -9`` of the auctioneer mid-run and
a restart on the same ledger finish the run with every task done exactly once; ``meetmarket run``
does the restart by itself; a second auctioneer on a live swarm is refused."""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from launch_scripts.testing.handles import AuctioneerHandle
from launch_scripts.testing.processes import Proc

pytestmark = pytest.mark.integration

ROBOTS = ("r1", "r2", "r3")
SCENARIO = (
    """
name = "relay"
seed = 3

[world]
bounds = [0, 0, 30, 30]
clearance = 0.2
obstacles = []

[[robots]]
id = "r1"
position = [1, 1]
speed = 1.0

[[robots]]
id = "r2"
position = [29, 1]
speed = 1.0

[[robots]]
id = "r3"
position = [15, 29]
speed = 1.0
"""
    + "".join(
        f"""
[[tasks]]
id = "v{i}"
kind = "visit"
location = [{x}, {y}]
service_time = 2.0
release_at = {release}
"""
        for i, (x, y, release) in enumerate(
            [
                (5, 5, 0),
                (25, 5, 0),
                (15, 25, 0),
                (10, 15, 0),
                (20, 15, 10),
                (5, 25, 10),
                (25, 25, 20),
                (15, 5, 30),
            ],
            start=1,
        )
    )
    + """
[market]
bid_window = 0.1
ack_timeout = 1.0
patience = 60.0
"""
)
TASKS = [f"v{i}" for i in range(1, 9)]
TIME_SCALE = 10


def _events(proc: Proc | AuctioneerHandle, event: str) -> list[dict[str, Any]]:
    return [line for line in proc.log_lines() if line.get("event") == event]


def _wait_for(what: Callable[[], bool], timeout: float, why: str) -> None:
    deadline = time.monotonic() + timeout
    while not what():
        assert time.monotonic() < deadline, f"timed out waiting: {why}"
        time.sleep(0.05)


def _done_by(robots: list[Proc]) -> dict[str, list[str]]:
    """task -> every robot that logged doing it (once per time it did it)."""
    out: dict[str, list[str]] = defaultdict(list)
    for proc in robots:
        for line in _events(proc, "task_done"):
            out[line["task"]].append(proc.name)
    return out


@pytest.mark.timeout(240)
def test_kill_9_and_a_restart_on_the_same_ledger_finish_the_run_with_every_task_done_once(
    meetmarket_dir: Path,
    start_auctioneer: Callable[..., AuctioneerHandle],
    start_agent: Callable[..., Proc],
) -> None:
    ledger = meetmarket_dir / "market.sqlite"
    first = start_auctioneer(SCENARIO, state=ledger, time_scale=TIME_SCALE)
    robots = [start_agent(robot, SCENARIO) for robot in ROBOTS]
    # kill it once some work is done and some committed work is still under way
    _wait_for(lambda: len(_events(first, "task_done")) >= 2, 120, "two tasks done")
    first.proc.kill()
    done_before = {line["task"]: line for line in _events(first, "task_done")}
    rounds_before = {line["auction"] for line in _events(first, "round_open")}
    assert len(done_before) < len(TASKS)
    time.sleep(1.0)  # the robots work on alone, and wait (patience)
    assert all(proc.process.poll() is None for proc in robots), "a robot gave up on the auctioneer"

    second = start_auctioneer(SCENARIO, state=ledger, time_scale=TIME_SCALE)
    results = second.results(timeout=180)
    assert {t["id"]: t["status"] for t in results["tasks"]} == {t: "done" for t in TASKS}
    done_by = _done_by(robots)
    for task in results["tasks"]:  # each done exactly once, by the team the results name
        assert sorted(done_by[task["id"]]) == sorted(task["team"]), task["id"]
    final = {t["id"]: t for t in results["tasks"]}
    for task_id, line in done_before.items():  # the results cover the first life too
        assert final[task_id]["finish_time"] == line["finish_time"]
        assert final[task_id]["team"] == line["robots"]
    (resumed,) = _events(second, "market_resumed")
    assert resumed["term"] == 2
    rounds_after = {line["auction"] for line in _events(second, "round_open")}
    numbers_before = {int(a[1:]) for a in rounds_before}
    assert all(int(a[1:]) > max(numbers_before) for a in rounds_after)  # auction ids go on
    for proc in robots:  # the market closed: every robot left by itself, content
        assert proc.wait(30) == 0, proc.log()[-2000:]
        assert not [r for r in _events(proc, "refused") if r.get("reason") == "fenced"]


@pytest.mark.timeout(300)
def test_run_restarts_a_killed_auctioneer_from_its_ledger(meetmarket_dir: Path, start_swarm: Any) -> None:
    swarm = start_swarm(SCENARIO, time_scale=TIME_SCALE, kill=["auctioneer@25"])
    results = swarm.results(timeout=240)
    assert {t["id"]: t["status"] for t in results["tasks"]} == {t: "done" for t in TASKS}
    (restart,) = results["live"]["auctioneer_restarts"]
    assert restart["exit"] == -9
    assert "restarted from its ledger" in swarm.log()
    assert results["live"]["restarts"] == {"auctioneer": 1}
    done_by: dict[str, list[str]] = defaultdict(list)
    for robot in ROBOTS:
        for line in swarm.process_log(robot).splitlines():
            if '"event": "task_done"' in line:
                done_by[line.split('"task": "')[1].split('"')[0]].append(robot)
    for task in results["tasks"]:
        assert sorted(done_by[task["id"]]) == sorted(task["team"]), task["id"]


@pytest.mark.timeout(240)
def test_a_second_auctioneer_on_a_live_swarm_is_refused_and_the_allocation_stays_single(
    meetmarket_dir: Path,
    start_auctioneer: Callable[..., AuctioneerHandle],
    start_agent: Callable[..., Proc],
) -> None:
    ledger = meetmarket_dir / "market.sqlite"
    first = start_auctioneer(SCENARIO, state=ledger, time_scale=TIME_SCALE)
    # live (its token is up) and waiting for its robots: a market that cannot end under us
    _wait_for(lambda: bool(_events(first, "auctioneer_up")), 120, "the first auctioneer")
    rival = start_auctioneer(SCENARIO, time_scale=TIME_SCALE)  # its own market, no ledger
    twin = start_auctioneer(SCENARIO, state=ledger, time_scale=TIME_SCALE)  # the same ledger
    assert rival.wait(90) == 4
    assert _events(rival, "rival_auctioneer") and not _events(rival, "clock")
    assert twin.wait(90) == 4
    assert "in use by another auctioneer" in twin.log()
    robots = [start_agent(robot, SCENARIO) for robot in ROBOTS]
    results = first.results(timeout=180)
    assert {t["id"]: t["status"] for t in results["tasks"]} == {t: "done" for t in TASKS}
    done_by = _done_by(robots)
    for task in results["tasks"]:
        assert sorted(done_by[task["id"]]) == sorted(task["team"]), task["id"]
    for proc in robots:
        assert proc.wait(30) == 0
