"""Every piece of a live swarm has its own process title, in both robot process modes, and the
run's log folder lists their pids (``pids.json``)."""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

import psutil
import pytest

from launch_scripts.commands.titles import process_title
from tests.support.processes import ROOT, child_env, meetmarket

pytestmark = pytest.mark.integration


def cmdline(pid: int) -> str:
    """What ``ps`` shows: ``/proc/<pid>/cmdline`` with its NUL separators as spaces."""
    return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode().strip()


@pytest.mark.parametrize("mode", ["zygote", "spawn"])
def test_each_process_is_titled_and_listed_in_pids_json(run_dir: Path, mode: str) -> None:
    logs = run_dir / "logs"
    # A slow market clock (1 market s per wall s), so the swarm is still up while we look.
    run = subprocess.Popen(
        meetmarket(
            "run",
            "small",
            "--swarm",
            "depot",
            "--time-scale",
            "1",
            "--log-dir",
            str(logs),
            "--robot-processes",
            mode,
            "--no-progress",
            "--quiet",
        ),
        cwd=ROOT,
        env=child_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    expected = {
        "hub": process_title("hub"),
        "auctioneer": process_title("auctioneer", swarm="depot"),
        "r1": process_title("agent", "r1", swarm="depot"),
        "r2": process_title("agent", "r2", swarm="depot"),
    }
    if mode == "zygote":
        expected["robot-host"] = process_title("robot-host", swarm="depot")
    seen: dict[str, str] = {}
    try:
        deadline = time.monotonic() + 60
        while seen.keys() != expected.keys():
            assert run.poll() is None, run.stderr.read().decode() if run.stderr else ""
            assert time.monotonic() < deadline, f"titles seen so far: {seen}"
            pids_file = logs / "pids.json"
            pids = json.loads(pids_file.read_text()) if pids_file.exists() else {}
            for name, want in expected.items():
                if name in pids and name not in seen:
                    try:
                        if cmdline(pids[name]) == want:
                            seen[name] = want
                    except FileNotFoundError:
                        pytest.fail(f"{name} (pid {pids[name]}) is gone before its title was seen")
            time.sleep(0.05)
        pids = json.loads((logs / "pids.json").read_text())
        assert pids["launcher"] == run.pid
        assert len(set(pids.values())) == len(pids), "one pid per piece"
        assert psutil.Process(pids["r1"]).is_running()  # a live process, found by its pid
    finally:
        run.terminate()  # the launcher stops every piece on SIGTERM
        run.wait(timeout=60)
    assert seen == expected
    for name in expected:
        assert not psutil.pid_exists(pids[name]) or psutil.Process(pids[name]).status() == "zombie"
