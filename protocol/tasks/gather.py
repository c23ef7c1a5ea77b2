"""The ``gather`` task: ``team_size`` robots must all meet at one point, optionally in a region."""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

from pydantic import Field, Strict

from protocol.fields import Identifier, NonNegative, Point
from protocol.tasks.kind import Polygon, TaskEntry, TaskKind, WireTask

MAX_GATHER_TEAM = 8
"""The largest team a gathering may ask for."""


class GatherTask(WireTask):
    """``team_size`` robots must meet at one free point (inside ``region``, a polygon, when
    given); done when the last of them gets there."""

    ROLES: ClassVar[tuple[str, ...]] = ("gather",)
    MAX_TEAM_SIZE: ClassVar[int] = MAX_GATHER_TEAM
    MEETING_ONLY: ClassVar[bool] = True

    kind: Literal["gather"] = "gather"
    id: Identifier
    team_size: int = Field(ge=2, le=MAX_GATHER_TEAM)
    region: tuple[Point, ...] | None = Field(default=None, min_length=3)
    release_at: NonNegative = 0.0

    def team_sizes(self) -> frozenset[int]:
        return frozenset({self.team_size})


class GatherSpec(TaskEntry):
    """``team_size`` robots (2..8) must meet, inside ``region`` (a polygon) when given."""

    kind: Literal["gather"]
    team_size: Annotated[int, Strict(), Field(ge=2, le=MAX_GATHER_TEAM)]
    region: Polygon | None = None

    def to_task(self) -> GatherTask:
        region = None if self.region is None else tuple(self.region)
        return GatherTask(id=self.id, team_size=self.team_size, region=region, release_at=self.release_at)

    def regions(self) -> tuple[list[tuple[float, float]], ...]:
        return () if self.region is None else (self.region,)


KIND = TaskKind("gather", GatherTask, GatherSpec)
