"""The conformance runner's fork host (``launch_scripts/commands/fork_host.py``): a hub and an
auctioneer forked from it behave, as the runner sees them, like the processes it used to start
(their output in their log, their exit codes as ``subprocess`` gives them, signals that reach
them), it forks nothing else, and closing it stops what it forked.  Real processes on loopback."""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

import pytest

from launch_scripts.testing.forked import ForkHost, ForkHostError, forkable
from launch_scripts.testing.processes import Proc, meetmarket_argv, start_hub

pytestmark = pytest.mark.integration


def _hub(tmp_path: Path, host: ForkHost, name: str = "hub") -> Proc:
    """A forked insecure hub on a private unix socket, once it said it is ready."""
    started: list[Proc] = []

    def start(proc_name: str, argv: list[str]) -> Proc:
        proc = Proc(proc_name, argv, tmp_path, host=host)
        started.append(proc)
        return proc

    folder = tmp_path / name
    folder.mkdir()
    start_hub(folder, lambda _, argv: start(name, argv))
    return started[0]


def test_a_forked_hub_is_a_real_hub_with_the_exit_codes_of_a_subprocess(tmp_path: Path) -> None:
    with ForkHost() as host:
        hub = _hub(tmp_path, host)
        assert not isinstance(hub.process, subprocess.Popen)  # forked, not started from scratch
        assert hub.process.poll() is None
        assert "hub ready" in hub.log()
        with pytest.raises(subprocess.TimeoutExpired):
            hub.process.wait(timeout=0.2)
        hub.process.terminate()  # the hub's own SIGTERM handler: a clean exit
        assert hub.process.wait(timeout=30) == 0
        killed = _hub(tmp_path, host, "killed")
        killed.process.kill()
        assert killed.process.wait(timeout=30) == -signal.SIGKILL
        killed.process.terminate()  # after its exit: nothing is signalled, nothing fails
        assert killed.process.poll() == -signal.SIGKILL


def test_a_forked_auctioneer_refuses_bad_input_in_one_line_with_exit_code_2(tmp_path: Path) -> None:
    with ForkHost() as host:
        argv = meetmarket_argv("auctioneer", "--scenario", str(tmp_path / "missing.toml"), "--insecure")
        proc = Proc("auctioneer", argv, tmp_path, host=host)
        assert proc.wait(timeout=60) == 2
        lines = [line for line in proc.log().splitlines() if "without credentials" not in line]
        assert len(lines) == 1 and "missing.toml" in lines[0], proc.log()
        proc.stop()


def test_only_the_runners_own_pieces_are_forked(tmp_path: Path) -> None:
    assert forkable(meetmarket_argv("hub", "--insecure")) == ["hub", "--insecure"]
    assert forkable(meetmarket_argv("auctioneer", "--scenario", "x")) == ["auctioneer", "--scenario", "x"]
    assert forkable(meetmarket_argv("agent", "--id", "r1")) is None  # the agent under test: never
    assert forkable(["python3", "-m", "launch_scripts.cli", "hub"]) is None  # another interpreter
    with ForkHost() as host:
        agent = Proc("agent", meetmarket_argv("agent", "--help"), tmp_path, host=host)
        assert isinstance(agent.process, subprocess.Popen)  # started as a process of its own
        agent.stop()
        with pytest.raises(ForkHostError, match="starts only hub, auctioneer"):
            host.start(["agent", "--help"], tmp_path, tmp_path / "agent-forked.log")


def test_closing_the_host_stops_what_it_forked(tmp_path: Path) -> None:
    host = ForkHost()
    hub = _hub(tmp_path, host)
    host.close()
    assert hub.process.poll() == 0  # SIGTERM from the host: the hub's clean exit


def test_waiting_on_a_piece_of_a_host_that_died_says_so(tmp_path: Path) -> None:
    host = ForkHost()
    hub = _hub(tmp_path, host)
    try:
        os.kill(host.pid, signal.SIGKILL)  # the host dies without reporting the hub's exit
        with pytest.raises(ForkHostError, match="fork host is gone"):
            hub.process.wait()  # no timeout: it would otherwise wait for ever, or time out at 0
    finally:
        os.kill(hub.process.pid, signal.SIGKILL)  # the orphaned hub
        host.close()
