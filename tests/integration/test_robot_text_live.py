"""A robot's own words reach the operator's terminal as plain text.

A failure report's ``reason`` is any text of up to 500 characters, and the results quote it.  A
robot that joins a ``meetmarket run`` swarm from outside (``open_joining``) wins a task and
reports it failed with a reason holding an unmatched rich closing tag, terminal escapes (clear
screen, set the window title) and a bidirectional override.  The run must end as a market with a
failed task ends (exit 3), write its results, and print the reason escaped: the unmatched tag
used to raise in the results table, before the results were written, so the run exited 1 with a
traceback and lost them.  Real processes on loopback: the run's hub, auctioneer and robot r1, and
the outside robot r2 (``tests/support/broken_agent.py marked-up-failure``).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from launch_scripts.testing.processes import Proc, free_tcp_port, meetmarket_argv
from tests.support.broken_agent import MARKED_UP_REASON
from tests.support.hostile_swarm import wait_for_agent_clock, wait_for_hub
from tests.support.scenario_text import robots

pytestmark = pytest.mark.integration

# r2 (outside) is near the task, r1 (started by the run) is far and slow: r2 wins it.  The task
# is released once r2 has had time to join (30 wall s at time scale 2), and fails at r2's first
# failure report.
SCENARIO = f"""
name = "robot-text"
seed = 1
[world]
bounds = [0, 0, 10, 10]
{robots(("r1", (1, 1), 0.2), ("r2", (9, 9), 1.0))}
[[tasks]]
id = "v1"
kind = "visit"
location = [8, 8]
release_at = 60.0
[market]
team_bids = false
open_joining = true
max_award_attempts = 1
"""
CONTROL = ("\x1b", "\x07", "\u202e")


@pytest.mark.timeout(180)
def test_a_robots_marked_up_failure_reason_is_printed_escaped_and_the_results_are_written(
    meetmarket_dir: Path, meetmarket_procs: Callable[..., Proc]
) -> None:
    scenario = meetmarket_dir / "robot-text.toml"
    scenario.write_text(SCENARIO)
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    out = meetmarket_dir / "results.json"
    run_argv = meetmarket_argv(
        "run", str(scenario), "--robots", "1", "--insecure", "--listen", endpoint,
        "--time-scale", "2", "--out", str(out), "--no-progress", "--log-dir", str(meetmarket_dir / "logs"),
    )  # fmt: skip
    agent_argv = [
        sys.executable, "-m", "tests.support.broken_agent", "marked-up-failure", "--insecure",
        "--connect", endpoint, "--id", "r2", "--scenario", str(scenario),
    ]  # fmt: skip
    with open(meetmarket_dir / "table.txt", "wb") as table:
        run = meetmarket_procs("run", run_argv, stdout=table)
        wait_for_hub(run, meetmarket_dir / "logs")
        agent = meetmarket_procs("r2", agent_argv)
        wait_for_agent_clock(agent)
        code = run.wait(timeout=150)
    printed = (meetmarket_dir / "table.txt").read_text(encoding="utf-8")
    assert code == 3, run.log() + printed
    assert "Traceback" not in run.log()
    results = json.loads(out.read_text())
    (task,) = results["tasks"]
    assert task["status"] == "failed"
    assert f"r2 failed: {MARKED_UP_REASON}" in task["reason"]  # the results keep the words as sent
    # The terminal gets them escaped: no control character, the unmatched tag as text.
    assert not [c for c in CONTROL if c in printed], printed
    escaped = "[/bold] \\x1b[2J\\x1b]0;owned\\x07 [link=file:///etc/passwd]click[/link] \\u202egnp.exe"
    assert escaped in " ".join(printed.split()), printed  # the table wraps long lines at spaces
