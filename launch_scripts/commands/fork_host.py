"""A fork host for the conformance runner's own pieces: load once, fork a hub or an auctioneer.

``python -m launch_scripts.commands.fork_host`` (started by
:class:`launch_scripts.testing.forked.ForkHost`, never by hand)

Every rule of ``meetmarket conformance`` starts its own hub and auctioneer (and the restart rule
a second auctioneer), and each of those processes spent most of its CPU importing pydantic, numpy,
shapely and the market code before doing anything: about 0.6 CPU s per auctioneer and 0.2 per
hub, some 75 rules' worth in the project's own conformance tests.  This host imports that once
and forks a child per piece, which then runs exactly what ``meetmarket hub`` / ``meetmarket
auctioneer`` runs (the command module's ``configure`` and ``run``): its own zenoh session, its
own log file, its own session and process group.  The agent under test is never forked: it is
whatever command the user gave.

Forking is safe for the same reason as in :mod:`launch_scripts.commands.robot_host`: this process
never imports zenoh (checked before every fork); each child imports it and opens its session after
the fork.

Requests, one JSON object per line on stdin:
``{"start": N, "argv": ["auctioneer", ...], "cwd": DIR, "log": FILE}`` forks piece ``N`` (``argv``
as for ``meetmarket``), ``{"signal": N, "number": 15, "group": false}`` signals it (only while it
has not been reaped, so a reused pid is never signalled).  Replies, one per line on stdout:
``{"started": N, "pid": P}`` (or ``{"started": N, "error": "..."}``) and ``{"exited": N, "code":
C}`` when it ends (``-9`` for ``kill -9``, like ``subprocess``).  When stdin closes (the runner
went away) every child is sent SIGTERM, then SIGKILL after a grace period, and the host exits once
they have.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import importlib
import io
import json
import os
import select
import signal
import sys
import time
from typing import Any

from launch_scripts.runtime.forking import emit, exit_code, fork_child

COMMANDS = ("hub", "auctioneer")
"""What the host forks: the conformance runner's own pieces (the agent under test never)."""
PRELOAD = (
    "launch_scripts.scenario.schema",
    "launch_scripts.drive.build",
    "launch_scripts.drive.ledger",
    "launch_scripts.commands.outputs",
    "launch_scripts.commands.titles",
    "launch_scripts.runtime.flag_ranges",
    "auctioneer.auctioneer",
    "agents.robot",
)
"""Modules every forked piece imports besides its command's own (none of them imports zenoh)."""
GRACE_SECONDS = 3.0
"""Wall seconds the children have to exit after SIGTERM once the runner went away."""


def _parser(command: str) -> argparse.ArgumentParser:
    module = importlib.import_module(f"launch_scripts.commands.{command}")
    parser = argparse.ArgumentParser(prog=f"meetmarket {command}")
    module.configure(parser)
    return parser


def _child(argv: list[str], cwd: str, log: str) -> int:
    """In the forked child: become ``meetmarket ARGV`` (own session, ``log`` for stdout and
    stderr, stdin from /dev/null, output unbuffered like the runner's other children)."""
    os.setsid()
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGCHLD, signal.SIGPIPE):
        signal.signal(sig, signal.SIG_DFL)
    os.chdir(cwd)
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.close(null)
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    sys.stdin = open(0, encoding="utf-8", closefd=False)  # noqa: SIM115 - the process's own stdin
    sys.stdout = io.TextIOWrapper(open(1, "wb", buffering=0), write_through=True)  # noqa: SIM115
    sys.stderr = io.TextIOWrapper(open(2, "wb", buffering=0), write_through=True)  # noqa: SIM115
    gc.unfreeze()
    command, rest = argv[0], argv[1:]
    module = importlib.import_module(f"launch_scripts.commands.{command}")
    sys.argv = ["meetmarket", *argv]
    try:
        return int(module.run(_parser(command).parse_args(rest)) or 0)
    except SystemExit as stop:  # argparse's errors and --help
        return stop.code if isinstance(stop.code, int) else (0 if stop.code is None else 1)


class _Host:
    def __init__(self) -> None:
        self.children: dict[int, int] = {}  # pid -> piece number
        self.pids: dict[int, int] = {}  # piece number -> pid, while not reaped
        self.closing_at: float | None = None

    def start(self, request: dict[str, Any]) -> None:
        number = int(request["start"])
        argv = [str(a) for a in request["argv"]]
        if not argv or argv[0] not in COMMANDS:
            emit({"started": number, "error": f"the fork host starts only {', '.join(COMMANDS)}"})
            return
        cwd, log = str(request["cwd"]), str(request["log"])
        pid = fork_child("fork host", lambda: _child(argv, cwd, log))
        self.children[pid] = number
        self.pids[number] = pid
        emit({"started": number, "pid": pid})

    def signal(self, request: dict[str, Any]) -> None:
        pid = self.pids.get(int(request["signal"]))
        if pid is None:  # already reaped: its pid may belong to someone else by now
            return
        with contextlib.suppress(ProcessLookupError, PermissionError):
            if request.get("group"):
                os.killpg(pid, int(request["number"]))
            else:
                os.kill(pid, int(request["number"]))

    def reap(self) -> None:
        while self.children:
            try:
                pid, status = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                return
            if not pid:
                return
            number = self.children.pop(pid, None)
            if number is not None:
                del self.pids[number]
                emit({"exited": number, "code": exit_code(status)})

    def close(self) -> None:
        if self.closing_at is None:
            self.closing_at = time.monotonic()
            for pid in self.children:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGTERM)
        elif time.monotonic() - self.closing_at > GRACE_SECONDS:
            for pid in self.children:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(pid, signal.SIGKILL)


def serve() -> int:
    """Preload, then serve requests until stdin closes and every child has exited."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the runner's Ctrl-C: it stops the pieces itself
    for command in COMMANDS:
        _parser(command)  # imports what configure imports (security, credentials, protocol)
    for name in PRELOAD:
        importlib.import_module(name)
    from launch_scripts.commands.titles import set_process_title

    set_process_title("fork-host")
    gc.collect()
    gc.freeze()  # keep the collector off the pages the children share
    host = _Host()
    pending = b""
    open_stdin = True
    while open_stdin or host.children:
        if open_stdin:
            ready, _, _ = select.select([0], [], [], 0.02)
            if ready:
                chunk = os.read(0, 65536)
                if not chunk:
                    open_stdin = False
                pending += chunk
                *lines, pending = pending.split(b"\n")
                for line in lines:
                    if line.strip():
                        request = json.loads(line)
                        if "start" in request:
                            host.start(request)
                        elif "signal" in request:
                            host.signal(request)
        else:
            host.close()
            time.sleep(0.02)
        host.reap()
    return 0


if __name__ == "__main__":
    raise SystemExit(serve())
