"""The offline searches' view of a ``gather``: a pair's closed-form meeting time as a bound."""

from __future__ import annotations

import math

from agents.routes import Geometry
from launch_scripts.evaluation.tasks.hook import OfflineHook, Start
from protocol.tasks import WireTask
from protocol.tasks.gather import GatherTask

_EPS = 1e-9


class GatherOffline(OfflineHook):
    kind = "gather"

    def pair_lower_bound(self, geo: Geometry, task: WireTask, a: Start, b: Start) -> float:
        """For a gathering of two, ERRATA's closed form on the geodesic between the two (as a
        rendezvous); larger teams are priced exactly, not bounded (``inf``: no pair plan)."""
        assert isinstance(task, GatherTask)
        if task.team_size != 2:
            return math.inf
        gap = geo.distance(a.position, b.position)
        ka, kb, sa, sb = a.speed, b.speed, a.time, b.time
        return max(sa, sb, (gap + ka * sa + kb * sb) / (ka + kb)) - _EPS
