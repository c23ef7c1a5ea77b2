"""The simulator with the robots' work spread over worker processes, the same run to the byte.

Why it can be exact (:mod:`launch_scripts.drive.sim`): messages take zero market time, and events
are ordered by ``(time, priority, sequence)`` with every message due at an instant before every
peer event and timer due then.  A new send gets a later sequence number than everything queued.
So the frames queued for the present instant are delivered, in sequence order, before anything
else can happen to a robot: no timer fires, no peer joins or dies in between, and what another
machine does meanwhile reaches a robot only as frames queued *after* these.  A robot is its own
state machine behind its own gate, and reads nothing global: given the frames it is handed, in
order, it returns the same actions wherever it runs.

The robots are dealt out in turn (every ``n``-th of the scenario's order) to this process and
``n - 1`` worker processes; a worker holds its robots, their gates and, with faults, their
receipted-delivery wrappers.  :class:`ParallelEventLoop`, when it is about to deliver a frame to
a robot and some frame of this instant is for a worker's robot, hands every frame queued for a
robot at this instant (a *round*) to the workers that own their robots, each robot's frames in
order, takes the frames of the robots here meanwhile, and then delivers in the serial order
exactly as :class:`~launch_scripts.drive.sim.EventLoop` does, performing each robot's effects at
its frame's place: sequence numbers, timers, fault draws and log lines are the serial ones.  The
auctioneer runs here in line (its ``finished`` ends a run between two deliveries).  A timer of a
worker's robot, and the workers' robots' starts, are one round trip each.

Frames go to the workers as bytes (a broadcast's bytes once per worker); each worker parses a
frame once (:func:`bus_message`) and hands the message to the gate with the bytes, as the serial
bus hands over its own; so do the gates here for the workers' frames.  What comes back is each
robot's effects, recorded in the worker by the kernel's own
:func:`~launch_scripts.drive.kernel.perform`: frames already encoded, log lines already
rendered, timers with their due time.

Workers are forked from this process after the machines are built when no zenoh is loaded in it
(forking after a session was opened hangs the child); else spawned, each rebuilding its robots
from the scenario (the same robots: building is deterministic).  They always stop with the loop
(:meth:`ParallelEventLoop.close`), ignore Ctrl-C (the parent stops them) and exit when the parent
goes; a robot that raises, or a worker that dies, is a :class:`~launch_scripts.drive.sim.SimulationError`
here, at the frame where the serial run would have raised.
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import signal
import sys
import time
import traceback
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import TYPE_CHECKING, Any, Literal

from launch_scripts.drive.faults import FaultInjector
from launch_scripts.drive.kernel import MESSAGE, Machine, perform
from launch_scripts.drive.sim import (
    MAX_EVENTS,
    EventLoop,
    Frame,
    MemoryJournal,
    SimulationError,
    _Delivery,
    kind_of,
    log_line,
    machine_failure,
)
from protocol.actions import BROADCAST, Action, Event, Log, Send
from protocol.authority import Gate, Refusal
from protocol.codec import encode
from protocol.keys import key_for_send
from protocol.messages import AUCTIONEER_ID, MESSAGE_ADAPTER, Message

if TYPE_CHECKING:
    from multiprocessing.context import BaseContext

    from launch_scripts.scenario.schema import Scenario

# --------------------------------------------------------------------------- recorded effects

_SEND, _LOG, _START, _CANCEL = range(4)
Op = tuple[Any, ...]
"""One recorded effect: ``(_SEND, to, Frame)`` (``(_SEND, to, Frame, message)`` in this
process, which keeps the message the frame encodes for its own gates), ``(_LOG, line)``,
``(_START, name, at)`` or ``(_CANCEL, name)`` (times in market s)."""

_ADMITTED, _REJECTED, _IGNORED, _FAILED = range(4)
Outcome = tuple[int, str, list[Op]]
"""What became of one frame in a worker: ``(_ADMITTED, kind, effects)``, ``(_REJECTED, reason,
effects)``, ``(_IGNORED, "", [])`` (the gate returned nothing) or ``(_FAILED, error text, [])``."""


@dataclass
class _Recorder:
    """The kernel's effects and timers of one robot in a worker, written down as :data:`Op`."""

    swarm: str
    now: float
    keep_messages: bool = False
    """Record each frame's message with it (for the gates of this process)."""
    ops: list[Op] = field(default_factory=list)

    def send(self, owner: str, action: Send) -> None:
        message = action.message
        key = key_for_send(self.swarm, action, sender=owner)
        frame = Frame(encode(message), key, message.kind, message.msg_id)
        self.ops.append(
            (_SEND, action.to, frame, message) if self.keep_messages else (_SEND, action.to, frame)
        )

    def log_action(self, owner: str, action: Log) -> None:
        self.ops.append((_LOG, log_line(owner, action, self.now)))

    def start(self, owner: str, name: str, at: float) -> None:
        self.ops.append((_START, name, at))

    def cancel(self, owner: str, name: str) -> None:
        self.ops.append((_CANCEL, name))


def _recorded(
    swarm: str, owner: str, actions: Iterable[Action], now: float, *, keep_messages: bool = False
) -> list[Op]:
    recorder = _Recorder(swarm, now, keep_messages)
    perform(owner, actions, now, recorder, recorder)  # no journal: a robot persists nothing
    return recorder.ops


def bus_message(data: bytes) -> Message:
    """The message frame ``data`` is the codec's encoding of, for a frame the bus made
    (:func:`protocol.codec.encode`, here or in a worker): the second half of
    :func:`~protocol.codec.decode` (its first half only checks what ``encode`` guarantees), so
    the same message ``decode`` gives, about half its cost.  The gate is handed it as the
    frame's ``encoded_from`` and runs every check on the bytes, as the serial bus does."""
    message: Message = MESSAGE_ADAPTER.validate_json(data, strict=True)
    return message


# --------------------------------------------------------------------------- the worker side


def take_frame(
    machines: Mapping[str, Machine],
    gates: Mapping[str, Gate],
    recipient: str,
    key: str,
    data: bytes,
    message: Message | None,
    now: float,
) -> tuple[int, str, list[Action]]:
    """Frame ``data`` on ``key`` through ``recipient``'s gate (``message``: what it encodes) to
    its machine at ``now`` (s), as :meth:`~launch_scripts.drive.sim.EventLoop._deliver` does it:
    ``(_ADMITTED, kind, actions)``, ``(_REJECTED, reason, actions)``, ``(_IGNORED, "", [])``,
    or ``(_FAILED, error text, [])``."""
    try:
        verdict = gates[recipient].admit(key, data, now, encoded_from=message)
        if verdict is None:
            return (_IGNORED, "", [])
        if isinstance(verdict, Refusal):
            return (_REJECTED, verdict.reason, machines[recipient].handle(verdict.rejected(), now))
        return (_ADMITTED, kind_of(verdict), machines[recipient].handle(verdict, now))
    except Exception as exc:
        return (_FAILED, machine_failure(recipient, now, exc), [])


class _Robots:
    """A worker's robots and their gates, answering the parent's requests."""

    def __init__(self, machines: Mapping[str, Machine], gates: Mapping[str, Gate], swarm: str) -> None:
        self.machines = dict(machines)
        self.gates = dict(gates)
        self.swarm = swarm

    def call(self, name: str, method: str, *args: Any) -> list[Op]:
        """``name``'s ``start(now)`` or ``handle(event, now)``, its effects recorded."""
        now = args[-1]
        return _recorded(self.swarm, name, getattr(self.machines[name], method)(*args), now)

    def start(self, names: Sequence[str], now: float) -> list[Outcome]:
        out: list[Outcome] = []
        for name in names:
            try:
                out.append((_ADMITTED, "", self.call(name, "start", now)))
            except Exception as exc:
                out.append((_FAILED, machine_failure(name, now, exc), []))
                break
        return out

    def deliver(self, now: float, frames: Sequence[tuple[str, str, bytes]]) -> list[Outcome]:
        """Each ``(recipient, key, frame)`` through the recipient's gate to its machine, in order;
        stops at the first that raises (the parent raises there, before it needs any later one)."""
        out: list[Outcome] = []
        made: dict[bytes, Message] = {}  # a broadcast's frame is parsed once for all my robots
        for recipient, key, data in frames:
            message = made.get(data)
            if message is None:
                try:
                    message = made[data] = bus_message(data)
                except Exception as exc:
                    out.append((_FAILED, machine_failure(recipient, now, exc), []))
                    break
            tag, text, actions = take_frame(self.machines, self.gates, recipient, key, data, message, now)
            if tag != _FAILED:
                try:
                    out.append((tag, text, _recorded(self.swarm, recipient, actions, now)))
                    continue
                except Exception as exc:
                    text = machine_failure(recipient, now, exc)
            out.append((_FAILED, text, []))
            break
        return out

    def handle(self, name: str, event: Event, now: float) -> Outcome:
        try:
            return (_ADMITTED, "", self.call(name, "handle", event, now))
        except Exception as exc:
            return (_FAILED, machine_failure(name, now, exc), [])

    def attribute(self, name: str) -> dict[str, Any]:
        return {robot: getattr(machine, name) for robot, machine in self.machines.items()}


def _serve(conn: Connection, robots: _Robots) -> None:
    """Answer requests on ``conn`` until told to stop or the parent goes away."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group: the parent decides
    while True:
        try:
            request = conn.recv()
        except (EOFError, OSError):  # the parent is gone
            return
        try:
            verb, *args = request
            if verb == "stop":
                conn.send(("ok", None, 0.0))
                return
            started = time.process_time()
            answer = getattr(robots, verb)(*args)
            conn.send(("ok", answer, time.process_time() - started))
        except Exception:
            conn.send(("fatal", traceback.format_exc(), 0.0))
            return


def _forked_worker(conn: Connection, robots: _Robots) -> None:
    _serve(conn, robots)


def _spawned_worker(conn: Connection, scenario: Scenario, names: list[str], receipted: bool) -> None:
    from launch_scripts.drive.build import buy_compiled_search
    from launch_scripts.drive.sim import robot_gates, robot_machines

    gc.disable()  # as in the parent for the run (collector_paused); this process ends with it
    buy_compiled_search(scenario)
    machines = robot_machines(scenario, names, receipted=receipted)
    _serve(conn, _Robots(machines, robot_gates(scenario, names), scenario.name))


def share_site_table(scenario: Scenario) -> None:
    """Fill this process's table of distances between ``scenario``'s places (robots' starts,
    visit sites) now, for forked workers to inherit.

    The robots of one process share that table (:mod:`agents.routes`): serially the first robot
    to price fills it for all; each worker would fill its own copy again.  Every length is the
    same whichever pass computes it (:mod:`meetpoint.sites`), so filling it early changes no bit.
    """
    from agents.routes import Geometry
    from protocol.tasks.visit import VisitTask

    places = [(float(robot.position[0]), float(robot.position[1])) for robot in scenario.robots]
    places += [task.location for task in scenario.protocol_tasks() if isinstance(task, VisitTask)]
    if len(places) < 2:
        return
    geometry = Geometry(scenario.world)
    geometry.expect(places)
    geometry.distance(places[0], places[-1])  # one miss between two of them fills every pair


# --------------------------------------------------------------------------- the parent side

StartMethod = Literal["fork", "spawn"]


def start_method() -> StartMethod:
    """``fork`` when it is safe here (the platform has it and no zenoh is loaded), else ``spawn``."""
    if "zenoh" in sys.modules or "fork" not in multiprocessing.get_all_start_methods():
        return "spawn"
    return "fork"


class _Worker:
    def __init__(self, index: int, context: BaseContext, target: Any, args: tuple[Any, ...]) -> None:
        self.index = index
        self.cpu = 0.0
        """CPU seconds the worker spent on its last answer."""
        parent, child = context.Pipe()
        self.conn = parent
        self.process = context.Process(  # type: ignore[attr-defined]
            target=target, args=(child, *args), name=f"meetmarket-sim-{index}", daemon=True
        )
        self.process.start()
        child.close()

    def ask(self, *request: Any) -> None:
        try:
            self.conn.send(request)
        except (BrokenPipeError, OSError):
            raise self._gone() from None

    def answer(self) -> Any:
        try:
            status, payload, self.cpu = self.conn.recv()
        except (EOFError, OSError):
            raise self._gone() from None
        if status != "ok":
            raise SimulationError(f"simulation worker {self.index} failed:\n{payload}")
        return payload

    def _gone(self) -> SimulationError:
        self.process.join(timeout=1.0)
        return SimulationError(
            f"simulation worker {self.index} (pid {self.process.pid}) died, exit code {self.process.exitcode}"
        )

    def stop(self) -> None:
        try:
            self.conn.send(("stop",))
            if self.conn.poll(5.0):
                self.conn.recv()
        except (BrokenPipeError, EOFError, OSError):
            pass
        self.process.join(timeout=5.0)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(timeout=5.0)
        self.conn.close()


class _Remote:
    """Stands in this process for a robot that runs in worker ``index``."""

    def __init__(self, robot: str, index: int) -> None:
        self.robot = robot
        self.index = index

    def start(self, now: float) -> list[Action]:
        raise RuntimeError(f"robot {self.robot} runs in simulation worker {self.index}")

    def handle(self, event: Event, now: float) -> list[Action]:
        raise RuntimeError(f"robot {self.robot} runs in simulation worker {self.index}")


class ParallelEventLoop(EventLoop):
    """An :class:`~launch_scripts.drive.sim.EventLoop` whose robots' work is shared by this
    process and ``workers - 1`` worker processes (module docstring): the same log, stats and
    machine states as the serial loop.

    The robots are dealt out in turn, every ``workers``-th of the loop's order: the first share
    stays here (with the auctioneer), each other share runs in a worker.  ``machines`` and
    ``gates`` as for the serial loop (every robot has a gate).  With ``method="spawn"`` each
    worker rebuilds its robots with :func:`~launch_scripts.drive.sim.robot_machines` from
    ``scenario`` (``receipted``: wrapped for receipted delivery), so ``machines``' robots must be
    built that way.  Call :meth:`close` (or use it as a context manager) to stop the workers.
    """

    def __init__(
        self,
        machines: Mapping[str, Machine],
        *,
        workers: int,
        gates: Mapping[str, Gate],
        method: StartMethod | None = None,
        scenario: Scenario | None = None,
        receipted: bool = False,
        swarm: str = "",
        faults: FaultInjector | None = None,
        journal: MemoryJournal | None = None,
        decode_own_frames: bool = False,
        max_events: int = MAX_EVENTS,
    ) -> None:
        # the default codec only: the workers encode and parse with it
        super().__init__(
            machines,
            gates=gates,
            swarm=swarm,
            faults=faults,
            journal=journal,
            decode_own_frames=decode_own_frames,
            max_events=max_events,
        )
        robots = [name for name in self.machines if name != AUCTIONEER_ID]
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        missing = [name for name in robots if name not in self.gates]
        if missing:
            raise ValueError(f"the parallel simulator needs a gate for every robot; none for {missing}")
        method = method or start_method()
        if method == "spawn" and scenario is None:
            raise ValueError("spawned simulation workers rebuild their robots from a scenario: pass one")
        shares = [robots[i::workers] for i in range(workers)]
        self._here = set(shares[0])
        groups = [share for share in shares[1:] if share]
        self._owner = {name: i for i, group in enumerate(groups) for name in group}
        """Robot -> the index of the worker it runs in (the robots here are not in it)."""
        self._results: dict[int, tuple[_Delivery, tuple[int, str, list[Any]], bool]] = {}
        """Per frame taken in a round (by ``id``): the frame, what became of it, and whether its
        effects are recorded :data:`Op` (else a robot here's actions, performed in place)."""
        self._starts: dict[str, Outcome] = {}
        self.rounds = 0
        """Round trips to the workers so far (rounds of frames, robots' timers, the starts)."""
        self.waited_cpu = 0.0
        """CPU seconds a worker spent in a round beyond what this process spent meanwhile, summed
        over the rounds: the time this process waits for its workers when each has a CPU."""
        context = multiprocessing.get_context(method)
        if method == "fork" and scenario is not None and groups:
            share_site_table(scenario)
        self._workers: list[_Worker] = []
        try:
            for i, group in enumerate(groups):
                if method == "fork":
                    own = _Robots(
                        {name: self.machines[name] for name in group},
                        {name: self.gates[name] for name in group},
                        self.swarm,
                    )
                    self._workers.append(_Worker(i, context, _forked_worker, (own,)))
                else:
                    self._workers.append(_Worker(i, context, _spawned_worker, (scenario, group, receipted)))
        except BaseException:
            self.close()
            raise
        for name, i in self._owner.items():  # these robots live in the workers from now on
            self.machines[name] = _Remote(name, i)
            del self.gates[name]

    # ----------------------------------------------------------------- lifetime

    def close(self) -> None:
        """Stop every worker (idempotent)."""
        workers, self._workers = self._workers, []
        for worker in workers:
            worker.stop()

    def __enter__(self) -> ParallelEventLoop:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def fetch(self, attribute: str) -> dict[str, object]:
        """Every robot's ``attribute`` (picklable), by robot id in the loop's order."""
        for worker in self._workers:
            worker.ask("attribute", attribute)
        found = {name: getattr(self.machines[name], attribute) for name in self._here}
        for worker in self._workers:
            found |= worker.answer()
        return {name: found[name] for name in self.robots if name in found}

    def crash(self, name: str) -> None:
        if any(d.recipient == name for d, _, _ in self._results.values()):
            # it already handled frames the serial run would now drop
            raise SimulationError(f"cannot crash {name} between the frames of one instant in parallel")
        super().crash(name)

    # ----------------------------------------------------------------- the robots' work

    def _start_machine(self, name: str) -> None:
        if name not in self._owner:
            super()._start_machine(name)
            return
        if not self._starts:  # a start depends on nothing but the time: every robot's in one round
            by_worker = self._split(self._owner, lambda robot: robot)
            for i, group in by_worker.items():
                self._workers[i].ask("start", group, self.now)
            for i, group in by_worker.items():
                self._starts.update(zip(group, self._workers[i].answer(), strict=False))
            self.rounds += 1
            self.waited_cpu += max(self._workers[i].cpu for i in by_worker)
        tag, text, ops = self._starts.pop(name, (_FAILED, f"{name} was not started", []))
        if tag == _FAILED:
            raise SimulationError(text)
        self._replay(name, ops)

    def _dispatch(self, name: str, event: Event) -> None:
        index = self._owner.get(name)
        if index is None:
            super()._dispatch(name, event)
            return
        worker = self._workers[index]
        worker.ask("handle", name, event, self.now)
        tag, text, ops = worker.answer()
        self.rounds += 1
        self.waited_cpu += worker.cpu
        if tag == _FAILED:
            raise SimulationError(text)
        self._replay(name, ops)

    def _deliver(self, d: _Delivery) -> None:
        robot = d.recipient
        if (robot not in self._owner and robot not in self._here) or robot in self.dead:
            super()._deliver(d)
            return
        found = self._results.pop(id(d), None)
        if found is None or found[0] is not d:
            if not self._round(d):  # a robot here, and no worker has a frame now
                super()._deliver(d)
                return
            found = self._results.pop(id(d))
        _, (tag, text, effects), recorded = found
        if tag == _IGNORED:
            return
        if tag == _FAILED:
            raise SimulationError(text)
        if tag == _REJECTED:
            self._count_rejected(d, text)
        else:
            self._count_delivered(d, text)
        if recorded:
            self._replay(robot, effects)
        else:
            self._perform(robot, effects)

    def _round(self, first: _Delivery) -> bool:
        """Hand every frame queued for a live robot at this instant (``first`` the earliest) to
        the workers of their robots, take the frames of the robots here meanwhile, and keep what
        became of each; ``False`` (nothing done) when no worker has a frame."""
        queued = sorted(
            (entry.seq, entry.payload)
            for entry in self._queue
            if entry.time == self.now
            and entry.priority == MESSAGE
            and isinstance(entry.payload, _Delivery)
            and entry.payload.recipient not in self.dead
            and (entry.payload.recipient in self._owner or entry.payload.recipient in self._here)
            and id(entry.payload) not in self._results
        )
        frames = [first, *(d for _, d in queued)]
        remote = [d for d in frames if d.recipient in self._owner]
        if not remote:
            return False
        by_worker = self._split(remote, lambda d: d.recipient)
        for i, group in by_worker.items():
            self._workers[i].ask("deliver", self.now, [(d.recipient, d.key, d.data) for d in group])
        started = time.process_time()
        for d in frames:  # while the workers take theirs
            if d.recipient in self._here:
                taken = take_frame(self.machines, self.gates, d.recipient, d.key, d.data, d.message, self.now)
                if taken[0] == _FAILED:
                    self._results[id(d)] = (d, taken, False)
                    break  # the run stops there: the later frames here are never needed
                self._results[id(d)] = self._recorded_here(d, taken)
        mine = time.process_time() - started
        for i, group in by_worker.items():
            for d, outcome in zip(group, self._workers[i].answer(), strict=False):
                self._results[id(d)] = (d, outcome, True)
        self.rounds += 1
        self.waited_cpu += max(0.0, max(self._workers[i].cpu for i in by_worker) - mine)
        return True

    def _recorded_here(
        self, d: _Delivery, taken: tuple[int, str, list[Action]]
    ) -> tuple[_Delivery, tuple[int, str, list[Any]], bool]:
        """What frame ``d``, taken by a robot here, became, with its effects encoded and rendered
        now, as the workers do theirs, while they work: only their replay is left for the serial
        order.  Actions whose recording raises are kept as they are, to be performed in place
        (where the serial run raises)."""
        tag, text, actions = taken
        try:
            ops = _recorded(self.swarm, d.recipient, actions, self.now, keep_messages=self._own_frames)
        except Exception:
            return (d, taken, False)
        return (d, (tag, text, ops), True)

    def _split(self, items: Iterable[Any], robot_of: Any) -> dict[int, list[Any]]:
        by_worker: dict[int, list[Any]] = {}
        for item in items:
            by_worker.setdefault(self._owner[robot_of(item)], []).append(item)
        return by_worker

    def _replay(self, owner: str, ops: list[Op]) -> None:
        """Carry out ``owner``'s recorded effects here, in order, as :func:`perform` would have."""
        for op in ops:
            what = op[0]
            if what == _SEND:
                to, frame = op[1], op[2]
                made_from = op[3] if len(op) > 3 else None  # recorded here, with its message
                if (
                    made_from is None
                    and self._own_frames
                    and owner not in self.dead
                    and self._taken_here(to, owner)
                ):
                    # the gates here are handed the message, as the serial bus hands it over
                    made_from = bus_message(frame.data)
                self.post(owner, to, frame, made_from)
            elif what == _LOG:
                self.log.append(op[1])
            elif what == _START:
                self.timers.start(owner, op[1], op[2])
            else:
                self.timers.cancel(owner, op[1])

    def _taken_here(self, to: str, sender: str) -> bool:
        """Whether a frame from ``sender`` to ``to`` reaches a machine of this process."""
        if to == BROADCAST:
            return bool(self._here - {sender})
        return to == AUCTIONEER_ID or to in self._here


# --------------------------------------------------------------------------- how many workers

AUTO_SINGLE_WORK = 20000
"""Robots x tasks from which ``auto`` runs workers.  Measured on an idle 2-core machine
(docs/BENCHMARKS.md, "`simulate` on main after the eighth pass"), parallel wall time against
serial in fresh processes: visit-only 10 x 100 (1,000) 1.57x, 20 x 200 (4,000) 1.27x, 50 x 500
(25,000) 0.96x; 10 x 40 mixed 1.26x (with pair floors its pair questions are few, so team tasks
no longer make a run worth sharing out)."""

AUTO_MIN_ROBOTS = 4
"""Fewer robots than this: ``auto`` stays serial (a worker's share would be one robot)."""


def usable_cpus() -> int:
    """CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def idle_cpus() -> float:
    """CPUs not in use by the rest of the machine: usable ones less the 1-minute load average."""
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):  # no load average here: assume an idle machine
        load = 0.0
    return usable_cpus() - load


def auto_workers(scenario: Scenario) -> int:
    """How many processes ``--workers auto`` shares ``scenario``'s robots among: 2 when the
    instance is large enough to pay for the workers' start and round trips (:data:`AUTO_SINGLE_WORK`,
    :data:`AUTO_MIN_ROBOTS`) and a CPU is idle; else 1.

    An idle CPU because on a busy machine each round trip waits for the scheduler: measured
    on 2 cores at load 8-12 (docs/BENCHMARKS.md), 20 x 200 visit-only took 2.9x the serial wall
    time in parallel for the same CPU.  Never more than 2: that is what was measured (a 2-core
    machine); the auctioneer's serial share (~25 % at 50 x 500) caps what more would give.
    The choice changes no result, only the time.
    """
    robots = len(scenario.robots)
    if robots < AUTO_MIN_ROBOTS or idle_cpus() < 1.0:
        return 1
    return 2 if robots * len(scenario.tasks) >= AUTO_SINGLE_WORK else 1
