"""A member that answers with frames no award asked for, over real zenoh: with each award it
accepts, robot r2 acks the award a second time, acks another robot's award in the same auction,
and sends 20 sync reports no resync asked for, every frame with a fresh id of its own (so only the
market can refuse them).  The market refuses each (``duplicate_ack``, ``ack_not_awarded``,
``sync_not_asked``: an empty sync report would otherwise take back every task awarded to it) and
counts it, and ends with every task done once, by the robot the results name.

Real processes on loopback: a ``meetmarket run`` of robot r1, and r2 joining it from outside
(``open_joining``) as ``tests/support/broken_agent.py meddles``."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from launch_scripts.testing.processes import Proc, free_tcp_port, meetmarket_argv
from tests.support.broken_agent import MEDDLE_SYNCS, MEDDLE_TASK
from tests.support.hostile_swarm import log_lines, wait_for_agent_clock, wait_for_hub
from tests.support.scenario_text import robots

pytestmark = pytest.mark.integration

# r1 (started by the run) is next to v2, r2 (outside) next to v1; both are released once r2 has
# had time to join (20 wall s at time scale 2), so r2 wins v1 and meddles with v2's award.
SCENARIO = f"""
name = "meddling"
seed = 1
[world]
bounds = [0, 0, 10, 10]
{robots(("r1", (1, 1), 1.0), ("r2", (9, 9), 1.0))}
[[tasks]]
id = "v1"
kind = "visit"
location = [8, 8]
release_at = 40.0
[[tasks]]
id = "{MEDDLE_TASK}"
kind = "visit"
location = [2, 1]
release_at = 40.0
[market]
team_bids = false
open_joining = true
"""


@pytest.mark.timeout(180)
def test_acks_of_awards_never_given_and_unasked_sync_reports_are_refused_and_counted(
    meetmarket_dir: Path, meetmarket_procs: Callable[..., Proc]
) -> None:
    scenario = meetmarket_dir / "meddling.toml"
    scenario.write_text(SCENARIO)
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    out, logs = meetmarket_dir / "results.json", meetmarket_dir / "logs"
    run_argv = meetmarket_argv(
        "run", str(scenario), "--robots", "1", "--insecure", "--listen", endpoint,
        "--time-scale", "2", "--out", str(out), "--no-progress", "--quiet", "--log-dir", str(logs),
    )  # fmt: skip
    agent_argv = [
        sys.executable, "-m", "tests.support.broken_agent", "meddles", "--insecure",
        "--connect", endpoint, "--id", "r2", "--scenario", str(scenario),
    ]  # fmt: skip
    run = meetmarket_procs("run", run_argv)
    wait_for_hub(run, logs)
    agent = meetmarket_procs("r2", agent_argv)
    wait_for_agent_clock(agent)
    assert run.wait(timeout=150) == 0, run.log()

    results = json.loads(out.read_text())
    teams = {t["id"]: (t["status"], tuple(t["team"])) for t in results["tasks"]}
    assert teams == {"v1": ("done", ("r2",)), MEDDLE_TASK: ("done", ("r1",))}, teams
    refusals = results["refusals"]
    assert refusals.get("sync_not_asked", 0) >= MEDDLE_SYNCS, refusals  # r2 accepted v1 at least
    assert refusals.get("duplicate_ack", 0) >= 1 and refusals.get("ack_not_awarded", 0) >= 1, refusals
    for log in [*logs.glob("*.log"), agent.log_path]:
        bad = [line for line in log_lines(log) if line.get("event") in ("handler_error", "worker_crashed")]
        assert not bad, (log.name, bad[:2])
