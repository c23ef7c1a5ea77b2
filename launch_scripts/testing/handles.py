"""What ``start_auctioneer`` and ``start_swarm`` return: a running ``meetmarket`` process, its log
and, once it exited, its results."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from launch_scripts.testing.processes import Proc


@dataclass
class ProcessHandle:
    """A ``meetmarket`` child: :attr:`proc` (a :class:`~launch_scripts.testing.processes.Proc`),
    the results file it writes (:attr:`out`), the swarm id."""

    proc: Proc
    out: Path
    swarm: str

    def wait(self, timeout: float = 120.0) -> int:
        """Its exit code, waiting at most ``timeout`` seconds."""
        return self.proc.wait(timeout)

    def stop(self) -> None:
        """SIGTERM (then SIGKILL after a grace period); fixtures do this at the end of a test."""
        self.proc.stop()

    def results(self, timeout: float = 120.0) -> dict[str, Any]:
        """The results JSON (``docs/CONTRACTS.md``), after waiting for the process to exit; an
        ``AssertionError`` with its log if it failed or wrote none."""
        code = self.wait(timeout)
        assert code == 0 and self.out.exists(), f"{self.proc.name} exited with {code}:\n{self.proc.log()}"
        data: dict[str, Any] = json.loads(self.out.read_text(encoding="utf-8"))
        return data

    def log(self) -> str:
        """Everything it wrote (stdout and stderr)."""
        return self.proc.log()

    def log_lines(self) -> list[dict[str, Any]]:
        """Its structured log: the JSON objects among its output lines."""
        return self.proc.log_lines()


class AuctioneerHandle(ProcessHandle):
    """A ``meetmarket auctioneer`` process."""

    def refusals(self) -> list[dict[str, Any]]:
        """Its ``refused`` log lines so far (``reason``, ``kind``, ``sender``, ``detail``...)."""
        return [line for line in self.log_lines() if line.get("event") == "refused"]


@dataclass
class SwarmHandle(ProcessHandle):
    """A ``meetmarket run`` process (hub, auctioneer and robots), its per-process logs in
    :attr:`log_dir`."""

    log_dir: Path = Path()

    def process_log(self, name: str) -> str:
        """The log of one process of the swarm (``"auctioneer"``, ``"hub"``, a robot id)."""
        return (self.log_dir / f"{name}.log").read_text(encoding="utf-8", errors="replace")
