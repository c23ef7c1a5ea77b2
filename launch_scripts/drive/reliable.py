"""Receipted delivery: every frame whose loss matters is re-sent until its recipient confirms it.

:class:`ReceiptedDelivery` wraps one state machine and is itself a
:class:`~launch_scripts.drive.kernel.Machine`, so every driver (the simulator, the zenoh driver)
runs it unchanged; it is sans-I/O like the machine it wraps, and its re-send timers go through
the kernel's timer heap like the machine's own (names starting ``prompt:delivery:``: they fire
before the machine's timers due at the same instant).

What it guarantees, per pair of sender and recipient (a *link*), while both run: every frame of
a receipted kind reaches the recipient's machine **exactly once** (copies are refused by the
recipient's gate as ``duplicate`` and only confirmed again), and the *ordered* kinds in the order
they were sent.  How:

- the recipient answers every receipted frame it admits, and every ``duplicate`` of one, with a
  :class:`~protocol.messages.Receipt` naming its ``msg_id`` (so a re-send whose first copy did
  arrive, but whose receipt was lost, is confirmed again instead of being lost as a replay);
- the sender keeps each receipted frame until its receipt arrives, re-sending what is still
  unconfirmed after the link's re-send wait: ``resend_after`` until a round trip was measured,
  then TCP's estimate (smoothed round trip + 4 x its variation, RFC 6298, from frames confirmed
  at their first send) within ``[min_resend_after, max_resend_after]``, doubled after each
  timeout; after ``max_attempts`` sends it gives the frame up (``delivery_abandoned``: the peer
  is gone);
- nothing on a link goes out before every earlier *ordered* frame of the link is confirmed
  (stop and wait), so an ordered frame overtakes no ordered frame and nothing overtakes it;
  unordered frames hold nothing up (they may overtake each other, and be overtaken by an ordered
  frame sent after them).

Every message kind is in :data:`DELIVERY`.  What changes who holds a task is ordered: awards,
their acks, progress reports, cancels, releases and their acks, and a robot's state to the
auctioneer (an ``award`` overtaken by its ``cancel``, a ``started`` report by its ``done``, or a
state by an older one would be misread).  What a round is made of is unordered: calls for bids
and for trade quotes, ``bids`` frames, team invitations and replies, trade quotes -- each
names its auction (or trade round), the machines take them in any order already (bids travel on
other keys than a robot's inbox), and a lost one must not stall the next round's frames behind
it.  A robot's broadcast (its shared state) is best effort: its state is superseded by the next
one, and the auctioneer's own copy is receipted.
The auctioneer's broadcast (a call for bids) is confirmed by each robot the call names and re-sent
to each that did not confirm it, on that robot's inbox.

Times are market seconds: the simulator's messages take no time, so it re-sends at the same
instant (``resend_after=0``, after every message of the instant arrived); live drivers pass wall
seconds times the time scale.
"""

from __future__ import annotations

from collections import Counter, deque
from collections.abc import Iterable
from dataclasses import dataclass, field, fields
from enum import Enum

from launch_scripts.drive.kernel import PROMPT_TIMER_PREFIX, Machine
from protocol.actions import (
    BROADCAST,
    Action,
    CancelTimer,
    Event,
    Log,
    PeerJoined,
    PeerLost,
    Rejected,
    Resumed,
    Send,
    StartTimer,
    TimerFired,
)
from protocol.authority import DUPLICATE
from protocol.codec import MESSAGE_KINDS
from protocol.json_types import JsonObject
from protocol.messages import AUCTIONEER_ID, MAX_RECEIPT_IDS, Message, Receipt


class Delivery(Enum):
    """How a kind of frame travels."""

    ORDERED = "re-sent until receipted, in order"
    UNORDERED = "re-sent until receipted, in any order"
    BEST_EFFORT = "sent once, superseded by the next one"
    RECEIPT = "never receipted: a lost receipt brings the frame again"


DELIVERY: dict[str, Delivery] = {
    "robot_state": Delivery.ORDERED,  # to the auctioneer; a robot's broadcast copy is best effort
    "call_for_bids": Delivery.UNORDERED,
    "bids": Delivery.UNORDERED,
    "team_invite": Delivery.UNORDERED,
    "team_reply": Delivery.UNORDERED,
    "award": Delivery.ORDERED,
    "award_ack": Delivery.ORDERED,
    "task_progress": Delivery.ORDERED,
    "cancel": Delivery.ORDERED,
    "trade_call": Delivery.UNORDERED,
    "trade_quote": Delivery.UNORDERED,
    "release": Delivery.ORDERED,
    "release_ack": Delivery.ORDERED,
    "resync": Delivery.UNORDERED,  # a broadcast that names no robots: one put, best effort
    "sync_report": Delivery.ORDERED,  # before the reports it sends again
    "receipt": Delivery.RECEIPT,
}
"""Every message kind and how it travels (a kind missing here is a bug: see the module test)."""

ROBOT_BROADCAST_KINDS = frozenset({"robot_state"})
"""Kinds a robot broadcasts to its peers: best effort, so a robot never receipts them."""

TIMER_PREFIX = f"{PROMPT_TIMER_PREFIX}delivery:"
DEFAULT_MAX_ATTEMPTS = 30
DEFAULT_WINDOW = 8
"""Frames of one link on the wire unconfirmed at most: a burst (a robot's bids) goes out as
its first frames are confirmed, so a busy receiver is not sent the whole burst again."""


def receipted(kind: str) -> bool:
    """Whether frames of ``kind`` are re-sent until receipted (a robot's broadcast aside)."""
    return DELIVERY.get(kind) in (Delivery.ORDERED, Delivery.UNORDERED)


def _resend_timer(peer: str) -> str:
    return f"{TIMER_PREFIX}resend:{peer}"


@dataclass
class DeliveryStats:
    """What one side of receipted delivery did (frames, not messages of the machine)."""

    sent: int = 0
    """Receipted frames put on the wire the first time (a broadcast once per robot)."""
    resent: int = 0
    receipts_sent: int = 0
    receipts_received: int = 0
    duplicates: int = 0
    """Second copies the gate refused as ``duplicate`` (confirmed again, never handled twice)."""
    abandoned: int = 0
    by_kind: Counter[str] = field(default_factory=Counter)
    """Re-sends by kind."""

    def as_dict(self) -> JsonObject:
        return {
            "sent": self.sent,
            "resent": self.resent,
            "receipts_sent": self.receipts_sent,
            "receipts_received": self.receipts_received,
            "duplicates": self.duplicates,
            "abandoned": self.abandoned,
            "resent_by_kind": dict(sorted(self.by_kind.items())),
        }


def merged(stats: Iterable[DeliveryStats]) -> JsonObject:
    """The sum of several sides' stats, as :meth:`DeliveryStats.as_dict` shapes it."""
    total = DeliveryStats()
    counters = [f.name for f in fields(DeliveryStats) if f.name != "by_kind"]
    for one in stats:
        for name in counters:
            setattr(total, name, getattr(total, name) + getattr(one, name))
        total.by_kind.update(one.by_kind)
    return total.as_dict()


@dataclass(slots=True)
class _Outgoing:
    message: Message
    ordered: bool
    attempts: int = 0
    """Times put on the wire (0: waiting behind an earlier frame of the link)."""
    sent_at: float = 0.0
    """When it was last put on the wire (market s); it is re-sent at ``due`` unless confirmed."""
    due: float = 0.0


@dataclass(slots=True)
class _Link:
    peer: str
    queue: deque[_Outgoing] = field(default_factory=deque)
    armed: float | None = None
    """When its re-send timer is due (market s), ``None`` when it is not running."""
    srtt: float | None = None
    """Smoothed round trip (s) of frames confirmed at their first send; ``rttvar`` its variation."""
    rttvar: float = 0.0

    def measure(self, sample: float) -> None:
        """Fold one round trip (s) into the estimate (RFC 6298, section 2)."""
        if self.srtt is None:
            self.srtt, self.rttvar = sample, sample / 2.0
        else:
            self.rttvar = 0.75 * self.rttvar + 0.25 * abs(self.srtt - sample)
            self.srtt = 0.875 * self.srtt + 0.125 * sample


class ReceiptedDelivery:
    """``machine`` (identity ``me`` in ``swarm``) with receipted delivery; see the module docstring.

    ``resend_after``: market seconds before an unconfirmed frame is re-sent while no round trip
    of its link was measured; ``min_resend_after`` / ``max_resend_after``: the bounds of the
    measured wait (doubled after each timeout, never beyond the maximum); ``max_attempts``: sends
    of one frame before it is given up.
    """

    def __init__(
        self,
        machine: Machine,
        me: str,
        swarm: str,
        *,
        resend_after: float,
        min_resend_after: float = 0.0,
        max_resend_after: float | None = None,
        max_attempts: int = DEFAULT_MAX_ATTEMPTS,
        window: int = DEFAULT_WINDOW,
    ) -> None:
        missing = sorted(set(MESSAGE_KINDS) - set(DELIVERY))
        if missing:
            raise ValueError(f"receipted delivery does not classify the kinds {missing}")
        if not resend_after >= 0.0 or not min_resend_after >= 0.0 or max_attempts < 1:
            raise ValueError(
                f"resend_after {resend_after!r} s and min_resend_after {min_resend_after!r} s must be "
                f">= 0, max_attempts {max_attempts} >= 1"
            )
        self.machine = machine
        self.me = me
        self.swarm = swarm
        self.resend_after = resend_after
        self.min_resend_after = min_resend_after
        self.max_resend_after = max(resend_after, min_resend_after, max_resend_after or 0.0)
        self.max_attempts = max_attempts
        self.window = max(1, window)
        self.stats = DeliveryStats()
        self._links: dict[str, _Link] = {}
        self._receipts = 0
        self._receipt_prefix = "r"

    # ------------------------------------------------------------------ the machine's face

    @property
    def msg_prefix(self) -> str:
        """The wrapped machine's message id prefix; receipts use the same with ``r`` for ``m``."""
        return str(getattr(self.machine, "msg_prefix", "m"))

    @msg_prefix.setter
    def msg_prefix(self, prefix: str) -> None:
        if hasattr(self.machine, "msg_prefix"):
            self.machine.msg_prefix = prefix
        self._receipt_prefix = prefix[:-1] + "r" if prefix.endswith("m") else "r"

    def start(self, now: float) -> list[Action]:
        return self._outbound(self.machine.start(now), now)

    def handle(self, event: Event, now: float) -> list[Action]:
        out: list[Action] = []
        if isinstance(event, TimerFired) and event.name.startswith(TIMER_PREFIX):
            self._on_resend_timer(event.name[len(_resend_timer("")) :], now, out)
            return out
        if isinstance(event, Receipt):
            self._on_receipt(event, now, out)
            return out
        if isinstance(event, Rejected) and event.code == DUPLICATE:
            self.stats.duplicates += 1
            if event.msg_id and self._confirms(event.kind):
                out.append(self._receipt(event.sender_hint, event.msg_id))
            return out
        if isinstance(event, PeerLost):
            self._forget(event.robot, out)
        elif isinstance(event, PeerJoined):
            self._forget(event.robot, out)  # a robot back from the dead starts a fresh link
        elif not isinstance(event, TimerFired | Rejected | Resumed) and self._confirms(event.kind):
            out.append(self._receipt(event.sender, event.msg_id))
        out.extend(self._outbound(self.machine.handle(event, now), now))
        return out

    # ------------------------------------------------------------------ receiving

    def _confirms(self, kind: str) -> bool:
        if not receipted(kind):
            return False
        return self.me == AUCTIONEER_ID or kind not in ROBOT_BROADCAST_KINDS

    def _receipt(self, to: str, msg_id: str) -> Send:
        self._receipts += 1
        self.stats.receipts_sent += 1
        receipt = Receipt(
            swarm=self.swarm,
            sender=self.me,
            msg_id=f"{self._receipt_prefix}{self._receipts}",
            msg_ids=(msg_id,),
        )
        return Send(to=to, message=receipt)

    def _on_receipt(self, receipt: Receipt, now: float, out: list[Action]) -> None:
        self.stats.receipts_received += 1
        link = self._links.get(receipt.sender)
        if link is None:
            return
        confirmed = set(receipt.msg_ids[:MAX_RECEIPT_IDS])
        kept: deque[_Outgoing] = deque()
        for item in link.queue:
            if item.message.msg_id not in confirmed:
                kept.append(item)
            elif item.attempts == 1:  # Karn: a re-sent frame's round trip is ambiguous
                link.measure(max(0.0, now - item.sent_at))
        if len(kept) == len(link.queue):
            return  # a receipt for a frame confirmed already (its duplicate's)
        link.queue = kept
        self._pump(link, now, out)
        self._rearm(link, now, out)

    # ------------------------------------------------------------------ sending

    def _outbound(self, actions: Iterable[Action], now: float) -> list[Action]:
        out: list[Action] = []
        for action in actions:
            if not isinstance(action, Send) or not receipted(action.message.kind):
                out.append(action)
            elif action.to == BROADCAST:
                if self.me == AUCTIONEER_ID:
                    self._broadcast(action, now, out)
                else:
                    out.append(action)  # a robot's shared state: best effort
            else:
                link = self._link(action.to)
                ordered = DELIVERY[action.message.kind] is Delivery.ORDERED
                link.queue.append(_Outgoing(action.message, ordered))
                self._pump(link, now, out)
                self._rearm(link, now, out)
        return out

    def _broadcast(self, action: Send, now: float, out: list[Action]) -> None:
        """One put when every named robot's link is idle (the usual case), else one frame per
        robot, each in its place on its link."""
        robots = [r for r in getattr(action.message, "robots", ()) if r != self.me]
        links = [self._link(robot) for robot in robots]
        ordered = DELIVERY[action.message.kind] is Delivery.ORDERED
        if all(not link.queue for link in links):
            out.append(action)
            for link in links:
                due = now + self._wait(link, 1)
                link.queue.append(_Outgoing(action.message, ordered, attempts=1, sent_at=now, due=due))
                self.stats.sent += 1
                self._rearm(link, now, out)
            return
        for link in links:
            link.queue.append(_Outgoing(action.message, ordered))
            self._pump(link, now, out)
            self._rearm(link, now, out)

    def _link(self, peer: str) -> _Link:
        link = self._links.get(peer)
        if link is None:
            link = self._links[peer] = _Link(peer)
        return link

    def _pump(self, link: _Link, now: float, out: list[Action]) -> None:
        """Put on the wire what may go: nothing passes an ordered frame that is not confirmed
        yet; unordered frames hold nothing up."""
        in_flight = sum(1 for item in link.queue if item.attempts)
        for item in link.queue:
            if item.attempts == 0:
                if in_flight >= self.window:
                    return
                item.attempts, item.sent_at, item.due = 1, now, now + self._wait(link, 1)
                in_flight += 1
                self.stats.sent += 1
                out.append(Send(to=link.peer, message=item.message))
            if item.ordered:
                return

    def _wait(self, link: _Link, attempts: int) -> float:
        """How long a frame sent ``attempts`` times waits for its receipt before it goes again:
        the link's estimate (``resend_after`` before any), doubled for each earlier send."""
        base = self.resend_after
        if link.srtt is not None:
            base = max(self.min_resend_after, link.srtt + 4.0 * link.rttvar)
        return float(min(base * 2 ** (attempts - 1), self.max_resend_after))

    def _rearm(self, link: _Link, now: float, out: list[Action]) -> None:
        dues = [item.due for item in link.queue if item.attempts]
        if dues:
            at = max(now, min(dues))
            if at != link.armed:
                out.append(StartTimer(name=_resend_timer(link.peer), at=at))
                link.armed = at
        elif link.armed is not None:
            out.append(CancelTimer(name=_resend_timer(link.peer)))
            link.armed = None

    def _on_resend_timer(self, peer: str, now: float, out: list[Action]) -> None:
        """Re-send every frame of the link whose receipt is overdue (each on its own clock, so a
        burst confirmed one by one is not sent again whole), or give it up."""
        link = self._links.get(peer)
        if link is None:
            return
        link.armed = None
        keep: deque[_Outgoing] = deque()
        for item in link.queue:
            if item.attempts == 0 or item.due > now:
                keep.append(item)
            elif item.attempts >= self.max_attempts:
                self.stats.abandoned += 1
                out.append(
                    Log(
                        level="warning",
                        event="delivery_abandoned",
                        detail={
                            "peer": peer,
                            "kind": item.message.kind,
                            "msg_id": item.message.msg_id,
                            "attempts": item.attempts,
                        },
                    )
                )
            else:
                item.attempts += 1
                item.sent_at, item.due = now, now + self._wait(link, item.attempts)
                self.stats.resent += 1
                self.stats.by_kind[item.message.kind] += 1
                out.append(Send(to=peer, message=item.message))
                keep.append(item)
        link.queue = keep
        self._pump(link, now, out)
        self._rearm(link, now, out)

    def _forget(self, peer: str, out: list[Action]) -> None:
        link = self._links.pop(peer, None)
        if link is not None and link.armed is not None:
            out.append(CancelTimer(name=_resend_timer(peer)))
