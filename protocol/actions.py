"""What a state machine asks its driver to do, and the local events a driver feeds back.

The auctioneer and the robot agent are sans-I/O: ``handle(event, now) -> list[Action]``.  The
simulator and the zenoh runtime are the two drivers that perform these actions.  Nothing here goes
on the wire; it lives beside the messages because both state machines and both drivers share it.

Addresses: ``Send.to`` is a robot id, :data:`~protocol.messages.AUCTIONEER_ID`, or
:data:`BROADCAST` (every robot).  The driver maps an address to a key with :mod:`protocol.keys`.
Times are seconds on the market clock (simulated, or scaled wall clock in live runs).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from protocol.messages import Message

BROADCAST = "*"


@dataclass(frozen=True, slots=True, kw_only=True)
class Send:
    """Deliver ``message`` to ``to`` (robot id, ``"auctioneer"`` or ``BROADCAST``)."""

    to: str
    message: Message


@dataclass(frozen=True, slots=True, kw_only=True)
class StartTimer:
    """Fire :class:`TimerFired` with ``name`` at absolute time ``at`` (s).

    Restarting a name replaces it."""

    name: str
    at: float


@dataclass(frozen=True, slots=True, kw_only=True)
class CancelTimer:
    name: str


@dataclass(frozen=True, slots=True, kw_only=True)
class Log:
    """A structured log line; ``event`` is a short snake_case tag, ``detail`` JSON-able."""

    level: Literal["debug", "info", "warning", "error"]
    event: str
    detail: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True, kw_only=True)
class Persist:
    """Append ``record`` (one line of text: the event just handled, see
    :mod:`auctioneer.journal`) to the machine's ledger before performing the actions after it.

    A journaling machine puts it first in every list it returns, so the driver writes ahead:
    nothing the event caused leaves the process before the event is on disk.  ``durable``: the
    actions that follow are seen outside (a message is sent), so the record (and every record
    before it) must be committed first; otherwise it may wait for the next durable one (losing
    it in a crash is losing a message that changed nothing anybody saw)."""

    record: str
    durable: bool


Action = Send | StartTimer | CancelTimer | Log | Persist


# ---------------------------------------------------------------- local events (never on the wire)


@dataclass(frozen=True, slots=True, kw_only=True)
class TimerFired:
    name: str


@dataclass(frozen=True, slots=True, kw_only=True)
class PeerJoined:
    """The driver saw robot ``robot``'s liveliness token appear."""

    robot: str


@dataclass(frozen=True, slots=True, kw_only=True)
class PeerLost:
    """The driver saw robot ``robot``'s liveliness token disappear (killed or lease expired)."""

    robot: str


@dataclass(frozen=True, slots=True, kw_only=True)
class Rejected:
    """Frames the driver refused (undecodable, or refused by :class:`protocol.authority.Gate`),
    fed to the state machine so it can log and count them: ``code`` is the stable reason
    (``sender_mismatch``...), ``reason`` the human detail, ``count`` how many frames (a driver
    reports a flood of refusals in one event)."""

    sender_hint: str
    reason: str
    code: str = "malformed_frame"
    count: int = 1
    msg_id: str = ""
    """For a ``duplicate`` (a second copy of a frame already handled): its message id and kind,
    so receipted delivery can confirm it again (:mod:`launch_scripts.drive.reliable`)."""
    kind: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class Resumed:
    """The driver restarted the machine from its ledger: it is now in its ``term``-th life, and
    the robots in ``alive`` hold a liveliness token (the others were lost while it was away)."""

    term: int
    alive: tuple[str, ...] = ()


LocalEvent = TimerFired | PeerJoined | PeerLost | Rejected | Resumed
Event = Message | LocalEvent
