"""``meetmarket run``: a whole live swarm on this machine — hub, auctioneer and one process per robot.

What :func:`run_swarm` does, in order:

1. copies the scenario file into a private run directory (every child reads that copy and is
   given the same ``--robots N``);
2. makes the run's credentials (a fresh set in the run directory, unless ``keys`` names one) and
   starts the hub: ``meetmarket hub --keys``, a zenoh router in its own Python process, listening
   with TLS on a free loopback port (or ``hub_listen``) and applying the swarm's access control;
   with ``insecure``, no credentials and a unix socket in the run directory instead;
3. connects its own client session to the hub to watch the swarm (every message, every
   liveliness token, the market clock): the live progress, the kill schedule and the run report
   come from what it sees;
4. starts one ``meetmarket agent`` process per robot and one ``meetmarket auctioneer`` process,
   all zenoh clients of the hub, in their own process group, each told our pid so it exits if we
   vanish (``kill -9`` of the launcher included);
5. kills robots with ``kill -9`` as scheduled (``[[robots]] fail_at`` in the scenario, or
   ``--kill ROBOT@T``), like the simulator's simulated deaths, and the auctioneer
   (``--kill auctioneer@T``);
6. gives the auctioneer a ledger in its private folder (``--state``), and restarts it from that
   ledger when it dies before the market is over (it resumes the same run; at most
   :data:`AUCTIONEER_RESTARTS` times), saying so in the progress output;
7. waits for the auctioneer to finish (every task done, failed or cancelled) and reads the
   results JSON it wrote, adds a ``live`` section (kills, losses, re-awards, message counts,
   announce-to-award latencies) and returns it;
8. always, also on Ctrl-C, SIGTERM, SIGHUP or an error: SIGTERM to every child still running,
   SIGKILL after a grace period, sessions closed, the run's fresh keys removed (a failed run
   keeps its logs and ledger to read; a finished one leaves nothing behind).

Processes are started with ``subprocess`` (fork + exec), never a bare fork: a process that ever
opened a zenoh session hangs in a forked child (measured with zenoh 1.x).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import queue
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from launch_scripts.drive.signals import stop_on_signals
from launch_scripts.runtime.clock_hold import DEFAULT_LIMIT as DEFAULT_HOLD_LIMIT
from protocol.call_tasks import CallTasks
from protocol.tasks.push import PushSpec

if TYPE_CHECKING:
    from launch_scripts.scenario.schema import Scenario

GRACE_SECONDS = 3.0
"""How long a child has to exit after SIGTERM before it gets SIGKILL."""
ROBOT_HOST = "robot-host"
AUCTIONEER = "auctioneer"
AUCTIONEER_RESTARTS = 3
"""How many times a dead auctioneer is restarted from its ledger before the run is given up."""
EXIT_FENCED = 4
"""An auctioneer's exit code when it refused or stood down for another (runtime.live)."""
ANY_ROBOT = "*"
"""In a kill spec: whichever robot is mid-task first (``--kill '*@start'``)."""
MAX_RESTARTS = 5
"""Restarts of one piece in one run before ``meetmarket run`` gives up on it."""
ROBOT_PROCESSES = ("zygote", "spawn")
"""How robot processes start: forked by the robot host after it loaded everything once
(``zygote``), or each its own ``meetmarket agent`` subprocess (``spawn``)."""


# --------------------------------------------------------------------------- options and kills


@dataclass(frozen=True, slots=True)
class Kill:
    """``kill -9`` robot ``robot`` at market time ``at`` (s), or (``at is None``) as soon as it
    is mid-task: it reported a task started and not yet done.  With ``hang`` the robot is
    stopped (SIGSTOP) instead: its socket stays open, so only its zenoh lease (~1 s) gives it
    away."""

    robot: str
    at: float | None
    hang: bool = False
    resume_after: float | None = None
    """For a hang: wall seconds after which the robot gets SIGCONT (``None``: never)."""

    @classmethod
    def parse(cls, text: str, *, hang: bool = False) -> Kill:
        """``"r2@12.5"`` (market seconds) or ``"r2@start"``, for a hang optionally ``+W``
        (resume after W wall seconds: ``"r2@12.5+3"``); ``ValueError`` naming the text."""
        flag = "--hang" if hang else "--kill"
        robot, sep, when = text.partition("@")
        if not sep or not robot:
            raise ValueError(f"{flag} {text!r}: expected ROBOT@SECONDS or ROBOT@start")
        resume_after = None
        if hang and "+" in when:
            when, _, wait = when.partition("+")
            try:
                resume_after = float(wait)
            except ValueError:
                raise ValueError(f"{flag} {text!r}: {wait!r} is not a number of seconds") from None
            if not (resume_after > 0 and math.isfinite(resume_after)):
                raise ValueError(f"{flag} {text!r}: the time before resuming must be > 0 s")
        if when == "start":
            return cls(robot, None, hang, resume_after)
        try:
            at = float(when)
        except ValueError:
            raise ValueError(f"{flag} {text!r}: {when!r} is not a number of seconds") from None
        if not (at >= 0 and math.isfinite(at)):
            raise ValueError(f"{flag} {text!r}: the time must be >= 0 s")
        return cls(robot, at, hang, resume_after)


@dataclass(frozen=True, kw_only=True)
class SwarmOptions:
    """What ``meetmarket run`` was asked to do."""

    scenario_path: Path
    robots: int | None = None
    time_scale: float = 10.0
    swarm: str | None = None
    kills: tuple[Kill, ...] = ()
    hub_listen: tuple[str, ...] = ()
    """Endpoints for the hub (default: a unix socket in the run directory)."""
    zenoh_config: Path | None = None
    lease_ms: int = 1000
    log_dir: Path | None = None
    """Keep the processes' logs here (default: a temporary directory, kept only on failure)."""
    timeout: float | None = None
    """Wall seconds before the run is abandoned (default: generous, from the scenario)."""
    wait_robots: float = 60.0
    robot_processes: str = "zygote"
    """``zygote`` or ``spawn`` (see :data:`ROBOT_PROCESSES`)."""
    progress: bool = True
    log_level: str = "info"
    keys: Path | None = None
    """The swarm's credentials (``meetmarket keys``); default: a fresh set in the run directory."""
    insecure: bool = False
    """No credentials at all: plain links on a unix socket, no access control on the hub."""
    free_clock: bool = False
    """Let the market clock run while the market deliberates (default: it holds)."""
    hold_limit: float = DEFAULT_HOLD_LIMIT
    """Wall seconds a round may hold the market clock without hearing from any robot."""
    faults: str | None = None
    """``--faults`` for every piece (:mod:`launch_scripts.drive.faults`): each injects them into
    what it sends, and all run receipted delivery."""


# --------------------------------------------------------------------------- child processes


@dataclass
class Child:
    """A process we started: a ``subprocess`` child, or a robot forked by the robot host (whose
    pid and exit code the host reports)."""

    name: str
    argv: list[str]
    log_path: Path
    process: subprocess.Popen[bytes] | None = None
    killed_at: float | None = None
    """Unix time of our ``kill -9`` or SIGSTOP (a scheduled failure), if any."""
    hung: bool = False
    """Stopped with SIGSTOP rather than killed."""
    host: Child | None = None
    """For a forked robot: the robot host that forked it."""
    forked_pid: int | None = None
    forked_exit: int | None = None
    restarts: int = 0
    """How many times :meth:`Supervisor.restart` started it again."""

    @property
    def pid(self) -> int:
        if self.process is not None:
            return self.process.pid
        assert self.forked_pid is not None, f"{self.name} has no pid yet"
        return self.forked_pid

    def running(self) -> bool:
        if self.process is not None:
            return self.process.poll() is None
        if self.host is None or self.forked_exit is not None:
            return False
        if self.forked_pid is None:
            return self.host.running()  # not forked yet
        if self.host.running():
            return True
        try:  # the host is gone without a report: is the robot still there?
            os.kill(self.forked_pid, 0)
        except ProcessLookupError:
            return False
        return True

    def returncode(self) -> int | None:
        if self.process is not None:
            return self.process.poll()
        return self.forked_exit

    def signal(self, sig: int) -> None:
        with contextlib.suppress(ProcessLookupError, AssertionError):
            if self.process is not None:
                self.process.send_signal(sig)
            elif self.forked_pid is not None:
                os.kill(self.forked_pid, sig)

    def log_text(self) -> str:
        """Everything it wrote so far ("" before its log exists)."""
        try:
            return self.log_path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            return ""

    def log_tail(self, lines: int = 15) -> str:
        return _tail(self.log_text(), lines)


class Supervisor:
    """Starts children in their own session and makes sure none outlives :meth:`shutdown`."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.children: dict[str, Child] = {}
        self._readers: list[threading.Thread] = []
        self._pids_lock = threading.Lock()

    def write_pids(self) -> None:
        """``pids.json`` in the log folder: ``{"launcher": pid, "hub": pid, "r1": pid, ...}`` for
        every child whose pid is known (rewritten as forked robots report theirs)."""
        with self._pids_lock:
            pids = {"launcher": os.getpid()}
            for name, child in list(self.children.items()):
                if child.process is not None or child.forked_pid is not None:
                    pids[name] = child.pid
            partial = self.log_dir / ".pids.json.partial"
            partial.write_text(json.dumps(pids, indent=1) + "\n", encoding="utf-8")
            os.replace(partial, self.log_dir / "pids.json")

    def start(self, name: str, argv: list[str], *, append: bool = False) -> Child:
        log_path = self.log_dir / f"{name}.log"
        child = Child(name, argv, log_path)
        with open(log_path, "ab" if append else "wb") as log:
            # start_new_session: the terminal's Ctrl-C reaches only us; we stop the children in
            # order.  fork + exec (subprocess), never a bare fork: zenoh forbids it.
            child.process = subprocess.Popen(
                argv,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                close_fds=True,
                env=_child_env(),
            )
        self.children[name] = child
        self.write_pids()
        return child

    def restart(self, name: str) -> Child:
        """Start the dead child ``name`` again with the same command line (same address, same
        credentials, its log continued); the new :class:`Child` replaces it."""
        old = self.children[name]
        if old.running() or old.process is None:
            raise RuntimeError(f"{name} is running, or not a child of ours: it cannot be restarted")
        with contextlib.suppress(subprocess.TimeoutExpired):
            old.process.wait(timeout=1)
        child = self.start(name, old.argv, append=True)
        child.restarts = old.restarts + 1
        return child

    def start_host(self, name: str, argv: list[str], robots: Sequence[str]) -> Child:
        """Start the robot host (``launch_scripts.commands.robot_host``), which forks ``robots``."""
        log_path = self.log_dir / f"{name}.log"
        host = Child(name, argv, log_path)
        with open(log_path, "wb") as log:
            host.process = subprocess.Popen(
                argv,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=log,
                start_new_session=True,
                close_fds=True,
                env=_child_env(),
            )
        self.children[name] = host
        self.write_pids()
        forked = {r: Child(r, argv, self.log_dir / f"{r}.log", host=host) for r in robots}
        self.children.update(forked)

        def read_reports() -> None:
            assert host.process is not None and host.process.stdout is not None
            for line in host.process.stdout:
                with contextlib.suppress(ValueError, KeyError, TypeError):
                    report = json.loads(line)
                    child = forked[report["robot"]]
                    if "pid" in report:
                        child.forked_pid = int(report["pid"])
                        self.write_pids()
                    if "exit" in report:
                        child.forked_exit = int(report["exit"])

        reader = threading.Thread(target=read_reports, name=f"{name}-reports", daemon=True)
        reader.start()
        self._readers.append(reader)
        return host

    def kill(self, name: str, *, hang: bool = False) -> bool:
        """``kill -9`` child ``name`` (or SIGSTOP it: ``hang``); False if it was not running."""
        child = self.children[name]
        if not child.running() or (child.process is None and child.forked_pid is None):
            return False
        child.killed_at = time.time()
        child.hung = hang
        child.signal(signal.SIGSTOP if hang else signal.SIGKILL)
        return True

    def shutdown(self, names: Sequence[str] | None = None, grace: float = GRACE_SECONDS) -> None:
        """SIGTERM ``names`` (default all), wait up to ``grace`` s, SIGKILL whatever is left."""
        targets = [self.children[n] for n in (list(self.children) if names is None else names)]
        for child in targets:
            if child.running():
                child.signal(signal.SIGTERM)
                if child.hung:
                    child.signal(signal.SIGCONT)  # a stopped process acts on SIGTERM only now
        deadline = time.monotonic() + grace
        while any(c.running() for c in targets) and time.monotonic() < deadline:
            time.sleep(0.02)
        for child in targets:
            if child.running():
                with contextlib.suppress(ProcessLookupError, AssertionError):
                    os.killpg(child.pid, signal.SIGKILL)  # each child leads its own group
            if child.process is not None:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    child.process.wait(timeout=5)
        for reader in self._readers:
            reader.join(timeout=0.5)

    def wait_all(self, names: Sequence[str], timeout: float) -> bool:
        """Wait until every child in ``names`` has exited; False on timeout."""
        deadline = time.monotonic() + timeout
        while any(self.children[n].running() for n in names):
            if time.monotonic() > deadline:
                return False
            time.sleep(0.05)
        return True


def _child_env() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("PYTHONUNBUFFERED", "1")
    # One BLAS thread per process: robots do small numpy work, and 50 processes with a thread
    # pool each would only fight over two cores (and fork more cleanly without them).
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(name, "1")
    # Children must import this very source tree, whatever the caller's working directory.
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def meetmarket_argv(command: str, *args: str) -> list[str]:
    """``python -m launch_scripts.cli COMMAND ARGS`` with this interpreter."""
    return [sys.executable, "-m", "launch_scripts.cli", command, *args]


# --------------------------------------------------------------------------- watching the swarm


@dataclass
class AwardRecord:
    wall: float
    auction_id: str
    task_id: str
    team: tuple[str, ...]
    announced_wall: float | None
    """When the hub saw the call for bids of this auction (for the latency)."""


def _rounded(value: float | None) -> float | None:
    return None if value is None else round(value, 3)


@dataclass
class SwarmWatch:
    """What the launcher's session sees of the swarm; updated only by :meth:`drain`."""

    swarm: str
    tasks: tuple[str, ...]
    clock: Any = None
    clocks: list[tuple[float, Any]] = field(default_factory=list)
    """Every clock announcement seen, with the wall time it arrived (a held clock changes)."""
    messages: Counter[str] = field(default_factory=Counter)
    bytes_seen: int = 0
    gate: Any = None
    """An observer :class:`protocol.authority.Gate`: the report counts only frames that pass it
    (without credentials anyone may put anything on any key)."""
    announced: dict[str, float] = field(default_factory=dict)
    """auction id -> Unix time the call for bids was seen."""
    deadlines: dict[str, float] = field(default_factory=dict)
    calls: list[tuple[float, str, tuple[str, ...]]] = field(default_factory=list)
    """(Unix time seen, auction id, task ids) of every call for bids."""
    call_tasks: CallTasks = field(default_factory=CallTasks)
    """The task lists of the calls seen, to resolve a call of changes only (``since``)."""
    awards: list[AwardRecord] = field(default_factory=list)
    rounds: list[tuple[float, str, str, str]] = field(default_factory=list)
    """(Unix time seen, kind, sender, auction id) of every call, ``bids`` frame, award and ack of
    an auction round: where a round's wall time goes (``bench.burst``)."""
    team: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """task id -> the team of its latest award."""
    done_by: dict[str, set[str]] = field(default_factory=dict)
    finished: dict[str, str] = field(default_factory=dict)
    """task id -> done | failed | cancelled (as far as the messages tell)."""
    started: dict[str, float] = field(default_factory=dict)
    """robot id -> Unix time it first reported a task started."""
    working: dict[str, set[str]] = field(default_factory=dict)
    """robot id -> tasks it reported started and not yet done (it is mid-task)."""
    alive: set[str] = field(default_factory=set)
    joined: dict[str, float] = field(default_factory=dict)
    lost: dict[str, float] = field(default_factory=dict)
    auctioneer_alive: bool = False
    children: dict[str, Child] = field(default_factory=dict)
    """The processes of the run, by name (robot ids, ``auctioneer``, ``hub``...)."""
    auctioneer_restarts: list[dict[str, Any]] = field(default_factory=list)
    """One entry per restart of a dead auctioneer: the market time, its exit code, the new pid."""
    market_closed: float | None = None
    """Unix time the auctioneer said the market is closed, or its token went away (the market
    is over, or it died and has not come back yet)."""
    presence: Any = None
    """A :class:`launch_scripts.runtime.presence.Presence` on the launcher session's hub link:
    a hub outage takes every token away at once, and that loses nobody."""
    _inbox: queue.SimpleQueue[tuple[str, float, str, Any]] = field(default_factory=queue.SimpleQueue)

    # called on zenoh's threads (through runtime.callbacks): enqueue only
    def on_message(self, key: str, payload: bytes) -> None:
        self._inbox.put(("msg", time.time(), key, payload))

    def on_token(self, key: str, up: bool) -> None:
        self._inbox.put(("token", time.time(), key, up))

    def drain(self) -> None:
        """Apply everything seen since the last call (main thread)."""
        while True:
            try:
                what, wall, key, data = self._inbox.get_nowait()
            except queue.Empty:
                break
            if what == "token":
                self._token(wall, key, bool(data))
            else:
                self._message(wall, key, data)
        if self.presence is not None:
            for change in self.presence.due(time.time()):
                self._presence(change.at, change.name, change.present)

    def _token(self, wall: float, key: str, up: bool) -> None:
        from protocol import keys
        from protocol.codec import ProtocolError
        from protocol.messages import AUCTIONEER_ID

        if key == keys.auctioneer_alive_key(self.swarm):
            name = AUCTIONEER_ID
        else:
            try:
                name = keys.robot_from_alive_key(self.swarm, key)
            except ProtocolError:
                return
        if self.presence is None:
            self._presence(wall, name, up)
            return
        for change in self.presence.token(name, up, wall):
            self._presence(change.at, change.name, change.present)

    def _presence(self, wall: float, name: str, up: bool) -> None:
        from protocol.messages import AUCTIONEER_ID

        if name == AUCTIONEER_ID:
            self.auctioneer_alive = up
            # gone: the market is over, or it died (then it comes back, restarted from its
            # ledger); robots that leave meanwhile are the auctioneer's to count as lost
            self.market_closed = None if up else wall
            return
        robot = name
        if up:
            self.alive.add(robot)
            self.joined.setdefault(robot, wall)
        else:
            self.alive.discard(robot)
            if self.market_closed is None:  # robots leave by themselves after the market
                self.lost.setdefault(robot, wall)

    def _message(self, wall: float, key: str, data: bytes) -> None:
        from launch_scripts.runtime.live import MarketClock
        from protocol import keys
        from protocol.codec import ProtocolError, decode
        from protocol.messages import Award, AwardAck, Bids, CallForBids, CancelTask, TaskProgress

        if key == keys.market_closed_key(self.swarm):
            # the auctioneer's last word: robots leave on it, and their tokens can go before
            # the auctioneer's does, so from here on a robot leaving is not a robot lost
            if self.market_closed is None:
                self.market_closed = wall
            return
        if key == keys.clock_key(self.swarm):
            with contextlib.suppress(ValueError):
                clock = MarketClock.from_bytes(data, self.swarm)
                if self.clock is None and self.gate is not None:
                    self.gate.require_fresh(clock.epoch)
                self.clock = clock  # the latest: a market clock that holds stops and runs again
                self.clocks.append((wall, clock))
            return
        if self.gate is not None:
            verdict = self.gate.admit(key, data, wall)
            if verdict is None or not hasattr(verdict, "kind"):
                return  # refused (counted by the gate) or a duplicate
            message = verdict
        else:
            try:
                message = decode(data)
            except ProtocolError:
                return  # not a market frame: nothing to count
        self.messages[message.kind] += 1
        self.bytes_seen += len(data)
        if isinstance(message, CallForBids | Bids | Award | AwardAck):
            self.rounds.append((wall, message.kind, message.sender, message.auction_id))
        if isinstance(message, CallForBids):
            tasks = self.call_tasks.tasks_of(message)  # None: it names a call not seen here
            listed = message.tasks if tasks is None else tasks
            self.calls.append((wall, message.auction_id, tuple(t.id for t in listed)))
            self.announced.setdefault(message.auction_id, wall)
            self.deadlines[message.auction_id] = message.deadline
        elif isinstance(message, Award):
            team = tuple(message.plan.robots)
            announced = self.announced.get(message.auction_id)
            self.awards.append(AwardRecord(wall, message.auction_id, message.task_id, team, announced))
            self.team[message.task_id] = team
            self.done_by[message.task_id] = set()
        elif isinstance(message, TaskProgress):
            if message.status == "started":
                self.started.setdefault(message.sender, wall)
                self.working.setdefault(message.sender, set()).add(message.task_id)
            elif message.status == "done":
                self.working.get(message.sender, set()).discard(message.task_id)
                reporters = self.done_by.setdefault(message.task_id, set())
                reporters.add(message.sender)
                if reporters >= set(self.team.get(message.task_id, ())):
                    self.finished[message.task_id] = "done"
            else:
                self.finished.setdefault(message.task_id, "failed")
        elif isinstance(message, CancelTask):
            self.finished[message.task_id] = "cancelled"

    def market_now(self) -> float | None:
        return None if self.clock is None else self.clock.now()

    def market_at(self, wall: float) -> float | None:
        """The market time (s) at Unix time ``wall``, by the clock announced by then."""
        in_effect = [clock for seen, clock in self.clocks if seen <= wall] or [c for _, c in self.clocks[:1]]
        return None if not in_effect else float(in_effect[-1].market_time(wall))

    def reawards(self) -> list[dict[str, Any]]:
        """Awards of a task that had been awarded before to a team with a lost robot."""
        out = []
        previous: dict[str, tuple[str, ...]] = {}
        for award in self.awards:
            before = previous.get(award.task_id)
            if before is not None and before != award.team:
                lost = [r for r in before if r in self.lost and self.lost[r] <= award.wall]
                out.append(
                    {
                        "task": award.task_id,
                        "from": list(before),
                        "to": list(award.team),
                        "lost": lost,
                        "wall": award.wall,
                        "market_time": _rounded(self.market_at(award.wall)),
                    }
                )
            previous[award.task_id] = award.team
        return out

    def held_by(self, robot: str, before: float) -> set[str]:
        """Tasks whose latest award before Unix time ``before`` included ``robot``."""
        latest: dict[str, tuple[str, ...]] = {}
        for award in self.awards:
            if award.wall <= before:
                latest[award.task_id] = award.team
        return {t for t, team in latest.items() if robot in team}

    def latencies(self) -> list[float]:
        """Seconds from a call for bids to each of its awards, as seen at the hub."""
        return [a.wall - a.announced_wall for a in self.awards if a.announced_wall is not None]


# --------------------------------------------------------------------------- the run


class SwarmError(RuntimeError):
    """The live run could not complete; the message says why (and where the logs are)."""


@dataclass
class SwarmOutcome:
    """The results JSON (with its ``live`` section), the watch, and where the logs are."""

    results: dict[str, Any]
    watch: SwarmWatch
    log_dir: Path
    pids: dict[str, int]
    children: dict[str, Child]


def _hub_endpoint(run_dir: Path) -> str:
    return f"unixsock-stream/{run_dir / 'hub.sock'}"


def _check_log_dir(path: Path) -> None:
    """:class:`SwarmError` unless ``path`` is a folder (made if missing) this process can write
    logs into: a file there, or a folder it cannot write, failed only once the hub's log was
    opened, with a traceback."""
    from launch_scripts.runtime.folders import folder_problem

    problem = folder_problem("--log-dir", path, what="logs")
    if problem is not None:
        raise SwarmError(problem)


def _short_run_dir() -> Path:
    # A unix socket path must stay under ~108 bytes: a short private directory in /tmp.
    return Path(tempfile.mkdtemp(prefix="mm-", dir="/tmp" if os.path.isdir("/tmp") else None))


def _run_keys(options: SwarmOptions, run_dir: Path, swarm: str, scenario: Scenario) -> Path:
    """The key folder of this run: ``options.keys`` (checked against the swarm), or a fresh set
    in the run directory for a hub on ``options.hub_listen`` or a free loopback port."""
    from launch_scripts.runtime.credentials import (
        HUB_ID,
        WATCH_ID,
        CredentialsError,
        read_key_set,
        write_swarm_keys,
    )

    try:
        if options.keys is not None:
            key_set = read_key_set(options.keys)
            if key_set.swarm != swarm:
                raise SwarmError(
                    f"--keys {str(options.keys)!r} holds keys for swarm {key_set.swarm!r}, not {swarm!r}"
                )
            missing = [r for r in scenario.robot_ids if r not in key_set.robots]
            if missing:
                raise SwarmError(f"--keys {str(options.keys)!r} has no credentials for {', '.join(missing)}")
            for identity in (HUB_ID, AUCTIONEER, WATCH_ID, *scenario.robot_ids):
                key_set.config_file(identity)  # each file there and in PEM form, before any start
            return options.keys
        listen = list(options.hub_listen)
        if len(listen) > 1:
            raise SwarmError(
                "with credentials the hub listens on one endpoint; give one --listen tls/HOST:PORT"
            )
        endpoint = listen[0] if listen else f"tls/127.0.0.1:{free_tcp_port()}"
        key_dir = run_dir / "keys"
        write_swarm_keys(key_dir, swarm, scenario.robot_ids, endpoint, lease_ms=options.lease_ms)
        return key_dir
    except CredentialsError as error:
        raise SwarmError(str(error)) from None


def _key_set_hub(key_dir: Path) -> str:
    from launch_scripts.runtime.credentials import read_key_set

    return read_key_set(key_dir).hub


def free_tcp_port() -> int:
    """A TCP port free on loopback right now (for a hub that must come back on the same one)."""
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def _zenoh_flags(options: SwarmOptions, endpoints: Sequence[str]) -> list[str]:
    flags = ["--insecure", "--mode", "client", "--lease-ms", str(options.lease_ms)]
    for endpoint in endpoints:
        flags += ["--connect", endpoint]
    if options.zenoh_config is not None:
        flags += ["--zenoh-config", str(options.zenoh_config)]
    return flags


def _default_timeout(scenario: Scenario, time_scale: float) -> float:
    """Wall seconds a run may take before it is abandoned: very generous."""
    xmin, ymin, xmax, ymax = scenario.world_spec.bounds
    span = math.hypot(xmax - xmin, ymax - ymin) / min(r.speed for r in scenario.robots)
    push_speeds = [max(t.speed_table().values()) for t in scenario.tasks if isinstance(t, PushSpec)]
    slowest_push = min([*push_speeds, 1.0])
    market = (len(scenario.tasks) + 1) * span * (1.0 / slowest_push + 1.0)
    rounds = (len(scenario.tasks) + 1) * 6 * scenario.market.bid_window
    return 60.0 + market / time_scale + rounds


@contextlib.contextmanager
def _interruptible() -> Iterator[threading.Event]:
    """An event set by SIGINT/SIGTERM while the block runs (main thread only)."""
    stop = threading.Event()
    with stop_on_signals(stop.set):
        yield stop


class Interrupted(SwarmError):
    """Ctrl-C (SIGINT) or SIGTERM stopped the run."""


@dataclass(frozen=True)
class SwarmPlan:
    """What a run will start, worked out before anything is: the scenario (resized to
    ``--robots N``), the swarm id and every kill (the scenario's ``fail_at`` included)."""

    scenario: Scenario
    swarm: str
    kills: tuple[Kill, ...]


def plan_swarm(options: SwarmOptions) -> SwarmPlan:
    """Load and check everything ``options`` names (scenario, ``--robots``, swarm id, kills)
    without a side effect: ``ScenarioError`` or ``ValueError`` with one line on bad input, so a
    caller can refuse it before it prints or starts anything."""
    from launch_scripts.scenario.robot_count import scenario_with_robot_count
    from launch_scripts.scenario.schema import load_scenario
    from protocol import keys

    scenario = load_scenario(options.scenario_path)
    if options.robots is not None:
        scenario = scenario_with_robot_count(scenario, options.robots)
    swarm = options.swarm or scenario.name
    keys.check_id("swarm", swarm)
    known = set(scenario.robot_ids)
    kills = list(options.kills)
    for robot in scenario.robots:
        if robot.fail_at is not None:
            kills.append(Kill(robot.id, robot.fail_at))
    for kill in kills:
        if kill.robot == AUCTIONEER and kill.at is None:
            raise ValueError("--kill auctioneer@start: give the auctioneer a time (auctioneer@SECONDS)")
        if kill.robot == AUCTIONEER and kill.hang and kill.resume_after is None:
            # stopped for ever, it is neither gone (no restart) nor there: no market could end
            raise ValueError(
                "--hang auctioneer@T: an auctioneer never resumed ends no market; "
                "give it a time to resume after (auctioneer@T+W, W wall seconds)"
            )
        if kill.robot not in known and kill.robot not in (ANY_ROBOT, AUCTIONEER):  # bad input: exit 2
            raise ValueError(
                f"--kill {kill.robot!r}: no such robot; robots are {', '.join(scenario.robot_ids)}"
            )
    return SwarmPlan(scenario, swarm, tuple(kills))


def run_swarm(
    options: SwarmOptions,
    *,
    on_update: Callable[[SwarmWatch, Scenario], None] = lambda watch, scenario: None,
    on_event: Callable[[str], None] = lambda text: None,
    plan: SwarmPlan | None = None,
) -> SwarmOutcome:
    """Run the swarm described by ``options`` to the end; see the module docstring.

    ``plan``: what :func:`plan_swarm` made of ``options`` (made here if not given).

    ``on_update(watch, scenario)`` is called about ten times a second (progress display);
    ``on_event(text)`` for notable events (a kill, a robot lost, a task re-awarded).
    Raises :class:`SwarmError` (or :class:`Interrupted`) when the run cannot complete; the
    processes are gone either way.
    """
    from launch_scripts.runtime.callbacks import message_callback, token_callback
    from launch_scripts.runtime.hub_link import HubLink, watch_hub_link
    from launch_scripts.runtime.presence import Presence
    from launch_scripts.runtime.zenoh_config import ZenohSettings, build_config, open_session
    from protocol import keys

    plan = plan_swarm(options) if plan is None else plan
    scenario, swarm, kills = plan.scenario, plan.swarm, list(plan.kills)
    if options.log_dir is not None:
        _check_log_dir(options.log_dir)
    run_dir = _short_run_dir()
    log_dir = options.log_dir or run_dir / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    # The children read a private copy of the file, each applying the same ``--robots N``, as a
    # swarm started by hand does: a smaller swarm may leave a task undoable (a rendezvous with one
    # robot), which the market fails at run time, but as a file of its own it would be refused.
    scenario_file = run_dir / "scenario.toml"
    shutil.copyfile(options.scenario_path, scenario_file)
    results_file = run_dir / "results.json"
    auctioneer_dir = run_dir / AUCTIONEER  # its private folder: the ledger it resumes from
    auctioneer_dir.mkdir(mode=0o700)
    ledger_file = auctioneer_dir / "ledger.sqlite"
    try:
        key_dir = None if options.insecure else _run_keys(options, run_dir, swarm, scenario)
    except SwarmError:
        shutil.rmtree(run_dir, ignore_errors=True)  # nothing ran: no logs to keep, no keys to leave
        raise
    if key_dir is not None:
        hub_endpoints = [_key_set_hub(key_dir)]
    else:
        hub_endpoints = list(options.hub_listen) or [_hub_endpoint(run_dir)]
    connect = [_connectable(e) for e in hub_endpoints]
    timeout = options.timeout or _default_timeout(scenario, options.time_scale)
    me = str(os.getpid())
    supervisor = Supervisor(log_dir)
    from protocol.authority import Gate

    watch = SwarmWatch(swarm=swarm, tasks=tuple(t.id for t in scenario.tasks))
    roster, open_joining = scenario.robot_ids, scenario.market.open_joining
    watch.gate = Gate(swarm, "watch", roster=roster, open_joining=open_joining, observer=True)
    watch.children = supervisor.children
    ok = False
    try:
        with _interruptible() as interrupted:
            hub_args = ["--parent-pid", me, "--lease-ms", str(options.lease_ms)]
            if key_dir is not None:
                hub_args += ["--keys", str(key_dir)]
            else:
                hub_args.append("--insecure")
                for endpoint in hub_endpoints:
                    hub_args += ["--listen", endpoint]
                if options.zenoh_config is not None:
                    hub_args += ["--zenoh-config", str(options.zenoh_config)]
            hub = supervisor.start("hub", meetmarket_argv("hub", *hub_args))
            # Every child is started before this process opens a zenoh session (fork + exec
            # is safe either way; this keeps the question from arising).  They import for a
            # second before they connect, by which time the hub listens.
            # ids as ``--flag=ID``: a valid id may start with "-", which argparse would
            # otherwise take for an option
            common = [
                "--scenario",
                str(scenario_file),
                *(["--robots", str(options.robots)] if options.robots is not None else []),
                f"--swarm={swarm}",
                "--parent-pid",
                me,
                "--log-level",
                options.log_level,
                *(["--keys", str(key_dir)] if key_dir is not None else _zenoh_flags(options, connect)),
                *(["--faults", options.faults] if options.faults is not None else []),
            ]
            if options.robot_processes == "zygote":
                supervisor.start_host(
                    ROBOT_HOST,
                    [
                        sys.executable,
                        "-m",
                        "launch_scripts.commands.robot_host",
                        *(f"--ids={robot_id}" for robot_id in scenario.robot_ids),
                        "--log-dir",
                        str(log_dir),
                        *common,
                    ],
                    scenario.robot_ids,
                )
            else:
                for robot_id in scenario.robot_ids:
                    supervisor.start(robot_id, meetmarket_argv("agent", f"--id={robot_id}", *common))
            supervisor.start(
                "auctioneer",
                meetmarket_argv(
                    "auctioneer",
                    *common,
                    "--time-scale",
                    repr(options.time_scale),
                    "--out",
                    str(results_file),
                    "--wait-robots",
                    repr(options.wait_robots),
                    "--state",
                    str(ledger_file),
                    "--hold-limit",
                    repr(options.hold_limit),
                    *(["--free-clock"] if options.free_clock else []),
                ),
            )
            on_event(
                f"started hub, auctioneer and {len(scenario.robot_ids)} robot processes (logs: {log_dir})"
            )
            _wait_for_hub(hub, connect, interrupted)
            if key_dir is not None:  # the read-only watch identity: hears all, may say nothing
                from launch_scripts.runtime.credentials import WATCH_ID

                settings = ZenohSettings(config_file=key_dir / f"{WATCH_ID}.json5")
            else:
                settings = ZenohSettings(
                    mode="client",
                    connect=tuple(connect),
                    config_file=options.zenoh_config,
                    lease_ms=options.lease_ms,
                    connect_timeout=10.0,
                )
            with open_session(build_config(settings)) as session, contextlib.ExitStack() as subs:
                link = HubLink()
                subs.enter_context(watch_hub_link(session, link))
                watch.presence = Presence(link)
                on_message = message_callback(watch.on_message)
                on_token = token_callback(watch.on_token)
                subs.enter_context(session.declare_subscriber(keys.swarm_pattern(swarm), on_message))
                for pattern in (keys.alive_pattern(swarm), keys.auctioneer_alive_key(swarm)):
                    subs.enter_context(
                        session.liveliness().declare_subscriber(pattern, on_token, history=True)
                    )

                def fetch_clock() -> None:
                    # In case the clock was put before our subscription was in place.
                    for reply in session.get(keys.clock_key(swarm), timeout=0.5):
                        if reply.ok is not None:
                            on_message(reply.ok)

                # A dead hub comes back where it was, with the same credentials: every client
                # retries that address and reconnects by itself.
                credentials = "the same credentials" if key_dir is not None else "no credentials"
                where = f" on {', '.join(hub_endpoints)} with {credentials}"
                _supervise(
                    supervisor,
                    watch,
                    scenario,
                    kills,
                    timeout,
                    interrupted,
                    on_update,
                    on_event,
                    fetch_clock,
                    restartable={"hub": where},
                )
                # The market is over: robots exit by themselves once the auctioneer's token
                # is gone; give them a moment, then make sure.
                robots = list(scenario.robot_ids)
                supervisor.wait_all(robots, timeout=GRACE_SECONDS)
                supervisor.shutdown(robots)
                if ROBOT_HOST in supervisor.children:
                    supervisor.shutdown([ROBOT_HOST])
                watch.drain()
            # The session is closed before the hub goes (no reconnect noise).
            supervisor.shutdown(["hub"])
            results = _collect_results(results_file, supervisor, watch, scenario, options)
            ok = True
            return SwarmOutcome(
                results,
                watch,
                log_dir,
                {n: c.pid for n, c in supervisor.children.items()},
                supervisor.children,
            )
    finally:
        # The auctioneer first: robots vanishing under a running market would make it re-auction
        # and fail their tasks on the way out.  Then the robots, then the hub they talk through.
        for stage in (["auctioneer"], [n for n in supervisor.children if n != "hub"], ["hub"]):
            supervisor.shutdown([n for n in stage if n in supervisor.children])
        if ok:  # (the logs are in --log-dir, if given, not here)
            shutil.rmtree(run_dir, ignore_errors=True)
        else:  # the logs (and the ledger) are kept to read; the run's own keys are not
            with contextlib.suppress(OSError):
                (run_dir / "hub.sock").unlink()
            if key_dir is not None and key_dir != options.keys:
                shutil.rmtree(key_dir, ignore_errors=True)


HUB_READY = "hub ready"
"""What ``meetmarket hub`` prints once its session is open (so its listener is bound)."""


class HubNotReady(RuntimeError):
    """A hub we started exited, or did not say it was ready in time."""


def wait_for_hub_ready(
    log: Callable[[], str],
    exit_code: Callable[[], int | None],
    timeout: float,
    *,
    interrupted: Callable[[], bool] = lambda: False,
    who: str = "the hub",
) -> bool:
    """Until the log of a hub we started says :data:`HUB_READY`: True then, False if
    ``interrupted()`` first.  Raises :class:`HubNotReady` (with the log's tail) if ``exit_code()``
    (of ``who``: the hub, or the process that started it) is not None first, or after ``timeout`` s.

    Not "until something accepts connections on its port": a TCP port picked free before the hub
    binds it can be taken in between (by another swarm's hub, say); it then answers while our
    hub exits with "Address already in use", and our clients talk to a stranger's hub."""
    deadline = time.monotonic() + timeout
    while HUB_READY not in log():
        code = exit_code()
        if code is not None:
            raise HubNotReady(f"{who} exited with {code}:\n{_tail(log())}")
        if interrupted():
            return False
        if time.monotonic() > deadline:
            raise HubNotReady(f"{who} did not say {HUB_READY!r} within {timeout:g} s:\n{_tail(log())}")
        time.sleep(0.01)
    return True


def _tail(text: str, lines: int = 15) -> str:
    return "\n".join(text.splitlines()[-lines:])


def _wait_for_hub(
    hub: Child, endpoints: Sequence[str], interrupted: threading.Event, timeout: float = 20.0
) -> None:
    """Wait until our hub is ready (:func:`wait_for_hub_ready`) to listen on ``endpoints``."""
    try:
        ready = wait_for_hub_ready(hub.log_text, hub.returncode, timeout, interrupted=interrupted.is_set)
    except HubNotReady as error:
        raise SwarmError(f"{error} (to listen on {', '.join(endpoints)})") from None
    if not ready:
        raise Interrupted("interrupted while the hub started")


def _connectable(endpoint: str) -> str:
    """An endpoint a local client can connect to (``0.0.0.0``/``[::]`` -> loopback)."""
    return endpoint.replace("/0.0.0.0:", "/127.0.0.1:").replace("/[::]:", "/[::1]:")


def _supervise(
    supervisor: Supervisor,
    watch: SwarmWatch,
    scenario: Scenario,
    kills: list[Kill],
    timeout: float,
    interrupted: threading.Event,
    on_update: Callable[[SwarmWatch, Scenario], None],
    on_event: Callable[[str], None],
    fetch_clock: Callable[[], None] = lambda: None,
    restartable: dict[str, str] | None = None,
) -> None:
    """Watch until the auctioneer exits for good (restarting it from its ledger when it dies
    before the market is over); perform kills; restart the ``restartable`` pieces that die
    (name -> what to say about where it came back); raise on trouble."""
    deadline = time.monotonic() + timeout
    auctioneer = supervisor.children[AUCTIONEER]
    restartable = {"hub": ""} if restartable is None else restartable
    pending = list(kills)
    resumes: list[tuple[float, str]] = []
    """(monotonic time, robot) of the hung robots to resume."""
    reported_lost: set[str] = set()
    reported_reawards = 0
    exited: set[str] = set()
    clock_asked = 0.0
    while True:
        watch.drain()
        if watch.clock is None and watch.auctioneer_alive and time.monotonic() > clock_asked + 1:
            clock_asked = time.monotonic()
            fetch_clock()
            watch.drain()
        now = watch.market_now()
        for kill in list(pending):
            robot = kill.robot
            if robot == ANY_ROBOT:  # the first robot seen mid-task that is not a victim yet
                robot = next(
                    (
                        r
                        for r in sorted(watch.working)
                        if watch.working[r] and supervisor.children[r].killed_at is None
                    ),
                    ANY_ROBOT,
                )
            due = (kill.at is not None and now is not None and now >= kill.at) or (
                kill.at is None and bool(watch.working.get(robot))
            )
            if due and robot != ANY_ROBOT:
                pending.remove(kill)
                if supervisor.kill(robot, hang=kill.hang):
                    when = f"t={now:.2f} s" if now is not None else "start"
                    how = "kill -STOP (hung)" if kill.hang else "kill -9"
                    pid = supervisor.children[robot].pid
                    on_event(f"{how} {robot} (pid {pid}) at {when}")
                    if kill.resume_after is not None:
                        resumes.append((time.monotonic() + kill.resume_after, robot))
        for resume_at, robot_id in list(resumes):
            if time.monotonic() >= resume_at:
                resumes.remove((resume_at, robot_id))
                supervisor.children[robot_id].signal(signal.SIGCONT)
                when = "" if now is None else f" at t={now:.2f} s"
                on_event(f"kill -CONT {robot_id} (resumed){when}")
        for robot, wall in watch.lost.items():
            if robot not in reported_lost and watch.clock is not None and auctioneer.running():
                reported_lost.add(robot)
                on_event(f"robot {robot} lost at t={watch.market_at(wall) or 0.0:.2f} s")
        reawards = watch.reawards()
        for item in reawards[reported_reawards:]:
            on_event(
                f"task {item['task']} re-awarded: {'+'.join(item['from'])} -> "
                f"{'+'.join(item['to'])} at t={item['market_time']} s"
            )
        reported_reawards = len(reawards)
        for name, child in supervisor.children.items():
            if name in ("auctioneer", "hub", ROBOT_HOST) or name in exited or child.running():
                continue
            exited.add(name)
            if child.killed_at is None and watch.auctioneer_alive:
                on_event(f"robot process {name} exited with code {child.returncode()}")
        on_update(watch, scenario)
        if interrupted.is_set():
            raise Interrupted("interrupted: stopping every process")
        if not auctioneer.running():
            code = auctioneer.returncode()
            if code in (0, EXIT_FENCED) or auctioneer.restarts >= AUCTIONEER_RESTARTS:
                return
            when = f" at t={now:.2f} s" if now is not None else ""
            old, old_killed = auctioneer.pid, auctioneer.killed_at
            auctioneer = supervisor.restart(AUCTIONEER)  # the same --state: it resumes the run
            watch.auctioneer_restarts.append(
                {
                    "market_time": None if now is None else round(now, 3),
                    "exit": code,
                    "pid": auctioneer.pid,
                    "wall": round(time.time(), 4),
                    "killed_at": old_killed,
                }
            )
            on_event(
                f"auctioneer (pid {old}) died{when} (exit {code}): restarted from its ledger "
                f"(pid {auctioneer.pid}, restart {auctioneer.restarts} of {AUCTIONEER_RESTARTS})"
            )
            continue
        for name, where in restartable.items():
            if not supervisor.children[name].running():
                revive(supervisor, name, on_event, where)
        if time.monotonic() > deadline:
            raise SwarmError(
                f"the market did not finish within {timeout:.0f} s of wall time (logs: {supervisor.log_dir})"
            )
        time.sleep(0.05)


def revive(supervisor: Supervisor, name: str, on_event: Callable[[str], None], where: str = "") -> Child:
    """Restart the dead piece ``name`` (same command line) and say so in the progress output;
    :class:`SwarmError` once it died :data:`MAX_RESTARTS` times after restarts."""
    child = supervisor.children[name]
    code = child.returncode()
    if child.restarts >= MAX_RESTARTS:
        raise SwarmError(
            f"the {name} died (exit {code}) again after {child.restarts} restarts:\n{child.log_tail()}"
        )
    new = supervisor.restart(name)
    how = "killed" if code == -signal.SIGKILL else f"exit {code}"
    on_event(f"{name} died ({how}); restarted it{where} (pid {new.pid}, restart {new.restarts})")
    return new


def _collect_results(
    results_file: Path,
    supervisor: Supervisor,
    watch: SwarmWatch,
    scenario: Scenario,
    options: SwarmOptions,
) -> dict[str, Any]:
    auctioneer = supervisor.children["auctioneer"]
    code = auctioneer.returncode()
    if code != 0 or not results_file.exists():
        raise SwarmError(
            f"the auctioneer exited with code {code} without results "
            f"(logs: {supervisor.log_dir}):\n{auctioneer.log_tail()}"
        )
    from auctioneer.results import validate_results

    try:
        results = validate_results(json.loads(results_file.read_text(encoding="utf-8"))).to_json()
    except ValueError as error:  # not JSON, or not the results JSON
        raise SwarmError(f"{results_file}: {error}") from None
    market_end = results_file.stat().st_mtime  # written the moment the market finished
    live = dict(results.get("live", {}))
    latencies = watch.latencies()
    n_tasks = max(1, len(scenario.tasks))
    total_messages = sum(watch.messages.values())
    live.update(
        {
            "robots": list(scenario.robot_ids),
            "killed": sorted(
                n for n, c in supervisor.children.items() if c.killed_at is not None and not c.hung
            ),
            "hung": sorted(n for n, c in supervisor.children.items() if c.hung),
            "lost": {
                r: _rounded(watch.market_at(w))
                for r, w in sorted(watch.lost.items())
                if w < market_end  # robots leave by themselves once the market is over
            },
            "reawards": [{k: v for k, v in r.items() if k != "wall"} for r in watch.reawards()],
            "messages": dict(sorted(watch.messages.items())),
            "messages_total": total_messages,
            "messages_per_task": round(total_messages / n_tasks, 2),
            "bytes_total": watch.bytes_seen,
            "announce_to_award_s": _percentiles(latencies),
            "exit_codes": {n: c.returncode() for n, c in supervisor.children.items()},
            "restarts": {n: c.restarts for n, c in sorted(supervisor.children.items()) if c.restarts},
            "auctioneer_restarts": list(watch.auctioneer_restarts),
            "robot_refusals": _robot_refusals(supervisor, scenario.robot_ids),
            "watch_refusals": dict(sorted(watch.gate.refusals.items())) if watch.gate is not None else {},
        }
    )
    results["live"] = live
    return results


def _robot_refusals(supervisor: Supervisor, robots: Sequence[str]) -> dict[str, dict[str, int]]:
    """``{robot: {reason: n}}``: what each robot's gate refused (its ``robot_down`` log line)."""
    out: dict[str, dict[str, int]] = {}
    for robot in robots:
        child = supervisor.children.get(robot)
        if child is None:
            continue
        with contextlib.suppress(OSError):
            for line in reversed(child.log_path.read_text(encoding="utf-8", errors="replace").splitlines()):
                if '"robot_down"' not in line:
                    continue
                with contextlib.suppress(ValueError, KeyError, TypeError, AttributeError):
                    refusals = json.loads(line)["stats"]["refusals"]
                    if refusals:
                        out[robot] = {str(k): int(v) for k, v in refusals.items()}
                break
    return out


def _percentiles(values: Sequence[float]) -> dict[str, float | int | None]:
    if not values:
        return {"count": 0, "median": None, "p99": None, "max": None}
    ordered = sorted(values)
    return {
        "count": len(ordered),
        "median": round(percentile(ordered, 50), 4),
        "p99": round(percentile(ordered, 99), 4),
        "max": round(ordered[-1], 4),
    }


def percentile(ordered: Sequence[float], q: float) -> float:
    """The ``q``-th percentile of sorted ``ordered`` (linear interpolation)."""
    if len(ordered) == 1:
        return float(ordered[0])
    rank = (len(ordered) - 1) * q / 100.0
    low = math.floor(rank)
    high = min(low + 1, len(ordered) - 1)
    return float(ordered[low] + (ordered[high] - ordered[low]) * (rank - low))
