"""The ``meetmarket conformance`` runs of ``tests/integration/test_conformance.py``, started once
per test session in the background (``tests/conftest.py``) so that their waiting on market timers
overlaps the rest of the suite; each conformance test then waits for its own run's outcome.

Real processes: each run starts hubs, auctioneers and agents on loopback.
"""

from __future__ import annotations

import fcntl
import json
import shlex
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from launch_scripts.testing.processes import child_env, meetmarket_argv

PYTHON = shlex.quote(sys.executable)
# --stay: the agent waits for an auctioneer that went away (the restart rule) instead of leaving.
AGENT = f"{PYTHON} -m launch_scripts.cli agent --keys {{keys}} --id {{id}} --scenario {{scenario}} --stay"
INSECURE_AGENT = (
    f"{PYTHON} -m launch_scripts.cli agent --insecure --connect {{connect}} "
    "--id {id} --scenario {scenario}"
)


def broken(flaw: str) -> str:
    """The agent command of ``tests/support/broken_agent.py`` with ``flaw``."""
    return (
        f"{PYTHON} -m tests.support.broken_agent {flaw} --keys {{keys}} --id {{id}} "
        "--scenario {scenario} --stay"
    )


def report(code: int, stdout: str, stderr: str) -> tuple[int, dict[str, Any]]:
    """A ``meetmarket conformance ... --json`` run's exit code and its rules by id."""
    assert stdout.strip(), stderr
    return code, {rule["id"]: rule for rule in json.loads(stdout)["rules"]}


INSECURE_RULES = "announces,refuses-forged-frames,leaves-on-sigterm"
FLOOR_RULES = "honest-floor,prices,acknowledges-awards"
TRADE_FLOOR_RULES = "honest-trade-floor,prices,acknowledges-awards"
# The runs are independent and spend most of their wall time waiting on market timers (a broken
# agent makes the auctioneer hold its clock for the whole hold limit, again and again), so they
# are all started at once, at the session's start.  ``--jobs`` per run keeps about a dozen rules
# side by side in all, the never-acking agent's (the longest rules) the most.
RUNS: dict[str, tuple[str, ...]] = {
    "never-acks": ("--agent", broken("never-acks"), "--jobs", "5"),
    "late-bids": ("--agent", broken("late-bids"), "--jobs", "3"),
    "teleports": ("--agent", broken("teleports"), "--jobs", "2"),
    "prices-early": ("--agent", broken("prices-early"), "--jobs", "2"),
    "dishonest-floor": ("--agent", broken("dishonest-floor"), "--rules", FLOOR_RULES, "--jobs", "1"),
    "dishonest-trade-floor": (
        "--agent",
        broken("dishonest-trade-floor"),
        "--rules",
        TRADE_FLOOR_RULES,
        "--jobs",
        "1",
    ),
    "own": ("--agent", AGENT, "--jobs", "2"),
    "insecure": ("--agent", INSECURE_AGENT, "--insecure", "--rules", INSECURE_RULES, "--jobs", "1"),
}
RUN_TIMEOUT = 280.0
"""Wall seconds a test waits for its run (each rule's market is limited to 60 s)."""


class Runs:
    """The :data:`RUNS`, started together in ``directory``; :meth:`result` waits for one.

    The directory is shared by pytest-xdist's workers: the first to get here starts the runs, the
    others wait for their files (so a session split across workers does not start them twice).
    Each run writes ``NAME.out``, ``NAME.err`` and, when it ended, its exit code in ``NAME.rc``.
    """

    def __init__(self, directory: Path) -> None:
        self.directory = directory
        self._procs: list[subprocess.Popen[bytes]] = []
        directory.mkdir(parents=True, exist_ok=True)
        with (directory / "lock").open("w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if (directory / "started").exists():
                return
            for name, args in RUNS.items():
                argv = shlex.join(meetmarket_argv("conformance", *args, "--json"))
                out, err, rc = (shlex.quote(str(directory / f"{name}.{ext}")) for ext in ("out", "err", "rc"))
                script = f"{argv} > {out} 2> {err}; echo $? > {rc}.part && mv {rc}.part {rc}"
                self._procs.append(subprocess.Popen(["sh", "-c", script], env=child_env()))
            (directory / "started").touch()

    def result(self, name: str) -> tuple[int, dict[str, Any]]:
        rc = self.directory / f"{name}.rc"
        deadline = time.monotonic() + RUN_TIMEOUT
        while not rc.exists():
            assert time.monotonic() < deadline, f"the {name} run did not end in {RUN_TIMEOUT:g} s"
            time.sleep(0.2)
        out, err = (self.directory / f"{name}.{ext}" for ext in ("out", "err"))
        code = int(rc.read_text(encoding="utf-8"))
        return report(code, out.read_text(encoding="utf-8"), err.read_text(encoding="utf-8"))

    def stop(self) -> None:
        """Wait for the runs this worker started (one no test waited for, too: each ends by itself,
        its rules' markets being time-limited), killing only one that outlives :data:`RUN_TIMEOUT`."""
        for proc in self._procs:
            try:
                proc.wait(timeout=RUN_TIMEOUT)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)
