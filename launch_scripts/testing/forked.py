"""The runner's side of :mod:`launch_scripts.commands.fork_host`: :class:`ForkHost` starts the
host, :meth:`ForkHost.start` forks a ``meetmarket hub`` / ``meetmarket auctioneer`` from it, and
:class:`ForkedProcess` is that piece as the runner sees it, with the part of ``subprocess.Popen``
the stages use (``pid``, ``poll``, ``wait``, ``send_signal``, ``terminate``, ``kill``).

The pieces are children of the host, not of the runner: their exits come from the host's replies,
and every signal goes through the host, which signals a piece only while it has not reaped it (a
reaped piece's pid may already be someone else's).  Safe to share between threads (the runner
runs rules side by side).
"""

from __future__ import annotations

import contextlib
import json
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import IO, Any

from launch_scripts.testing.processes import child_env, meetmarket_argv

FORKED_COMMANDS = ("hub", "auctioneer")
"""The ``meetmarket`` commands the host forks (its ``COMMANDS``)."""
START_TIMEOUT = 60.0
"""Wall seconds to wait for the host's answer to a start (it forks at once; a loaded machine)."""


def forkable(argv: list[str]) -> list[str] | None:
    """The ``meetmarket`` arguments of ``argv`` if it is ``meetmarket hub ...`` or ``meetmarket
    auctioneer ...`` as :func:`~launch_scripts.testing.processes.meetmarket_argv` builds it, else
    ``None`` (started as a process of its own)."""
    prefix = meetmarket_argv("")[:-1]
    rest = argv[len(prefix) :]
    if argv[: len(prefix)] == prefix and rest and rest[0] in FORKED_COMMANDS:
        return rest
    return None


class ForkHostError(RuntimeError):
    """The host could not start a piece, or is gone; one line."""


class ForkHost:
    """A running fork host; a context manager that closes it (its pieces get SIGTERM)."""

    def __init__(self) -> None:
        self._process = subprocess.Popen(
            [sys.executable, "-m", "launch_scripts.commands.fork_host"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=child_env(),
            start_new_session=True,
        )
        assert self._process.stdin is not None and self._process.stdout is not None
        self._stdin: IO[bytes] = self._process.stdin
        self._changed = threading.Condition()
        self._next = 0
        self._pids: dict[int, int] = {}
        self._errors: dict[int, str] = {}
        self._codes: dict[int, int] = {}
        self._gone = False
        self._reader = threading.Thread(target=self._read, args=(self._process.stdout,), daemon=True)
        self._reader.start()

    def _read(self, stdout: IO[bytes]) -> None:
        for line in stdout:
            reply = json.loads(line)
            with self._changed:
                if "started" in reply:
                    number = int(reply["started"])
                    if "pid" in reply:
                        self._pids[number] = int(reply["pid"])
                    else:
                        self._errors[number] = str(reply.get("error", "the fork host refused"))
                elif "exited" in reply:
                    self._codes[int(reply["exited"])] = int(reply["code"])
                self._changed.notify_all()
        with self._changed:
            self._gone = True
            self._changed.notify_all()

    def _send(self, request: dict[str, Any]) -> None:
        try:
            self._stdin.write((json.dumps(request) + "\n").encode())
            self._stdin.flush()
        except (BrokenPipeError, ValueError):
            raise ForkHostError("the fork host is gone") from None

    def start(self, argv: list[str], cwd: Path, log: Path) -> ForkedProcess:
        """Fork ``meetmarket ARGV`` (``argv[0]`` one of :data:`FORKED_COMMANDS`) in ``cwd``, its
        stdout and stderr in ``log``."""
        with self._changed:
            number = self._next
            self._next += 1
            self._send({"start": number, "argv": argv, "cwd": str(cwd), "log": str(log)})
            answered = self._changed.wait_for(
                lambda: number in self._pids or number in self._errors or self._gone, START_TIMEOUT
            )
            if number in self._errors:
                raise ForkHostError(f"meetmarket {argv[0]} could not be forked: {self._errors[number]}")
            if not answered or number not in self._pids:
                raise ForkHostError(f"the fork host did not start meetmarket {argv[0]}")
            return ForkedProcess(self, number, self._pids[number], argv)

    def signal(self, number: int, signum: int, *, group: bool = False) -> None:
        self._send({"signal": number, "number": signum, "group": group})

    @property
    def pid(self) -> int:
        """The host process's own pid."""
        return self._process.pid

    def code(self, number: int) -> int | None:
        with self._changed:
            return self._codes.get(number)

    def wait(self, number: int, timeout: float | None) -> int | None:
        """Piece ``number``'s exit code, or ``None`` if it is still running after ``timeout`` s.

        Raises :class:`ForkHostError` if the host went away without reporting it: that piece's
        exit will never be known, which waiting longer cannot change."""
        with self._changed:
            self._changed.wait_for(lambda: number in self._codes or self._gone, timeout)
            if number not in self._codes and self._gone:
                raise ForkHostError("the fork host is gone before reporting how its piece ended")
            return self._codes.get(number)

    def close(self) -> None:
        """Close the host's stdin (it stops its pieces, then exits) and wait for it."""
        with contextlib.suppress(BrokenPipeError):
            self._stdin.close()
        try:
            self._process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait(timeout=10)
        self._reader.join(timeout=10)

    def __enter__(self) -> ForkHost:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


class ForkedProcess:
    """A piece forked by a :class:`ForkHost`, seen like a ``subprocess.Popen``."""

    def __init__(self, host: ForkHost, number: int, pid: int, argv: list[str]) -> None:
        self._host = host
        self._number = number
        self.pid = pid
        self.args = argv
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            self.returncode = self._host.code(self._number)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if self.returncode is None:
            self.returncode = self._host.wait(self._number, timeout)
        if self.returncode is None:
            raise subprocess.TimeoutExpired(self.args, timeout or 0.0)
        return self.returncode

    def send_signal(self, signum: int, *, group: bool = False) -> None:
        if self.poll() is None:
            self._host.signal(self._number, signum, group=group)

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)
