"""Check that a run's timed routes are drivable: no leg faster than its robot, none through an
obstacle.

An independent check of a results JSON (``docs/CONTRACTS.md``) against its scenario, built on
shapely directly (not on :mod:`meetpoint`), so it can catch a planner bug rather than repeat it:

- every leg of a robot's route moves at most at that robot's speed (m/s);
- every leg of a box route moves at most as fast as its team can push it: the first robot of the
  task's team alone at ``min(solo_speed, its speed)``, a pair at ``min(joint_speed, both
  speeds)``;
- no leg (robot or box) enters an obstacle grown by the robot ``clearance`` (a mitred buffer, as
  the scenario docs say), and no waypoint lies outside the bounds shrunk by the clearance.

Speeds may exceed by a relative ``speed_tolerance`` (float noise), positions by ``extent *
distance_tolerance`` metres.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import shapely
from shapely.geometry import LineString, Point, Polygon, box

from launch_scripts.scenario.schema import Scenario
from protocol.tasks.push import PushSpec

SPEED_TOLERANCE = 1e-9
"""Relative excess of a leg's speed over its robot's that still counts as float noise."""

DISTANCE_TOLERANCE = 1e-9
"""Depth (relative to the world's extent) a leg may reach into an obstacle's margin: float noise
of a path that runs along the margin's edge."""

MITRE_LIMIT = 5.0
"""The scenario docs' obstacle growth: a mitred buffer, corners beyond 5 x clearance bevelled."""


@dataclass(frozen=True, slots=True)
class RouteViolation:
    """One leg that cannot be driven: ``route`` (``robot r1`` or ``box b1``), the leg's index,
    ``kind`` (``too_fast``, ``time_backwards``, ``through_obstacle``, ``out_of_bounds``), and a
    readable ``detail``."""

    route: str
    leg: int
    kind: str
    detail: str

    def __str__(self) -> str:
        return f"{self.route} leg {self.leg}: {self.kind}: {self.detail}"


def route_violations(
    results: Mapping[str, Any],
    scenario: Scenario,
    *,
    speed_tolerance: float = SPEED_TOLERANCE,
    distance_tolerance: float = DISTANCE_TOLERANCE,
) -> list[RouteViolation]:
    """Every leg of ``results``' robot and box routes that breaks a rule of the module docstring
    (empty: every route is drivable)."""
    checker = _Checker(scenario, speed_tolerance, distance_tolerance)
    speeds = {r.id: r.speed for r in scenario.robots}
    out: list[RouteViolation] = []
    for robot in results.get("robots", []):
        limit = speeds.get(robot["id"])
        if limit is None:
            out.append(RouteViolation(f"robot {robot['id']}", 0, "unknown_robot", "not in the scenario"))
            continue
        out += checker.check(f"robot {robot['id']}", robot.get("route", []), limit)
    teams = {t["id"]: t.get("team", []) for t in results.get("tasks", [])}
    for task_id, route in results.get("box_routes", {}).items():
        out += checker.check(f"box {task_id}", route, _box_limit(scenario, task_id, teams, speeds))
    return out


def _box_limit(
    scenario: Scenario, task_id: str, teams: Mapping[str, Sequence[str]], speeds: Mapping[str, float]
) -> float:
    """The fastest a box may move (m/s): pushed alone by the team's first robot (the pusher) at
    ``min(solo_speed, its speed)``, or by the whole team at ``min(its size's speed, every
    member's speed)`` (``joint_speed`` for a pair)."""
    try:
        task = scenario.task(task_id)
    except KeyError:
        return 0.0
    if not isinstance(task, PushSpec):
        return 0.0
    team = [speeds[r] for r in teams.get(task_id, []) if r in speeds] or list(speeds.values())
    table = task.speed_table()
    alone = min(table[1], team[0])
    together = min(table.get(len(team), 0.0), *team) if len(team) > 1 else 0.0
    return max(alone, together)


class _Checker:
    def __init__(self, scenario: Scenario, speed_tolerance: float, distance_tolerance: float) -> None:
        spec = scenario.world_spec
        c = spec.clearance
        xmin, ymin, xmax, ymax = spec.bounds
        extent = max(xmax - xmin, ymax - ymin, 1e-300)
        self.tol = distance_tolerance * extent
        self.speed_tolerance = speed_tolerance
        polygons = [Polygon(p) for p in spec.obstacles]
        grown = [p.buffer(c, join_style="mitre", mitre_limit=MITRE_LIMIT) if c > 0 else p for p in polygons]
        self.blocked = shapely.union_all(grown).buffer(-self.tol, join_style="mitre") if grown else None
        if self.blocked is not None:
            shapely.prepare(self.blocked)
        self.inner = box(xmin + c, ymin + c, xmax - c, ymax - c).buffer(self.tol, join_style="mitre")
        shapely.prepare(self.inner)

    def check(self, name: str, route: Sequence[Sequence[float]], limit: float) -> list[RouteViolation]:
        out: list[RouteViolation] = []
        for i, (t, x, y) in enumerate(route):
            if not self.inner.covers(Point(x, y)):
                out.append(RouteViolation(name, i, "out_of_bounds", f"waypoint ({x}, {y}) at {t} s"))
        for i, ((t0, x0, y0), (t1, x1, y1)) in enumerate(itertools.pairwise(route)):
            length = math.hypot(x1 - x0, y1 - y0)
            dt = t1 - t0
            if dt < 0.0:
                out.append(RouteViolation(name, i, "time_backwards", f"{t0} s -> {t1} s"))
                continue
            moved = length > self.tol
            if moved and length > limit * dt * (1.0 + self.speed_tolerance):
                speed = math.inf if dt == 0.0 else length / dt
                out.append(
                    RouteViolation(
                        name,
                        i,
                        "too_fast",
                        f"{length:.6g} m in {dt:.6g} s = {speed:.6g} m/s > {limit:.6g} m/s",
                    )
                )
            if (
                moved
                and self.blocked is not None
                and self.blocked.intersects(LineString([(x0, y0), (x1, y1)]))
            ):
                out.append(
                    RouteViolation(name, i, "through_obstacle", f"({x0}, {y0}) -> ({x1}, {y1}) at {t0} s")
                )
        return out
