"""What a market achieved, read off its records: the makespan and total time of the tasks done,
each robot's timed route, and the results document of docs/CONTRACTS.md
(:class:`~auctioneer.results.MarketResults`).  Functions of the records they are given: the
auctioneer calls them for its finish log line and its ``results()``, trading for its baselines."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from auctioneer.box_moves import join_box_routes
from auctioneer.config import MarketConfig
from auctioneer.lifecycle import TaskState
from auctioneer.records import RobotRecord, TaskRecord, TimedPoint
from auctioneer.results import TOLERANCE, MarketResults


def makespan(tasks: Iterable[TaskRecord]) -> float:
    """The latest finish time (s) of the tasks done (0 if none)."""
    return max(
        (r.finish_time for r in tasks if r.finish_time is not None and r.state is TaskState.DONE),
        default=0.0,
    )


def total_time(tasks: Iterable[TaskRecord]) -> float:
    """The sum of the finish times (s) of the tasks done."""
    return sum(
        (r.finish_time for r in tasks if r.finish_time is not None and r.state is TaskState.DONE),
        0.0,
    )


def route_of(robot: RobotRecord, segments: Sequence[tuple[TimedPoint, ...]]) -> list[list[float]]:
    """The robot's timed waypoints: its start, then its task routes (``segments``) in time order."""
    route: list[list[float]] = []
    if robot.start_position is not None:
        route.append([0.0, robot.start_position[0], robot.start_position[1]])
    for segment in sorted((seg for seg in segments if seg), key=lambda seg: seg[0][0]):
        for point in segment:
            waypoint = [float(point[0]), float(point[1]), float(point[2])]
            # reports whose times overlap (a robot's word, unchecked) must not make the
            # route go back in time: the point of the later-starting one is dropped
            if route and waypoint[0] < route[-1][0] - TOLERANCE:
                continue
            if not route or waypoint != route[-1]:
                route.append(waypoint)
    return route


def market_results(
    market: MarketConfig,
    tasks: Sequence[TaskRecord],
    robots: Iterable[RobotRecord],
    segments: Mapping[str, list[tuple[TimedPoint, ...]]],
    *,
    rounds: int,
    trade_rounds: int,
    trades: list[dict[str, Any]],
    refusals: dict[str, int],
    reauctions: list[dict[str, Any]],
) -> dict[str, Any]:
    """The results JSON of docs/CONTRACTS.md, through :class:`~auctioneer.results.MarketResults`:
    every task as it stands, the routes of the robots expected or joined (``segments``: each
    robot's reported task routes), and the market's counts."""
    task_rows = []
    for rec in tasks:
        award = rec.award
        start = rec.start_time
        if start is None and rec.started:
            start = min(rec.started.values())
        task_rows.append(
            {
                "id": rec.task.id,
                "kind": rec.task.kind,
                "status": rec.state.value,
                "team": [] if award is None else list(award.plan.robots),
                "start_time": start,
                "finish_time": rec.finish_time if rec.state is TaskState.DONE else None,
                "meet_point": None if rec.meet_point is None else list(rec.meet_point),
                "reason": rec.reason,
            }
        )
    robot_rows = [
        {
            "id": robot.id,
            "route": route_of(robot, segments.get(robot.id, [])),
            "lost_at": robot.lost_at,
        }
        for robot in robots
        if robot.expected or robot.joined_at is not None
    ]
    # a done push's whole box path; a push not done shows how far its cut attempts moved the box
    box_routes = {
        rec.task.id: [
            list(p) for p in (rec.box_route if rec.state is TaskState.DONE else join_box_routes(rec.box_cuts))
        ]
        for rec in tasks
        if rec.task.HAS_BOX_ROUTE and (rec.box_route if rec.state is TaskState.DONE else rec.box_cuts)
    }
    return MarketResults.model_validate(
        {
            "objective": market.objective,
            "clearing": market.clearing,
            "makespan": makespan(tasks),
            "total_time": total_time(tasks),
            "tasks": task_rows,
            "robots": robot_rows,
            "box_routes": box_routes,
            "rounds": rounds,
            "trade_rounds": trade_rounds,
            "trades": trades,
            "refusals": refusals,
            "reauctions": reauctions,
        }
    ).to_json()
