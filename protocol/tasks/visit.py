"""The ``visit`` task: one robot goes to a place and stays there a while."""

from __future__ import annotations

from typing import ClassVar, Literal

from protocol.fields import Identifier, NonNegative, Point
from protocol.tasks.kind import Place, StrictPoint, StrictTime, TaskEntry, TaskKind, WireTask


class VisitTask(WireTask):
    """One robot goes to ``location`` and stays ``service_time`` seconds."""

    ROLES: ClassVar[tuple[str, ...]] = ("visit",)

    kind: Literal["visit"] = "visit"
    id: Identifier
    location: Point
    service_time: NonNegative = 0.0
    release_at: NonNegative = 0.0

    def team_sizes(self) -> frozenset[int]:
        return frozenset({1})


class VisitSpec(TaskEntry):
    """One robot goes to ``location`` and stays ``service_time`` seconds."""

    kind: Literal["visit"]
    location: StrictPoint
    service_time: StrictTime = 0.0

    def to_task(self) -> VisitTask:
        return VisitTask(
            id=self.id,
            location=self.location,
            service_time=self.service_time,
            release_at=self.release_at,
        )

    def places(self) -> tuple[Place, ...]:
        return (Place("location", "", self.location),)


KIND = TaskKind("visit", VisitTask, VisitSpec)
