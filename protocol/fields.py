"""The field types every wire model is built from, and the frozen base model.

Units: metres, seconds (on the market clock), metres per second.  Models are frozen, reject
unknown fields and reject NaN / infinity, so a decoded message is always safe to act on.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

Finite = Annotated[float, Field(allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
Identifier = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")]
# Integers interoperable as JSON numbers (RFC 7493, I-JSON: exact in an IEEE double).  The bound
# also lets a JSON Schema validator refuse 1e300 for a count: it reads an integral float as an
# "integer", where the codec refuses any number written with a fraction or exponent.
MAX_WIRE_INTEGER = 2**53 - 1
"""Largest integer a wire field holds."""
Count = Annotated[int, Field(ge=0, le=MAX_WIRE_INTEGER)]
"""A count or a round number, at most :data:`MAX_WIRE_INTEGER`."""
Point = tuple[Finite, Finite]
"""A point (x, y) in metres."""
TimedPoint = tuple[NonNegative, Finite, Finite]
"""A timed waypoint (t, x, y): seconds, metres, metres."""


# The ranges a scenario file's entries accept (``launch_scripts/scenario/limits.py`` lists all of
# a scenario's ranges): inside the meet-point solver's (``meetpoint/limits.py``: coordinates
# +-1e6 m, speeds 1e-9 .. 1e9 m/s, times up to 1e12 s), narrower where the market clock's
# microsecond tolerances need it.  Wire messages are not bound by them.
ENTRY_MAX_COORDINATE = 1e6
"""Largest absolute coordinate (m) of a scenario entry: meetpoint's ``COORDINATE_MAX``."""
ENTRY_MIN_SPEED = 1e-3
"""Slowest speed (m/s) of a scenario entry (other than a push's ``solo_speed`` of 0)."""
ENTRY_MAX_SPEED = 1e3
"""Fastest speed (m/s) of a scenario entry."""
ENTRY_MAX_TIME = 1e6
"""Latest market time and longest duration (s) of a scenario entry."""
ENTRY_MAX_POLYGON_VERTICES = 500
"""Most vertices of one polygon (an obstacle, a rendezvous region) of a scenario entry."""


class Frozen(BaseModel):
    """The base of every wire model: immutable, no unknown fields, finite numbers only."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)
