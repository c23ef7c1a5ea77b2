"""The ``rendezvous`` task: two robots must meet, optionally inside a region."""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field

from protocol.fields import Identifier, NonNegative, Point
from protocol.tasks.kind import Polygon, TaskEntry, TaskKind, WireTask


class RendezvousTask(WireTask):
    """Two robots must meet (optionally inside ``region``, a polygon); done when both are there."""

    ROLES: ClassVar[tuple[str, ...]] = ("meet",)
    MEETING_ONLY: ClassVar[bool] = True
    MAX_TEAM_SIZE: ClassVar[int] = 2

    kind: Literal["rendezvous"] = "rendezvous"
    id: Identifier
    region: tuple[Point, ...] | None = Field(default=None, min_length=3)
    release_at: NonNegative = 0.0

    def team_sizes(self) -> frozenset[int]:
        return frozenset({2})


class RendezvousSpec(TaskEntry):
    """Two robots must meet, inside ``region`` (a polygon) when given."""

    kind: Literal["rendezvous"]
    region: Polygon | None = None

    def to_task(self) -> RendezvousTask:
        region = None if self.region is None else tuple(self.region)
        return RendezvousTask(id=self.id, region=region, release_at=self.release_at)

    def regions(self) -> tuple[list[tuple[float, float]], ...]:
        return () if self.region is None else (self.region,)


KIND = TaskKind("rendezvous", RendezvousTask, RendezvousSpec)
