"""The market clock's wire format: what the auctioneer puts on (and answers for) the clock key.

``{"swarm": ..., "epoch": <Unix s>, "time_scale": <market s per wall s>, "term": <n>, "life": <ms>}``
as JSON: ``term`` and ``life`` name the auctioneer life that put it (its fencing term and
incarnation, see :mod:`protocol.authority`), so a second auctioneer hearing it knows whether it
must stand down.  It goes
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


class ClockAnnouncement(BaseModel):
    """The shared epoch (Unix seconds) and time scale (market seconds per wall second) of a swarm."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    swarm: Identifier
    epoch: _Positive
    time_scale: _Positive
    term: int = Field(default=0, ge=0)
    """The fencing term of the auctioneer life that put it (0: not said)."""
    life: int = Field(default=0, ge=0)
    """That life's incarnation (Unix ms; 0: not said)."""


def encode_clock(swarm: str, epoch: float, time_scale: float, term: int = 0, life: int = 0) -> bytes:
    """The clock frame (validated first: we never put a clock we would refuse)."""
    ClockAnnouncement(swarm=swarm, epoch=epoch, time_scale=time_scale, term=term, life=life)
    fields = {"swarm": swarm, "epoch": epoch, "time_scale": time_scale, "term": term, "life": life}
    return json.dumps(fields).encode()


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
