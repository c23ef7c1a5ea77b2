"""What a task kind declares on the protocol layer: its wire model and its scenario entry.

A task kind is one module per layer (see ``docs/EXTENDING.md``): this layer holds what every
other layer needs to agree on, so the wire, the auctioneer, the robots and the scenario loader
read it from one place:

- the **wire model** (a :class:`WireTask` subclass with a literal ``kind``), which also says how
  many robots may do a task (:meth:`WireTask.team_sizes`), the roles they play, and whether the
  work moves an object whose route the results keep (``box_route``);
- the **scenario entry** (a :class:`TaskEntry` subclass): the ``[[tasks]]`` table of a scenario
  file, strictly typed (TOML has real types), converted to the wire model by ``to_task``; it
  also names the task's places (``places``), which the loader checks are free and reachable and
  the route plots draw.

Units: metres, seconds, metres per second.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any, ClassVar

from pydantic import Field, GetJsonSchemaHandler, Strict
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import CoreSchema

from protocol.fields import (
    ENTRY_MAX_COORDINATE,
    ENTRY_MAX_POLYGON_VERTICES,
    ENTRY_MAX_SPEED,
    ENTRY_MAX_TIME,
    ENTRY_MIN_SPEED,
    Frozen,
)


class WireTask(Frozen):
    """The base of every task's wire model.

    It declares no pydantic fields (each kind lists all of its own, so the order of the keys on
    the wire is the kind's own); the three every kind has are declared for the type checker.
    """

    if TYPE_CHECKING:
        kind: str
        id: str
        release_at: float

    ROLES: ClassVar[tuple[str, ...]] = ()
    """The roles robots play in this kind of task (the agents' legs), e.g. ``("visit",)``."""
    MAX_TEAM_SIZE: ClassVar[int] = 1
    """The largest team :meth:`team_sizes` ever allows (bounds the wire's ``plan.robots``)."""
    HAS_BOX_ROUTE: ClassVar[bool] = False
    """Whether the work moves an object whose timed route the results keep (``box_routes``)."""
    MEETING_ONLY: ClassVar[bool] = False
    """Whether the task is only a meeting: no place of its own and no work once the team is
    together (done when the last member arrives), so it ties its team's schedules together and
    nothing else (``MarketConfig.meetings_last``)."""

    def team_sizes(self) -> frozenset[int]:
        """How many robots may do this task together (every allowed team size)."""
        raise NotImplementedError(f"task kind {self.kind!r} does not say its team sizes")

    @classmethod
    def __get_pydantic_json_schema__(
        cls, core_schema: CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        """``kind`` is required in the schema: the model defaults it, but the wire's tagged union
        refuses a task without it."""
        schema = handler(core_schema)
        model: dict[str, Any] = handler.resolve_ref_schema(schema)
        model["required"] = ["kind", *[f for f in model.get("required", []) if f != "kind"]]
        return schema


# Strict: TOML has real types, so "1.0" (a string) for a speed is a mistake worth reporting.
# Ranges: protocol/fields.py (ENTRY_*).
StrictNumber = Annotated[
    float, Strict(), Field(ge=-ENTRY_MAX_COORDINATE, le=ENTRY_MAX_COORDINATE, allow_inf_nan=False)
]
"""A coordinate (m)."""
StrictNonNegative = Annotated[float, Strict(), Field(ge=0.0, allow_inf_nan=False)]
StrictPositive = Annotated[float, Strict(), Field(gt=0.0, allow_inf_nan=False)]
StrictTime = Annotated[float, Strict(), Field(ge=0.0, le=ENTRY_MAX_TIME, allow_inf_nan=False)]
"""A market time or a duration (s)."""
StrictSpeed = Annotated[float, Strict(), Field(ge=ENTRY_MIN_SPEED, le=ENTRY_MAX_SPEED, allow_inf_nan=False)]
"""A speed (m/s)."""
# Same rule as protocol.fields.Identifier, so every id can go on the wire.
StrictIdentifier = Annotated[str, Strict(), Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")]
StrictPoint = tuple[StrictNumber, StrictNumber]
"""A point (x, y) in metres."""
Polygon = Annotated[list[StrictPoint], Field(min_length=3, max_length=ENTRY_MAX_POLYGON_VERTICES)]


@dataclass(frozen=True, slots=True)
class Place:
    """A point of a task a robot (or the object it moves) must get to.

    ``field`` names the scenario field (``location``, ``box``), ``what`` says what it is for
    messages (``""`` for the task itself, ``"box"``); ``point`` is in metres.  ``reached_by``
    says who must get there: ``"robot"`` (some robot can reach it) or ``"box"`` (the object moved
    from the place named by the previous entry).
    """

    field: str
    what: str
    point: tuple[float, float]
    reached_by: str = "robot"


class TaskEntry(Frozen):
    """The base of every task's scenario entry (one ``[[tasks]]`` table)."""

    if TYPE_CHECKING:
        kind: str

    id: StrictIdentifier
    release_at: StrictTime = 0.0
    """Market time (s) at which the task enters the market."""
    cancel_at: StrictTime | None = None
    """Market time (s) at which the task is withdrawn; ``None``: never."""

    def to_task(self) -> WireTask:
        """This entry as the wire model the market trades."""
        raise NotImplementedError(f"task kind {self.kind!r} has no wire model")

    def places(self) -> tuple[Place, ...]:
        """The points robots must reach, for the scenario checks and the route plots."""
        return ()

    def regions(self) -> tuple[list[tuple[float, float]], ...]:
        """Polygons the task is confined to (m), for the route plots."""
        return ()


@dataclass(frozen=True, slots=True)
class TaskKind:
    """One task kind on the protocol layer: its ``kind`` tag, wire model and scenario entry."""

    name: str
    wire: type[WireTask]
    entry: type[TaskEntry]
