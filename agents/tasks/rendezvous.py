"""How robots do a ``rendezvous``: two meet where the meet-point solver says, at the earliest."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from agents.kinds import KindPricing
from agents.pricing import Availability, NoBid, team_leg
from agents.routes import Geometry, Route, TimedPoint
from agents.schedule import MissedMeeting, check_on_time, job_meeting
from meetpoint import GeometryError
from protocol.tasks.rendezvous import RendezvousTask

if TYPE_CHECKING:
    from agents.schedule import Job, Leg
    from protocol.tasks import WireTask


class RendezvousPricing(KindPricing):
    kind = "rendezvous"
    team_roles = frozenset({"meet"})

    def walk(self, geo: Geometry, job: Job, speed: float, route: Route) -> tuple[TimedPoint, ...]:
        meet, meet_time = job_meeting(job)
        route.move_along(geo.path(route.position, meet), speed)
        check_on_time(job.task_id, job.role, route.time, meet_time)
        route.wait_until(meet_time)
        return ()

    def team_legs(
        self, geo: Geometry, task: WireTask, first: Availability, second: Availability
    ) -> tuple[tuple[str, Leg], ...]:
        assert isinstance(task, RendezvousTask)
        try:
            meet = geo.rendezvous_meeting(first.mover(), second.mover(), task.region)
            arrivals = (r.ready_at + geo.distance(r.position, meet) / r.speed for r in (first, second))
            meet_time = max(arrivals)
            team = (first.robot, second.robot)
            return (
                (first.robot, team_leg(geo, task, "meet", team, first, meet, meet_time)),
                (second.robot, team_leg(geo, task, "meet", team, second, meet, meet_time)),
            )
        except (GeometryError, MissedMeeting) as exc:
            raise NoBid(f"task {task.id!r}: no meeting: {exc}") from None

    def team_role(self, task: WireTask, team: tuple[str, ...], robot: str) -> str:
        return "meet"

    def partner_estimate(self, task: WireTask, me: Availability, peer: Availability) -> float:
        # The obstacle-free rendezvous time max(s1, s2, (L + k1 s1 + k2 s2)/(k1 + k2)) (ERRATA).
        gap = math.dist(me.position, peer.position)
        k1, k2, s1, s2 = me.speed, peer.speed, me.ready_at, peer.ready_at
        return max(s1, s2, (gap + k1 * s1 + k2 * s2) / (k1 + k2))

    def pair_finish_floor(
        self, geo: Geometry, task: WireTask, first: Availability, second: Availability
    ) -> float:
        # Paths are no shorter than straight lines and a region only narrows where they may
        # meet, so the obstacle-free time bounds the meeting, which the team finishes at.
        return self.partner_estimate(task, first, second)
