"""The zenoh driver for one state machine (an ``Auctioneer`` or a ``RobotAgent``) in one process.

The state machines are sans-I/O (``start(now)``, ``handle(event, now) -> [Action]``); this module
is the thin layer that moves their bytes over zenoh and gives them a clock:

- zenoh callbacks only enqueue ``(arrival wall time, key, raw bytes)`` (or a liveliness change) on
  one queue: a slow handler must never stall zenoh's callback threads (they also deliver other samples);
- one worker thread admits each frame through the receiving side's authority
  (:class:`protocol.authority.Gate`: sender from the key, roster, rate, strict decoding, kinds,
  replay; a refusal is logged and becomes a ``Rejected`` event, never a crash), calls
  ``handle(event, now)`` and performs the actions:
  ``Send`` -> ``put`` on ``protocol.keys.key_for_send`` (in this process's identity's chunk of
  the key) with ``CongestionControl.BLOCK`` (bids,
  awards and acks must arrive), ``StartTimer``/``CancelTimer`` -> a timer heap in the worker,
  ``Log`` -> one JSON line on the process log;
- messages and due timers are handled in order of time; a message that arrived before a timer's
  due time is handled first (the simulator's rule: at equal times messages before timers).  A
  message is handled at the present market time, capped at the next due timer's time; a timer
  at its own time, or the present if the worker is late.

Market time is ``(wall seconds since the shared epoch) * time_scale`` (:class:`MarketClock`).  All
processes of a swarm share one epoch: the auctioneer chooses it once every expected robot's
liveliness token is up, publishes it on the swarm's clock key (and answers queries for it, for
robots that join later), and only then starts; a robot starts when it learns the clock.

The auctioneer may keep a ledger (:mod:`launch_scripts.drive.ledger`): its records are written
ahead of every action (the machine's ``Persist``), and an auctioneer started on a ledger that
holds a run resumes it: the ledger's clock and message ids, one fencing term more, the robots
re-synced.  There is one auctioneer per swarm: one that finds another's token refuses to start,
one that hears a clock of a life that outranks its own stands down (:data:`EXIT_FENCED`).  When the
market is over it puts its clock on the ``closed`` key; robots leave then, and only wait
(``patience``) when its token goes without it.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import logging
import os
import queue
import sys
import threading
import time
import traceback
from collections import Counter, deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from contextlib import ExitStack
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TextIO

import zenoh

from auctioneer.limits import live_report_slack
from launch_scripts.drive.faults import FaultInjector, FaultPlan, Put, faulty_sender
from launch_scripts.drive.kernel import (
    MESSAGE,
    PEER,
    Journal,
    Machine,
    TimerHeap,
    handled_before_timer,
    perform,
)
from launch_scripts.drive.reliable import ReceiptedDelivery
from launch_scripts.drive.signals import stop_on_signals
from launch_scripts.runtime.callbacks import in_link_order
from launch_scripts.runtime.hub_link import HubLink, watch_hub_link
from launch_scripts.runtime.outbox import Outbox
from launch_scripts.runtime.presence import Change, Presence
from launch_scripts.runtime.silence import SilenceHint, no_clock_detail, robots_missing_detail
from protocol import codec, keys
from protocol.actions import (
    Action,
    Event,
    LocalEvent,
    Log,
    PeerJoined,
    PeerLost,
    Persist,
    Rejected,
    Resumed,
    Send,
    TimerFired,
)
from protocol.authority import Gate, Refusal, id_prefix
from protocol.clock import ClockAnnouncement, decode_clock, encode_clock
from protocol.json_types import JsonObject
from protocol.messages import AUCTIONEER_ID, Message

if TYPE_CHECKING:
    from auctioneer.auctioneer import Auctioneer
    from launch_scripts.drive.ledger import Ledger, LedgerLife

EXIT_FENCED = 4
"""Exit code of an auctioneer that found another live auctioneer on its swarm (or whose ledger is
in use), or stood down when it heard a life of higher rank: it never awards beside another.  Also
of a robot that found another process holding its own id's token: it never bids beside it."""
RIVAL_PROBE_SECONDS = 3.0
"""How long an auctioneer (a robot) waits for another auctioneer's token (its own id's) to go
before it refuses to start (a killed one's token lingers until the hub notices its session is
gone)."""

LOGGER_NAME = "meetmarket.live"
CALL_AHEAD = 0.5
"""Wall seconds a call's deadline may lie ahead of this process's clock and still stop it."""
POLL_INTERVAL = 0.1
"""Seconds the worker sleeps at most between checks of its stop flag and parent process."""
STALL_CONFIRM = 0.5
"""Seconds a worker that was stopped waits for zenoh to report the hub link closed."""
RESEND_AFTER = 0.1
"""Wall seconds before receipted delivery re-sends an unconfirmed frame on a link whose round
trip it has not measured yet (a re-send too soon only costs a duplicate)."""
MIN_RESEND_AFTER = 0.015
"""Wall seconds a measured re-send wait is at least (a round trip through the hub is ~1 ms; a
peer's worker busy pricing makes it longer, and the estimate follows)."""
MAX_RESEND_AFTER = 2.0
"""Wall seconds the doubling wait between re-sends grows to at most."""


# --------------------------------------------------------------------------- the market clock


@dataclass(frozen=True, slots=True)
class MarketClock:
    """Market time = (wall seconds since ``epoch``) × ``time_scale``, or ``held_at`` while held.

    ``epoch`` is Unix time (s) shared by every process of a swarm; ``time_scale`` is market
    seconds per wall second (10: robots move ten times faster than real time).  ``holds``: the
    auctioneer stops the clock while it deliberates, so that bidding takes no market time, as in
    the simulator; while it stands, ``held_at`` is the market time (s) and nothing later is due.
    """

    epoch: float
    time_scale: float
    holds: bool = False
    held_at: float | None = None

    def __post_init__(self) -> None:
        if not (self.time_scale > 0 and self.time_scale < float("inf")):
            raise ValueError(f"time_scale must be a positive number, got {self.time_scale!r}")

    def market_time(self, wall: float) -> float:
        """Market seconds at Unix time ``wall`` (never negative)."""
        if self.held_at is not None:
            return self.held_at
        return max(0.0, (wall - self.epoch) * self.time_scale)

    def wall_time(self, market: float) -> float:
        """Unix time at which the market clock reads ``market`` seconds (``inf``: not while the
        clock stands still)."""
        if self.held_at is not None and market >= self.held_at:
            return float("inf")
        return self.epoch + market / self.time_scale

    def now(self) -> float:
        return self.market_time(time.time())

    def held(self, market: float) -> MarketClock:
        """This clock stopped at ``market`` seconds."""
        return MarketClock(epoch=self.epoch, time_scale=self.time_scale, holds=self.holds, held_at=market)

    def resumed(self, wall: float) -> MarketClock:
        """This clock running again from where it stands, as of Unix time ``wall``."""
        if self.held_at is None:
            return self
        epoch = wall - self.held_at / self.time_scale
        return MarketClock(epoch=epoch, time_scale=self.time_scale, holds=self.holds)

    def to_bytes(self, swarm: str, term: int = 0, life: int = 0) -> bytes:
        """The clock frame, naming the auctioneer life (``term``, incarnation ``life``) that puts it."""
        return encode_clock(
            swarm, self.epoch, self.time_scale, holds=self.holds, held_at=self.held_at, term=term, life=life
        )

    @classmethod
    def from_bytes(cls, data: bytes, swarm: str) -> MarketClock:
        """The clock announced in ``data`` (:func:`protocol.clock.decode_clock`: the strict
        decoder); a ``ValueError`` (a ``RemoteProtocolError``) with a reason if it is not one."""
        clock = decode_clock(data, swarm)
        return cls(epoch=clock.epoch, time_scale=clock.time_scale, holds=clock.holds, held_at=clock.held_at)


# --------------------------------------------------------------------------- structured logging


class JsonLineFormatter(logging.Formatter):
    """One JSON object per line: ``{"wall", "level", "node", "event", ...detail}``."""

    def __init__(self, node: str) -> None:
        super().__init__()
        self.node = node

    def format(self, record: logging.LogRecord) -> str:
        line: dict[str, Any] = {
            "wall": round(record.created, 4),
            "level": record.levelname.lower(),
            "node": self.node,
        }
        fields = getattr(record, "fields", None)
        if isinstance(fields, dict):
            line.update(fields)
        else:
            line["event"] = "message"
            line["text"] = record.getMessage()
        if record.exc_info:
            line["traceback"] = "".join(traceback.format_exception(*record.exc_info))
        return json.dumps(line, default=str)


def configure_logging(node: str, level: str = "info", stream: TextIO | None = None) -> logging.Logger:
    """The process's JSON-lines logger (to stderr unless ``stream`` is given)."""
    logger = logging.getLogger(LOGGER_NAME)
    logger.handlers.clear()
    handler = logging.StreamHandler(stream or sys.stderr)
    handler.setFormatter(JsonLineFormatter(node))
    logger.addHandler(handler)
    logger.setLevel(level.upper())
    logger.propagate = False
    return logger


_LEVELS = {
    "debug": logging.DEBUG,
    "info": logging.INFO,
    "warning": logging.WARNING,
    "error": logging.ERROR,
}


_RESERVED_FIELDS = frozenset({"wall", "level", "node", "event", "market_time"})


def log_event(
    logger: logging.Logger,
    level: str,
    event: str,
    detail: Mapping[str, object] | None = None,
    /,
    **more: object,
) -> None:
    """One JSON log line (a value JSON cannot hold is logged as its ``str``); ``detail`` keys
    that clash with the line's own get a ``detail_`` prefix (a state machine's ``Log.detail`` may
    well contain ``"event"``)."""
    fields: dict[str, object] = {"event": event}
    for key, value in itertools.chain((detail or {}).items(), more.items()):
        fields[f"detail_{key}" if key in _RESERVED_FIELDS and key in fields else key] = value
    logger.log(_LEVELS.get(level, logging.INFO), event, extra={"fields": fields})


# --------------------------------------------------------------------------- the driver


@dataclass(frozen=True, slots=True)
class _Inbound:
    arrival: float
    """Unix time (s) the callback saw it."""
    key: str
    payload: bytes | None = None
    local: LocalEvent | None = None
    clock: MarketClock | None = None
    """A new announcement of the market clock (it stopped or runs again)."""


Decoder = Callable[[bytes], Message]
KeyForSend = Callable[[str, Send], str]


@dataclass
class DriverStats:
    """What one driver saw and did, for the run report and the benchmark."""

    received: Counter[str] = field(default_factory=Counter)
    sent: Counter[str] = field(default_factory=Counter)
    rejected: int = 0
    refusals: Counter[str] = field(default_factory=Counter)
    """Frames the gate refused, by reason."""
    handler_errors: int = 0
    timers_fired: int = 0

    def as_dict(self) -> JsonObject:
        return {
            "received": dict(self.received),
            "sent": dict(self.sent),
            "rejected": self.rejected,
            "refusals": dict(sorted(self.refusals.items())),
            "handler_errors": self.handler_errors,
            "timers_fired": self.timers_fired,
        }


class LiveDriver:
    """Drives one state machine: zenoh callbacks enqueue, :meth:`run_worker` handles.

    ``publish(key, payload)`` performs a ``Send`` (a BLOCK ``put`` in production; tests may pass
    anything).  ``finished()`` is polled after every step; when it returns true the worker stops.
    ``key_check(key, message)`` may return a reason to refuse a message that arrived on a key it
    does not belong on (e.g. a bid on another robot's bid key); the default accepts everything.
    With ``alive_senders_only`` a message whose sender holds no liveliness token (as of the
    ``PeerJoined``/``PeerLost`` events handled so far) is refused the same way: on the live bus
    liveliness, not a self-declared ``RobotState``, says who is in the swarm.

    With a ``gate`` (:class:`protocol.authority.Gate`, what the nodes use) every frame is admitted
    by it instead of ``decode``: a refusal is logged (``refused_on_arrival``) and handed to the
    machine as ``Rejected(code=reason)``; refusals for a sender over its frame rate are reported
    at most once a second each, as one ``Rejected`` with their count.

    Hub outages (:mod:`launch_scripts.runtime.hub_link`): with an ``outbox`` every ``Send`` goes
    through it (held while the hub is away, the last lease's frames sent again on its return).
    While ``hold()`` is true no timer fires (the auctioneer's, from the hub's loss until the
    robots are back: a round must not close on bids the outage swallowed); messages handled
    meanwhile are handled no later than the next timer's time, as if they had arrived before
    it.  With ``stall_after`` (s) and a ``link``, a worker that did not run for that long (the
    process was stopped: SIGSTOP) and whose hub link then closed was dropped by the hub, and so
    declared lost by the auctioneer, which re-auctions all its unfinished work: the machine gets
    ``PeerLost(robot=<itself>)`` at the market time it stopped, before any late timer.
    """

    def __init__(
        self,
        *,
        machine: Machine | None,
        node_id: str,
        swarm: str,
        publish: Callable[[str, bytes], None],
        logger: logging.Logger,
        finished: Callable[[], bool] = lambda: False,
        key_for_send: KeyForSend = keys.key_for_send,
        decode: Decoder = codec.decode,
        encode: Callable[[Message], bytes] = codec.encode,
        decode_errors: tuple[type[BaseException], ...] = (codec.ProtocolError,),
        key_check: Callable[[str, Message], str | None] | None = None,
        alive_senders_only: bool = False,
        wall: Callable[[], float] = time.time,
        gate: Gate | None = None,
        outbox: Outbox | None = None,
        hold: Callable[[], bool] = lambda: False,
        stall_after: float | None = None,
        link: HubLink | None = None,
        after_step: Callable[[LiveDriver], None] | None = None,
    ) -> None:
        self.machine = machine
        self._after_step = after_step
        self._wall = wall
        self.outbox = outbox
        self._hold = hold
        self._stall_after = stall_after
        self._link = link
        self._beat: tuple[float, float] | None = None
        """(wall, worker thread CPU) seconds at the worker's last check."""
        self.node_id = node_id
        self.swarm = swarm
        self._publish = publish
        if key_for_send is keys.key_for_send:
            # The key names this process's identity, whatever a message claims.
            key_for_send = lambda swarm, send: keys.key_for_send(swarm, send, sender=node_id)  # noqa: E731
        self._key_for_send = key_for_send
        self.gate = gate
        self._floods: Counter[str] = Counter()
        # per sender, the first and last arrival (Unix s) of the frames counted in ``_floods``
        self._flood_spans: dict[str, tuple[float, float]] = {}
        self._floods_reported = 0.0
        self._decode = decode
        self._encode = encode
        self._decode_errors = decode_errors
        self.logger = logger
        self._finished = finished
        self._key_check = key_check
        self._alive_senders_only = alive_senders_only
        self.alive_peers: set[str] = set()
        """Robots whose liveliness token is up, in the order the worker handled the changes."""
        self._inbox: queue.SimpleQueue[_Inbound] = queue.SimpleQueue()
        self._pending: deque[_Inbound] = deque()
        self.timers = TimerHeap()
        self._stop = threading.Event()
        self._last_now = 0.0
        self.clock: MarketClock | None = None
        self._running_since = -1.0
        """Market time (s) the clock last started running again after a hold."""
        self.stats = DriverStats()
        self.done = threading.Event()
        """Set when the worker has stopped (finished, asked to stop, or crashed)."""
        self.failure: BaseException | None = None
        self.journal: Journal | None = None
        """Where a journaling machine's ``Persist`` records go (the auctioneer's ledger)."""
        self.starter: Callable[[float], list[Action]] | None = None
        """What :meth:`begin` calls instead of ``machine.start`` (a resume from a ledger)."""

    # ---- called from zenoh callback threads: enqueue only
    def on_sample(self, sample: zenoh.Sample) -> None:
        self._inbox.put(_Inbound(self._wall(), str(sample.key_expr), sample.payload.to_bytes()))

    def on_bytes(self, key: str, payload: bytes) -> None:
        self._inbox.put(_Inbound(self._wall(), key, payload))

    def on_local(self, event: LocalEvent, key: str = "") -> None:
        self._inbox.put(_Inbound(self._wall(), key, local=event))

    def on_clock(self, clock: MarketClock) -> None:
        """A later announcement of the market clock, applied in order with the messages."""
        self._inbox.put(_Inbound(self._wall(), "", clock=clock))

    def stop(self) -> None:
        self._stop.set()
        self._inbox.put(_Inbound(self._wall(), "", local=None))  # wake the worker

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    # ---- the worker
    def run_worker(self, clock: MarketClock, *, alive: Callable[[], bool] = lambda: True) -> None:
        """Start the machine on ``clock`` and handle events until stopped or finished.

        ``alive()`` is checked every :data:`POLL_INTERVAL` (e.g. "is my parent process still
        there"); when it turns false the worker stops.
        """
        try:
            self.begin(clock)
            while not self._stop.is_set() and not self._finished():
                self._wait_for_work()
                self.check_stall()
                if self.outbox is not None:
                    self.outbox.flush()
                self.handle_due()
                if not alive():
                    log_event(self.logger, "warning", "parent_gone")
                    break
            self.report_floods(self._last_now, force=True)
        except BaseException as error:  # a crash of the worker must still end the process
            self.failure = error
            self.logger.error(
                "worker_crashed",
                exc_info=True,
                extra={"fields": {"event": "worker_crashed", "error": repr(error)}},
            )
        finally:
            self.done.set()

    def begin(self, clock: MarketClock) -> None:
        """Start the machine on ``clock`` (what :meth:`run_worker` does first)."""
        self.clock = clock
        if self.machine is None:
            raise RuntimeError("LiveDriver: no state machine to drive")
        self._last_now = max(self._last_now, clock.market_time(self._wall()))
        start = self.machine.start if self.starter is None else self.starter
        self._perform(start(self._last_now))

    @property
    def last_now(self) -> float:
        """The market time (s) of the last event handled."""
        return self._last_now

    def set_clock(self, clock: MarketClock) -> None:
        """Follow ``clock`` from now on.  A clock that stands at a market time this driver has
        already passed (the announcement took its trip while our clock ran on) sets the driver
        back to it: while the auctioneer deliberates, every process is at the instant it held."""
        before = self.clock
        self.clock = clock
        if clock.held_at is not None:
            self._last_now = min(self._last_now, clock.held_at)
        elif before is not None and before.held_at is not None:
            self._running_since = before.held_at

    def _stop_at_call(self, message: Any, now: float) -> float:
        """The market time to handle ``message`` at, stopping a holding clock at a call.

        A holding auctioneer stops its clock when a round opens, at the call's deadline, and
        says so on the clock key; that frame comes before the call over one link (subscribers
        run in link order), but not with a zenoh-python that runs each callback on its own
        thread, nor when the two take different routes.  So a (trade) call that is newer than the clock's last
        restart stops the clock here at its deadline, and the call is handled at that instant.
        """
        clock = self.clock
        if (
            clock is None
            or not clock.holds
            or clock.held_at is not None
            or message.kind not in ("call_for_bids", "trade_call")
            or message.sender != AUCTIONEER_ID
            or not message.deadline > self._running_since
            # a call from the future is no hold of ours (a forged frame on an insecure swarm)
            or message.deadline > self._market_now() + CALL_AHEAD * clock.time_scale
        ):
            return now
        self.set_clock(clock.held(message.deadline))
        self._last_now = float(message.deadline)
        return self._last_now

    def _market_now(self) -> float:
        assert self.clock is not None
        return self.clock.market_time(self._wall())

    def _now_for_message(self) -> float:
        """Market time to handle a message at: the present, but not past the next due timer.

        A message handled before a timer arrived before that timer was due: it must not look
        as if it came after (a bid that arrived in time is never late because the worker was
        busy).  Otherwise the present, so the machine's own deadlines start from when it acts.
        """
        now = self._market_now()
        next_at = self.timers.next_at()
        if next_at is not None:
            now = min(now, next_at)
        self._last_now = max(self._last_now, now)
        return self._last_now

    def _wait_for_work(self) -> None:
        """Move queued items to the pending ones, blocking until one arrives or a timer is due."""
        assert self.clock is not None
        if not self._pending:
            next_at = self.timers.next_at()
            timeout = POLL_INTERVAL
            if next_at is not None and not self._hold():
                timeout = min(timeout, max(0.0, self.clock.wall_time(next_at) - self._wall()))
            try:
                item = self._inbox.get(timeout=timeout) if timeout > 0 else self._inbox.get_nowait()
            except queue.Empty:
                return
            self._pending.append(item)
        self._drain_inbox()

    def _drain_inbox(self) -> None:
        while True:
            try:
                self._pending.append(self._inbox.get_nowait())
            except queue.Empty:
                return

    def handle_due(self) -> None:
        """Handle everything that is due by the wall clock, in the kernel's order (messages and
        peer events that arrived by a timer's due time before it)."""
        assert self.clock is not None
        while not self._stop.is_set():
            if self._after_step is not None:
                self._after_step(self)  # e.g. hold or release the market clock
            self._drain_inbox()  # what arrived while we were busy may precede a timer
            next_at = self.timers.next_at()
            timer_wall = None if next_at is None else self.clock.wall_time(next_at)
            first = self._pending[0] if self._pending else None
            if first is not None and (
                timer_wall is None
                or handled_before_timer(first.arrival, MESSAGE if first.local is None else PEER, timer_wall)
            ):
                self._handle_inbound(self._pending.popleft())
            elif timer_wall is not None and timer_wall <= self._wall() and not self._hold():
                at, _, name = self.timers.pop()
                self.stats.timers_fired += 1
                # Never before its time; when the worker is late, the present, unless the clock
                # holds: then what the timer starts can stop the clock at the timer's own instant
                # (a round opened by a release at 5 s opens at 5 s, as in the simulator).
                if self.clock.holds:
                    self._last_now = max(self._last_now, at)
                else:
                    self._last_now = max(self._last_now, at, self._market_now())
                self._dispatch(TimerFired(name=name), self._last_now)
            else:
                # Nothing due: the over-rate frames counted since the last report are reported
                # now, not only when the next one arrives (a flood that stopped would otherwise
                # stay unreported until this process exits).
                self.report_floods(self._last_now)
                return
            if self._finished():
                return

    def check_stall(self) -> None:
        """Notice that this process did not run for ``stall_after`` seconds (see the class
        docstring); called by the worker before it handles anything due."""
        now, cpu = self._wall(), time.thread_time()
        before, self._beat = self._beat, (now, cpu)
        if self._stall_after is None or self._link is None or before is None:
            return
        # Off-CPU time only: a long computation in the worker is not a stall.
        if (now - before[0]) - (cpu - before[1]) <= self._stall_after:
            return
        before_wall = before[0]
        # The hub noticed our silence when our lease expired; we notice its closing the link as
        # soon as zenoh's threads run again.  Wait a moment for it before acting on late timers.
        deadline = time.monotonic() + STALL_CONFIRM
        while not self._link.lost_since(before_wall) and time.monotonic() < deadline:
            time.sleep(0.01)
        dropped = self._link.lost_since(before_wall)
        assert self.clock is not None
        stopped_at = max(self._last_now, self.clock.market_time(before_wall))
        log_event(
            self.logger,
            "warning",
            "stalled",
            seconds=round(now - before_wall, 3),
            dropped_by_hub=dropped,
            market_time=round(stopped_at, 4),
        )
        if dropped:
            self._last_now = stopped_at
            self._dispatch(PeerLost(robot=self.node_id), stopped_at)
        self._beat = (self._wall(), time.thread_time())

    def _handle_inbound(self, item: _Inbound) -> None:
        if item.clock is not None:
            self.set_clock(item.clock)
            return
        now = self._now_for_message()
        if item.local is not None:
            if isinstance(item.local, PeerJoined):
                self.alive_peers.add(item.local.robot)
            elif isinstance(item.local, PeerLost):
                self.alive_peers.discard(item.local.robot)
            self._dispatch(item.local, now)
            return
        if item.payload is None:
            return  # a wake-up from stop()
        if self.gate is not None:
            self._admit(item, now)
            return
        try:
            message = self._decode(item.payload)
        except self._decode_errors as error:
            self.stats.rejected += 1
            reason = str(error) or type(error).__name__
            log_event(
                self.logger,
                "warning",
                "decode_failed",
                key=item.key,
                reason=reason,
                size=len(item.payload),
            )
            self._dispatch(Rejected(sender_hint=item.key, reason=reason), now)
            return
        if message.sender == self.node_id:
            return  # our own broadcast echoed back by zenoh
        refusal: str | None = None
        if message.swarm != self.swarm:
            refusal = f"message for swarm {message.swarm!r} on a {self.swarm!r} key"
        elif self._alive_senders_only and message.sender not in self.alive_peers:
            refusal = f"sender {message.sender!r} holds no liveliness token in swarm {self.swarm!r}"
        elif self._key_check is not None:
            refusal = self._key_check(item.key, message)
        if refusal is not None:
            self.stats.rejected += 1
            log_event(
                self.logger,
                "warning",
                "refused_on_arrival",
                key=item.key,
                reason=refusal,
                sender=message.sender,
                kind=message.kind,
            )
            self._dispatch(Rejected(sender_hint=message.sender, reason=refusal), now)
            return
        self.stats.received[message.kind] += 1
        self._dispatch(message, self._stop_at_call(message, now))

    def _admit(self, item: _Inbound, now: float) -> None:
        assert self.gate is not None and item.payload is not None
        verdict = self.gate.admit(item.key, item.payload, item.arrival)
        if verdict is None:
            return  # our own frame coming back
        if isinstance(verdict, Refusal):
            self.stats.rejected += 1
            self.stats.refusals[verdict.reason] += 1
            if verdict.reason == "rate_limited":
                self._floods[verdict.sender] += 1
                first, last = self._flood_spans.get(verdict.sender, (item.arrival, item.arrival))
                self._flood_spans[verdict.sender] = (min(first, item.arrival), max(last, item.arrival))
                self.report_floods(now)
                return
            log_event(
                self.logger,
                "warning",
                "refused_on_arrival",
                key=item.key[:200],
                reason=verdict.reason,
                why=verdict.detail,
                sender=verdict.sender,
                size=len(item.payload),
                arrival=item.arrival,
            )
            self._dispatch(verdict.rejected(), now)
            return
        message = verdict
        if self._alive_senders_only and message.sender not in self.alive_peers:
            refusal = f"sender {message.sender!r} holds no liveliness token in swarm {self.swarm!r}"
            self.stats.rejected += 1
            self.stats.refusals["sender_not_alive"] += 1
            log_event(
                self.logger,
                "warning",
                "refused_on_arrival",
                key=item.key,
                reason="sender_not_alive",
                why=refusal,
                sender=message.sender,
                kind=message.kind,
            )
            self._dispatch(Rejected(sender_hint=message.sender, reason=refusal, code="sender_not_alive"), now)
            return
        self.stats.received[message.kind] += 1
        self._dispatch(message, self._stop_at_call(message, now))

    def report_floods(self, now: float, *, force: bool = False) -> None:
        """Hand the machine the rate-limited refusals counted since the last report (at most
        once a wall second, or now with ``force``).  Called on every over-rate frame and
        whenever the worker has nothing due, so the last of a flood is reported about a second
        after it, whether or not another frame follows."""
        if not self._floods or (not force and self._wall() < self._floods_reported + 1.0):
            return
        self._floods_reported = self._wall()
        floods, self._floods = self._floods, Counter()
        spans, self._flood_spans = self._flood_spans, {}
        for sender, count in sorted(floods.items()):
            detail = f"{count} frames from {sender!r} over the rate limit"
            first, last = spans[sender]
            log_event(
                self.logger,
                "warning",
                "refused_on_arrival",
                reason="rate_limited",
                sender=sender,
                count=count,
                first_arrival=first,
                last_arrival=last,
            )
            if self.machine is not None:
                self._dispatch(
                    Rejected(sender_hint=sender, reason=detail, code="rate_limited", count=count), now
                )

    def _dispatch(self, event: Event, now: float) -> None:
        assert self.machine is not None
        try:
            actions = self.machine.handle(event, now)
        except Exception as error:
            # A bug in a state machine: log it loudly, keep serving the other events.
            self.stats.handler_errors += 1
            self.logger.error(
                "handler_error",
                exc_info=True,
                extra={
                    "fields": {
                        "event": "handler_error",
                        "input": type(event).__name__,
                        "error": repr(error),
                        "market_time": now,
                    }
                },
            )
            return
        if self._after_step is not None:
            self._after_step(self)  # before the sends: a clock that stops must precede the call
        self._perform(actions)

    def _perform(self, actions: Iterable[Action]) -> None:
        perform(self.node_id, peer_frames_first(actions), self._last_now, self.timers, self, self.journal)

    def send(self, owner: str, action: Send) -> None:
        """Publish ``action``'s message on its key (kernel ``Effects``)."""
        publish = self._publish if self.outbox is None else self.outbox.publish
        publish(self._key_for_send(self.swarm, action), self._encode(action.message))
        self.stats.sent[action.message.kind] += 1

    def log_action(self, owner: str, action: Log) -> None:
        """A machine's ``Log`` as a JSON line, with the market time (kernel ``Effects``)."""
        fields = {"market_time": round(self._last_now, 4), **action.detail}
        log_event(self.logger, action.level, action.event, fields)


def peer_frames_first(actions: Iterable[Action]) -> list[Action]:
    """``actions`` with the frames for robots (peers, or every robot) put before the frames for
    the auctioneer; each group keeps its order, and so does everything that is no ``Send``.

    The simulator delivers every frame of a step before anything sent in answer to one of them.
    On the bus the auctioneer's answer travels auctioneer -> hub -> peer and can overtake a frame
    its sender put *after* the frame answered: a robot acks an award, then broadcasts its new
    ``RobotState``; the last ack opens the next round, and a peer that gets that call first ranks
    its pair partners on the winner's old state (it invites others than in the simulator, and
    the market goes another way).  The same holds for the first call, which the last robot's
    state for the auctioneer opens.  Put before the frame the auctioneer answers, a frame for a
    peer is routed by the hub first, and one link delivers in order, so it reaches the peer ahead
    of the answer.  A list without frames for both is returned as it is.
    """
    actions = list(actions)
    sends = [a for a in actions if isinstance(a, Send)]
    if all(a.to != AUCTIONEER_ID for a in sends) or all(a.to == AUCTIONEER_ID for a in sends):
        return actions  # nothing to overtake (every auctioneer's list: it sends to robots only)

    def for_peer(action: Action) -> bool:
        return isinstance(action, Send) and action.to != AUCTIONEER_ID

    # a Persist (a journaling machine's record) leads its list and stays first
    lead = [a for a in actions[:1] if isinstance(a, Persist)]
    rest = actions[len(lead) :]
    return [*lead, *(a for a in rest if for_peer(a)), *(a for a in rest if not for_peer(a))]


def bid_on_own_key(swarm: str) -> Callable[[str, Message], str | None]:
    """A ``key_check``: a ``bids`` frame must arrive on its sender's bid key of its auction."""

    def check(key: str, message: Message) -> str | None:
        if message.kind != "bids":
            return None
        try:
            expected = keys.bid_key(swarm, message.auction_id, message.sender)
        except codec.ProtocolError as error:
            return str(error)
        if key != expected:
            return f"bids from {message.sender!r} arrived on {key!r}, not on its own bid key"
        return None

    return check


# --------------------------------------------------------------------------- process plumbing


def blocking_publisher(session: zenoh.Session) -> Callable[[str, bytes], None]:
    """``publish(key, payload)``: a reliable put (BLOCK: never dropped under congestion)."""
    block = zenoh.CongestionControl.BLOCK

    def publish(key: str, payload: bytes) -> None:
        session.put(key, payload, congestion_control=block)

    return publish


def _put_later(delay: float, action: Callable[[], None]) -> None:
    """Run ``action`` after ``delay`` wall seconds on a daemon timer (an injected delay); a put on
    a session that closed meanwhile is a frame lost at exit."""

    def run() -> None:
        with contextlib.suppress(Exception):
            action()

    timer = threading.Timer(delay, run)
    timer.daemon = True
    timer.start()


@dataclass
class Delivery:
    """Fault injection and receipted delivery for one node (``meetmarket ... --faults``)."""

    plan: FaultPlan
    node_id: str
    injector: FaultInjector = field(init=False)
    machine: ReceiptedDelivery | None = None

    def __post_init__(self) -> None:
        self.injector = FaultInjector(self.plan, self.node_id)

    def publisher(self, put: Put) -> Put:
        return faulty_sender(put, self.injector, _put_later)

    def wrap(self, machine: Machine, swarm: str, time_scale: float) -> ReceiptedDelivery:
        """``machine`` with receipted delivery (re-send waits: :data:`RESEND_AFTER`,
        :data:`MIN_RESEND_AFTER`, :data:`MAX_RESEND_AFTER` wall s, in market s)."""
        self.machine = ReceiptedDelivery(
            machine,
            self.node_id,
            swarm,
            resend_after=RESEND_AFTER * time_scale,
            min_resend_after=MIN_RESEND_AFTER * time_scale,
            max_resend_after=MAX_RESEND_AFTER * time_scale,
        )
        return self.machine

    def as_dict(self) -> JsonObject:
        """The injected faults (counts by fate) and receipted delivery's counters."""
        report: JsonObject = {
            "faults": self.plan.describe(),
            **dict(sorted(self.injector.counts.items())),
        }
        if self.machine is not None:
            report |= self.machine.stats.as_dict()
        return report


def parent_watch(parent_pid: int | None) -> Callable[[], bool]:
    """``alive()`` that turns false once ``parent_pid`` is no longer our parent (it died)."""
    if parent_pid is None:
        return lambda: True
    return lambda: os.getppid() == parent_pid


class _Latch:
    """A value set once from a callback thread, awaited from the main thread."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self.value: Any = None

    def set(self, value: Any) -> None:
        if not self._event.is_set():
            self.value = value
            self._event.set()

    def wait(self, timeout: float) -> bool:
        return self._event.wait(timeout)

    def is_set(self) -> bool:
        return self._event.is_set()


def _wait_in_main_thread(
    condition: Callable[[], bool],
    timeout: float | None,
    stopping: Callable[[], bool],
    alive: Callable[[], bool],
    every: Callable[[], None] = lambda: None,
) -> bool:
    """Wait (signals stay deliverable) until ``condition()``; False on timeout, stop or orphan."""
    deadline = None if timeout is None else time.monotonic() + timeout
    while not condition():
        if stopping() or not alive():
            return False
        if deadline is not None and time.monotonic() >= deadline:
            return False
        every()
        time.sleep(0.02)
    return True


def _run_worker_in_thread(
    driver: LiveDriver,
    clock: MarketClock,
    alive: Callable[[], bool],
    every: Callable[[], None] = lambda: None,
) -> None:
    thread = threading.Thread(
        target=driver.run_worker,
        args=(clock,),
        kwargs={"alive": alive},
        name=f"meetmarket-worker-{driver.node_id}",
    )
    thread.start()
    # The main thread only waits (and calls ``every``), so SIGINT/SIGTERM handlers run promptly.
    while thread.is_alive():
        thread.join(timeout=POLL_INTERVAL / 2)
        every()


@dataclass
class HubWatch:
    """One process's view of its hub: the link, who is present, what to send again; and the
    ``hub_lost`` / ``hub_back`` log lines (see :mod:`launch_scripts.runtime.hub_link`)."""

    link: HubLink
    presence: Presence
    outbox: Outbox
    logger: logging.Logger
    _reported_outages: int = 0
    _lost_logged: bool = False

    @classmethod
    def open(
        cls,
        session: zenoh.Session,
        config: zenoh.Config,
        logger: logging.Logger,
        put: Callable[[str, bytes], None] | None = None,
    ) -> HubWatch:
        """The watch of ``session``'s hub; its outbox sends through ``put`` (default: a
        :func:`blocking_publisher`; with faults, the injector in front of one)."""
        from launch_scripts.runtime.zenoh_config import lease_seconds

        link = HubLink()
        presence = Presence(link)
        outbox = Outbox(
            put or blocking_publisher(session),
            link,
            resend_window=lease_seconds(config),
            ready=lambda: presence.ready_to_flush(time.time()),
        )
        return cls(link, presence, outbox, logger)

    def report(self) -> None:
        """Log the hub's loss and return (called from the main thread's wait loops)."""
        if not self.link.connected and not self._lost_logged:
            self._lost_logged = True
            log_event(self.logger, "warning", "hub_lost", hint="waiting for the hub to come back")
        elif self.link.connected and self.link.outages > self._reported_outages:
            self._reported_outages = self.link.outages
            self._lost_logged = False
            back, lost = self.link.restored_at, self.link.lost_at
            away = None if back is None or lost is None else round(back - lost, 3)
            # What the outbox held and sent again is in the final line (``outbox``): it flushes
            # only once the receivers are back too.
            log_event(self.logger, "info", "hub_back", away_s=away)


@dataclass(frozen=True, slots=True, kw_only=True)
class NodeReport:
    """How a node's run ended."""

    exit_code: int
    reason: str
    stats: JsonObject


def run_robot_node(
    make_machine: Callable[[MarketClock], Machine],
    *,
    swarm: str,
    robot_id: str,
    config: zenoh.Config,
    logger: logging.Logger,
    parent_pid: int | None = None,
    clock_timeout: float | None = None,
    stay_after_market: bool = False,
    gate: Gate | None = None,
    faults: FaultPlan | None = None,
    patience: float = 30.0,
) -> NodeReport:
    """Run one robot until stopped (signal, parent gone), the market closes or the auctioneer
    stays away longer than ``patience``.

    Opens the session, subscribes to the robot's keys (``protocol.keys.robot_subscriptions``),
    holds its liveliness token, waits for the market clock (published by the auctioneer, or
    fetched with a query when the robot joins late) and then runs the worker.  When the
    auctioneer closes the market (its clock on the ``closed`` key) the robot exits (exit 0).  When
    the auctioneer's token disappears without that while the hub stays (it died; presence's loss
    grace decides), the robot goes on with its committed work and waits ``patience`` wall seconds
    for a token again (a restart from its ledger) before it exits (``auctioneer_lost``, exit 1).
    With ``stay_after_market`` it does neither.  The state machine is made by
    ``make_machine(clock)`` once the clock is known (its timing margins depend on the time scale).
    Frames are admitted by ``gate`` (see :class:`LiveDriver`); once the clock is known it refuses
    frames from before the clock's epoch, and the machine's message ids carry this process's
    incarnation (:func:`stamp_incarnation`).  With ``faults`` the frames it puts go through the
    fault injector and the machine runs with receipted delivery (:class:`Delivery`).
    """
    from launch_scripts.runtime.zenoh_config import open_session

    alive = parent_watch(parent_pid)
    delivery = None if faults is None else Delivery(faults, robot_id)
    with open_session(config) as session, ExitStack() as stack:
        publish = blocking_publisher(session)
        if delivery is not None:
            publish = delivery.publisher(publish)  # what the network loses, after the outbox
        hub = HubWatch.open(session, config, logger, put=publish)
        stack.enter_context(watch_hub_link(session, hub.link))
        driver = LiveDriver(
            machine=None,  # made once the clock is known
            node_id=robot_id,
            swarm=swarm,
            publish=publish,
            logger=logger,
            gate=gate,
            outbox=hub.outbox,
            stall_after=hub.outbox.resend_window,
            link=hub.link,
        )
        clock_latch = _Latch()
        auctioneer_seen = threading.Event()
        ended = _Latch()

        def on_clock(sample: zenoh.Sample) -> None:
            try:
                clock = MarketClock.from_bytes(sample.payload.to_bytes(), swarm)
            except ValueError as error:
                log_event(logger, "warning", "bad_clock", reason=str(error))
                return
            if clock_latch.is_set():
                driver.on_clock(clock)  # the clock stopped or runs again
            else:
                clock_latch.set(clock)

        def on_auctioneer(sample: zenoh.Sample) -> None:
            up = sample.kind == zenoh.SampleKind.PUT
            if up:
                auctioneer_seen.set()
            hub.presence.token(AUCTIONEER_ID, up, time.time())

        def give_up() -> None:
            log_event(logger, "warning", "auctioneer_lost", waited=patience)
            ended.set("auctioneer_lost")
            driver.stop()

        away = _Countdown(patience, give_up)

        def watch_auctioneer() -> None:
            # The auctioneer is gone only if its token vanished while the hub stayed, or did not
            # come back with the hub (a hub outage alone must not end the robot).  Gone without
            # closing the market, it crashed: wait for it to come back (restarted from its ledger).
            hub.report()
            for change in hub.presence.due(time.time()):
                if change.name != AUCTIONEER_ID or stay_after_market:
                    continue
                if not change.present:
                    log_event(logger, "warning", "auctioneer_away", patience=patience)
                    away.start()
                elif away.cancel():
                    log_event(logger, "info", "auctioneer_back")

        def on_closed(sample: zenoh.Sample) -> None:
            try:
                closed = decode_clock(sample.payload.to_bytes(), swarm)
            except ValueError as error:
                log_event(logger, "warning", "bad_closed", reason=str(error))
                return
            clock = clock_latch.value if clock_latch.is_set() else None
            # a held clock moves its epoch on: an epoch before our first clock's is another run's
            if stay_after_market or clock is None or closed.epoch < clock.epoch - 1e-6:
                return  # another run's market, or we stay for the next one
            away.cancel()
            ended.set("market_closed")
            driver.stop()

        def stop() -> None:
            ended.set("signal")
            driver.stop()

        # One thread for every frame, in link order: a call must not overtake the cancel or
        # award sent before it (other keys), nor the clock frame that stopped the clock for it.
        for key in keys.robot_subscriptions(swarm, robot_id):
            stack.enter_context(session.declare_subscriber(key, in_link_order(driver.on_sample)))
        stack.enter_context(session.declare_subscriber(keys.clock_key(swarm), in_link_order(on_clock)))
        stack.enter_context(session.declare_subscriber(keys.market_closed_key(swarm), on_closed))
        stack.callback(away.cancel)
        stack.enter_context(
            session.liveliness().declare_subscriber(
                keys.auctioneer_alive_key(swarm), on_auctioneer, history=True
            )
        )
        twin = _twin_robot(session, swarm, robot_id, RIVAL_PROBE_SECONDS)
        if twin:
            log_event(logger, "error", "twin_robot", robot=robot_id, swarm=swarm, why=twin)
            return NodeReport(exit_code=EXIT_FENCED, reason="twin", stats=driver.stats.as_dict())
        stack.enter_context(session.liveliness().declare_token(keys.robot_alive_key(swarm, robot_id)))
        stack.enter_context(stop_on_signals(stop))
        log_event(logger, "info", "robot_up", robot=robot_id, swarm=swarm)

        last_query = [0.0]
        waiting_since = time.monotonic()
        hint = SilenceHint(
            logger,
            "no_clock_yet",
            no_clock_detail(session, swarm, auctioneer_seen.is_set, lambda: time.monotonic() - waiting_since),
        )

        def ask_for_clock() -> None:
            watch_auctioneer()
            hint()
            # A robot that joins after the clock was put asks the auctioneer's queryable.
            if time.monotonic() - last_query[0] < 0.25:
                return
            last_query[0] = time.monotonic()
            for reply in session.get(keys.clock_key(swarm), timeout=0.2):
                if reply.ok is not None:
                    on_clock(reply.ok)

        if not _wait_in_main_thread(
            clock_latch.is_set, clock_timeout, driver_stopping(driver), alive, every=ask_for_clock
        ):
            reason = ended.value or ("parent_gone" if not alive() else "no_clock")
            log_event(logger, "warning" if reason == "no_clock" else "info", "robot_down", reason=reason)
            return NodeReport(
                exit_code=1 if reason == "no_clock" else 0,
                reason=reason,
                stats=driver.stats.as_dict(),
            )
        clock = clock_latch.value
        log_event(logger, "info", "clock", epoch=clock.epoch, time_scale=clock.time_scale)
        robot = make_machine(clock)
        driver.machine = robot if delivery is None else delivery.wrap(robot, swarm, clock.time_scale)
        stamp_incarnation(driver.machine, gate, clock)
        _run_worker_in_thread(driver, clock, alive, every=watch_auctioneer)
        reason = ended.value or ("parent_gone" if not alive() else "stopped")
        if driver.failure is not None:
            reason = "worker_crashed"
        log_event(logger, "info", "robot_down", reason=reason, **summary_fields(driver, delivery))
        code = 1 if driver.failure or reason == "auctioneer_lost" else 0
        return NodeReport(exit_code=code, reason=reason, stats=node_stats(driver, delivery))


class _Countdown:
    """Call ``expire()`` (from a timer thread) ``seconds`` after :meth:`start`, unless
    :meth:`cancel`\\ led first; starting a running countdown keeps its first deadline."""

    def __init__(self, seconds: float, expire: Callable[[], None]) -> None:
        self.seconds = seconds
        self._expire = expire
        self._timer: threading.Timer | None = None
        self._lock = threading.Lock()

    def start(self) -> None:
        with self._lock:
            if self._timer is None:
                self._timer = threading.Timer(self.seconds, self._expire)
                self._timer.daemon = True
                self._timer.start()

    def cancel(self) -> bool:
        """Stop the countdown; whether one was running."""
        with self._lock:
            timer, self._timer = self._timer, None
        if timer is None:
            return False
        timer.cancel()
        return True


def stamp_incarnation(machine: Machine, gate: Gate | None, clock: MarketClock) -> int:
    """Give ``machine`` message ids of a new incarnation (this instant, in Unix ms: after the
    clock's epoch, and later than any earlier life of this identity), and make ``gate`` refuse
    frames older than the epoch.  Returns the incarnation."""
    incarnation = max(int(time.time() * 1000), int(clock.epoch * 1000))
    if hasattr(machine, "msg_prefix"):
        machine.msg_prefix = id_prefix(incarnation)
    if gate is not None:
        gate.require_fresh(clock.epoch)
    return incarnation


def driver_stopping(driver: LiveDriver) -> Callable[[], bool]:
    return lambda: driver.stopping


def run_auctioneer_node(
    machine: Auctioneer,
    *,
    swarm: str,
    config: zenoh.Config,
    expected_robots: Sequence[str],
    time_scale: float,
    logger: logging.Logger,
    finished: Callable[[], bool],
    wait_robots: float = 30.0,
    parent_pid: int | None = None,
    on_clock: Callable[[MarketClock], None] = lambda clock: None,
    gate: Gate | None = None,
    deliberation: Callable[[], str | None] | None = None,
    hold_limit: float = 1.0,
    faults: FaultPlan | None = None,
    ledger: Ledger | None = None,
) -> NodeReport:
    """Run the auctioneer until ``finished()``, a signal, the parent's death or a rival's rank.

    Refuses to start (:data:`EXIT_FENCED`) while another auctioneer's token is up.  Watches every
    robot's liveliness token (history=True, so tokens that existed before are seen) and feeds
    ``PeerJoined``/``PeerLost``.  Waits up to ``wait_robots`` seconds for every expected robot's
    token (after a restart: the robots' grace to come back before they count as lost), then
    fixes the market clock's epoch, publishes it (and answers queries for it) and starts the
    market.  With ``faults``: fault injection and receipted delivery, as :func:`run_robot_node`
    (the clock is never touched); the report's stats then have a ``delivery`` section.  With a
    ``ledger`` every record is written ahead of the actions, and a ledger that holds a run is
    resumed: its epoch and message ids, one term more, the journal replayed, ``Resumed`` handled
    (with ``faults``, its receipts get a new incarnation: their ids are not in the ledger).  With
    ``deliberation`` (the machine's :attr:`~auctioneer.auctioneer.Auctioneer.deliberation`) the
    clock holds: it stands still while the market deliberates, until it hears nothing for
    ``hold_limit`` wall seconds (:class:`~launch_scripts.runtime.clock_hold.ClockHold`); the
    ledger keeps the clock as it was last announced, and a resumed life lets a held clock run
    again from where it stood.
    """
    from launch_scripts.runtime.clock_hold import TOTAL_LIMITS, ClockHold
    from launch_scripts.runtime.zenoh_config import open_session

    alive = parent_watch(parent_pid)
    auction = machine
    delivery = None if faults is None else Delivery(faults, AUCTIONEER_ID)
    driven: Machine = machine if delivery is None else delivery.wrap(machine, swarm, time_scale)
    with open_session(config) as session, ExitStack() as stack:
        publish = blocking_publisher(session)
        if delivery is not None:
            publish = delivery.publisher(publish)  # what the network loses, after the outbox
        hub = HubWatch.open(session, config, logger, put=publish)
        stack.enter_context(watch_hub_link(session, hub.link))
        current_clock: list[MarketClock] = []

        def announce(clock: MarketClock) -> None:
            current_clock[:] = [clock]
            if ledger is not None:  # a restart resumes the clock as the robots last heard it
                ledger.set_clock(clock.epoch, clock.held_at)
            session.put(
                keys.clock_key(swarm), clock_frame(), congestion_control=zenoh.CongestionControl.BLOCK
            )
            held = clock.held_at is not None
            event = "clock_held" if held else "clock_running"
            log_event(logger, "info", event, market_time=round(clock.market_time(time.time()), 4))

        clock_hold = None if deliberation is None else ClockHold(deliberation, announce, hold_limit)
        driver = LiveDriver(
            machine=driven,
            node_id=AUCTIONEER_ID,
            swarm=swarm,
            publish=publish,
            logger=logger,
            finished=finished,
            key_check=None if gate is not None else bid_on_own_key(swarm),
            alive_senders_only=True,
            gate=gate,
            outbox=hub.outbox,
            # No round may close, no award time out, while the robots cannot be heard.
            hold=lambda: hub.presence.settling(time.time()),
            after_step=clock_hold,
        )
        alive_robots: set[str] = set()
        lock = threading.Lock()
        down = threading.Event()
        interrupted = _Latch()
        life = _Latch()  # (term, incarnation) of this auctioneer once it has a clock

        rival = _rival_auctioneer(session, swarm, RIVAL_PROBE_SECONDS)
        if rival:
            log_event(logger, "error", "rival_auctioneer", swarm=swarm, why=rival)
            return NodeReport(exit_code=EXIT_FENCED, reason="fenced", stats=driver.stats.as_dict())

        def on_robot_token(sample: zenoh.Sample) -> None:
            key = str(sample.key_expr)
            try:
                robot = keys.robot_from_alive_key(swarm, key)
            except codec.ProtocolError as error:
                log_event(logger, "warning", "foreign_token", key=key, reason=str(error))
                return
            apply(hub.presence.token(robot, sample.kind == zenoh.SampleKind.PUT, time.time()))

        def apply(changes: list[Change]) -> None:
            for change in changes:
                robot, joined = change.name, change.present
                with lock:
                    if down.is_set():
                        return  # robots leaving as we stop: "auctioneer_down" stays the last line
                    (alive_robots.add if joined else alive_robots.discard)(robot)
                    log_event(logger, "info", "peer_joined" if joined else "peer_lost", robot=robot)
                event: LocalEvent = PeerJoined(robot=robot) if joined else PeerLost(robot=robot)
                driver.on_local(event, keys.robot_alive_key(swarm, robot))

        def watch_robots() -> None:
            # A robot is lost when its token vanished while the hub stayed, or did not come back
            # with the hub; a hub outage alone loses nobody.
            hub.report()
            apply(hub.presence.due(time.time()))

        def clock_frame() -> bytes:
            term, incarnation = life.value
            return bytes(current_clock[0].to_bytes(swarm, term, incarnation))

        def on_clock_query(query: zenoh.Query) -> None:
            with query:
                if current_clock and life.is_set():
                    query.reply(keys.clock_key(swarm), clock_frame())

        def on_clock_put(sample: zenoh.Sample) -> None:
            # Another auctioneer's clock: the lower life stands down (robots follow the higher).
            if not life.is_set():
                return
            try:
                other = decode_clock(sample.payload.to_bytes(), swarm)
            except ValueError:
                return
            verdict = _rank_against(life.value, other)
            if verdict == "outranked":
                log_event(logger, "error", "fenced", mine=list(life.value), other=[other.term, other.life])
                interrupted.set("fenced")
                driver.stop()
            elif verdict == "outranks":  # make sure the other one hears us
                session.put(
                    keys.clock_key(swarm), clock_frame(), congestion_control=zenoh.CongestionControl.BLOCK
                )

        def stop() -> None:
            interrupted.set("signal")
            driver.stop()

        for key in keys.auctioneer_subscriptions(swarm):
            stack.enter_context(session.declare_subscriber(key, in_link_order(driver.on_sample)))
        stack.enter_context(session.declare_queryable(keys.clock_key(swarm), on_clock_query))
        stack.enter_context(session.declare_subscriber(keys.clock_key(swarm), on_clock_put))
        stack.enter_context(
            session.liveliness().declare_subscriber(keys.alive_pattern(swarm), on_robot_token, history=True)
        )
        stack.enter_context(session.liveliness().declare_token(keys.auctioneer_alive_key(swarm)))
        stack.enter_context(stop_on_signals(stop))
        log_event(logger, "info", "auctioneer_up", swarm=swarm, robots=list(expected_robots))

        expected = set(expected_robots)

        def everyone_here() -> bool:
            with lock:
                return expected <= alive_robots

        def missing() -> list[str]:
            with lock:
                return sorted(expected - alive_robots)

        waiting_since = time.monotonic()
        hint = SilenceHint(
            logger,
            "robots_not_heard",
            robots_missing_detail(
                session, swarm, missing, lambda: time.monotonic() - waiting_since, wait_robots
            ),
        )

        def wait_hint() -> None:
            watch_robots()
            hint()

        all_here = _wait_in_main_thread(
            everyone_here, wait_robots, driver_stopping(driver), alive, every=wait_hint
        )
        if driver.stopping or not alive():
            return NodeReport(
                exit_code=0, reason=interrupted.value or "parent_gone", stats=driver.stats.as_dict()
            )
        if not all_here:
            log_event(logger, "warning", "robots_missing", robots=missing(), waited=wait_robots)
        begun = None if ledger is None else ledger.life()
        holds = clock_hold is not None
        if ledger is not None and begun is not None and begun.epoch is not None:
            clock, term, incarnation = _resume_from(
                ledger, begun, auction, driver, gate, alive_robots, lock, holds=holds
            )
            if driven is not auction:  # receipted delivery: receipts of a new incarnation
                driven.msg_prefix = id_prefix(max(int(time.time() * 1000), incarnation + 1))  # type: ignore[attr-defined]
                auction.msg_prefix = str(begun.msg_prefix)
            log_event(logger, "info", "resumed", term=term, records=begun.records, ledger=str(ledger.path))
        else:
            clock = MarketClock(epoch=time.time(), time_scale=time_scale, holds=holds)
            incarnation = stamp_incarnation(driven, gate, clock)
            term = 1
            if ledger is not None:
                term = ledger.begin_run(
                    epoch=clock.epoch, time_scale=time_scale, msg_prefix=auction.msg_prefix
                )
            if clock_hold is not None:
                clock = clock_hold.start(clock)
        # robots follow this clock from afar: their reports may disagree with it by this much
        auction.report_slack = live_report_slack(clock.time_scale, TOTAL_LIMITS * hold_limit)
        if ledger is not None:
            driver.journal = ledger
            auction.journal = True
        life.set((term, incarnation))
        announce(clock)
        log_event(
            logger,
            "info",
            "clock",
            epoch=clock.epoch,
            time_scale=clock.time_scale,
            holds=clock.holds,
            term=term,
        )
        on_clock(clock)
        _run_worker_in_thread(driver, clock, alive, every=watch_robots)
        if ledger is not None:
            ledger.commit()
        if driver.failure is not None:
            reason, code = "worker_crashed", 1
        elif interrupted.value == "fenced":
            reason, code = "fenced", EXIT_FENCED
        elif finished():
            reason, code = "finished", 0
            # the market is over: robots may leave (its token going alone may be a crash)
            session.put(
                keys.market_closed_key(swarm), clock_frame(), congestion_control=zenoh.CongestionControl.BLOCK
            )
        else:
            reason, code = interrupted.value or ("parent_gone" if not alive() else "stopped"), 1
        stats = node_stats(driver, delivery)
        if clock_hold is not None:
            stats["clock_hold"] = clock_hold.summary()
        with lock:
            down.set()
            log_event(logger, "info", "auctioneer_down", reason=reason, **summary_fields(driver, delivery))
        return NodeReport(exit_code=code, reason=reason, stats=stats)


def _resume_from(
    ledger: Ledger,
    begun: LedgerLife,
    machine: Auctioneer,
    driver: LiveDriver,
    gate: Gate | None,
    alive_robots: set[str],
    lock: threading.Lock,
    *,
    holds: bool = False,
) -> tuple[MarketClock, int, int]:
    """Set ``driver`` up to resume the run ``ledger`` holds: the same clock and message ids, one
    term more.  Returns the clock, the new term and the (first life's) incarnation."""
    assert begun.epoch is not None and begun.time_scale is not None and begun.msg_prefix is not None
    # the clock as the robots last heard it; one that stood still runs again from where it stood
    epoch = begun.epoch if begun.clock_epoch is None else begun.clock_epoch
    clock = MarketClock(epoch=epoch, time_scale=begun.time_scale, holds=holds)
    if begun.held_at is not None:
        clock = clock.held(begun.held_at).resumed(time.time())
    machine.msg_prefix = begun.msg_prefix  # ids continue the first life's
    if gate is not None:
        gate.require_fresh(begun.epoch)  # the first life's epoch: the robots' ids began after it
    term = ledger.next_life()
    records = ledger.records()

    def resume(now: float) -> list[Action]:
        with lock:
            up = tuple(sorted(alive_robots))
        return [*machine.replay(records), *machine.handle(Resumed(term=term, alive=up), now)]

    driver.starter = resume
    return clock, term, _incarnation_of(begun.msg_prefix)


def _incarnation_of(prefix: str) -> int:
    """The incarnation (Unix ms) in a message-id prefix ``i<incarnation>.m`` (0 for ``m``)."""
    head = prefix.removeprefix("i").removesuffix(".m")
    return int(head) if head.isdigit() and prefix.startswith("i") else 0


def _rank_against(mine: tuple[int, int], other: ClockAnnouncement) -> str:
    """``outranked`` when the auctioneer life ``other`` announced outranks ours (a higher term, or
    the same term and an older incarnation: see :mod:`protocol.authority`), ``outranks`` when ours
    does, ``same`` for our own clock."""
    theirs = (other.term, other.life)
    if theirs == mine:
        return "same"
    return "outranked" if (theirs[0], -theirs[1]) > (mine[0], -mine[1]) else "outranks"


def _rival_auctioneer(session: zenoh.Session, swarm: str, wait: float) -> str:
    """What tells of another live auctioneer on ``swarm`` (its liveliness token still up after
    ``wait`` seconds), or "" when there is none."""
    key = keys.auctioneer_alive_key(swarm)
    if not _token_stays(session, key, wait):
        return ""
    return f"another auctioneer holds {key}: one auctioneer per swarm"


def _twin_robot(session: zenoh.Session, swarm: str, robot_id: str, wait: float) -> str:
    """What tells of another live process with robot id ``robot_id`` (its liveliness token still
    up after ``wait`` seconds), or "" when there is none.  Two processes with one id both bid;
    the auctioneer's gate follows the newer one's ids, so the older one's reports of the work it
    holds are refused (``stale``) and the market waits for that work while its token lives."""
    key = keys.robot_alive_key(swarm, robot_id)
    if not _token_stays(session, key, wait):
        return ""
    return f"another process holds {key}: one process per robot id (stop it, or wait until it is gone)"


def _token_stays(session: zenoh.Session, key: str, wait: float) -> bool:
    """Whether a liveliness token on ``key`` is up and stays up for ``wait`` seconds (a process
    that just died leaves its token until the hub sees its link close)."""
    deadline = time.monotonic() + wait
    while True:
        replies = list(session.liveliness().get(key, timeout=0.5))
        if not any(reply.ok is not None for reply in replies):
            return False
        if time.monotonic() >= deadline:
            return True
        time.sleep(0.2)


def node_stats(driver: LiveDriver, delivery: Delivery | None = None) -> JsonObject:
    """The driver's counters, with the ``delivery`` section when faults were injected."""
    stats: JsonObject = dict(driver.stats.as_dict())
    if delivery is not None:
        stats["delivery"] = delivery.as_dict()
    return stats


def summary_fields(driver: LiveDriver, delivery: Delivery | None = None) -> JsonObject:
    fields: JsonObject = {"stats": node_stats(driver, delivery), "pending_timers": len(driver.timers)}
    if driver.outbox is not None:
        fields["outbox"] = dict(driver.outbox.stats.as_dict())
    return fields
