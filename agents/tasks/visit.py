"""How a robot does a ``visit``: go to the place, stay ``service_time`` seconds."""

from __future__ import annotations

from typing import TYPE_CHECKING

from agents.kinds import KindPricing
from agents.routes import Geometry, Point, Route, TimedPoint
from protocol.tasks.visit import VisitTask

if TYPE_CHECKING:
    from agents.schedule import Job
    from protocol.tasks import WireTask


class VisitPricing(KindPricing):
    kind = "visit"

    def solo_role(self, task: WireTask) -> str | None:
        return "visit"

    def solo_duration(self, geo: Geometry, job: Job, speed: float, start: Point) -> tuple[float, Point]:
        task = job.task
        assert isinstance(task, VisitTask)
        return geo.distance(start, task.location) / speed + task.service_time, task.location

    def solo_end(self, job: Job) -> Point:
        task = job.task
        assert isinstance(task, VisitTask)
        return task.location

    def walk(self, geo: Geometry, job: Job, speed: float, route: Route) -> tuple[TimedPoint, ...]:
        task = job.task
        assert isinstance(task, VisitTask)
        route.move_along(geo.path(route.position, task.location), speed)
        route.wait_until(route.time + task.service_time)
        return ()
