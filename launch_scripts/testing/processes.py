"""Child processes for loopback tests: :class:`Proc` (a child with its output in a file), the
``meetmarket`` argv, scenario arguments and a hub on a private unix socket."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import launch_scripts

# re-exported: the plugin's users and the conformance stage take it from here
from launch_scripts.swarm.launcher import free_tcp_port as free_tcp_port
from launch_scripts.swarm.launcher import meetmarket_argv as meetmarket_argv
from launch_scripts.swarm.launcher import wait_for_hub_ready

if TYPE_CHECKING:
    from launch_scripts.testing.forked import ForkedProcess, ForkHost

PACKAGE_ROOT = Path(launch_scripts.__file__).resolve().parents[1]
"""The directory holding the ``launch_scripts`` package (put on the children's ``PYTHONPATH``)."""

Scenario = str | Path | None
"""A scenario for a fixture: a TOML file, TOML text, a bundled name, or ``None`` (the default)."""


def child_env() -> dict[str, str]:
    """The environment of every child: this package importable, output unbuffered."""
    env = dict(os.environ)
    path = env.get("PYTHONPATH")
    env["PYTHONPATH"] = str(PACKAGE_ROOT) + (os.pathsep + path if path else "")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def python_json(code: str, timeout: float = 300.0) -> Any:
    """Run ``code`` in a fresh interpreter (this package importable) and parse the last line it
    prints as JSON; a failed child fails with its stderr."""
    done = subprocess.run(
        [sys.executable, "-c", code],
        cwd=PACKAGE_ROOT,
        env=child_env(),
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def options_argv(options: dict[str, Any]) -> list[str]:
    """Command-line flags from keyword options: ``time_scale=1`` -> ``--time-scale=1``,
    ``no_progress=True`` -> ``--no-progress`` (``False``/``None`` leave the flag out), a list
    repeats the flag.  A value goes in the same word (``--swarm=-s``), so one that starts with
    "-" is not taken for an option."""
    argv: list[str] = []
    for name, value in options.items():
        flag = "--" + name.replace("_", "-")
        if value is None or value is False:
            continue
        if value is True:
            argv.append(flag)
        elif isinstance(value, list | tuple):
            argv += [f"{flag}={item}" for item in value]
        else:
            argv.append(f"{flag}={value}")
    return argv


def scenario_argument(scenario: Scenario, directory: Path) -> str | None:
    """What to pass as the scenario on a command line: TOML text (it has a newline) is written to
    ``directory/scenario.toml`` first; a file or bundled name is passed as it is."""
    if scenario is None:
        return None
    if isinstance(scenario, str) and "\n" in scenario:
        path = directory / "scenario.toml"
        path.write_text(scenario, encoding="utf-8")
        return str(path)
    return str(scenario)


class Proc:
    """A child process with its output (stdout and stderr) in ``log_dir/<name>.log``; stopped
    (TERM, then KILL after ``grace`` seconds) by :meth:`stop`.

    With a ``host`` (:class:`~launch_scripts.testing.forked.ForkHost`) a ``meetmarket hub`` or
    ``meetmarket auctioneer`` argv is forked from it instead of started from scratch (the same
    code run, without its seconds of imports); any other argv is started as usual.
    """

    def __init__(
        self, name: str, argv: list[str], log_dir: Path, *, host: ForkHost | None = None, **popen: Any
    ) -> None:
        from launch_scripts.testing.forked import forkable

        self.name = name
        self.log_path = log_dir / f"{name}.log"
        self._log: IO[bytes] | None = None
        command = forkable(argv) if host is not None and not popen else None
        if host is not None and command is not None:
            self.log_path.write_bytes(b"")  # there before the child opens it: readers poll it at once
            self.process: subprocess.Popen[bytes] | ForkedProcess = host.start(
                command, log_dir, self.log_path
            )
            return
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        popen.setdefault("stdout", self._log)
        popen.setdefault("cwd", log_dir)
        self.process = subprocess.Popen(
            argv, stderr=self._log, env=child_env(), start_new_session=True, **popen
        )

    @property
    def popen(self) -> subprocess.Popen[bytes]:
        """The process as ``subprocess`` started it (one with pipes is never forked)."""
        assert isinstance(self.process, subprocess.Popen), f"{self.name} was forked, it has no pipes"
        return self.process

    def log(self) -> str:
        """Everything the process wrote so far."""
        return self.log_path.read_text(encoding="utf-8", errors="replace")

    def log_lines(self) -> list[dict[str, Any]]:
        """The JSON objects among its output lines (the structured log)."""
        out = []
        for line in self.log().splitlines():
            with contextlib.suppress(ValueError):
                item = json.loads(line)
                if isinstance(item, dict):
                    out.append(item)
        return out

    def kill(self) -> None:
        """``kill -9`` it (no chance to clean up: what a crash leaves is what a restart finds)."""
        self.process.kill()
        self.process.wait(timeout=10)

    def wait(self, timeout: float) -> int:
        """Its exit code, waiting at most ``timeout`` seconds (else ``subprocess.TimeoutExpired``)."""
        return self.process.wait(timeout=timeout)

    def stop(self, grace: float = 3.0) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                if isinstance(self.process, subprocess.Popen):
                    with contextlib.suppress(ProcessLookupError):
                        os.killpg(self.process.pid, signal.SIGKILL)
                else:
                    self.process.send_signal(signal.SIGKILL, group=True)
                self.process.wait(timeout=5)
        if self._log is not None:
            self._log.close()


def start_hub(directory: Path, start: Any, timeout: float = 20.0, *, keys: Path | None = None) -> str:
    """Start a ``meetmarket hub`` with ``start(name, argv)``; its endpoint, once that hub says it
    is ready (its session is open, so its listener is bound).

    Not "once something accepts connections there": the TCP port comes from
    :func:`free_tcp_port` before the hub binds it, and a port taken in between (by another test's
    hub, say) is reachable while this hub exits with "Address already in use"; its clients then
    talked TLS to a stranger's hub and failed with "Timeout!".

    Without ``keys``: ``--insecure`` on ``directory/hub.sock`` (a raw client has no credentials,
    and a private unix socket is reachable only by this user).  With ``keys`` (a folder from
    ``meetmarket keys``): ``--keys``, listening with TLS where those keys say, applying their
    access control.
    """
    from launch_scripts.runtime.credentials import read_key_set

    if keys is None:
        endpoint = f"unixsock-stream/{directory / 'hub.sock'}"
        argv = meetmarket_argv("hub", "--insecure", "--listen", endpoint)
    else:
        endpoint = read_key_set(keys).hub
        argv = meetmarket_argv("hub", "--keys", str(keys))
    proc: Proc = start("hub", argv)
    wait_for_hub_ready(proc.log, proc.process.poll, timeout)
    return endpoint
