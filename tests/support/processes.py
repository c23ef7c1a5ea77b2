"""Child processes for the loopback tests: :class:`Proc` (a child with its output in a file),
``meetmarket(...)`` argv, and :class:`RawPeer` (drives ``raw_peer.py``, a remote-controlled zenoh peer).

The pytest process itself never opens a zenoh session: a process that did must never fork.
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
RAW_PEER = Path(__file__).with_name("raw_peer.py")  # the remote-controlled zenoh peer


def child_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if "PYTHONPATH" in env else "")
    env["PYTHONUNBUFFERED"] = "1"
    return env


class Proc:
    """A child process with its output in a file; stopped (TERM, then KILL) by :meth:`stop`."""

    def __init__(self, name: str, argv: list[str], log_dir: Path, **popen: Any) -> None:
        self.name = name
        self.log_path = log_dir / f"{name}.log"
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        popen.setdefault("stdout", self._log)
        self.process = subprocess.Popen(
            argv, stderr=self._log, env=child_env(), start_new_session=True, cwd=ROOT, **popen
        )

    def log(self) -> str:
        return self.log_path.read_text(encoding="utf-8", errors="replace")

    def log_lines(self) -> list[dict[str, Any]]:
        out = []
        for line in self.log().splitlines():
            with contextlib.suppress(ValueError):
                item = json.loads(line)
                if isinstance(item, dict):
                    out.append(item)
        return out

    def wait(self, timeout: float) -> int:
        return self.process.wait(timeout=timeout)

    def stop(self, grace: float = 3.0) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(timeout=5)
        self._log.close()


def meetmarket(*args: str) -> list[str]:
    return [sys.executable, "-m", "launch_scripts.cli", *args]


class RawPeer:
    """Drives ``raw_peer.py``: tokens, subscriptions and raw puts, samples read back."""

    def __init__(self, proc: Proc, *, expect_refusal: bool = False) -> None:
        self.proc = proc
        self.samples: list[tuple[str, bytes]] = []
        self._events: queue.SimpleQueue[dict[str, Any]] = queue.SimpleQueue()
        self._n = 0
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        first = self._expect(lambda e: e["event"] in ("ready", "refused"), 30)
        self.refused: str | None = first.get("error") if first["event"] == "refused" else None
        """Why the session could not be opened (``None``: it is open)."""
        assert expect_refusal or self.refused is None, f"raw peer could not connect: {self.refused}"

    def _read(self) -> None:
        assert self.proc.process.stdout is not None
        for line in self.proc.process.stdout:
            self._events.put(json.loads(line))

    def _expect(self, match: Callable[[dict[str, Any]], bool], timeout: float) -> dict[str, Any]:
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            assert remaining > 0, f"raw peer: timed out\n{self.proc.log()}"
            try:
                event = self._events.get(timeout=remaining)
            except queue.Empty:
                continue
            if event["event"] == "sample":
                self.samples.append((event["key"], base64.b64decode(event["data"])))
            if match(event):
                return event

    def _command(self, **command: Any) -> None:
        assert self.proc.process.stdin is not None
        n = self._n
        self._n += 1
        self.proc.process.stdin.write((json.dumps(command) + "\n").encode())
        self.proc.process.stdin.flush()
        self._expect(lambda e: e["event"] == "ok" and e["n"] == n, 20)

    def token(self, key: str) -> None:
        self._command(op="token", key=key)

    def subscribe(self, key: str) -> None:
        self._command(op="sub", key=key)

    def drain(self) -> list[tuple[str, bytes]]:
        """Every sample received so far (those not yet read are read now)."""
        while True:
            try:
                event = self._events.get_nowait()
            except queue.Empty:
                return self.samples
            if event["event"] == "sample":
                self.samples.append((event["key"], base64.b64decode(event["data"])))

    def get(self, key: str) -> None:
        """Query ``key``; the replies become samples."""
        self._command(op="get", key=key)

    def put(self, key: str, data: bytes) -> None:
        self._command(op="put", key=key, data=base64.b64encode(data).decode())

    def wait_for_sample(
        self, match: Callable[[str, bytes], bool], timeout: float = 20.0
    ) -> tuple[str, bytes]:
        """The first sample (already seen or arriving within ``timeout``) that ``match``es."""
        for key, data in self.samples:
            if match(key, data):
                return key, data
        event = self._expect(
            lambda e: e["event"] == "sample" and match(e["key"], base64.b64decode(e["data"])),
            timeout,
        )
        return event["key"], base64.b64decode(event["data"])
