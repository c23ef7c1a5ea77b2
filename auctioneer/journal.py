"""The auctioneer's journal: every input it handled, one line of text each, in order.

The auctioneer is deterministic (the same events at the same market times give the same
actions), so its state is the fold of its inputs: the journal of a life is enough to rebuild
it.  A journaling :class:`~auctioneer.auctioneer.Auctioneer` puts a
:class:`~protocol.actions.Persist` with the record of each event first in the actions the event
caused; the driver appends it to a durable ledger before performing the rest (write-ahead).  A
restarted auctioneer replays the records (:meth:`~auctioneer.auctioneer.Auctioneer.replay`) and
goes on where its last durable record left it.

A record is a compact JSON object: ``at`` (market s) and exactly one of ``start`` (true),
``message`` (the frame, as :func:`protocol.codec.encode` made it), ``timer`` (a timer's name),
``joined`` / ``lost`` (a robot id), ``rejected`` (the :class:`~protocol.actions.Rejected`'s
fields) or ``resumed`` (the :class:`~protocol.actions.Resumed`'s fields).  Floats keep their
exact value through JSON (``repr`` round-trips), so a replay sees the very times of the first
life.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from protocol.actions import Event, PeerJoined, PeerLost, Rejected, Resumed, TimerFired
from protocol.codec import ProtocolError, decode, encode, loads_strict


class JournalError(ValueError):
    """A record that is not one this module writes (names the field and the value)."""


@dataclass(frozen=True, slots=True)
class Entry:
    """One journal record, decoded: the event (``None``: ``start``) and its market time (s)."""

    event: Event | None
    at: float


def record_of(event: Event | None, at: float) -> str:
    """The journal line of ``event`` handled at market time ``at`` (``None``: the start)."""
    fields: dict[str, Any] = {"at": at}
    if event is None:
        fields["start"] = True
    elif isinstance(event, TimerFired):
        fields["timer"] = event.name
    elif isinstance(event, PeerJoined):
        fields["joined"] = event.robot
    elif isinstance(event, PeerLost):
        fields["lost"] = event.robot
    elif isinstance(event, Rejected):
        fields["rejected"] = {
            "sender_hint": event.sender_hint,
            "reason": event.reason,
            "code": event.code,
            "count": event.count,
        }
    elif isinstance(event, Resumed):
        fields["resumed"] = {"term": event.term, "alive": list(event.alive)}
    else:
        fields["message"] = encode(event).decode()
    return json.dumps(fields, separators=(",", ":"))


def entry_of(record: str) -> Entry:
    """The :class:`Entry` a :func:`record_of` line holds; :class:`JournalError` otherwise."""
    try:
        fields = loads_strict(record.encode())
    except ProtocolError as error:
        raise JournalError(f"not a journal record: {error}") from None
    if not isinstance(fields, dict):
        raise JournalError("a journal record must be a JSON object")
    at = fields.pop("at", None)
    if isinstance(at, bool) or not isinstance(at, int | float) or not at >= 0.0:
        raise JournalError(f"journal field 'at' must be a market time >= 0 s, got {at!r}")
    if len(fields) != 1:
        raise JournalError(f"a journal record holds exactly one event, got fields {sorted(fields)}")
    ((kind, value),) = fields.items()
    try:
        return Entry(_event(kind, value), float(at))
    except (TypeError, ValueError, KeyError, ProtocolError) as error:
        raise JournalError(f"journal field {kind!r}: {error}") from None


def _event(kind: str, value: Any) -> Event | None:
    if kind == "start" and value is True:
        return None
    if kind == "message" and isinstance(value, str):
        return decode(value.encode())
    if kind == "timer" and isinstance(value, str):
        return TimerFired(name=value)
    if kind == "joined" and isinstance(value, str):
        return PeerJoined(robot=value)
    if kind == "lost" and isinstance(value, str):
        return PeerLost(robot=value)
    if kind == "rejected" and isinstance(value, dict):
        return Rejected(
            sender_hint=str(value["sender_hint"]),
            reason=str(value["reason"]),
            code=str(value["code"]),
            count=int(value["count"]),
        )
    if kind == "resumed" and isinstance(value, dict):
        alive = value["alive"]
        if not isinstance(alive, list) or not all(isinstance(r, str) for r in alive):
            raise ValueError(f"'alive' must be a list of robot ids, got {alive!r}")
        return Resumed(term=int(value["term"]), alive=tuple(alive))
    raise ValueError(f"unknown event or bad value {value!r}")
