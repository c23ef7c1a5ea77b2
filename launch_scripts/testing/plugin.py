"""The ``meetmarket`` pytest plugin: protocol tests against real processes on loopback.

Installed with the package (the ``pytest11`` entry point), so any test suite can use:

- ``hub``: a ``meetmarket hub --insecure`` on a private unix socket (raw clients have no
  credentials); the fixture's value is its endpoint.
- ``start_auctioneer(scenario, keys=None, **options)``: a ``meetmarket auctioneer --insecure``
  connected to the hub, or with ``keys=DIR`` (from ``meetmarket keys``) one that connects where
  those keys say, as an :class:`~launch_scripts.testing.handles.AuctioneerHandle` (``results()``,
  ``log_lines()``, ``refusals()``, ``wait()``).  ``options`` are its command-line flags
  (``time_scale=1`` -> ``--time-scale 1``); by default it logs at debug level and writes its
  results to a private file.
- ``start_agent(robot_id, scenario, **options)``: a real robot, ``meetmarket agent --insecure``
  connected to the hub, as a :class:`~launch_scripts.testing.processes.Proc`.
- ``robot_client(robot_id, scenario, alive=True)``: a raw
  :class:`~launch_scripts.testing.raw_client.RobotClient` on the hub (``send(message)``,
  ``expect(kind, timeout=...)``, ``frames``).
- ``start_swarm(scenario=None, **options)``: the whole thing, ``meetmarket run`` (its own hub,
  auctioneer and robots, with a fresh key set unless ``keys=DIR`` or ``insecure=True``), as a
  :class:`~launch_scripts.testing.handles.SwarmHandle`.
- ``meetmarket_dir`` (a short private directory for sockets, scenarios and logs) and
  ``meetmarket_procs`` (``start(name, argv)``: any child process, stopped after the test).

A scenario is a TOML file, TOML text, or the name of a bundled scenario.  Every process is
stopped (SIGTERM, then SIGKILL) when the test ends; the pytest process never opens a zenoh
session.
"""

from __future__ import annotations

import itertools
import shutil
import subprocess
import sys
import tempfile
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from launch_scripts.testing.handles import AuctioneerHandle, SwarmHandle
from launch_scripts.testing.processes import (
    Proc,
    Scenario,
    meetmarket_argv,
    options_argv,
    scenario_argument,
    start_hub,
)
from launch_scripts.testing.raw_client import RawPeer, RobotClient

StartProc = Callable[..., Proc]


def _swarm_of(scenario_arg: str | None, options: dict[str, Any]) -> str:
    from launch_scripts.scenario.schema import load_scenario, resolve_scenario_path

    if options.get("swarm"):
        return str(options["swarm"])
    return load_scenario(resolve_scenario_path(scenario_arg)).name


@pytest.fixture
def meetmarket_dir() -> Iterator[Path]:
    """A private directory under /tmp, short enough for a unix socket path (~108 bytes)."""
    path = Path(tempfile.mkdtemp(prefix="mmt-", dir="/tmp"))
    yield path
    shutil.rmtree(path, ignore_errors=True)


@pytest.fixture
def meetmarket_procs(meetmarket_dir: Path) -> Iterator[StartProc]:
    """``start(name, argv, **popen)`` starts a child with its output in ``meetmarket_dir/<name>.log``
    (``<name>-2.log``, ``<name>-3.log``... for a name already used in the test: a second process
    with one robot's id must not truncate the first one's log); every child is stopped at the end
    of the test, the last started first."""
    started: list[Proc] = []
    used: Counter[str] = Counter()

    def start(name: str, argv: list[str], **popen: Any) -> Proc:
        used[name] += 1
        unique = name if used[name] == 1 else f"{name}-{used[name]}"
        proc = Proc(unique, argv, meetmarket_dir, **popen)
        started.append(proc)
        return proc

    yield start
    for proc in reversed(started):
        proc.stop()


@pytest.fixture
def hub(meetmarket_dir: Path, meetmarket_procs: StartProc) -> str:
    """A ``meetmarket hub`` on a private unix socket; the endpoint to ``--connect`` to."""
    return start_hub(meetmarket_dir, meetmarket_procs)


@pytest.fixture
def start_auctioneer(
    hub: str, meetmarket_dir: Path, meetmarket_procs: StartProc
) -> Callable[..., AuctioneerHandle]:
    counter = itertools.count(1)

    def start(scenario: Scenario, keys: str | Path | None = None, **options: Any) -> AuctioneerHandle:
        n = next(counter)
        name = "auctioneer" if n == 1 else f"auctioneer-{n}"
        scenario_arg = scenario_argument(scenario, meetmarket_dir)
        out = meetmarket_dir / f"{name}.json"
        # Credentials name their own hub; without them, the fixture's insecure hub.
        where: dict[str, Any] = (
            {"keys": keys} if keys is not None else {"mode": "client", "connect": hub, "insecure": True}
        )
        flags = {**where, "out": out, "log_level": "debug", **options}
        argv = meetmarket_argv("auctioneer", "--scenario", str(scenario_arg), *options_argv(flags))
        swarm = _swarm_of(scenario_arg, flags)
        return AuctioneerHandle(meetmarket_procs(name, argv), Path(flags["out"]), swarm)

    return start


@pytest.fixture
def start_agent(hub: str, meetmarket_dir: Path, meetmarket_procs: StartProc) -> Callable[..., Proc]:
    def start(robot_id: str, scenario: Scenario, **options: Any) -> Proc:
        scenario_arg = scenario_argument(scenario, meetmarket_dir)
        flags = {"mode": "client", "connect": hub, "insecure": True, **options}
        argv = meetmarket_argv(
            "agent", f"--id={robot_id}", "--scenario", str(scenario_arg), *options_argv(flags)
        )
        return meetmarket_procs(robot_id, argv)

    return start


@pytest.fixture
def robot_client(hub: str, meetmarket_dir: Path, meetmarket_procs: StartProc) -> Callable[..., RobotClient]:
    def start(
        robot_id: str, scenario: Scenario, *, alive: bool = True, swarm: str | None = None
    ) -> RobotClient:
        swarm_id = swarm or _swarm_of(scenario_argument(scenario, meetmarket_dir), {})
        proc = meetmarket_procs(
            f"client-{robot_id}",
            [sys.executable, "-m", "launch_scripts.runtime.raw_peer", hub],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
        )
        return RobotClient(RawPeer(proc), swarm_id, robot_id, alive=alive)

    return start


@pytest.fixture
def start_swarm(meetmarket_dir: Path, meetmarket_procs: StartProc) -> Callable[..., SwarmHandle]:
    counter = itertools.count(1)

    def start(scenario: Scenario = None, **options: Any) -> SwarmHandle:
        name = f"swarm-{next(counter)}"
        scenario_arg = scenario_argument(scenario, meetmarket_dir)
        flags = {
            "out": meetmarket_dir / f"{name}.json",
            "log_dir": meetmarket_dir / f"{name}-logs",
            "no_progress": True,
            **options,
        }
        positional = [] if scenario_arg is None else [scenario_arg]
        argv = meetmarket_argv("run", *positional, *options_argv(flags))
        proc = meetmarket_procs(name, argv)
        # The swarm id is not read here: a test may start a swarm on a bad scenario on purpose.
        return SwarmHandle(
            proc, Path(flags["out"]), str(flags.get("swarm", "")), log_dir=Path(flags["log_dir"])
        )

    return start
