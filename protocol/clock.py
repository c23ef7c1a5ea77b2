"""The market clock's wire format: what the auctioneer puts on (and answers for) the clock key.

``{"swarm": ..., "epoch": <Unix s>, "time_scale": <market s per wall s>}`` as JSON, plus, from an
auctioneer that holds the clock while it deliberates, ``"holds": true`` and, while the clock
stands, ``"held_at": <market s>``, and ``"term"`` and ``"life"``: the auctioneer life that put it
(its fencing term and incarnation, see :mod:`protocol.authority`), so a second auctioneer hearing
it knows whether it must stand down.  It goes
through the same strict decoder as every message (:func:`protocol.codec.loads_strict`: size,
depth, finite numbers, no duplicate keys), then a frozen model that refuses unknown fields, a
non-positive epoch or time scale, and another swarm's clock, so a hostile clock frame is a
:class:`~protocol.codec.RemoteProtocolError`, never an exception from a parser.
"""

from __future__ import annotations

import json
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from protocol.codec import MAX_FRAME_BYTES, RemoteProtocolError, loads_strict, summarise_validation
from protocol.fields import Identifier

MAX_CLOCK_BYTES = 4096
"""A clock announcement is about 80 bytes; anything much larger is not one."""

_Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
_NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]


class ClockAnnouncement(BaseModel):
    """The shared epoch (Unix seconds) and time scale (market seconds per wall second) of a swarm."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    swarm: Identifier
    epoch: _Positive
    time_scale: _Positive
    holds: bool = False
    """The auctioneer stops this clock while it deliberates (a later frame says when)."""
    held_at: _NonNegative | None = None
    """The market time (s) the clock stands at until the next frame; ``None``: it runs."""
    term: int = Field(default=0, ge=0)
    """The fencing term of the auctioneer life that put it (0: not said)."""
    life: int = Field(default=0, ge=0)
    """That life's incarnation (Unix ms; 0: not said)."""


def encode_clock(
    swarm: str,
    epoch: float,
    time_scale: float,
    *,
    holds: bool = False,
    held_at: float | None = None,
    term: int = 0,
    life: int = 0,
) -> bytes:
    """The clock frame (validated first: we never put a clock we would refuse).  ``holds``,
    ``held_at``, ``term`` and ``life`` appear only when set, so a running clock without holds is
    the original frame."""
    ClockAnnouncement(
        swarm=swarm, epoch=epoch, time_scale=time_scale, holds=holds, held_at=held_at, term=term, life=life
    )
    frame: dict[str, object] = {"swarm": swarm, "epoch": epoch, "time_scale": time_scale}
    if holds:
        frame["holds"] = True
    if held_at is not None:
        frame["held_at"] = held_at
    if term:
        frame["term"] = term
    if life:
        frame["life"] = life
    return json.dumps(frame).encode()


def decode_clock(data: bytes, swarm: str) -> ClockAnnouncement:
    """The clock announced in ``data`` for ``swarm``; :class:`RemoteProtocolError` otherwise."""
    if not isinstance(data, bytes):
        data = bytes(data)
    if len(data) > min(MAX_CLOCK_BYTES, MAX_FRAME_BYTES):
        raise RemoteProtocolError("oversize_frame", f"clock frame of {len(data)} bytes")
    obj = loads_strict(data)
    if not isinstance(obj, dict):
        raise RemoteProtocolError("not_an_object", "clock frame must be a JSON object")
    try:
        clock = ClockAnnouncement.model_validate(obj, strict=True)
    except ValidationError as err:
        raise RemoteProtocolError("invalid_clock", f"invalid clock: {summarise_validation(err)}") from None
    if clock.swarm != swarm:
        raise RemoteProtocolError("wrong_swarm", f"clock is for swarm {clock.swarm!r}, not {swarm!r}")
    return clock
