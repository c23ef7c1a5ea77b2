"""``meetmarket run`` end to end: hub, auctioneer and one OS process per robot over real zenoh.

Each test runs the real command in a child process through the plugin's ``start_swarm`` (the
pytest process never opens a zenoh session), with its own hub on a private unix socket, so tests
run in parallel and repeatedly.
"""

from __future__ import annotations

import json
import os
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import psutil
import pytest

from launch_scripts.testing.handles import SwarmHandle
from tests.support.scenario_text import robots, visits

pytestmark = pytest.mark.integration

TIME_SCALE = 10.0
BID_WINDOW = 0.25
"""Wall seconds per auction round."""

SMALL = f"""
name = "live-small"
seed = 11
[world]
bounds = [0, 0, 12, 8]
clearance = 0.2
obstacles = [[[5, 2], [7, 2], [7, 5], [5, 5]]]
{robots(("r1", (1, 1), 1.0), ("r2", (11, 7), 1.0), ("r3", (1, 7), 0.8))}
{visits(("v1", (10, 1), 0.5), ("v2", (3, 4)))}
[[tasks]]
id = "b1"
kind = "push"
box = [9, 6]
goal = [3, 6.5]
solo_speed = 0.0
joint_speed = 0.8
[[tasks]]
id = "m1"
kind = "rendezvous"
[market]
bid_window = {BID_WINDOW}
ack_timeout = 1.0
[sim]
# The same market-time rounds as the live run: bid_window x time scale.
bid_window = {BID_WINDOW * TIME_SCALE}
ack_timeout = 10.0
"""

# r2 and r3 wait next to a box only two robots can push; r1 is far away with two visits.  The pair
# (r2, r3) gets the box; r2 is killed when it starts, so the box must go to r1 + r3.
KILL = f"""
name = "live-kill"
seed = 5
[world]
bounds = [0, 0, 20, 10]
clearance = 0.2
{robots(("r1", (1, 5), 1.0), ("r2", (15, 3), 1.0), ("r3", (15, 7), 1.0))}
[[tasks]]
id = "b1"
kind = "push"
box = [14, 5]
goal = [6, 5]
solo_speed = 0.0
joint_speed = 0.5
{visits(("v1", (2, 2)), ("v2", (2, 8)))}
[market]
bid_window = {BID_WINDOW}
ack_timeout = 1.0
"""


StartSwarm = Callable[..., SwarmHandle]


def tasks_by_id(results: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {t["id"]: t for t in results["tasks"]}


@pytest.mark.timeout(240)
@pytest.mark.parametrize("scenario_name", ["small", "warehouse"])
def test_a_run_on_the_held_clock_is_the_simulated_market(
    meetmarket_dir: Path, start_swarm: StartSwarm, scenario_name: str
) -> None:
    """On the default clock (it stands still while the market deliberates) the live run makes
    the simulator's market: the same team for every task, the same times.

    The clock waits for every bid and acknowledgement, however loaded the machine; the hold
    limit is raised far above any pricing time here so that no round clears without its bids.
    """
    from launch_scripts.drive.sim import simulate
    from launch_scripts.scenario.schema import load_scenario, resolve_scenario_path

    path = meetmarket_dir / "small.toml"
    path.write_text(SMALL.split("[sim]")[0])  # the simulator's own bid window: 0
    if scenario_name != "small":
        path = resolve_scenario_path(scenario_name)
    swarm = start_swarm(path, hold_limit=120)
    live = swarm.results(timeout=200)
    sim = simulate(load_scenario(path)).results

    live_tasks, sim_tasks = tasks_by_id(live), tasks_by_id(sim)
    assert {t: (v["status"], v["team"]) for t, v in live_tasks.items()} == {
        t: (v["status"], v["team"]) for t, v in sim_tasks.items()
    }
    for task_id, sim_task in sim_tasks.items():
        if sim_task["status"] == "done":
            assert live_tasks[task_id]["finish_time"] == pytest.approx(sim_task["finish_time"], abs=1e-6)
    assert live["makespan"] == pytest.approx(sim["makespan"], abs=1e-6)
    assert live["live"]["clock"] == "hold" and live["live"]["auctioneer"]["clock_hold"]["overruns"] == 0
    assert live["refusals"] == {}


@pytest.mark.timeout(180)
def test_a_run_on_the_free_clock_allocates_like_the_simulator(
    meetmarket_dir: Path, start_swarm: StartSwarm
) -> None:
    """With ``--free-clock`` (bidding takes market time) the live run and the simulator give
    every task the same outcome and team size, and the same timing where the team is the same.

    Both see the same market: ``[sim] bid_window`` is the live window times the time scale, so
    rounds last as long in market time.  The window is long (2 wall s) so that every bid arrives
    in time on a loaded machine (at 0.25 s, bids came late and the teams differed).  What
    differs, so times are compared loosely:

    - live robots plan work to start ``AWARD_MARGIN`` (0.1 s wall = 0.2 s market here) after a
      round's deadline, because the award needs a few milliseconds to arrive; the simulator's
      robots start at the deadline;
    - a live round opens when the previous round's acks have arrived (milliseconds later, i.e.
      tenths of market seconds at this scale), not at the same instant;
    - the live market clock starts when every robot's liveliness token is up, and each robot's
      ``RobotState`` reaches the auctioneer a few milliseconds later.

    So each finish time may lag by about one margin per round plus the messaging delays; the
    allocation (who does what) is the same unless two bids were within that slack of each other,
    which this scenario avoids.  Which robot of the box's pair pushes first is not compared: the
    two orders are within the start margin of each other here, and the live pair bid picked the
    other one (also on main before the held clock, at load 11); the held clock's test compares
    the exact teams.
    """
    from launch_scripts.drive.sim import simulate
    from launch_scripts.scenario.schema import load_scenario

    scale, window = 2.0, 2.0
    scenario = meetmarket_dir / "small.toml"
    text = SMALL.replace(f"bid_window = {BID_WINDOW}\n", f"bid_window = {window}\n", 1)
    # No recreations: on the free clock each of their steps takes a bid window of market time,
    # so the live one starts later than the simulated one, from other times, and can find a move
    # the simulator's does not (b1's other push order: a plan 1 s shorter, not latency).
    text = text.replace("[market]\n", "[market]\nrecreate = false\n", 1)
    scenario.write_text(
        text.replace(f"bid_window = {BID_WINDOW * TIME_SCALE}\n", f"bid_window = {window * scale}\n")
    )
    # One `meetmarket agent` subprocess per robot here (the other tests use the robot host).
    swarm = start_swarm(scenario, time_scale=scale, robot_processes="spawn", free_clock=True)
    live = swarm.results(timeout=120)
    assert "makespan" in swarm.log()  # the results table was printed
    sim = simulate(load_scenario(scenario)).results

    live_tasks, sim_tasks = tasks_by_id(live), tasks_by_id(sim)
    # Same outcome and team size for every task.  Which robot takes a task can differ: on the
    # free clock bidding takes market time, so robots are free a margin later than in the
    # simulator, and with team tasks cleared first a single visit is then a near-tie between
    # two busy robots (v2 here, seen both ways).  The held clock's test compares exact teams.
    assert {t: (v["status"], len(v["team"])) for t, v in live_tasks.items()} == {
        t: (v["status"], len(v["team"])) for t, v in sim_tasks.items()
    }
    rounds = live["rounds"]
    slack = rounds * (0.1 * scale + 0.5) + 1.0
    for task_id, sim_task in sim_tasks.items():
        if sim_task["status"] == "done" and sorted(live_tasks[task_id]["team"]) == sorted(sim_task["team"]):
            lag = live_tasks[task_id]["finish_time"] - sim_task["finish_time"]
            assert -0.5 <= lag <= slack, (task_id, lag, slack)
    assert live["makespan"] <= sim["makespan"] * 1.25 + slack  # latency, not a worse plan
    assert live["live"]["robots"] == ["r1", "r2", "r3"]
    assert live["live"]["killed"] == [] and live["live"]["lost"] == {}
    assert set(live["live"]["exit_codes"].values()) == {0}  # everyone exited by themselves


@pytest.mark.timeout(180)
def test_kill_9_of_a_robot_mid_task_reawards_its_tasks_and_completes(start_swarm: StartSwarm) -> None:
    swarm = start_swarm(KILL, time_scale=TIME_SCALE, kill="r2@start")
    results = swarm.results(timeout=120)
    tasks = tasks_by_id(results)
    log = swarm.process_log("auctioneer")
    assert {t["status"] for t in tasks.values()} == {"done"}, (tasks, log[-6000:])
    assert sorted(tasks["b1"]["team"]) == ["r1", "r3"]  # the partner r3 stayed, r1 stepped in
    assert all("r2" not in t["team"] for t in tasks.values())
    live = results["live"]
    assert live["killed"] == ["r2"]
    assert "r2" in live["lost"]
    assert any(r["task"] == "b1" and "r2" in r["from"] and "r2" in r["lost"] for r in live["reawards"])
    assert any(r.get("task") == "b1" for r in results["reauctions"])
    assert live["exit_codes"]["r2"] == -signal.SIGKILL
    # The report says so, too.
    assert "killed (kill -9): r2" in swarm.log()
    assert "re-awarded: b1" in swarm.log()


@pytest.mark.timeout(180)
def test_a_hung_robot_is_lost_when_its_lease_expires_and_its_tasks_move(start_swarm: StartSwarm) -> None:
    """SIGSTOP keeps the socket open: only the 1 s zenoh lease reveals the robot is gone."""
    swarm = start_swarm(KILL, time_scale=TIME_SCALE, hang="r2@start")
    results = swarm.results(timeout=120)
    tasks = tasks_by_id(results)
    assert {t["status"] for t in tasks.values()} == {"done"}, tasks
    assert sorted(tasks["b1"]["team"]) == ["r1", "r3"]
    assert results["live"]["hung"] == ["r2"] and "r2" in results["live"]["lost"]
    assert "hung (SIGSTOP): r2" in swarm.log()


@pytest.mark.timeout(120)
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGHUP], ids=["ctrl-c", "hangup"])
def test_ctrl_c_stops_every_process(start_swarm: StartSwarm, sig: signal.Signals) -> None:
    """Ctrl-C, or the terminal closing (SIGHUP: before, it killed the launcher at once, its
    children left to notice, the run's private keys left behind), stops every process cleanly
    and removes the run's fresh keys (the logs stay)."""
    swarm = start_swarm(SMALL.replace(f"bid_window = {BID_WINDOW}\n", "bid_window = 1.0\n", 1), time_scale=1)
    me = psutil.Process(swarm.proc.process.pid)
    deadline = time.monotonic() + 60
    children: list[psutil.Process] = []
    # hub + auctioneer + robot host + 3 robots, the market clock running
    log = swarm.log_dir / "auctioneer.log"
    while time.monotonic() < deadline:
        children = me.children(recursive=True)
        if len(children) >= 6 and log.exists() and '"clock"' in log.read_text():
            break
        time.sleep(0.1)
    assert len(children) == 6, children
    # the run's private folder holds the auctioneer's ledger (titles hide the command lines)
    ledger = next(Path(f.path) for c in children for f in c.open_files() if f.path.endswith("ledger.sqlite"))
    keys = ledger.parent.parent / "keys"
    assert (keys / "ca.pem").exists()
    os.kill(swarm.proc.process.pid, sig)
    assert swarm.wait(timeout=30) == 130, swarm.log()
    assert "interrupted" in swarm.log()
    _gone, alive = psutil.wait_procs(children, timeout=5)
    assert not alive, alive
    assert not keys.exists()
    # ... and they went cleanly, on their signal, not by SIGKILL after the grace period.
    for name in ("r1", "r2", "r3", "auctioneer"):
        last = json.loads(swarm.process_log(name).splitlines()[-1])
        assert last["event"] in ("robot_down", "auctioneer_down"), (name, last)
        assert last["reason"] in ("signal", "auctioneer_left"), (name, last)


FAILING = f"""
name = "failing"
[world]
bounds = [0, 0, 10, 10]
{robots(("r1", (1, 1), 1.0), ("r2", (9, 1), 1.0))}
{visits(("v1", (2, 2)))}
[[tasks]]
id = "b1"
kind = "push"
box = [5, 5]
goal = [8, 8]
solo_speed = 0.0
joint_speed = 0.5
[market]
team_bids = false
"""


@pytest.mark.timeout(120)
@pytest.mark.parametrize("insecure", [False, True])
def test_a_run_with_a_failed_task_exits_3_and_still_prints_and_writes(
    start_swarm: StartSwarm, insecure: bool
) -> None:
    swarm = start_swarm(FAILING, insecure=insecure)
    assert swarm.wait(timeout=110) == 3, swarm.log()
    assert "b1 (failed): needs two robots, but team bids are disabled" in swarm.log()
    statuses = {t["id"]: t["status"] for t in json.loads(swarm.out.read_text())["tasks"]}
    assert statuses == {"v1": "done", "b1": "failed"}
    warned = "running without credentials (--insecure)" in swarm.log()
    assert warned == insecure


@pytest.mark.timeout(120)
def test_fewer_robots_than_a_task_needs_is_a_run_whose_task_fails(start_swarm: StartSwarm) -> None:
    """``--robots 1`` on a scenario with a rendezvous: every process applies ``--robots`` to the
    same file (as ``start_auctioneer(..., robots=1)`` does), so the market runs and the rendezvous
    fails in it; no child refuses the smaller scenario as a file."""
    swarm = start_swarm("small", robots=1, time_scale=20)
    assert swarm.wait(timeout=110) == 3, swarm.log()
    results = json.loads(swarm.out.read_text())
    assert {t["id"]: t["status"] for t in results["tasks"]} == {"v1": "done", "b1": "done", "m1": "failed"}
    assert results["live"]["robots"] == ["r1"] and "restarted" not in swarm.log()


DASHED = f"""
name = "-swarm"
[world]
bounds = [0, 0, 10, 10]
{robots(("-r1", (1, 1), 1.0), ("..", (9, 1), 1.0))}
{visits(("v1", (2, 2)), ("v2", (8, 2)))}
"""


@pytest.mark.timeout(120)
@pytest.mark.parametrize("robot_processes", ["zygote", "spawn"])
def test_ids_that_look_like_options_reach_every_process_as_ids(
    start_swarm: StartSwarm, robot_processes: str
) -> None:
    """A swarm name and robot ids may start with "-" (valid ids): the launcher hands them to its
    children as ``--flag=ID``, so no child's argument parser takes one for an option."""
    swarm = start_swarm(DASHED, time_scale=20, robot_processes=robot_processes)
    assert swarm.wait(timeout=110) == 0, swarm.log()
    results = json.loads(swarm.out.read_text())
    assert {t["id"]: t["status"] for t in results["tasks"]} == {"v1": "done", "v2": "done"}
    assert {t["team"][0] for t in results["tasks"]} == {"-r1", ".."}


@pytest.mark.timeout(60)
def test_a_bad_scenario_is_one_clear_line_and_exit_2(meetmarket_dir: Path, start_swarm: StartSwarm) -> None:
    bad = meetmarket_dir / "bad.toml"
    bad.write_text(SMALL.replace("speed = 0.8", "speed = -1.0"))
    swarm = start_swarm(bad)
    assert swarm.wait(timeout=60) == 2
    assert "bad.toml" in swarm.log() and "robots[2].speed" in swarm.log()
    assert "Traceback" not in swarm.log()


@pytest.mark.timeout(180)
def test_run_without_a_scenario_runs_the_bundled_default_with_an_extra_robot(start_swarm: StartSwarm) -> None:
    swarm = start_swarm(time_scale=20, robots=6)
    results = swarm.results(timeout=170)
    assert results["scenario"] == "warehouse"
    statuses = {t["id"]: t["status"] for t in results["tasks"]}
    assert len(statuses) == 11
    # v5 is withdrawn at 6 s by the scenario: cancelled, unless the extra robot's plan finished
    # it first (the five-robot plan does not; six robots may).  Every other task is done.
    assert statuses["v5"] in {"cancelled", "done"}
    assert {s for t, s in statuses.items() if t != "v5"} == {"done"}
    assert results["live"]["robots"] == ["r1", "r2", "r3", "r4", "r5", "r6"]  # one generated
    assert len(results["robots"]) == 6
