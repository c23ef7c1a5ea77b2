"""An independent physical checker of a simulated run's results (shapely only: nothing from
meetpoint or agents): no leg faster than the mover may go, no leg through an obstacle or closer to
it than the clearance, waits as repeated points, boxes moving only when enough robots push them,
teams of every size at their meeting point, and every task accounted for.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

from shapely.geometry import LineString, Point, Polygon, box

from launch_scripts.scenario.schema import GatherSpec, PushSpec, RendezvousSpec, Scenario, VisitSpec

TOL = 1e-6  # m and s: float noise allowed by the checker
SPEED_TOL = 1e-6  # relative


def _position_at(route: Sequence[Sequence[float]], t: float) -> tuple[float, float] | None:
    """Where a timed route is at ``t`` (None outside its time span)."""
    if not route or t < route[0][0] - TOL or t > route[-1][0] + TOL:
        return None
    for (t0, x0, y0), (t1, x1, y1) in itertools.pairwise(route):
        if t0 - TOL <= t <= t1 + TOL:
            if t1 - t0 <= TOL:
                return (x1, y1)
            f = min(1.0, max(0.0, (t - t0) / (t1 - t0)))
            return (x0 + f * (x1 - x0), y0 + f * (y1 - y0))
    return (route[-1][1], route[-1][2])


def _close(a: Sequence[float], b: Sequence[float], tol: float = 1e-5) -> bool:
    return math.dist(a, b) <= tol


def route_problems(scenario: Scenario, results: Mapping[str, Any]) -> list[str]:
    """Everything physically wrong with ``results`` for ``scenario`` (empty: all is well)."""
    problems: list[str] = []
    spec = scenario.world_spec
    clearance = spec.clearance
    obstacles = [Polygon(p) for p in spec.obstacles]
    xmin, ymin, xmax, ymax = spec.bounds
    inner = box(
        xmin + clearance - TOL, ymin + clearance - TOL, xmax - clearance + TOL, ymax - clearance + TOL
    )
    tasks = {t.id: t for t in scenario.tasks}
    reported = {t["id"]: t for t in results["tasks"]}

    def check_leg(label: str, a: Sequence[float], b: Sequence[float], top: float) -> None:
        (t0, x0, y0), (t1, x1, y1) = a, b
        dt, dist = t1 - t0, math.hypot(x1 - x0, y1 - y0)
        if dt < -TOL:
            problems.append(f"{label}: goes back in time {t0} -> {t1}")
            return
        if dist > TOL and (dt <= 0 or dist / dt > top * (1 + SPEED_TOL) + TOL):
            problems.append(f"{label}: leg {a} -> {b} at {dist / max(dt, 1e-12):.6f} m/s, limit {top} m/s")
        seg = LineString([(x0, y0), (x1, y1)]) if dist > TOL else Point(x0, y0)
        if not inner.covers(seg):
            problems.append(f"{label}: leg {a} -> {b} leaves the bounds (clearance {clearance})")
        for i, obstacle in enumerate(obstacles):
            gap = seg.distance(obstacle)
            if gap < clearance - 1e-6:
                problems.append(
                    f"{label}: leg {a} -> {b} comes {gap:.6f} m from obstacle {i} (clearance {clearance} m)"
                )

    box_routes: dict[str, list[Any]] = dict(results.get("box_routes") or {})
    # Pushes cut off (re-auctioned): the team that was on it and when it stopped.  A robot's
    # legs with a box are credited at its push's speeds (the box route must show them), and into
    # the cut of a push given up as `box_unknown`; a lost member's last moves are in no report,
    # so it may be on a box leg of the cut whose span its route says nothing of.
    cuts = [
        (tasks[r["task"]], float(r["time"]), tuple(r["robots"]))
        for r in results.get("reauctions") or []
        if isinstance(tasks.get(r["task"]), PushSpec)
    ]
    lost_at = {r["id"]: r.get("lost_at") for r in results["robots"]}

    def pushing_into_a_cut(rid: str, route: Sequence[Sequence[float]]) -> set[int]:
        """The indices of ``rid``'s legs that run at a cut push's speeds into its cut, for a
        push given up because nobody can say where its box is (so no box route shows it)."""
        credited: set[int] = set()
        for task, at, team in cuts:
            rep = reported.get(task.id) or {}
            if (
                rid not in team
                or rep.get("status") != "failed"
                or not rep.get("reason", "").startswith("box_unknown")
            ):
                continue
            assert isinstance(task, PushSpec)
            table = [v for v in task.speed_table().values() if v > 0]
            end = next((i for i, p in enumerate(route) if abs(p[0] - at) <= TOL), None)
            while end is not None and end > 0:
                a, b = route[end - 1], route[end]
                dist, dt = math.dist(a[1:], b[1:]), b[0] - a[0]
                if dist > TOL and not (
                    dt > TOL and any(abs(dist / dt - v) <= 1e-6 * max(1.0, v) for v in table)
                ):
                    break
                credited.add(end - 1)
                end -= 1
        return credited

    def with_a_box(a: Sequence[float], b: Sequence[float]) -> set[float]:
        """The push speeds of every box that is where the robot is at both ends of its leg
        (a robot moving a box, in a push done or in an attempt cut off)."""
        found: set[float] = set()
        for task_id, box_route in box_routes.items():
            task = tasks.get(task_id)
            if not isinstance(task, PushSpec) or not box_route:
                continue
            ends = [_position_at(box_route, t) for t in (a[0], b[0])]
            if all(p is not None and _close(p, q, 1e-4) for p, q in zip(ends, (a[1:], b[1:]), strict=True)):
                found |= set(task.speed_table().values())
        return found

    # Robots: start where the scenario says, never faster than allowed.  While a robot is on a
    # push team, or with a box at both ends of a leg, the push speeds are allowed too; otherwise
    # a leg is a wait or at full speed.
    for robot in results["robots"]:
        rid, route = robot["id"], robot["route"]
        spec_robot = scenario.robot(rid)
        if not route:
            problems.append(f"robot {rid}: empty route")
            continue
        if route[0][0] != 0.0 or not _close(route[0][1:], spec_robot.position):
            problems.append(f"robot {rid}: route starts at {route[0]}, not at its start at t=0")
        pushes = [
            (tasks[t["id"]], t)
            for t in results["tasks"]
            if t["kind"] == "push" and rid in (t.get("team") or []) and t["status"] == "done"
        ]
        into_cut = pushing_into_a_cut(rid, route)
        for index, (a, b) in enumerate(itertools.pairwise(route)):
            speeds = {spec_robot.speed}
            if index in into_cut:
                speeds |= {
                    v
                    for cut_task, at, team in cuts
                    if rid in team and b[0] <= at + TOL and isinstance(cut_task, PushSpec)
                    for v in cut_task.speed_table().values()
                }
            for task, rep in pushes:
                if rep["start_time"] - TOL <= a[0] and b[0] <= rep["finish_time"] + TOL:
                    assert isinstance(task, PushSpec)
                    speeds |= set(task.speed_table().values())
            if math.dist(a[1:], b[1:]) > TOL:
                speeds |= with_a_box(a, b)
            check_leg(f"robot {rid}", a, b, max(speeds))
            dist, dt = math.dist(a[1:], b[1:]), b[0] - a[0]
            if dist > TOL and dt > TOL:
                v = dist / dt
                if not any(abs(v - s) <= 1e-6 * max(1.0, s) for s in speeds if s > 0):
                    problems.append(
                        f"robot {rid}: leg {a} -> {b} at {v:.6f} m/s, neither a wait nor one "
                        f"of its speeds {sorted(speeds)}"
                    )

    # Boxes: start at the box, end at the goal when done, move only with a pusher on them.
    routes = {r["id"]: r["route"] for r in results["robots"]}
    for task_id, route in box_routes.items():
        task = tasks.get(task_id)
        if not isinstance(task, PushSpec):
            problems.append(f"box route for {task_id!r}, which is not a push task")
            continue
        rep = reported[task_id]
        if route and not _close(route[0][1:], task.box):
            problems.append(f"box {task_id}: starts at {route[0][1:]}, not at {task.box}")
        if rep["status"] == "done":
            if not route or not _close(route[-1][1:], task.goal):
                problems.append(f"box {task_id}: done but its route does not end at the goal")
            elif abs(route[-1][0] - rep["finish_time"]) > 1e-5:
                problems.append(
                    f"box {task_id}: reaches the goal at {route[-1][0]}, finish_time {rep['finish_time']}"
                )
        for a, b in itertools.pairwise(route):
            if math.dist(a[1:], b[1:]) <= TOL:
                continue
            # any robot may have pushed a leg: a push cut off is shown with the one done later
            with_box = [
                r
                for r in routes
                if all(
                    (p := _position_at(routes.get(r, []), t)) is not None and _close(p, q, 1e-4)
                    for t, q in ((a[0], a[1:]), (b[0], b[1:]))
                )
            ]
            if not with_box:
                problems.append(f"box {task_id}: leg {a} -> {b} moves with no robot pushing it")
                continue
            with_box += [
                r
                for cut_task, at, team in cuts
                if cut_task.id == task_id and b[0] <= at + TOL
                for r in team
                if r not in with_box
                and lost_at.get(r) is not None
                and (routes.get(r) or [[0.0]])[-1][0] <= a[0] + TOL
            ]
            table = task.speed_table()  # the fastest any team of at most len(with_box) pushes it
            top = max(v for k, v in table.items() if k <= len(with_box))
            if top <= 0.0:
                problems.append(f"box {task_id}: leg {a} -> {b} moves with {len(with_box)} robot(s) on it")
                continue
            check_leg(f"box {task_id}", a, b, top)

    # Tasks: each one reported once, finished, with a reason when not done; done ones really done.
    if set(reported) != set(tasks):
        problems.append(f"tasks reported {sorted(reported)} != scenario tasks {sorted(tasks)}")
    for task_id, rep in reported.items():
        task = tasks.get(task_id)
        status = rep["status"]
        if status not in ("done", "failed", "cancelled"):
            problems.append(f"task {task_id}: status {status!r} is not final")
        if status in ("failed", "cancelled") and not rep.get("reason"):
            problems.append(f"task {task_id}: {status} without a reason")
        if status != "done" or task is None:
            continue
        finish = rep["finish_time"]
        team = rep["team"]
        if rep["start_time"] < task.release_at - TOL:
            problems.append(f"task {task_id}: starts at {rep['start_time']} before its release")
        if isinstance(task, VisitSpec):
            stay = [p for p in routes[team[0]] if _close(p[1:], task.location) and p[0] <= finish + TOL]
            if not stay or max(p[0] for p in stay) - min(p[0] for p in stay) < (task.service_time - 1e-5):
                problems.append(
                    f"task {task_id}: {team[0]} never stays {task.service_time} s at {task.location}"
                )
        elif isinstance(task, RendezvousSpec):
            meet = rep["meet_point"]
            if len(team) != 2 or meet is None:
                problems.append(f"task {task_id}: rendezvous done without a pair and a point")
                continue
            for r in team:
                p = _position_at(routes[r], finish)
                if p is None or not _close(p, meet, 1e-4):
                    problems.append(f"task {task_id}: {r} is at {p}, not at {meet} at {finish}")
            if task.region is not None and not Polygon(task.region).buffer(1e-6).covers(Point(meet)):
                problems.append(f"task {task_id}: meets at {meet}, outside its region")
        elif isinstance(task, GatherSpec):
            meet = rep["meet_point"]
            if len(team) != task.team_size or len(set(team)) != len(team) or meet is None:
                problems.append(f"task {task_id}: a gathering of {task.team_size} done by {team} at {meet}")
                continue
            for r in team:
                p = _position_at(routes[r], finish)
                if p is None or not _close(p, meet, 1e-4):
                    problems.append(f"task {task_id}: {r} is at {p}, not at {meet} at {finish}")
            if task.region is not None and not Polygon(task.region).buffer(1e-6).covers(Point(meet)):
                problems.append(f"task {task_id}: gathers at {meet}, outside its region")
        elif isinstance(task, PushSpec):
            smallest = min(k for k, v in task.speed_table().items() if v > 0)
            if len(team) < smallest:
                problems.append(f"task {task_id}: a box that needs {smallest} robots pushed by {team}")
            for r in team:
                p = _position_at(routes[r], finish)
                if p is None or not _close(p, task.goal, 1e-4):
                    problems.append(f"task {task_id}: {r} is not at the goal when it is done")
    done = [t["finish_time"] for t in results["tasks"] if t["status"] == "done"]
    if abs(results["makespan"] - max(done, default=0.0)) > 1e-6:
        problems.append("makespan is not the latest done finish time")
    return problems
