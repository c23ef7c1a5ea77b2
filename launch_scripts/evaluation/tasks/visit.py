"""The offline searches' view of a ``visit``: the service time at the place."""

from __future__ import annotations

from agents.routes import Geometry
from launch_scripts.evaluation.tasks.hook import OfflineHook, Point
from protocol.tasks import WireTask
from protocol.tasks.visit import VisitTask


class VisitOffline(OfflineHook):
    kind = "visit"

    def work(self, geo: Geometry, task: WireTask) -> tuple[float, Point | None, Point | None]:
        assert isinstance(task, VisitTask)
        return task.service_time, task.location, task.location

    def greedy_target(self, task: WireTask) -> Point | None:
        assert isinstance(task, VisitTask)
        return task.location
