"""The offline searches' view of a ``rendezvous``: the closed-form meeting time as a bound."""

from __future__ import annotations

from agents.routes import Geometry
from launch_scripts.evaluation.tasks.hook import OfflineHook, Start
from protocol.tasks import WireTask

_EPS = 1e-9


class RendezvousOffline(OfflineHook):
    kind = "rendezvous"

    def pair_lower_bound(self, geo: Geometry, task: WireTask, a: Start, b: Start) -> float:
        """ERRATA's closed form on the geodesic between the two, ``max(s1, s2, (L + k1 s1 + k2
        s2) / (k1 + k2))`` (exact without a region)."""
        gap = geo.distance(a.position, b.position)
        ka, kb, sa, sb = a.speed, b.speed, a.time, b.time
        return max(sa, sb, (gap + ka * sa + kb * sb) / (ka + kb)) - _EPS
