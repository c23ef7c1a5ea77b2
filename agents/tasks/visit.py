"""How a robot does a ``visit``: go to the place, stay ``service_time`` seconds."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from agents.kinds import ClockPlan, KindPricing, plan_clock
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

    def solo_durations(
        self, geo: Geometry, job: Job, speed: float, starts: Sequence[Point]
    ) -> list[tuple[float, Point] | None]:
        task = job.task
        assert isinstance(task, VisitTask)
        place, service = task.location, task.service_time
        return [None if d is None else (d / speed + service, place) for d in geo.distances_to(starts, place)]

    def durations_from(
        self, geo: Geometry, jobs: Sequence[Job], speed: float, start: Point
    ) -> list[tuple[float, Point] | None]:
        tasks = [job.task for job in jobs]
        assert all(isinstance(task, VisitTask) for task in tasks)
        places = [task.location for task in tasks]  # type: ignore[attr-defined]
        return [
            None if d is None else (d / speed + task.service_time, place)  # type: ignore[attr-defined]
            for d, task, place in zip(geo.distances_from(start, places), tasks, places, strict=True)
        ]

    def solo_end(self, job: Job) -> Point:
        task = job.task
        assert isinstance(task, VisitTask)
        return task.location

    def solo_plan(self, geo: Geometry, job: Job, speed: float, start: Point) -> ClockPlan:
        # walk()'s moves on a RouteClock, written out: the steps of the path, then the service
        task = job.task
        assert isinstance(task, VisitTask)
        steps, here = geo.steps(start, task.location, speed)
        if not steps:
            here = start  # clock_along stays where it was (this very point, its bits)
        return steps, here, task.service_time

    def solo_clock(
        self, geo: Geometry, job: Job, speed: float, prev_time: float, prev_pos: Point
    ) -> tuple[float, Point]:
        plan = self.solo_plan(geo, job, speed, prev_pos)
        return plan_clock(prev_time, job.not_before, plan), plan[1]

    def walk(self, geo: Geometry, job: Job, speed: float, route: Route) -> tuple[TimedPoint, ...]:
        task = job.task
        assert isinstance(task, VisitTask)
        route.move_along(geo.path(route.position, task.location), speed)
        route.wait_until(route.time + task.service_time)
        return ()
