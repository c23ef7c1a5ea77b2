"""How robots do a ``gather``: every member walks to the gathering point and waits for the last.

The point comes from :func:`meetpoint.gather` (the exact earliest point all members can reach,
inside the task's region when given); each member's leg then follows its shortest path to it,
and the meeting time is the last member's arrival (never later than the solver's time).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from agents.kinds import KindPricing
from agents.pricing import Availability, NoBid, team_leg
from agents.routes import Geometry, Route, TimedPoint
from agents.schedule import MissedMeeting, check_on_time, job_meeting
from meetpoint import GeometryError, gather
from protocol.tasks.gather import GatherTask

if TYPE_CHECKING:
    from agents.schedule import Job, Leg
    from protocol.tasks import WireTask


class GatherPricing(KindPricing):
    kind = "gather"
    team_roles = frozenset({"gather"})

    def walk(self, geo: Geometry, job: Job, speed: float, route: Route) -> tuple[TimedPoint, ...]:
        meet, meet_time = job_meeting(job)
        route.move_along(geo.path(route.position, meet), speed)
        check_on_time(job.task_id, job.role, route.time, meet_time)
        route.wait_until(meet_time)
        return ()

    def team_legs(
        self, geo: Geometry, task: WireTask, first: Availability, second: Availability
    ) -> tuple[tuple[str, Leg], ...]:
        return self.coalition_legs(geo, task, (first, second))

    def coalition_legs(
        self, geo: Geometry, task: WireTask, members: Sequence[Availability]
    ) -> tuple[tuple[str, Leg], ...]:
        assert isinstance(task, GatherTask)
        try:
            found = gather(geo.world, [m.mover() for m in members], region=task.region)
            meet = (float(found.point[0]), float(found.point[1]))
            meet_time = max(m.ready_at + geo.distance(m.position, meet) / m.speed for m in members)
            team = tuple(m.robot for m in members)
            return tuple((m.robot, team_leg(geo, task, "gather", team, m, meet, meet_time)) for m in members)
        except (GeometryError, MissedMeeting) as exc:
            raise NoBid(f"task {task.id!r}: no gathering: {exc}") from None

    def team_role(self, task: WireTask, team: tuple[str, ...], robot: str) -> str:
        return "gather"

    def partner_estimate(self, task: WireTask, me: Availability, peer: Availability) -> float:
        # The obstacle-free rendezvous time of the pair (ERRATA), a lower bound on the team's.
        gap = math.dist(me.position, peer.position)
        k1, k2, s1, s2 = me.speed, peer.speed, me.ready_at, peer.ready_at
        return max(s1, s2, (gap + k1 * s1 + k2 * s2) / (k1 + k2))
