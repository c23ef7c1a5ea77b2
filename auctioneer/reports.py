"""What the auctioneer makes of holders' ``TaskProgress`` reports: which numbers it refuses
(:mod:`auctioneer.limits`; a route that goes back in time would make the whole run's results
invalid), the routes it keeps for each robot (what the results' routes are made of), and the
result of a task once every robot of its plan reported it done.  Times are market seconds.

Functions of the report and the records they are given, and the routes as a small record of
their own; who may report what (holders, acks, the lifecycle) stays with the auctioneer.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from auctioneer.box_moves import join_box_routes
from auctioneer.limits import first_step_back, report_before_award, report_in_future, report_out_of_range
from auctioneer.records import AwardRecord, TaskRecord, TimedPoint
from auctioneer.refusals import Refuse
from protocol.actions import Action, Log
from protocol.messages import TaskProgress


def check_report(msg: TaskProgress) -> None:
    """Refuse ``msg`` if a number in it is out of range or one of its routes goes back in time."""
    absurd = report_out_of_range(msg)
    if absurd is not None:
        raise Refuse("report_out_of_range", f"{msg.sender!r}'s report for {msg.task_id!r}: {absurd}")
    for label, route in (("route", msg.route), ("box_route", msg.box_route)):
        backwards = first_step_back(route)
        if backwards is not None:  # kept, it would make the whole run's results invalid
            raise Refuse(
                "route_back_in_time",
                f"{msg.sender!r}'s {label} for {msg.task_id!r} goes back in time "
                f"({backwards[0]} -> {backwards[1]})",
            )


def check_report_time(msg: TaskProgress, now: float, slack: float) -> None:
    """Refuse ``msg`` if it reports a time beyond the market's ``now + slack`` (s)."""
    ahead = report_in_future(msg, now, slack)
    if ahead is not None:
        raise Refuse("report_in_future", f"{msg.sender!r}'s report for {msg.task_id!r}: {ahead}")


def check_report_after_award(msg: TaskProgress, award: AwardRecord, slack: float) -> None:
    """Refuse holder ``msg``'s report if it says the work happened more than ``slack`` (s) before
    ``award`` was given: an honest robot sets off no earlier than it hears of the award."""
    before = report_before_award(msg, award.awarded_at, slack)
    if before is not None:
        raise Refuse("report_before_award", f"{msg.sender!r}'s {msg.status} for {msg.task_id!r}: {before}")


@dataclass(slots=True)
class ReportedRoutes:
    """The task routes each robot reported (done, failed, or moved for before it lost the task)."""

    segments: dict[str, list[tuple[TimedPoint, ...]]] = field(default_factory=dict)
    """Robot -> its reported routes, in the order they came."""

    def add(self, msg: TaskProgress) -> None:
        segments = self.segments.setdefault(msg.sender, [])
        if msg.route and msg.route not in segments:  # a report sent again adds no second copy
            segments.append(msg.route)


def complete(rec: TaskRecord, award: AwardRecord, out: list[Action]) -> None:
    """Every robot of ``award``'s plan reported ``rec`` done: its times, meeting point and box
    route from their reports (the plan's where no report says)."""
    reports = [rec.done[r] for r in award.plan.robots]
    rec.finish_time = max(p.time for p in reports)
    starts = list(rec.started.values()) or [award.plan.start_time]
    rec.start_time = min(min(starts), rec.finish_time)
    rec.meet_point = next((p.meet_point for p in reports if p.meet_point is not None), award.plan.meet_point)
    done_route = next((p.box_route for p in reports if p.box_route), ())
    rec.box_route = join_box_routes([*rec.box_cuts, done_route]) if rec.box_cuts else done_route
    out.append(
        Log(
            level="info",
            event="task_done",
            detail={
                "task": rec.task.id,
                "robots": list(award.plan.robots),
                "start_time": rec.start_time,
                "finish_time": rec.finish_time,
            },
        )
    )
