"""One rule's run: a real hub, the project's auctioneer, the agent under test, a read-only watcher
and, for some rules, a raw robot the runner drives; then what the watcher recorded.

Everything runs in child processes (the plugin's :class:`~launch_scripts.testing.processes.Proc`,
:func:`~launch_scripts.testing.processes.start_hub` and raw clients): the runner never opens a
zenoh session.  With credentials (the default) the swarm gets a fresh key set, the hub applies
its access control, the watcher is the read-only ``watch`` identity and the raw robot speaks as
``r0``; with ``insecure`` everything is plain on a private unix socket.
"""

from __future__ import annotations

import contextlib
import functools
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from launch_scripts.testing.conformance.template import AgentTemplate
from launch_scripts.testing.handles import AuctioneerHandle
from launch_scripts.testing.processes import Proc, child_env, free_tcp_port, meetmarket_argv, start_hub
from launch_scripts.testing.raw_client import RawPeer, RobotClient
from protocol import keys
from protocol.call_tasks import CallTasks
from protocol.codec import ProtocolError, decode
from protocol.messages import AUCTIONEER_ID, Bid, Bids, CallForBids, Message, Task

if TYPE_CHECKING:
    from launch_scripts.runtime.live import MarketClock
    from launch_scripts.scenario.schema import Scenario
    from launch_scripts.testing.forked import ForkHost

M = TypeVar("M", bound=Message)

WAIT_ROBOTS = 15.0
"""Wall seconds the auctioneer waits for the agents' liveliness tokens (an agent process may take
a few seconds to start on a loaded machine; one that never shows its token is given up on)."""
SIGTERM_GRACE = 5.0
"""Wall seconds an agent has to exit after SIGTERM before it is killed."""


@dataclass(frozen=True, slots=True)
class StageOptions:
    """How every rule runs: ``insecure`` (no credentials), ``time_scale`` (market s per wall s),
    ``timeout`` (wall s a rule's market may take)."""

    insecure: bool = False
    time_scale: float = 10.0
    timeout: float = 60.0


@dataclass(frozen=True, slots=True)
class Seen:
    """One frame the watcher saw: when (Unix s), on which key, who the key says put it, for whom,
    and the message (``None`` if it does not decode)."""

    wall: float
    key: str
    sender: str
    recipient: str
    message: Message | None


@dataclass
class Record:
    """What one rule's run left: every frame and token change the watcher saw, the market clock,
    the auctioneer's results (``None`` if it wrote none), its structured log and exit code, the
    agents' exit codes (``None``: still running when the runner stopped it) and logs, and notes of
    what the rule's script did (:attr:`notes` for people, :attr:`marks` for its check)."""

    swarm: str
    scenario: Scenario
    agents: tuple[str, ...]
    frames: list[Seen] = field(default_factory=list)
    tokens: list[tuple[float, str, bool]] = field(default_factory=list)
    clock: MarketClock | None = None
    results: dict[str, Any] | None = None
    auctioneer_log: list[dict[str, Any]] = field(default_factory=list)
    auctioneer_code: int | None = None
    agent_codes: dict[str, int | None] = field(default_factory=dict)
    agent_logs: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    marks: dict[str, float | None] = field(default_factory=dict)
    """What the rule's script did, by name: Unix times (s), exit codes (``None``: none)."""

    def messages(self, kind: str, *, sender: str | None = None, recipient: str | None = None) -> list[Seen]:
        """The decoded frames of ``kind`` whose key names ``sender`` (and whose ``sender`` field
        agrees) and ``recipient``, in arrival order."""
        return [
            s
            for s in self.frames
            if s.message is not None
            and s.message.kind == kind
            and (sender is None or (s.sender == sender and s.message.sender == sender))
            and (recipient is None or s.recipient == recipient)
        ]

    def of(
        self, cls: type[M], *, sender: str | None = None, recipient: str | None = None
    ) -> list[tuple[Seen, M]]:
        """Like :meth:`messages`, typed: ``(seen, message)`` pairs of message class ``cls``."""
        kind = str(cls.model_fields["kind"].default)
        found = self.messages(kind, sender=sender, recipient=recipient)
        return [(s, s.message) for s in found if isinstance(s.message, cls)]

    def sent_by(self, robot: str, cls: type[M]) -> list[tuple[Seen, M]]:
        """What robot ``robot`` sent of class ``cls`` (on its own keys, in its own name)."""
        return self.of(cls, sender=robot)

    def bids_by(self, robot: str) -> list[tuple[Seen, Bids, Bid]]:
        """Every bid robot ``robot`` sent, with the ``Bids`` frame that carried it."""
        return [(seen, frame, bid) for seen, frame in self.sent_by(robot, Bids) for bid in frame.bids]

    def sent_to(self, robot: str | None, cls: type[M]) -> list[tuple[Seen, M]]:
        """What the auctioneer sent of class ``cls`` to ``robot``'s inbox (``None``: anywhere)."""
        return self.of(cls, sender=AUCTIONEER_ID, recipient=robot)

    def call_tasks(self) -> dict[str, tuple[Task, ...]]:
        """Every task of each call for bids the auctioneer sent, by auction id: a call that
        carries only the changes since an earlier one (``CallForBids.since``) resolved from it
        (a call whose earlier one was never seen is left out)."""
        memory = CallTasks()
        found: dict[str, tuple[Task, ...]] = {}
        for _, cfb in self.sent_to(None, CallForBids):
            tasks = memory.tasks_of(cfb)
            if tasks is not None:
                found.setdefault(cfb.auction_id, tasks)
        return found

    def from_robot(self, robot: str, kind: str) -> list[Seen]:
        """What robot ``robot`` sent of ``kind`` (on its own keys, in its own name)."""
        return self.messages(kind, sender=robot)

    def from_auctioneer(self, kind: str, robot: str | None = None) -> list[Seen]:
        """What the auctioneer sent of ``kind`` (to ``robot``'s inbox, or anywhere)."""
        return self.messages(kind, sender=AUCTIONEER_ID, recipient=robot)

    def refusals(self, sender: str) -> list[dict[str, Any]]:
        """The auctioneer's ``refused`` log lines about frames from ``sender``."""
        return [
            line
            for line in self.auctioneer_log
            if line.get("event") in ("refused", "refused_on_arrival") and line.get("sender") == sender
        ]

    def log_events(self, event: str) -> list[dict[str, Any]]:
        """The auctioneer's log lines of ``event``."""
        return [line for line in self.auctioneer_log if line.get("event") == event]

    def market(self, wall: float) -> float | None:
        """Market time (s) of Unix time ``wall``, if the clock was seen."""
        return None if self.clock is None else self.clock.market_time(wall)

    def token_changes(self, key: str) -> list[tuple[float, bool]]:
        return [(t, up) for t, k, up in self.tokens if k == key]


class Stage:
    """The processes of one rule, in ``directory``; a context manager that stops them all.

    Order: :meth:`start` (keys, hub, watcher, raw robots), then :meth:`start_auctioneer` and
    :meth:`start_agents`; the rule's script acts meanwhile; :meth:`finish` waits for the market
    and stops the agents; :meth:`record` is what was seen.
    """

    def __init__(
        self,
        directory: Path,
        scenario_text: str,
        template: AgentTemplate,
        options: StageOptions,
        *,
        raw_robots: tuple[str, ...] = (),
        agent_flags: tuple[str, ...] = (),
        host: ForkHost | None = None,
    ) -> None:
        from launch_scripts.scenario.schema import load_scenario

        self.directory = directory
        self.host = host
        self.options = options
        self.template = template
        self.agent_flags = agent_flags
        self.scenario_path = directory / "scenario.toml"
        self.scenario_path.write_text(scenario_text, encoding="utf-8")
        self.scenario = load_scenario(self.scenario_path)
        self.swarm = self.scenario.name
        self.raw_ids = raw_robots
        self.agent_ids = tuple(r for r in self.scenario.robot_ids if r not in raw_robots)
        self.key_dir: Path | None = None
        self.endpoint = ""
        self._procs: list[Proc] = []
        self.watcher: RawPeer | None = None
        self.raw: dict[str, RobotClient] = {}
        self.auctioneer: AuctioneerHandle | None = None
        self.auctioneers: list[AuctioneerHandle] = []
        self.agents: dict[str, Proc] = {}
        self._exits: dict[str, int | None] = {}
        self.notes: list[str] = []
        self.marks: dict[str, float | None] = {}

    # ---------------------------------------------------------------- processes

    def _proc(self, name: str, argv: list[str], *, forked: bool = False, **popen: Any) -> Proc:
        """Start ``argv`` as ``name``; ``forked``: from :attr:`host`, if any (the runner's own
        hub and auctioneer, never the agent under test nor a raw peer)."""
        proc = Proc(name, argv, self.directory, host=self.host if forked else None, **popen)
        self._procs.append(proc)
        return proc

    def _peer(self, name: str, identity: str) -> RawPeer:
        where = ["--config", str(self.key_dir / f"{identity}.json5")] if self.key_dir else [self.endpoint]
        proc = self._proc(
            name,
            [sys.executable, "-m", "launch_scripts.runtime.raw_peer", *where],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
        )
        return RawPeer(proc)

    def start(self) -> None:
        """Credentials (unless insecure), the hub, the watcher and the raw robots."""
        if not self.options.insecure:
            from launch_scripts.runtime.credentials import write_swarm_keys

            self.key_dir = self.directory / "keys"
            write_swarm_keys(
                self.key_dir, self.swarm, self.scenario.robot_ids, f"tls/127.0.0.1:{free_tcp_port()}"
            )
        self.endpoint = start_hub(
            self.directory, lambda name, argv: self._proc(name, argv, forked=True), keys=self.key_dir
        )
        from launch_scripts.runtime.credentials import WATCH_ID

        self.watcher = self._peer("watch", WATCH_ID)
        self.watcher.subscribe(keys.swarm_pattern(self.swarm))
        self.watcher.watch(keys.swarm_pattern(self.swarm))
        for robot in self.raw_ids:
            self.raw[robot] = RobotClient(self._peer(f"raw-{robot}", robot), self.swarm, robot)

    def start_auctioneer(self, *extra: str) -> AuctioneerHandle:
        """The project's auctioneer on the rule's scenario (another one, if one ran before: a
        restart), with ``extra`` flags; the latest is :attr:`auctioneer`."""
        where = (
            ["--keys", str(self.key_dir)]
            if self.key_dir
            else ["--insecure", "--mode", "client", "--connect", self.endpoint]
        )
        n = len(self.auctioneers) + 1
        name = "auctioneer" if n == 1 else f"auctioneer-{n}"
        out = self.directory / f"{name}.json"
        argv = meetmarket_argv(
            "auctioneer",
            "--scenario",
            str(self.scenario_path),
            *where,
            "--out",
            str(out),
            "--log-level",
            "debug",
            "--time-scale",
            f"{self.options.time_scale:g}",
            "--wait-robots",
            f"{WAIT_ROBOTS:g}",
            *extra,
        )
        self.auctioneer = AuctioneerHandle(self._proc(name, argv, forked=True), out, self.swarm)
        self.auctioneers.append(self.auctioneer)
        return self.auctioneer

    def auctioneer_state_flags(self) -> tuple[str, ...]:
        """The flags that make an auctioneer keep its market in this stage's state file (what a
        restarted one resumes from); none if this auctioneer has no ``--state``."""
        if not auctioneer_keeps_state():
            return ()
        return ("--state", str(self.directory / "auctioneer-state.sqlite"))

    def kill_auctioneer(self) -> None:
        """kill -9 the running auctioneer (no goodbye: its token goes when its socket closes)."""
        if self.auctioneer is not None and self.auctioneer.proc.process.poll() is None:
            self.auctioneer.proc.process.kill()
            self.auctioneer.proc.process.wait(timeout=10)

    def start_agents(self) -> None:
        """One agent process per robot of the scenario the runner does not drive."""
        for robot in self.agent_ids:
            self.start_agent(robot)

    def start_agent(self, robot: str, name: str | None = None) -> Proc:
        values = {
            "id": robot,
            "connect": self.endpoint,
            "scenario": str(self.scenario_path),
            "keys": str(self.key_dir) if self.key_dir else "",
        }
        argv = [*self.template.argv(values), *self.agent_flags]
        try:
            proc = self._proc(name or f"agent-{robot}", argv)
        except OSError as error:
            raise StageError(f"the agent command for {robot} could not start: {error}") from None
        self.agents[robot] = proc
        return proc

    def terminate_agent(self, robot: str, grace: float = SIGTERM_GRACE) -> int | None:
        """SIGTERM robot ``robot``'s agent; its exit code, or ``None`` if it was still running
        ``grace`` seconds later (it is killed then)."""
        proc = self.agents[robot]
        if proc.process.poll() is None:
            proc.process.send_signal(signal.SIGTERM)
        try:
            code: int | None = proc.process.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            code = None
            proc.stop(grace=0.1)
        self._exits[robot] = code
        return code

    # ---------------------------------------------------------------- waiting

    def wait_until(self, condition: Callable[[Record], bool], timeout: float) -> bool:
        """Wait at most ``timeout`` wall s until ``condition(self.record())`` holds."""
        deadline = time.monotonic() + timeout
        while True:
            if condition(self.record()):
                return True
            if time.monotonic() > deadline or self.market_over():
                return condition(self.record())
            time.sleep(0.05)

    def market_over(self) -> bool:
        return self.auctioneer is not None and self.auctioneer.proc.process.poll() is not None

    def finish(self) -> None:
        """Wait for the auctioneer to end its market (at most ``options.timeout`` s), then stop
        the agents that still run (SIGTERM, as anyone would)."""
        if self.auctioneer is not None:
            try:
                self.auctioneer.wait(self.options.timeout)
            except subprocess.TimeoutExpired:
                self.notes.append(f"the auctioneer did not finish its market in {self.options.timeout:g} s")
        for robot in self.agents:
            if robot not in self._exits:
                proc = self.agents[robot].process
                self._exits[robot] = proc.poll() if proc.poll() is not None else self.terminate_agent(robot)

    def record(self) -> Record:
        """What the watcher saw so far, and the processes' results and logs."""
        from launch_scripts.runtime.live import MarketClock

        rec = Record(
            self.swarm, self.scenario, self.agent_ids, notes=list(self.notes), marks=dict(self.marks)
        )
        if self.watcher is not None:
            self.watcher.poll()
            clock_key = keys.clock_key(self.swarm)
            for (key, data), wall in zip(self.watcher.samples, self.watcher.sample_times, strict=True):
                if key == clock_key:
                    with contextlib.suppress(ValueError):
                        rec.clock = rec.clock or MarketClock.from_bytes(data, self.swarm)
                    continue
                try:
                    route = keys.route_of(self.swarm, key)
                except ProtocolError:
                    continue
                try:
                    message: Message | None = decode(data)
                except ProtocolError:
                    message = None
                rec.frames.append(Seen(wall, key, route.sender, route.recipient, message))
            rec.tokens = list(self.watcher.tokens)
        for handle in self.auctioneers:  # every incarnation's log, in order
            rec.auctioneer_log += handle.log_lines()
        if self.auctioneer is not None:
            rec.auctioneer_code = self.auctioneer.proc.process.poll()
            if rec.auctioneer_code == 0 and self.auctioneer.out.exists():
                import json

                with contextlib.suppress(ValueError):
                    rec.results = json.loads(self.auctioneer.out.read_text(encoding="utf-8"))
        for robot, proc in self.agents.items():
            rec.agent_codes[robot] = self._exits.get(robot, proc.process.poll())
            rec.agent_logs[robot] = _tail(proc.log())
        return rec

    # ---------------------------------------------------------------- context

    def __enter__(self) -> Stage:
        return self

    def __exit__(self, *_: object) -> None:
        for proc in reversed(self._procs):
            with contextlib.suppress(Exception):
                proc.stop(grace=2.0)


@functools.cache
def auctioneer_keeps_state() -> bool:
    """Whether ``meetmarket auctioneer`` takes ``--state FILE`` (a durable ledger it resumes from)."""
    done = subprocess.run(
        [*meetmarket_argv("auctioneer", "--help")],
        capture_output=True,
        text=True,
        env=child_env(),
        check=False,
    )
    return "--state" in done.stdout


class StageError(RuntimeError):
    """A rule's run could not be set up (the hub, the watcher, the agent command); one line."""


def _tail(text: str, lines: int = 12) -> str:
    return "\n".join(text.splitlines()[-lines:])


@contextlib.contextmanager
def stage(
    directory: Path,
    scenario_text: str,
    template: AgentTemplate,
    options: StageOptions,
    **kw: Any,
) -> Iterator[Stage]:
    """A started :class:`Stage` (hub, watcher, raw robots up), stopped on exit."""
    with Stage(directory, scenario_text, template, options, **kw) as s:
        s.start()
        yield s
