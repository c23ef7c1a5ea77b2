"""The deterministic discrete-event simulator: the market's state machines on a simulated clock.

One :class:`~auctioneer.auctioneer.Auctioneer` and one :class:`~agents.robot.RobotAgent` per robot
talk over an in-process bus that carries the **encoded bytes** of every message
(:func:`protocol.codec.encode` on send, :func:`protocol.codec.decode` on delivery), so the codec is
exercised exactly as on the wire.  Messages take zero market time.  Events are ordered by
``(time, priority, sequence)``: at equal times every pending message is delivered first, then peer
events (a robot joins or dies), then timers, so an auction round whose deadline is "now" closes
only after every bid already sent has arrived.  ``sequence`` is a global counter, so the order never
depends on dict or hash order: the same scenario always gives the same, byte-identical event log.

With ``gates`` (what :func:`simulate` uses) each recipient admits every frame through its own
:class:`protocol.authority.Gate`, on the key the sender's identity puts it on (the key names
the sending machine, whatever the message claims), exactly as a live process does; a refusal
reaches the recipient as ``Rejected(code=reason)`` and is logged as ``rejected``.  The bus made
each frame itself, with the codec's ``encode``, from a message it holds: the gate is handed that
message with the bytes (``Gate.admit(encoded_from=...)``) and runs every check on them, skipping
only the parse and validation whose answer is that message (``decode(encode(m)) == m``);
``decode_own_frames=True`` decodes every frame again, as before (the receivers then get equal
copies, not the sender's object).  The live runtime always decodes the bytes it receives.

A journaling auctioneer's records go to a :class:`MemoryJournal`; :meth:`EventLoop.crash` and
:meth:`EventLoop.restart_auctioneer` kill it and bring a new one back from what a ``kill -9``
would have left of its ledger (the durable records), as ``meetmarket auctioneer --state`` does.

Times are market seconds.  The log is one JSON object per line: every delivered message (``msg``),
every fired timer (``timer``), every peer event (``peer``), every ``Log`` action (``log``) and,
with fault injection, every frame dropped, duplicated or delayed (``fault``).
A delivered message's line is written when the log is read (:class:`EventLog`), from the frame's
bytes, which the deliveries of one broadcast share: a run keeps one copy of each frame, not one
rendered line per recipient, and renders each frame once however many robots it reached.  So is
the line of a ``Log`` action whose detail holds plain values only (kept as a copy of them).
"""

from __future__ import annotations

import functools
import heapq
import json
import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, NamedTuple

from auctioneer.results import Results, results_document
from launch_scripts.drive.build import build_auctioneer, build_robot, buy_compiled_search, has_team_tasks
from launch_scripts.drive.collector import collector_paused
from launch_scripts.drive.faults import DELIVERED, Fate, FaultInjector, FaultPlan
from launch_scripts.drive.kernel import (
    MESSAGE,
    PEER,
    Machine,
    TimerHeap,
    UnknownActionError,
    handled_before_timer,
    perform,
)
from launch_scripts.drive.reliable import DeliveryStats, ReceiptedDelivery, merged
from protocol.actions import (
    BROADCAST,
    Action,
    Event,
    Log,
    PeerJoined,
    PeerLost,
    Rejected,
    Resumed,
    Send,
    TimerFired,
)
from protocol.authority import Gate, Refusal, limits_for
from protocol.codec import SharedDecoding
from protocol.json_types import JsonObject
from protocol.keys import key_for_send
from protocol.messages import AUCTIONEER_ID, Message

if TYPE_CHECKING:
    from launch_scripts.scenario.schema import Scenario

SIM_MAX_ATTEMPTS = 200
"""Sends of one frame before receipted delivery gives it up in the simulator: its re-sends all
happen within the instant of the loss, while a delayed copy may still be on its way, so it needs
more of them than a live link (30 at 30 % drops and 25 % delays gave up about one frame a run)."""

MAX_EVENTS = 2_000_000
"""A run that needs more events than this is live-locked (machines answering each other forever)."""


class SimulationError(RuntimeError):
    """The simulation cannot go on (a live-lock, or a machine raised)."""


Encoder = Callable[[Message], bytes]
Decoder = Callable[[bytes], Message]


def _default_codec() -> tuple[Encoder, Decoder, type[Exception]]:
    from protocol.codec import ProtocolError, decode, encode

    return encode, decode, ProtocolError


@dataclass
class MemoryJournal:
    """A ledger in memory: every record appended, and how many of them are durable (committed)."""

    records: list[str] = field(default_factory=list)
    durable: int = 0

    def append(self, record: str, *, durable: bool) -> None:
        self.records.append(record)
        if durable:
            self.durable = len(self.records)

    def after_crash(self) -> list[str]:
        """What a crash leaves: the records up to the last durable one."""
        return self.records[: self.durable]


@dataclass
class _Delivery:
    sender: str
    recipient: str
    data: bytes
    key: str = ""
    message: Message | None = None
    """What ``data`` is the default codec's encoding of (``None``: decode ``data``)."""


@dataclass
class _PeerEvent:
    robot: str
    lost: bool


class _Entry(NamedTuple):
    """A queued event, ordered by ``(time, priority, seq)``: a tuple, so the heap compares it in
    C (``seq`` is unique, so ``payload`` is never compared)."""

    time: float
    priority: int
    seq: int
    payload: _Delivery | _PeerEvent


_Delivered = tuple[float, str, str, str, bytes]
"""A delivered message as the log keeps it: (time s, from, to, kind, frame)."""


class _Logged(NamedTuple):
    """A machine's ``Log`` action as the log keeps it until its line is read: the detail is a
    copy of plain values only (:func:`_settled`), so the line rendered later is the line it
    would have been when it was logged."""

    owner: str
    level: str
    event: str
    detail: dict[str, Any]
    now: float


_PLAIN = frozenset({str, int, float, bool, type(None)})
"""The types of detail values a line may be rendered from later: none can change."""


def _settled(detail: Mapping[str, Any]) -> dict[str, Any] | None:
    """A copy of ``detail`` that renders as it does now whatever happens to its values later:
    plain values as they are, a list or tuple of plain values as a tuple (json renders both
    alike); ``None`` if a value is anything else (render it now)."""
    out: dict[str, Any] = {}
    for key, value in detail.items():
        kind = type(value)
        if kind in _PLAIN:
            out[key] = value
        elif (kind is list or kind is tuple) and all(type(item) in _PLAIN for item in value):
            out[key] = tuple(value)
        else:
            return None
    return out


class EventLog(Sequence[str]):
    """The event log: one JSON line per entry (sorted keys, compact), rendered when read.

    Entries are kept as lines, except delivered messages, kept as their frame (shared by every
    delivery of it) until a line is asked for; each frame's JSON is rendered once per read; and
    ``Log`` actions whose detail holds plain values only, kept as those values (a run that is
    never asked for its log never renders them: most lines of a large run are such logs).
    """

    def __init__(self) -> None:
        self._entries: list[str | _Delivered | _Logged] = []
        self._frame_text: tuple[bytes, str] | None = None

    def append(self, line: str) -> None:
        self._entries.append(line)

    def append_action(self, owner: str, action: Log, now: float) -> None:
        """The line of ``owner``'s ``action`` at ``now`` (s), :func:`log_line`'s, rendered when
        read if its detail allows (:func:`_settled`), else now."""
        detail = _settled(action.detail)
        if detail is None:
            self._entries.append(log_line(owner, action, now))
        else:
            self._entries.append(_Logged(owner, action.level, action.event, detail, now))

    def append_delivery(self, t: float, sender: str, recipient: str, kind: str, data: bytes) -> None:
        self._entries.append((t, sender, recipient, kind, data))

    def __len__(self) -> int:
        return len(self._entries)

    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, slice):
            return [self._line(e) for e in self._entries[index]]
        return self._line(self._entries[index])

    def __iter__(self) -> Iterator[str]:
        return (self._line(e) for e in self._entries)

    def _line(self, entry: str | _Delivered | _Logged) -> str:
        if isinstance(entry, str):
            return entry
        if isinstance(entry, _Logged):
            return _log_text(entry.owner, entry.level, entry.event, entry.detail, entry.now)
        t, sender, recipient, kind, data = entry
        # json.dumps of {"t", "type": "msg", "from", "to", "kind", "msg"} with sorted keys, put
        # together from its parts so the frame's JSON is rendered once for all its deliveries
        remembered = self._frame_text
        if remembered is not None and remembered[0] is data:
            text = remembered[1]
        else:
            text = _dumps(_frame_as_json(data))
            self._frame_text = (data, text)
        return (
            f'{{"from":{_json_text(sender)},"kind":{_json_text(kind)},"msg":{text},'
            f'"t":{_json_number(t)},"to":{_json_text(recipient)},"type":"msg"}}'
        )


@dataclass
class Stats:
    """Counters of one run."""

    events: int = 0
    messages: int = 0
    bytes: int = 0
    timers: int = 0
    rejected: int = 0
    dropped: int = 0
    by_kind: dict[str, int] = field(default_factory=dict)


class EventLoop:
    """The bus, clock and timers that drive a set of machines.

    ``machines`` maps an address to its machine: :data:`~protocol.messages.AUCTIONEER_ID` for the
    auctioneer, the robot ids for the robots (``Send(to=BROADCAST)`` reaches every robot but the
    sender).  ``encode``/``decode``/``decode_error`` default to :mod:`protocol.codec`; with the
    default ``encode`` the gates are handed each frame's message (module docstring) unless
    ``decode_own_frames``.
    Messages and peer events wait on one queue, timers in a :class:`~launch_scripts.drive.kernel.TimerHeap`;
    the next event is the earlier of the two by the kernel's ordering rule.
    """

    def __init__(
        self,
        machines: Mapping[str, Machine],
        *,
        encode: Encoder | None = None,
        decode: Decoder | None = None,
        decode_error: type[Exception] | None = None,
        max_events: int = MAX_EVENTS,
        gates: Mapping[str, Gate] | None = None,
        swarm: str = "",
        faults: FaultInjector | None = None,
        journal: MemoryJournal | None = None,
        decode_own_frames: bool = False,
    ) -> None:
        # frames are handed to the gates with their message only if the codec's encode made them
        self._own_frames = encode is None and not decode_own_frames
        if encode is None or decode is None or decode_error is None:
            default_encode, default_decode, default_error = _default_codec()
            encode = encode or default_encode
            decode = decode or default_decode
            decode_error = decode_error or default_error
        self._encode = encode
        self._decode = decode
        self._decode_error = decode_error
        self.machines = dict(machines)
        self.robots = [name for name in self.machines if name != AUCTIONEER_ID]
        self.now = 0.0
        self.log = EventLog()
        self.stats = Stats()
        self.dead: set[str] = set()
        self._queue: list[_Entry] = []
        self._seq = 0
        self.timers = TimerHeap()
        self._max_events = max_events
        self.gates = dict(gates or {})
        self.swarm = swarm
        self.faults = faults
        self.journal = journal

    # ----------------------------------------------------------------- scheduling

    def _push(self, time: float, priority: int, payload: _Delivery | _PeerEvent) -> None:
        self._seq += 1
        heapq.heappush(self._queue, _Entry(time, priority, self._seq, payload))

    def schedule_peer(self, robot: str, at: float, *, lost: bool = True) -> None:
        """At market time ``at`` robot ``robot`` dies (``lost``) or joins."""
        self._push(at, PEER, _PeerEvent(robot, lost))

    # ----------------------------------------------------------------- running

    def start(self, order: Iterable[str] | None = None) -> None:
        """Start every machine at time 0 (the auctioneer first, then robots in order).

        Each robot's :class:`PeerJoined` reaches the auctioneer just before that robot starts, as a
        liveliness token appears before the robot's first message.
        """
        names = list(order) if order is not None else list(self.machines)
        if AUCTIONEER_ID in names:
            names.remove(AUCTIONEER_ID)
            names.insert(0, AUCTIONEER_ID)
        for name in names:
            if name != AUCTIONEER_ID and AUCTIONEER_ID in self.machines:
                self._record({"type": "peer", "event": "joined", "robot": name})
                self._dispatch(AUCTIONEER_ID, PeerJoined(robot=name))
            self._start_machine(name)

    def _start_machine(self, name: str) -> None:
        """Start machine ``name`` now and perform what it returns."""
        self._perform(name, self._call(name, "start", self.now))

    def step(self) -> bool:
        """Process the next event; ``False`` when there is none."""
        return self._step(float("inf"))

    def _step(self, horizon: float) -> bool:
        """Process the next event if it is due by ``horizon``; ``False`` when there is none."""
        timer_at = self.timers.next_at()
        queue = self._queue
        entry: _Entry | None = None
        if queue and (timer_at is None or handled_before_timer(queue[0].time, queue[0].priority, timer_at)):
            if queue[0].time > horizon:
                return False
            entry = heapq.heappop(queue)
            self.now = max(self.now, entry.time)
        elif timer_at is None or timer_at > horizon:
            return False
        else:
            at, owner, name = self.timers.pop()
            self.now = max(self.now, at)
        self.stats.events += 1
        if self.stats.events > self._max_events:
            raise SimulationError(
                f"more than {self._max_events} events by t={self.now:.6g} s: the machines never settle"
            )
        if entry is None:
            self._fire(owner, name)
        elif isinstance(entry.payload, _Delivery):
            self._deliver(entry.payload)
        else:
            self._peer(entry.payload)
        return True

    def run(self, *, until: Callable[[], bool], horizon: float = float("inf")) -> bool:
        """Step until ``until()`` holds (``True``), or no event is left before ``horizon``."""
        while not until():
            if not self._step(horizon):  # the next event (the earliest) is after the horizon
                return until()
        return True

    def close(self) -> None:
        """Release what the loop holds (nothing here; the parallel loop stops its workers)."""

    def crash(self, name: str) -> None:
        """Machine ``name`` dies now (``kill -9``): its timers go, messages to it are dropped.  The
        others are told nothing (a dead auctioneer's robots only see it gone)."""
        self.dead.add(name)
        self.timers.cancel_all(name)
        self._record({"type": "crash", "who": name})

    def restart_auctioneer(self, machine: Machine, *, term: int, gate: Gate | None = None) -> None:
        """Bring a new auctioneer ``machine`` (built like the dead one, journaling) back from the
        durable part of the journal, in life ``term``; the robots alive now are its ``alive``."""
        if self.journal is None:
            raise SimulationError("restart_auctioneer needs an EventLoop with a journal")
        records = self.journal.after_crash()
        self.journal = MemoryJournal(list(records), len(records))
        replay = getattr(machine, "replay", None)
        if replay is None:
            raise SimulationError("the auctioneer machine cannot replay a journal")
        armed = replay(records)
        self.machines[AUCTIONEER_ID] = machine
        self.dead.discard(AUCTIONEER_ID)
        if gate is not None:
            self.gates[AUCTIONEER_ID] = gate
        self._record({"type": "restart", "who": AUCTIONEER_ID, "records": len(records), "term": term})
        self._perform(AUCTIONEER_ID, armed)
        alive = tuple(r for r in self.robots if r not in self.dead)
        self._dispatch(AUCTIONEER_ID, Resumed(term=term, alive=alive))

    # ----------------------------------------------------------------- events

    def _deliver(self, d: _Delivery) -> None:
        if d.recipient in self.dead:
            self.stats.dropped += 1
            self._record({"type": "dropped", "from": d.sender, "to": d.recipient})
            return
        gate = self.gates.get(d.recipient)
        if gate is not None:
            verdict = gate.admit(d.key, d.data, self.now, encoded_from=d.message)
            if verdict is None:
                return
            if isinstance(verdict, Refusal):
                self._count_rejected(d, verdict.reason)
                self._dispatch(d.recipient, verdict.rejected())
                return
            message: Event = verdict
        else:
            try:
                message = self._decode(d.data)
            except self._decode_error as exc:
                reason = str(exc)
                self._count_rejected(d, reason)
                self._dispatch(d.recipient, Rejected(sender_hint=d.sender, reason=reason))
                return
        self._count_delivered(d, kind_of(message))
        self._dispatch(d.recipient, message)

    def _count_rejected(self, d: _Delivery, reason: str) -> None:
        """Count and log frame ``d`` refused by its recipient's gate (or codec) for ``reason``."""
        self.stats.rejected += 1
        self._record({"type": "rejected", "from": d.sender, "to": d.recipient, "reason": reason})

    def _count_delivered(self, d: _Delivery, kind: str) -> None:
        """Count and log frame ``d``, a message of ``kind``, handed to its recipient."""
        self.stats.messages += 1
        self.stats.bytes += len(d.data)
        self.stats.by_kind[kind] = self.stats.by_kind.get(kind, 0) + 1
        self.log.append_delivery(self.now, d.sender, d.recipient, kind, d.data)

    def _fire(self, owner: str, name: str) -> None:
        if owner in self.dead:
            return
        self.stats.timers += 1
        self._record({"type": "timer", "who": owner, "name": name})
        self._dispatch(owner, TimerFired(name=name))

    def _peer(self, event: _PeerEvent) -> None:
        if event.lost:
            if event.robot in self.dead or event.robot not in self.machines:
                return
            self.dead.add(event.robot)
            self.timers.cancel_all(event.robot)
            self._record({"type": "peer", "event": "lost", "robot": event.robot})
            if AUCTIONEER_ID in self.machines:
                self._dispatch(AUCTIONEER_ID, PeerLost(robot=event.robot))
        else:
            self.dead.discard(event.robot)
            self._record({"type": "peer", "event": "joined", "robot": event.robot})
            if AUCTIONEER_ID in self.machines:
                self._dispatch(AUCTIONEER_ID, PeerJoined(robot=event.robot))

    # ----------------------------------------------------------------- actions

    def _call(self, name: str, method: str, *args: Any) -> list[Action]:
        """Machine ``name``'s ``method(*args)`` (``start`` or ``handle``); what it raises is a
        :class:`SimulationError` naming the machine and the time."""
        try:
            actions: list[Action] = getattr(self.machines[name], method)(*args)
        except Exception as exc:
            raise SimulationError(machine_failure(name, self.now, exc)) from exc
        return actions

    def _dispatch(self, name: str, event: Event) -> None:
        self._perform(name, self._call(name, "handle", event, self.now))

    def _perform(self, owner: str, actions: list[Action]) -> None:
        try:
            perform(owner, actions, self.now, self.timers, self, self.journal)
        except UnknownActionError as exc:
            raise SimulationError(str(exc)) from None

    def log_action(self, owner: str, action: Log) -> None:
        self.log.append_action(owner, action, self.now)

    def send(self, sender: str, action: Send) -> None:
        """Put ``action``'s message, encoded, on the bus at the present time (kernel ``Effects``)."""
        if sender in self.dead:
            return
        message = action.message
        data = self._encode(message)
        key = key_for_send(self.swarm, action, sender=sender) if self.gates else ""
        made_from = message if self._own_frames else None
        self.post(sender, action.to, Frame(data, key, message.kind, message.msg_id), made_from)

    def post(self, sender: str, to: str, frame: Frame, made_from: Message | None = None) -> None:
        """Put ``frame``, encoded by ``sender`` for ``to``, on the bus at the present time
        (``made_from``: the message it is the default codec's encoding of, for the gates)."""
        if sender in self.dead:
            return
        if to == BROADCAST:
            recipients = [r for r in self.robots if r != sender]
        elif to in self.machines:
            recipients = [to]
        else:
            self.stats.dropped += 1
            self._record({"type": "undeliverable", "from": sender, "to": to})
            return
        data, key = frame.data, frame.key
        for recipient in recipients:
            fate = DELIVERED if self.faults is None else self.faults.fate()
            if fate != DELIVERED:
                self._record_fault(sender, recipient, frame, fate)
            for delay in fate:
                self._push(self.now + delay, MESSAGE, _Delivery(sender, recipient, data, key, made_from))

    def _record_fault(self, sender: str, recipient: str, frame: Frame, fate: Fate) -> None:
        what = "dropped" if not fate else "duplicated" if len(fate) > 1 else "delayed"
        entry: dict[str, Any] = {"type": "fault", "fault": what, "from": sender, "to": recipient}
        entry |= {"kind": frame.kind, "msg_id": frame.msg_id}
        if what == "delayed":
            entry["delay"] = fate[0]
        self._record(entry)

    def _record(self, entry: dict[str, Any]) -> None:
        self.log.append(_dumps({"t": self.now, **entry}))


class Frame(NamedTuple):
    """A message as the bus carries it: its encoding ``data``, the ``key`` it is sent on, and
    its ``kind`` and ``msg_id`` (for the fault log)."""

    data: bytes
    key: str
    kind: str
    msg_id: str


def kind_of(event: Event) -> str:
    """What the log calls a delivered ``event``: a message's kind, else its type's name."""
    return str(getattr(event, "kind", type(event).__name__))


def machine_failure(name: str, now: float, exc: BaseException) -> str:
    """The :class:`SimulationError` text for machine ``name`` raising ``exc`` at ``now`` (s)."""
    return f"{name} raised {type(exc).__name__} at t={now!r} s: {exc}"


def log_line(owner: str, action: Log, now: float) -> str:
    """The event log's line for ``owner``'s ``action`` at market time ``now`` (s)."""
    return _log_text(owner, action.level, action.event, action.detail, now)


def _log_text(owner: str, level: str, event: str, detail: Mapping[str, Any], now: float) -> str:
    """:func:`log_line` from the parts of the action."""
    # _dumps({"t", "type": "log", "who", "level", "event", "detail"}), its sorted keys written
    # out: json.dumps renders a value nested as it renders it alone, so only the detail
    # (the one part that differs line to line) is rendered here
    return (
        f'{{"detail":{_dumps(detail)},"event":{_json_text(event)},'
        f'"level":{_json_text(level)},"t":{_json_number(now)},'
        f'"type":"log","who":{_json_text(owner)}}}'
    )


def _dumps(value: Any) -> str:
    """``json.dumps(value, sort_keys=True, separators=(",", ":"), default=_jsonable)``, with one
    encoder for every line (``json.dumps`` with options builds a new one per call)."""
    return _ENCODER.encode(value)


@functools.lru_cache(maxsize=4096)
def _json_text(text: str) -> str:
    """``_dumps(text)`` of a string (ids, kinds, log events: few distinct ones, each rendered
    once)."""
    return _dumps(text)


def _json_number(value: float) -> str:
    """``_dumps(value)``: a finite float is its ``repr``, as json renders it."""
    if type(value) is float and math.isfinite(value):
        return repr(value)
    return _dumps(value)


def _frame_as_json(data: bytes) -> Any:
    """A frame for the log: the JSON it carries (the codec's frames are JSON), else its text."""
    try:
        return json.loads(data)
    except ValueError:
        return data.decode("utf-8", "backslashreplace")


def _jsonable(value: Any) -> Any:
    if isinstance(value, (set, frozenset)):
        return sorted(value)
    if isinstance(value, tuple):
        return list(value)
    if hasattr(value, "model_dump"):
        return value.model_dump(mode="json")
    return repr(value)


_ENCODER = json.JSONEncoder(sort_keys=True, separators=(",", ":"), default=_jsonable)


# ----------------------------------------------------------------------------- scenarios


@dataclass(frozen=True)
class SimResult:
    """The outcome of :func:`simulate`: the results JSON (docs/CONTRACTS.md) and the event log."""

    results: JsonObject
    log: Sequence[str]
    finished: bool
    end_time: float
    stats: Stats
    delivery: JsonObject | None = None
    """With faults: the injected faults and receipted delivery's counters (also in ``results``)."""
    rounds: int = 0
    """Round trips to the worker processes (0: the robots ran in this process)."""
    waited_cpu: float = 0.0
    """CPU s the workers spent beyond this process in the same rounds: what this process waits
    for them when every process has a CPU (``ParallelEventLoop.waited_cpu``)."""

    @cached_property
    def document(self) -> Results:
        """``results`` as the typed :class:`~auctioneer.results.Results` model."""
        return Results.model_validate(self.results)

    @property
    def log_text(self) -> str:
        return "".join(line + "\n" for line in self.log)

    def write_log(self, path: str | Path) -> None:
        Path(path).write_text(self.log_text, encoding="utf-8")


def _gate(scenario: Scenario, name: str, decoding: SharedDecoding) -> Gate:
    """Machine ``name``'s gate in a simulation of ``scenario``."""
    return Gate(
        scenario.name,
        name,
        roster=scenario.robot_ids,
        open_joining=scenario.market.open_joining,
        limits=limits_for(len(scenario.tasks)),
        decoding=decoding,
    )


def robot_gates(scenario: Scenario, names: Iterable[str]) -> dict[str, Gate]:
    """The gates of robots ``names`` of ``scenario`` (sharing their parsing: one process)."""
    decoding = SharedDecoding()
    return {name: _gate(scenario, name, decoding) for name in names}


def _receipted(machine: Machine, name: str, scenario: Scenario) -> ReceiptedDelivery:
    return ReceiptedDelivery(machine, name, scenario.name, resend_after=0.0, max_attempts=SIM_MAX_ATTEMPTS)


def robot_machines(scenario: Scenario, names: Iterable[str], *, receipted: bool) -> dict[str, Machine]:
    """Robots ``names`` of ``scenario`` as :func:`simulate` runs them (``receipted``: with faults)."""
    team_tasks = has_team_tasks(scenario)
    robots: dict[str, Machine] = {name: build_robot(scenario, name, team_tasks=team_tasks) for name in names}
    if receipted:
        return {name: _receipted(m, name, scenario) for name, m in robots.items()}
    return robots


def simulate(
    scenario: Scenario,
    faults: FaultPlan | None = None,
    *,
    auctioneer_crash: tuple[float, float] | None = None,
    decode_own_frames: bool = False,
    workers: int | Literal["auto"] = 1,
) -> SimResult:
    """Run ``scenario`` to the end (every task done, failed or cancelled) or to ``[sim] horizon``.

    With ``faults`` (:mod:`launch_scripts.drive.faults`) every delivery draws its fate from the
    plan's seed, and every machine runs with receipted delivery
    (:mod:`launch_scripts.drive.reliable`, re-sending at the same instant: the bus takes no time).
    With ``auctioneer_crash = (at, down)`` the auctioneer journals, dies at market time ``at`` (s)
    and a new one resumes from the journal ``down`` seconds later (if the market is not over by
    then), as a ``kill -9`` and a restart with ``--state`` would (not with ``faults``).
    Deterministic: the same scenario (and faults) give the same results and a byte-identical log.
    ``decode_own_frames``: every gate parses and validates every frame (see the module docstring;
    the same results and log, slower).
    ``workers``: robots' work in that many worker processes
    (:mod:`launch_scripts.drive.parallel`; the same results and log to the byte; 1: in this
    process; ``"auto"``: :func:`~launch_scripts.drive.parallel.auto_workers` decides).
    Automatic garbage collection is off for the call and back as it was on return
    (:mod:`launch_scripts.drive.collector`).
    """
    if faults is not None and auctioneer_crash is not None:
        raise ValueError("simulate: an auctioneer crash with faults injected is not supported")
    if workers == "auto":
        from launch_scripts.drive.parallel import auto_workers

        workers = auto_workers(scenario)
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise ValueError(f"simulate: workers must be an integer >= 1 or 'auto', got {workers!r}")
    workers = min(workers, len(scenario.robots))  # a worker with no robot would only cost
    with collector_paused():  # the run's caches make the collector's passes dear (its module)
        return _simulate(scenario, faults, auctioneer_crash, decode_own_frames, workers)


def _simulate(
    scenario: Scenario,
    faults: FaultPlan | None,
    auctioneer_crash: tuple[float, float] | None,
    decode_own_frames: bool,
    workers: int,
) -> SimResult:
    """:func:`simulate` with its arguments checked (``workers`` a number)."""
    buy_compiled_search(scenario)  # every robot prices in this process (or in a forked copy)
    auctioneer = build_auctioneer(scenario)
    machines: dict[str, Machine] = {AUCTIONEER_ID: auctioneer}
    wrapped: list[ReceiptedDelivery] = []
    if faults is not None:
        wrapped = [_receipted(auctioneer, AUCTIONEER_ID, scenario)]
        machines = {AUCTIONEER_ID: wrapped[0]}
    machines |= robot_machines(scenario, scenario.robot_ids, receipted=faults is not None)
    wrapped += [
        m for name, m in machines.items() if name != AUCTIONEER_ID and isinstance(m, ReceiptedDelivery)
    ]
    decoding = SharedDecoding()  # a broadcast is parsed and validated once for every robot
    gates = {name: _gate(scenario, name, decoding) for name in machines}
    injector = None if faults is None else FaultInjector(faults, "sim")
    journal = None
    if auctioneer_crash is not None:
        auctioneer.journal = True
        journal = MemoryJournal()
    loop: EventLoop
    if workers > 1:
        from launch_scripts.drive.parallel import ParallelEventLoop

        parallel = ParallelEventLoop(
            machines,
            workers=workers,
            gates=gates,
            scenario=scenario,
            receipted=faults is not None,
            swarm=scenario.name,
            faults=injector,
            journal=journal,
            decode_own_frames=decode_own_frames,
        )
        loop = parallel
    else:
        loop = EventLoop(
            machines,
            gates=gates,
            swarm=scenario.name,
            faults=injector,
            journal=journal,
            decode_own_frames=decode_own_frames,
        )
    try:
        for robot in scenario.robots:
            if robot.fail_at is not None:
                loop.schedule_peer(robot.id, robot.fail_at, lost=True)
        loop.start(order=[AUCTIONEER_ID, *scenario.robot_ids])
        if auctioneer_crash is not None:
            at, down = auctioneer_crash
            if not loop.run(until=lambda: bool(auctioneer.finished), horizon=at):
                loop.crash(AUCTIONEER_ID)
                loop.run(until=lambda: False, horizon=at + down)
                auctioneer = build_auctioneer(scenario)
                auctioneer.journal = True
                loop.restart_auctioneer(auctioneer, term=2, gate=_gate(scenario, AUCTIONEER_ID, decoding))
        finished = loop.run(until=lambda: bool(auctioneer.finished), horizon=scenario.sim.horizon)
        delivery: JsonObject | None = None
        if injector is not None and faults is not None:
            sides = [w.stats for w in wrapped]
            if workers > 1:  # the robots' wrappers counted in the workers
                fetched = parallel.fetch("stats").values()
                sides = [wrapped[0].stats, *(s for s in fetched if isinstance(s, DeliveryStats))]
            delivery = {"faults": faults.describe(), **dict(sorted(injector.counts.items()))}
            delivery |= merged(sides)
    finally:
        loop.close()
    document = results_document(
        auctioneer.results(), scenario=scenario.name, seed=scenario.seed, delivery=delivery
    )
    return SimResult(
        results=document.to_json(),
        log=loop.log,
        finished=finished,
        end_time=loop.now,
        stats=loop.stats,
        delivery=delivery,
        rounds=parallel.rounds if workers > 1 else 0,
        waited_cpu=parallel.waited_cpu if workers > 1 else 0.0,
    )
