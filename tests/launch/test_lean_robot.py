"""A robot process imports only what it uses: no plotting, no terminal UI, no MILP solver, and for
a small world neither numba nor scipy (``python -X importtime`` shows what each import costs).

The robot runs in a child process, the way ``meetmarket agent`` runs it: it opens its zenoh
session, waits briefly for a market clock that never comes, and then prices a single and a pair
bid for the scenario's tasks, so the pricing path's imports are counted too.
"""

from __future__ import annotations

from pathlib import Path

from launch_scripts.testing.processes import python_json

NOT_IN_A_ROBOT = (
    "matplotlib",
    "rich",
    "numba",
    "llvmlite",
    "scipy",
    "highspy",
    "networkx",
    "psutil",
    "tqdm",
    "cryptography",
)

ROBOT = """
import json, sys
from launch_scripts.cli import main

code = main(["agent", "--id", "r1", "--scenario", "warehouse", "--clock-timeout", "0.5",
             "--connect", "unixsock-stream/{sock}", "--mode", "peer", "--insecure"])
assert code == 1, code  # no clock: the auctioneer was never there

from agents.pricing import Availability, quote_pair, quote_single
from agents.robot import RobotAgent
from launch_scripts.commands.auctioneer import load_live_scenario
import argparse
scenario = load_live_scenario(argparse.Namespace(scenario="warehouse", robots=None))
a, b = scenario.robots[:2]
robot = RobotAgent(a.id, "s", scenario.world, a.position, a.speed)
at = lambda r: Availability(robot=r.id, position=r.position, speed=r.speed, ready_at=0.0)
priced = {{"single": 0, "pair": 0}}
for task in scenario.protocol_tasks():
    try:  # a kind one robot cannot do (a heavy box) refuses; the others price
        quote_single(robot.schedule, task, a.id, "makespan", now=0.0, earliest_start=0.0)
        priced["single"] += 1
    except Exception:
        pass
    try:
        quote_pair(robot.geometry, task, at(a), at(b), "makespan")
        priced["pair"] += 1
    except Exception:
        pass
print(json.dumps({{"priced": priced, "modules": sorted({{m.split(".")[0] for m in sys.modules}})}}))
"""


def test_a_robot_process_imports_no_plotting_ui_solver_or_compiler(tmp_path: Path) -> None:
    got = python_json(ROBOT.format(sock=tmp_path / "nobody.sock"), timeout=120)
    loaded = set(got["modules"])
    assert {"zenoh", "agents", "meetpoint", "setproctitle"} <= loaded, "the robot really ran"
    # the pricing path really ran too: a swallowed error in every quote would import nothing
    assert got["priced"]["single"] > 0 and got["priced"]["pair"] > 0, got["priced"]
    assert sorted(loaded & set(NOT_IN_A_ROBOT)) == []
