"""Real processes on loopback: a hub per test on a private unix socket, a fixture to start and
stop ``meetmarket`` processes, and a :class:`~tests.support.processes.RawPeer` (a remote-controlled
zenoh peer).

The pytest process itself never opens a zenoh session: a process that did must never fork.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.support.processes import RAW_PEER, Proc, RawPeer, meetmarket


@pytest.fixture
def run_dir() -> Iterator[Path]:
    # Short, private: a unix socket path must stay under ~108 bytes.
    path = Path(tempfile.mkdtemp(prefix="mmt-", dir="/tmp"))
    yield path
    shutil.rmtree(path, ignore_errors=True)


@pytest.fixture
def procs(run_dir: Path) -> Iterator[Callable[..., Proc]]:
    """``procs(name, argv)`` starts a child; every child is stopped at the end of the test."""
    started: list[Proc] = []

    def start(name: str, argv: list[str], **popen: Any) -> Proc:
        proc = Proc(name, argv, run_dir, **popen)
        started.append(proc)
        return proc

    yield start
    for proc in reversed(started):
        proc.stop()


@pytest.fixture
def hub(run_dir: Path, procs: Callable[..., Proc]) -> str:
    """A hub (``meetmarket hub``) on a private unix socket; returns its endpoint."""
    endpoint = f"unixsock-stream/{run_dir / 'hub.sock'}"
    proc = procs("hub", meetmarket("hub", "--insecure", "--listen", endpoint))
    deadline = time.monotonic() + 20
    while not (run_dir / "hub.sock").exists():
        assert proc.process.poll() is None, proc.log()
        assert time.monotonic() < deadline, "hub did not come up"
        time.sleep(0.02)
    return endpoint


@pytest.fixture
def raw_peer(hub: str, procs: Callable[..., Proc]) -> RawPeer:
    proc = procs(
        "raw_peer", [sys.executable, str(RAW_PEER), hub], stdin=subprocess.PIPE, stdout=subprocess.PIPE
    )
    return RawPeer(proc)
