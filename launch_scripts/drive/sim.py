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
reaches the recipient as ``Rejected(code=reason)`` and is logged as ``rejected``.

Times are market seconds.  The log is one JSON object per line: every delivered message (``msg``),
every fired timer (``timer``), every peer event (``peer``) and every ``Log`` action (``log``).
"""

from __future__ import annotations

import heapq
import json
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from protocol.actions import (
    BROADCAST,
    Action,
    CancelTimer,
    Event,
    Log,
    PeerJoined,
    PeerLost,
    Rejected,
    Send,
    StartTimer,
    TimerFired,
)
from protocol.authority import Gate, Refusal, limits_for
from protocol.keys import key_for_send
from protocol.messages import AUCTIONEER_ID, Message

if TYPE_CHECKING:
    from agents.robot import RobotAgent
    from auctioneer.auctioneer import Auctioneer
    from launch_scripts.scenario.schema import Scenario

# Priorities at equal times (lower first).
DELIVER, PEER, TIMER = 0, 1, 2

MAX_EVENTS = 2_000_000
"""A run that needs more events than this is live-locked (machines answering each other forever)."""


class Machine(Protocol):
    """A sans-I/O state machine: the auctioneer or a robot agent."""

    def start(self, now: float) -> list[Action]: ...

    def handle(self, event: Event, now: float) -> list[Action]: ...


class SimulationError(RuntimeError):
    """The simulation cannot go on (a live-lock, or a machine raised)."""


Encoder = Callable[[Message], bytes]
Decoder = Callable[[bytes], Message]


def _default_codec() -> tuple[Encoder, Decoder, type[Exception]]:
    from protocol.codec import ProtocolError, decode, encode

    return encode, decode, ProtocolError


@dataclass
class _Delivery:
    sender: str
    recipient: str
    data: bytes
    key: str = ""


@dataclass
class _Timer:
    owner: str
    name: str


@dataclass
class _PeerEvent:
    robot: str
    lost: bool


@dataclass(order=True)
class _Entry:
    time: float
    priority: int
    seq: int
    payload: _Delivery | _Timer | _PeerEvent = field(compare=False)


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
    sender).  ``encode``/``decode``/``decode_error`` default to :mod:`protocol.codec`.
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
    ) -> None:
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
        self.log: list[str] = []
        self.stats = Stats()
        self.dead: set[str] = set()
        self._queue: list[_Entry] = []
        self._seq = 0
        self._timers: dict[tuple[str, str], int] = {}
        self._max_events = max_events
        self.gates = dict(gates or {})
        self.swarm = swarm

    # ----------------------------------------------------------------- scheduling

    def _push(self, time: float, priority: int, payload: _Delivery | _Timer | _PeerEvent) -> int:
        self._seq += 1
        heapq.heappush(self._queue, _Entry(time, priority, self._seq, payload))
        return self._seq

    def schedule_peer(self, robot: str, at: float, *, lost: bool = True) -> None:
        """At market time ``at`` robot ``robot`` dies (``lost``) or joins."""
        self._push(at, PEER, _PeerEvent(robot, lost))

    @property
    def pending(self) -> int:
        return len(self._queue)

    @property
    def next_time(self) -> float | None:
        return self._queue[0].time if self._queue else None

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
            self._perform(name, self._call(name, lambda m: m.start(self.now)))

    def step(self) -> bool:
        """Process the next event; ``False`` when there is none."""
        self._drop_stale_timers()
        if not self._queue:
            return False
        entry = heapq.heappop(self._queue)
        self.now = max(self.now, entry.time)
        self.stats.events += 1
        if self.stats.events > self._max_events:
            raise SimulationError(
                f"more than {self._max_events} events by t={self.now:.6g} s: the machines never settle"
            )
        payload = entry.payload
        if isinstance(payload, _Delivery):
            self._deliver(payload)
        elif isinstance(payload, _Timer):
            self._fire(payload)
        else:
            self._peer(payload)
        return True

    def _drop_stale_timers(self) -> None:
        """Pop cancelled or replaced timers off the top, so they never move the clock."""
        while self._queue:
            top = self._queue[0]
            if not isinstance(top.payload, _Timer):
                return
            if self._timers.get((top.payload.owner, top.payload.name)) == top.seq:
                return
            heapq.heappop(self._queue)

    def run(self, *, until: Callable[[], bool], horizon: float = float("inf")) -> bool:
        """Step until ``until()`` holds (``True``), or no event is left before ``horizon``."""
        while not until():
            self._drop_stale_timers()
            if not self._queue or self._queue[0].time > horizon:
                return until()
            self.step()
        return True

    # ----------------------------------------------------------------- events

    def _deliver(self, d: _Delivery) -> None:
        if d.recipient in self.dead:
            self.stats.dropped += 1
            self._record({"type": "dropped", "from": d.sender, "to": d.recipient})
            return
        gate = self.gates.get(d.recipient)
        if gate is not None:
            verdict = gate.admit(d.key, d.data, self.now)
            if verdict is None:
                return
            if isinstance(verdict, Refusal):
                self.stats.rejected += 1
                self._record(
                    {"type": "rejected", "from": d.sender, "to": d.recipient, "reason": verdict.reason}
                )
                rejected = Rejected(sender_hint=verdict.sender, reason=verdict.detail, code=verdict.reason)
                self._dispatch(d.recipient, rejected)
                return
            message: Event = verdict
        else:
            try:
                message = self._decode(d.data)
            except self._decode_error as exc:
                self.stats.rejected += 1
                reason = str(exc)
                self._record({"type": "rejected", "from": d.sender, "to": d.recipient, "reason": reason})
                self._dispatch(d.recipient, Rejected(sender_hint=d.sender, reason=reason))
                return
        kind = str(getattr(message, "kind", type(message).__name__))
        self.stats.messages += 1
        self.stats.bytes += len(d.data)
        self.stats.by_kind[kind] = self.stats.by_kind.get(kind, 0) + 1
        self._record(
            {
                "type": "msg",
                "from": d.sender,
                "to": d.recipient,
                "kind": kind,
                "msg": _frame_as_json(d.data),
            }
        )
        self._dispatch(d.recipient, message)

    def _fire(self, timer: _Timer) -> None:
        del self._timers[(timer.owner, timer.name)]
        if timer.owner in self.dead:
            return
        self.stats.timers += 1
        self._record({"type": "timer", "who": timer.owner, "name": timer.name})
        self._dispatch(timer.owner, TimerFired(name=timer.name))

    def _peer(self, event: _PeerEvent) -> None:
        if event.lost:
            if event.robot in self.dead or event.robot not in self.machines:
                return
            self.dead.add(event.robot)
            for key in [k for k in self._timers if k[0] == event.robot]:
                del self._timers[key]
            self._record({"type": "peer", "event": "lost", "robot": event.robot})
            if AUCTIONEER_ID in self.machines:
                self._dispatch(AUCTIONEER_ID, PeerLost(robot=event.robot))
        else:
            self.dead.discard(event.robot)
            self._record({"type": "peer", "event": "joined", "robot": event.robot})
            if AUCTIONEER_ID in self.machines:
                self._dispatch(AUCTIONEER_ID, PeerJoined(robot=event.robot))

    # ----------------------------------------------------------------- actions

    def _call(self, name: str, fn: Callable[[Machine], list[Action]]) -> list[Action]:
        try:
            return fn(self.machines[name])
        except Exception as exc:
            raise SimulationError(f"{name} raised {type(exc).__name__} at t={self.now!r} s: {exc}") from exc

    def _dispatch(self, name: str, event: Event) -> None:
        self._perform(name, self._call(name, lambda m: m.handle(event, self.now)))

    def _perform(self, owner: str, actions: list[Action]) -> None:
        for action in actions:
            if isinstance(action, Send):
                self._send(owner, action)
            elif isinstance(action, StartTimer):
                at = max(float(action.at), self.now)
                seq = self._push(at, TIMER, _Timer(owner, action.name))
                self._timers[(owner, action.name)] = seq
            elif isinstance(action, CancelTimer):
                self._timers.pop((owner, action.name), None)
            elif isinstance(action, Log):
                self._record(
                    {
                        "type": "log",
                        "who": owner,
                        "level": action.level,
                        "event": action.event,
                        "detail": action.detail,
                    }
                )
            else:
                raise SimulationError(f"{owner} returned an unknown action {action!r}")

    def _send(self, sender: str, action: Send) -> None:
        if sender in self.dead:
            return
        data = self._encode(action.message)
        key = ""
        if self.gates:
            key = key_for_send(self.swarm, action, sender=sender)
        if action.to == BROADCAST:
            recipients = [r for r in self.robots if r != sender]
        elif action.to in self.machines:
            recipients = [action.to]
        else:
            self.stats.dropped += 1
            self._record({"type": "undeliverable", "from": sender, "to": action.to})
            return
        for recipient in recipients:
            self._push(self.now, DELIVER, _Delivery(sender, recipient, data, key))

    def _record(self, entry: dict[str, Any]) -> None:
        line = {"t": self.now, **entry}
        self.log.append(json.dumps(line, sort_keys=True, separators=(",", ":"), default=_jsonable))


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


# ----------------------------------------------------------------------------- scenarios


@dataclass(frozen=True)
class SimResult:
    """The outcome of :func:`simulate`: the results JSON (docs/CONTRACTS.md) and the event log."""

    results: dict[str, Any]
    log: tuple[str, ...]
    finished: bool
    end_time: float
    stats: Stats

    @property
    def log_text(self) -> str:
        return "".join(line + "\n" for line in self.log)

    def write_log(self, path: str | Path) -> None:
        Path(path).write_text(self.log_text, encoding="utf-8")


def build_machines(scenario: Scenario) -> tuple[Auctioneer, dict[str, RobotAgent]]:
    """One auctioneer and one robot agent per robot, as the scenario describes them.

    The auctioneer's bid window and ack timeout come from ``[sim]`` (market seconds): the
    ``[market]`` values are wall seconds for live runs.
    """
    from agents.robot import RobotAgent
    from auctioneer.auctioneer import Auctioneer
    from auctioneer.config import MarketConfig

    market = MarketConfig(
        objective=scenario.market.objective,
        clearing=scenario.market.clearing,
        team_bids=scenario.market.team_bids,
        bid_window=scenario.sim.bid_window,
        ack_timeout=scenario.sim.ack_timeout,
        open_joining=scenario.market.open_joining,
    )
    swarm = scenario.name
    auctioneer = Auctioneer(
        swarm,
        scenario.protocol_tasks(),
        market,
        scenario.robot_ids,
        cancellations=scenario.cancellations,
    )
    world = scenario.world
    robots = {
        robot.id: RobotAgent(robot.id, swarm, world, robot.position, robot.speed) for robot in scenario.robots
    }
    return auctioneer, robots


def simulate(scenario: Scenario) -> SimResult:
    """Run ``scenario`` to the end (every task done, failed or cancelled) or to ``[sim] horizon``.

    Deterministic: the same scenario gives the same results and a byte-identical log.
    """
    auctioneer, robots = build_machines(scenario)
    machines: dict[str, Machine] = {AUCTIONEER_ID: auctioneer, **robots}
    open_joining = scenario.market.open_joining
    gates = {
        name: Gate(
            scenario.name,
            name,
            roster=scenario.robot_ids,
            open_joining=open_joining,
            limits=limits_for(len(scenario.tasks)),
        )
        for name in machines
    }
    loop = EventLoop(machines, gates=gates, swarm=scenario.name)
    for robot in scenario.robots:
        if robot.fail_at is not None:
            loop.schedule_peer(robot.id, robot.fail_at, lost=True)
    loop.start(order=[AUCTIONEER_ID, *scenario.robot_ids])
    finished = loop.run(until=lambda: bool(auctioneer.finished), horizon=scenario.sim.horizon)
    results = dict(auctioneer.results())
    results["scenario"] = scenario.name
    results["seed"] = scenario.seed
    return SimResult(
        results=results,
        log=tuple(loop.log),
        finished=finished,
        end_time=loop.now,
        stats=loop.stats,
    )
