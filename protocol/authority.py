"""Who may say what: every frame that comes off the network passes :meth:`Gate.admit` first.

A zenoh subscriber is not told who published a sample, so the sender is derived from the key
(:func:`protocol.keys.route_of`: every message key names its sender), and on a swarm with
credentials the hub's access control lets each identity put only on its own keys.  The gate is
the application's half of that bargain, and the only half without credentials or in the
simulator.  In order, cheapest first, a frame is refused when:

1. its key is not a message key of the swarm, or is addressed to someone else (``foreign_key``,
   ``not_for_me``);
2. the key's sender is outside the roster and the market is not open to newcomers
   (``not_in_roster``), or is a robot using the auctioneer's id (``reserved_id``);
3. its sender is over its frame rate or byte rate (``rate_limited``; token buckets per sender,
   so a flood costs a counter update per frame and is never parsed);
4. it is not a strict JSON object of a known version and kind (the codec's reasons:
   ``bad_json``, ``too_deep``, ``oversize_frame``...);
5. its ``sender`` field disagrees with the key (``sender_mismatch``), or its swarm is another
   (``wrong_swarm``) -- steps 5 to 7 are checked on the parsed fields, before model validation,
   so a frame refused for who sent it or what kind it is costs no validation (and a frame that
   passes them and validates is the same message: validation is strict, it never changes a
   value, and the parser refused duplicate keys); a frame that fails validation is
   ``invalid_message``;
6. its kind is not its sender's to send: only the auctioneer announces, awards, cancels, calls
   for trade quotes and releases (``auctioneer_only``), the auctioneer sends no robot message
   (``robots_only``: states, bids, team messages, acks, progress, trade quotes, release acks),
   a ``bids`` frame travels on its own bid key of its own auction and nothing else does
   (``wrong_channel``), a robot states only its own state (``speaks_for_other``);
7. it is over a bound: more tasks in a call for bids than :attr:`Limits.max_tasks_per_call`
   (``too_many_tasks``), more bids in one ``bids`` frame than a round of that many tasks takes
   from one robot (``too_many_bids``);
8. it was seen before or is not fresh (``duplicate``, ``replayed``, ``stale``, ``bad_msg_id``,
   see below);
9. it is an auctioneer's market message from a life that has lost its place (``fenced``, see
   below).

Message ids.  ``msg_id`` is ``[i<incarnation>.]m<seq>`` (a receipt's ``[i<incarnation>.]r<seq>``,
a sequence of its own): ``seq`` counts the sender's messages from 1, ``incarnation`` (ms, Unix
time) names the sender's process life.  The gate keeps, per sender, its newest incarnation and a
window of the last :attr:`Limits.replay_window` sequence numbers with a digest of each frame: a
repeated ``seq`` whose frame is byte-identical to the first is a ``duplicate`` (the network, or
the sender's re-sending, delivered it twice: the first copy was admitted, so nothing is lost, and
:class:`Refusal` names its ``msg_id`` and ``kind`` so the receiver can confirm it again); a
repeated ``seq`` with other bytes is ``replayed`` (someone reuses an id); one below the window or
from an older incarnation is ``stale`` (a restarted sender starts a newer incarnation).  Live
drivers also call :meth:`Gate.require_fresh` with the market clock's epoch: a frame whose
incarnation began before this run's epoch (less :attr:`Limits.clock_skew`), or in the future, is
``stale`` -- recorded frames of an earlier run are refused.  The simulator's senders use incarnation 0.

Fencing.  Every auctioneer message carries its ``term`` (the life of the market's ledger: 1, then
one more per restart from it) and its ``msg_id`` its incarnation (a restarted auctioneer keeps its
first life's, see :mod:`auctioneer.journal`).  A robot's gate follows one auctioneer life, the
highest ``(term, -incarnation)`` it has admitted: a newer term wins (a restart), at one term the
older incarnation wins (the incumbent, not a rival that started later); frames of any other life
are refused (``fenced``).  So robots never act on two auctioneers, and every robot that has heard
both follows the same one.

Sans-I/O like the state machines: ``now`` (seconds, for the rate buckets) is given by the driver.
"""

from __future__ import annotations

import hashlib
import re
from collections import Counter
from collections.abc import Iterable, Sized
from dataclasses import dataclass, field, replace

from protocol import keys
from protocol.actions import BROADCAST, Rejected
from protocol.codec import ProtocolError, SharedDecoding, parse_envelope, validate
from protocol.messages import AUCTIONEER_ID, Message

AUCTIONEER_KINDS = frozenset({"call_for_bids", "award", "cancel", "trade_call", "release", "resync"})
"""Message kinds only the auctioneer may send (it announces, awards, cancels, calls for trade
quotes, takes traded tasks back and asks the robots to re-sync after a restart)."""

ROBOT_KINDS = frozenset(
    {
        "robot_state",
        "bids",
        "team_invite",
        "team_reply",
        "award_ack",
        "task_progress",
        "trade_quote",
        "release_ack",
        "sync_report",
    }
)
"""Message kinds only a robot sends, each in its own name (the key names the sender)."""

ANYONE_KINDS = frozenset({"receipt"})
"""Message kinds the auctioneer and the robots both send, only on inbox keys (to one peer)."""

_INBOX_CHANNELS = frozenset({"auctioneer_inbox", "robot_inbox"})

_MSG_ID = re.compile(r"(?:i(?P<inc>[0-9]{1,16})\.)?(?P<space>[mr])(?P<seq>[0-9]{1,18})")

ROUTES_KEPT = 4096
"""Keys whose route a gate remembers (a swarm's keys: a few per robot and auction)."""

DUPLICATE = "duplicate"
"""The refusal reason of a byte-identical second copy of an admitted frame (not an attack)."""


@dataclass(frozen=True, slots=True)
class Limits:
    """Bounds on what one sender may make a receiver do.

    - ``max_tasks_per_call``: tasks in one call for bids (each costs every robot a pricing).
    - ``max_bids_per_task``: bids one robot may send per task of a round; the auctioneer
      refuses the rest (``too_many_bids``).  32 covers a leader of teams of up to eight (one
      alone, one per partner, a new team of each size 3..8 per consent: 29).
    - ``rate`` / ``burst``: frames per second per sender, sustained / at once (token bucket).
    - ``byte_rate`` / ``byte_burst``: the same in bytes.
    - ``replay_window``: sequence numbers remembered per sender.
    - ``clock_skew``: seconds the processes' clocks may disagree by (live runs only).
    """

    max_tasks_per_call: int = 256
    max_bids_per_task: int = 32
    rate: float = 500.0
    burst: float = 2000.0
    byte_rate: float = 2.0 * (1 << 20)
    byte_burst: float = 4.0 * (1 << 20)
    replay_window: int = 4096
    clock_skew: float = 2.0


DEFAULT_LIMITS = Limits()


def limits_for(task_count: int, base: Limits = DEFAULT_LIMITS) -> Limits:
    """``base``, with room for a call for bids of every one of a market's ``task_count`` tasks."""
    return replace(base, max_tasks_per_call=max(base.max_tasks_per_call, task_count))


class ParsedEnvelope:
    """A parsed, not yet validated frame, seen through the attributes :meth:`Gate._check` reads
    (a wrong type just fails a comparison: nothing here raises)."""

    sender: object
    swarm: object
    kind: object
    auction_id: object
    robot: object
    tasks: Sized
    held: Sized
    bids: Sized

    def __init__(self, fields: dict[str, object]) -> None:
        self.sender = fields.get("sender")
        self.swarm = fields.get("swarm")
        self.kind = fields.get("kind")
        self.auction_id = fields.get("auction_id")
        self.robot = fields.get("robot")
        tasks = fields.get("tasks")
        self.tasks = tasks if isinstance(tasks, list) else []
        held = fields.get("held")
        self.held = held if isinstance(held, list) else []
        bids = fields.get("bids")
        self.bids = bids if isinstance(bids, list) else []

    @classmethod
    def of_message(cls, message: Message) -> ParsedEnvelope:
        """What parsing ``encode(message)`` gives, read off the message itself (the fields
        :meth:`Gate._check` reads are the message's fields: same names, same values; only the
        lengths of the lists are read)."""
        # the model's fields are its __dict__: reading a field a model lacks from there, not
        # with getattr, costs no AttributeError inside pydantic (a third of the gate's time)
        fields = message.__dict__
        view = cls.__new__(cls)
        view.sender = fields["sender"]
        view.swarm = fields["swarm"]
        view.kind = fields["kind"]
        view.auction_id = fields.get("auction_id")
        view.robot = fields.get("robot")
        view.tasks = fields.get("tasks", ())
        view.held = fields.get("held", ())
        view.bids = fields.get("bids", ())
        return view


@dataclass(frozen=True, slots=True)
class Refusal:
    """Why a frame was not admitted: a stable snake_case ``reason`` and a human ``detail``."""

    reason: str
    detail: str
    sender: str
    """The sender named by the key ("" when the key names none)."""
    key: str
    msg_id: str = ""
    """For a :data:`DUPLICATE`: the message id of the frame seen again (and its ``kind``)."""
    kind: str = ""

    def rejected(self) -> Rejected:
        """The local event a driver hands its machine for this refusal."""
        return Rejected(
            sender_hint=self.sender, reason=self.detail, code=self.reason, msg_id=self.msg_id, kind=self.kind
        )


def message_id(incarnation: int, seq: int) -> str:
    """The ``msg_id`` of a sender's ``seq``-th message in process life ``incarnation`` (ms)."""
    return f"i{incarnation}.m{seq}" if incarnation else f"m{seq}"


def id_prefix(incarnation: int) -> str:
    """What a state machine puts before its sequence number: ``msg_id = prefix + str(seq)``."""
    return f"i{incarnation}.m" if incarnation else "m"


@dataclass
class _Bucket:
    tokens: float
    bytes: float
    at: float


@dataclass
class _Seen:
    incarnation: int
    high: int = 0
    window: dict[int, bytes] = field(default_factory=dict)
    """seq -> digest of the frame admitted with it."""


def _digest(data: bytes) -> bytes:
    return hashlib.blake2b(data, digest_size=16).digest()


class Gate:
    """The receiving side's authority check for identity ``me`` (a robot id or the auctioneer).

    ``roster`` are the robot ids of the swarm; with ``open_joining`` other robot ids are let in
    too.  ``observer`` gates for a process that listens to every key (the launcher): frames for
    anyone are admitted, and nothing is its own.  ``decoding``: a
    :class:`~protocol.codec.SharedDecoding` shared with other gates of the process that are
    handed the same frames (each frame is then parsed and validated once).
    """

    def __init__(
        self,
        swarm: str,
        me: str,
        *,
        roster: Iterable[str],
        open_joining: bool = False,
        limits: Limits = DEFAULT_LIMITS,
        observer: bool = False,
        decoding: SharedDecoding | None = None,
    ) -> None:
        self.swarm = keys.check_id("swarm", swarm)
        self._decoding = decoding
        self.me = me
        self.roster = frozenset(roster)
        self.open_joining = open_joining
        self.limits = limits
        self.observer = observer
        self.refusals: Counter[str] = Counter()
        """Every refusal so far, by reason."""
        self.admitted = 0
        self._buckets: dict[str, _Bucket] = {}
        self._routes: dict[str, keys.Route] = {}
        """``route_of`` of the keys seen (a pure function of the key; never a refused key)."""
        self._seen: dict[tuple[str, str, str], _Seen] = {}
        self._fresh_from: int | None = None
        self.leader: tuple[int, int] | None = None
        """The auctioneer life followed: ``(term, incarnation)`` (None: none heard yet)."""

    def require_fresh(self, epoch: float) -> None:
        """From now on refuse frames whose incarnation predates ``epoch`` (Unix s), or lies ahead
        of ``now``, by more than the clock skew (``now`` is then Unix seconds)."""
        self._fresh_from = int((epoch - self.limits.clock_skew) * 1000)

    def admit(
        self, key: str, data: bytes, now: float, *, encoded_from: Message | None = None
    ) -> Message | Refusal | None:
        """The message on ``key``, a :class:`Refusal`, or ``None`` for our own frame coming back.

        ``encoded_from``: the message ``data`` is the :func:`~protocol.codec.encode` of, when the
        caller made the frame itself in this process (the simulator's bus).  Every check runs as
        for any frame, in the same order, on the same bytes (key, rate, size, sender, kind,
        freshness, fence); only parsing and validating ``data`` are skipped, because their
        answer is known: ``decode(encode(m)) == m`` for every message (the codec's round trip:
        encoding checks the version and the size, frames are the model's own JSON, validation
        is strict and changes no value).  A frame encode refuses never reaches a gate.
        """
        route = self._routes.get(key) if type(key) is str else None
        if route is None:
            try:
                route = keys.route_of(self.swarm, key)
            except ProtocolError as error:
                return self._refusal(error.reason, str(error), "", key)
            if len(self._routes) >= ROUTES_KEPT:  # keys are few; a flood of new ones starts over
                self._routes.clear()
            self._routes[str(key)] = route
        sender = route.sender
        if sender == self.me and not self.observer:
            return None
        if route.channel == "clock":
            return self._refusal("wrong_channel", "the clock is not a message key", sender, key)
        if not self.observer and route.recipient not in (self.me, BROADCAST):
            return self._refusal("not_for_me", f"addressed to {route.recipient!r}", sender, key)
        if sender != AUCTIONEER_ID and sender not in self.roster and not self.open_joining:
            return self._refusal("not_in_roster", f"{sender!r} is not a robot of this swarm", sender, key)
        if not self._take_token(sender, len(data), now):
            return self._refusal("rate_limited", f"{sender!r} is over its frame or byte rate", sender, key)
        shared = self._decoding
        if encoded_from is not None:
            refusal = self._check(route, ParsedEnvelope.of_message(encoded_from))
            if refusal is not None:
                return self._refusal(refusal[0], refusal[1], sender, key)
            message: Message = encoded_from
        else:
            try:
                envelope = parse_envelope(data) if shared is None else shared.parse_envelope(data)
                refusal = self._check(route, ParsedEnvelope(envelope))
                if refusal is not None:
                    return self._refusal(refusal[0], refusal[1], sender, key)
                message = validate(envelope, data) if shared is None else shared.validate(envelope, data)
            except ProtocolError as error:
                return self._refusal(error.reason, str(error), sender, key)
        unfresh = self._check_fresh(route, message, data, now)
        if unfresh is not None:
            if unfresh[0] == DUPLICATE:
                self.refusals[DUPLICATE] += 1
                return Refusal(DUPLICATE, unfresh[1], sender, key, msg_id=message.msg_id, kind=message.kind)
            return self._refusal(unfresh[0], unfresh[1], sender, key)
        fenced = self._check_fence(route, message)
        if fenced is not None:
            return self._refusal(fenced[0], fenced[1], sender, key)
        self.admitted += 1
        return message

    # ------------------------------------------------------------------ the checks

    def _check(self, route: keys.Route, message: ParsedEnvelope) -> tuple[str, str] | None:
        sender = route.sender
        if message.sender != sender:
            return "sender_mismatch", f"frame says sender {message.sender!r} on {sender!r}'s key"
        if message.swarm != self.swarm:
            return "wrong_swarm", f"message for swarm {message.swarm!r} on a {self.swarm!r} key"
        kind = message.kind
        if kind in AUCTIONEER_KINDS and sender != AUCTIONEER_ID:
            return "auctioneer_only", f"{sender!r} may not send {kind!r}"
        if kind in ROBOT_KINDS and sender == AUCTIONEER_ID:
            return "robots_only", f"the auctioneer does not send {kind!r}"
        if kind in ANYONE_KINDS and route.channel not in _INBOX_CHANNELS:
            return "wrong_channel", f"a {kind!r} goes to one peer's inbox, not on a {route.channel} key"
        if (route.channel == "bid") != (kind == "bids"):
            return "wrong_channel", f"a {kind!r} message on a {route.channel} key"
        if kind == "bids" and message.auction_id != route.auction_id:
            return (
                "wrong_channel",
                f"bids for auction {message.auction_id!r} on {route.auction_id!r}'s key",
            )
        if kind == "robot_state" and message.robot != sender:
            return "speaks_for_other", f"{sender!r} sent the state of {message.robot!r}"
        tasks = message.tasks
        if kind == "call_for_bids" and len(tasks) > self.limits.max_tasks_per_call:
            return (
                "too_many_tasks",
                f"{len(tasks)} tasks in one call for bids (at most {self.limits.max_tasks_per_call})",
            )
        bids = message.bids
        most = self.limits.max_tasks_per_call * self.limits.max_bids_per_task
        if kind == "bids" and len(bids) > most:
            return "too_many_bids", f"{len(bids)} bids in one frame (at most {most})"
        held = message.held
        if kind == "sync_report" and len(held) > self.limits.max_tasks_per_call:
            return (
                "too_many_tasks",
                f"{len(held)} tasks in one sync report (at most {self.limits.max_tasks_per_call})",
            )
        return None

    def _check_fresh(
        self, route: keys.Route, message: Message, data: bytes, now: float
    ) -> tuple[str, str] | None:
        parsed = _MSG_ID.fullmatch(message.msg_id)
        space = "r" if message.kind in ANYONE_KINDS else "m"
        if parsed is None or parsed["space"] != space:
            return "bad_msg_id", f"msg_id {message.msg_id!r} is not [i<incarnation>.]{space}<seq>"
        incarnation, seq = int(parsed["inc"] or 0), int(parsed["seq"])
        if self._fresh_from is not None:
            if incarnation < self._fresh_from:
                return "stale", f"incarnation {incarnation} predates this run ({self._fresh_from})"
            if incarnation > (now + self.limits.clock_skew) * 1000:
                return "stale", f"incarnation {incarnation} lies in the future"
        # An observer hears one message on two keys (a team reply to the inviter and to the
        # auctioneer): it remembers per (sender, recipient); a receiver has one recipient.  Each
        # auctioneer life (incarnation) has its own window: the fence, not age, chooses between them.
        slot = (route.sender, route.recipient if self.observer else "", space)
        if route.sender == AUCTIONEER_ID:
            slot = (route.sender, f"{slot[1]}#{incarnation}", space)
        seen = self._seen.get(slot)
        if seen is None or incarnation > seen.incarnation:
            seen = self._seen[slot] = _Seen(incarnation)
        elif incarnation < seen.incarnation:
            return "stale", f"incarnation {incarnation} is older than {route.sender!r}'s {seen.incarnation}"
        window = self.limits.replay_window
        digest = _digest(data)
        first = seen.window.get(seq)
        if first is not None:
            if first == digest:
                return DUPLICATE, f"a second copy of {route.sender!r}'s {message.msg_id!r}"
            return "replayed", f"{route.sender!r} already sent {message.msg_id!r}, with other content"
        if seq <= seen.high - window:
            return "stale", f"{message.msg_id!r} is {seen.high - seq} messages behind {route.sender!r}'s last"
        seen.window[seq] = digest
        if seq > seen.high:
            seen.high = seq
            if len(seen.window) > 2 * window:
                seen.window = {s: d for s, d in seen.window.items() if s > seen.high - window}
        return None

    def _check_fence(self, route: keys.Route, message: Message) -> tuple[str, str] | None:
        """Follow the highest auctioneer life (see the module docstring); refuse the others.  Only
        market messages carry a term: a receipt only stops a re-sending, whoever sends it."""
        if route.sender != AUCTIONEER_ID or self.observer:
            return None
        parsed = _MSG_ID.fullmatch(message.msg_id)
        if parsed is None or not hasattr(message, "term"):
            return None
        incarnation = int(parsed["inc"] or 0)
        term = getattr(message, "term", 1)
        if self.leader is not None and self.leader != (term, incarnation):
            leader_term, leader_life = self.leader
            if (term, -incarnation) < (leader_term, -leader_life):
                return (
                    "fenced",
                    f"auctioneer term {term} (life {incarnation}) is behind the followed term "
                    f"{leader_term} (life {leader_life})",
                )
        self.leader = (term, incarnation)
        return None

    def _take_token(self, sender: str, size: int, now: float) -> bool:
        limits = self.limits
        bucket = self._buckets.get(sender)
        if bucket is None:
            bucket = self._buckets[sender] = _Bucket(limits.burst, limits.byte_burst, now)
        elapsed = max(0.0, now - bucket.at)
        bucket.tokens = min(limits.burst, bucket.tokens + elapsed * limits.rate)
        bucket.bytes = min(limits.byte_burst, bucket.bytes + elapsed * limits.byte_rate)
        bucket.at = max(bucket.at, now)
        if bucket.tokens < 1.0 or bucket.bytes < size:
            return False
        bucket.tokens -= 1.0
        bucket.bytes -= size
        return True

    def _refusal(self, reason: str, detail: str, sender: str, key: str) -> Refusal:
        self.refusals[reason] += 1
        return Refusal(reason=reason, detail=detail, sender=sender, key=key)
