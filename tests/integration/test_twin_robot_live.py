"""A second robot process with the id of a live robot: real processes on loopback (a hub on a
private socket, a real ``meetmarket auctioneer`` and real ``meetmarket agent`` robots r1, r2,
then a second ``meetmarket agent --id r1`` once the market runs).

Both processes would hear every call and both would bid as r1; the auctioneer's gate follows the
newer incarnation, so the first r1's later frames are ``stale``: its reports of the work it holds
are refused, and the market waits for them while its token lives.  The twin must refuse to start
(exit 4, naming the token it found) and the market end with every task done once, by the robot
the results name.
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import pytest

from launch_scripts.testing.handles import AuctioneerHandle
from launch_scripts.testing.processes import Proc
from tests.support.scenario_text import robots, visits

pytestmark = pytest.mark.integration

TASKS = ("v1", "v2", "v3", "v4")
SCENARIO = f"""
name = "twins"
seed = 4
[world]
bounds = [0, 0, 30, 30]
obstacles = []
{robots(("r1", (1, 1), 1.0), ("r2", (29, 29), 1.0))}
{visits(*((t, p, 2.0) for t, p in zip(TASKS, [(6, 6), (24, 24), (6, 24), (24, 6)], strict=True)))}
"""


def _events(proc: Proc | AuctioneerHandle, event: str, wait: float = 0.0) -> list[dict[str, Any]]:
    """``proc``'s log lines of ``event``; with ``wait``, once there is one (at most ``wait`` s)."""
    deadline = time.monotonic() + wait
    while True:
        lines = [line for line in proc.log_lines() if line.get("event") == event]
        if lines or time.monotonic() >= deadline:
            return lines
        time.sleep(0.05)


@pytest.mark.timeout(240)
def test_a_second_process_with_a_live_robots_id_refuses_to_start(
    start_auctioneer: Callable[..., AuctioneerHandle],
    start_agent: Callable[..., Proc],
) -> None:
    auctioneer = start_auctioneer(SCENARIO, time_scale=1, wait_robots=60)
    agents = [start_agent(robot, SCENARIO) for robot in ("r1", "r2")]
    # the market runs: r1 holds work (an award it acknowledged)
    assert _events(agents[0], "committed", wait=120), "r1 never took on work"
    twin = start_agent("r1", SCENARIO)
    assert twin.wait(90) == 4, twin.log()
    assert _events(twin, "twin_robot") and not _events(twin, "clock"), twin.log()
    results = auctioneer.results(timeout=180)
    assert {t["id"]: t["status"] for t in results["tasks"]} == {t: "done" for t in TASKS}
    for proc in agents:
        assert proc.wait(30) == 0  # and its log is complete
    done_by: dict[str, list[str]] = defaultdict(list)
    for name, proc in zip(("r1", "r2"), agents, strict=True):
        for line in _events(proc, "task_done"):
            done_by[line["task"]].append(name)
    for task in results["tasks"]:
        # done once, by the robot the market has it done by (the twin writes its own log file,
        # so r1's is whole)
        assert done_by[task["id"]] == task["team"], (task["id"], dict(done_by))
