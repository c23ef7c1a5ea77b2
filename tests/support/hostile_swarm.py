"""Helpers of the live attack tests: a swarm with credentials under ``meetmarket run``, raw
clients with any identity's credentials, and the run's logs read back.

Every function starts real processes (children of the test, stopped with it) on loopback."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from launch_scripts.runtime.live import MarketClock
from launch_scripts.swarm.launcher import wait_for_hub_ready
from launch_scripts.testing.processes import Proc, child_env
from launch_scripts.testing.processes import meetmarket_argv as meetmarket
from launch_scripts.testing.raw_client import RawPeer
from protocol import keys
from protocol.authority import message_id

FORGED_TERM = 1 << 20
"""The fencing term on forged auctioneer frames: an attacker who knows the rule (robots follow the
highest term) claims a later one, so only authority (the hub's access control) can stop them."""


class Forger:
    """Envelopes in anyone's name on swarm ``swarm``, with fresh message ids (so only authority
    can refuse their frames)."""

    def __init__(self, swarm: str) -> None:
        self.swarm = swarm
        self.n = 0
        self.incarnation = int(time.time() * 1000)

    def env(self, sender: str) -> dict[str, Any]:
        self.n += 1
        return {"swarm": self.swarm, "sender": sender, "msg_id": message_id(self.incarnation, self.n)}


def make_keys(out: Path, scenario: Path, hub: str, *extra: str) -> None:
    """``meetmarket keys`` for ``scenario`` into ``out`` (``extra``: more of its flags)."""
    done = subprocess.run(
        meetmarket("keys", str(scenario), "--out", str(out), "--hub", hub, *extra),
        capture_output=True,
        text=True,
        env=child_env(),
        timeout=60,
    )
    assert done.returncode == 0, done.stderr


def start_run(
    procs: Callable[..., Proc],
    name: str,
    scenario: Path,
    key_dir: Path,
    out: Path,
    logs: Path,
    time_scale: float = 0.5,
) -> Proc:
    """``meetmarket run`` as a child of the test (stopped, with its swarm, when the test ends).

    A market must outlast the attack on it, whose wall time grows with the machine's load (1.6 s
    at load 17 on 2 cores) while the market's does not: ``time_scale`` (market s per wall s)
    stretches it (the hostile market, 6.4 market s of work, at 0.5 lasts at least 12.8 wall s)."""
    argv = meetmarket(
        "run", str(scenario), "--keys", str(key_dir), "--out", str(out), "--log-dir", str(logs),
        "--time-scale", str(time_scale), "--no-progress", "--quiet",
    )  # fmt: skip
    return procs(name, argv)


def wait_for_hub(run: Proc, logs: Path) -> None:
    """Until the run's own hub (logging to ``logs/hub.log``) says it is ready: a client started
    before gives up after its connect timeout (10 s), and on a loaded machine the hub can take
    longer to come up.  Not until something answers on the hub's port: that may be another
    test's hub, on a port taken after ours was picked free."""

    def hub_log() -> str:
        path = logs / "hub.log"
        return path.read_text(encoding="utf-8", errors="replace") if path.exists() else ""

    wait_for_hub_ready(hub_log, run.process.poll, 120, who=f"the run {run.name!r}")


def wait_for_agent_clock(agent: Proc, timeout: float = 60.0) -> None:
    """Until robot process ``agent`` logged the market's clock (it joined the swarm): it must
    still run, and hear it within ``timeout`` wall s."""
    deadline = time.monotonic() + timeout
    while not any(line.get("event") == "clock" for line in agent.log_lines()):
        assert agent.process.poll() is None, agent.log()
        assert time.monotonic() < deadline, f"{agent.name} never heard the market clock"
        time.sleep(0.1)


def start_peer(procs: Callable[..., Proc], name: str, *args: str) -> Proc:
    """A raw peer process (:mod:`launch_scripts.runtime.raw_peer`) with ``args``."""
    argv = [sys.executable, "-m", "launch_scripts.runtime.raw_peer", *args]
    return procs(name, argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE)


def peer(procs: Callable[..., Proc], name: str, *args: str) -> RawPeer:
    """A raw peer whose session must open."""
    return RawPeer(start_peer(procs, name, *args))


def wait_for_clock(attacker: RawPeer, swarm: str) -> MarketClock:
    """The market clock of ``swarm``, heard (or asked for) by ``attacker``."""
    clock_key = keys.clock_key(swarm)
    deadline = time.monotonic() + 60
    while True:
        found = [d for k, d in attacker.drain() if k == clock_key]
        if found:
            return MarketClock.from_bytes(found[-1], swarm)
        assert time.monotonic() < deadline, "no market clock"
        attacker.get(clock_key)
        time.sleep(0.1)


def allocation(results: dict[str, Any]) -> dict[str, tuple[str, list[str]]]:
    """task -> (status, team) of a results document."""
    return {t["id"]: (t["status"], t["team"]) for t in results["tasks"]}


def log_lines(path: Path) -> list[dict[str, Any]]:
    """The JSON lines of a log file (other lines skipped)."""
    lines = []
    for text in path.read_text(encoding="utf-8", errors="replace").splitlines():
        try:
            lines.append(json.loads(text))
        except ValueError:
            continue
    return lines


def refused_reasons(path: Path) -> list[str]:
    """The reason of every ``refused`` line of a log."""
    return [line["reason"] for line in log_lines(path) if line.get("event") == "refused"]


def robot_received(path: Path) -> dict[str, int]:
    """What a robot's state machine was handed, by kind (its ``robot_down`` line's counts)."""
    down = [line for line in log_lines(path) if line.get("event") == "robot_down"]
    assert down, f"{path.name}: the robot did not stop cleanly"
    return dict(down[-1]["stats"]["received"])
