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
Point = tuple[Finite, Finite]
"""A point (x, y) in metres."""
TimedPoint = tuple[NonNegative, Finite, Finite]
"""A timed waypoint (t, x, y): seconds, metres, metres."""


class Frozen(BaseModel):
    """The base of every wire model: immutable, no unknown fields, finite numbers only."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)
