"""The results JSON shared by ``meetmarket simulate`` and ``meetmarket run``: checking, writing,
reading and printing it.

The format is docs/CONTRACTS.md's "Results JSON"::

    {"scenario": "warehouse", "seed": 7, "objective": "makespan", "clearing": "sequential",
     "makespan": 41.2, "total_time": 120.5,
     "tasks": [{"id": "v1", "kind": "visit", "status": "done", "team": ["r1"], "start_time": 0.0,
                "finish_time": 12.3, "meet_point": null, "reason": ""}],
     "robots": [{"id": "r1", "route": [[0.0, 1.0, 1.0], [12.3, 12.0, 3.0]]}],
     "box_routes": {"b1": [[t, x, y], ...]}}

``makespan`` is the latest finish time of a done task, ``total_time`` the sum of the done tasks'
finish times (seconds).  Routes are timed waypoints ``[t, x, y]`` (s, m, m).  Extra keys are kept.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

Finite = Annotated[float, Field(allow_inf_nan=False)]
TimedPoint = tuple[Finite, Finite, Finite]

TOLERANCE = 1e-6
"""Seconds: how far ``makespan``/``total_time`` may differ from the task times they summarise."""

FINAL_STATUSES = ("done", "failed", "cancelled")


EXIT_OK = 0
"""``run``/``simulate``: every task is done or cancelled."""
EXIT_ERROR = 1
"""The run could not complete (a process died, a timeout, tasks left open)."""
EXIT_USAGE = 2
"""Bad input: a scenario, a flag, missing credentials."""
EXIT_TASKS_FAILED = 3
"""The market finished but some tasks failed (the table and the results JSON are still written)."""


def exit_code_for(results: Mapping[str, Any]) -> int:
    """:data:`EXIT_TASKS_FAILED` if any task of ``results`` failed, else :data:`EXIT_OK`."""
    failed = any(task.get("status") == "failed" for task in results.get("tasks", ()))
    return EXIT_TASKS_FAILED if failed else EXIT_OK


class ResultsError(ValueError):
    """A results document does not have the shape of docs/CONTRACTS.md, or contradicts itself."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="allow", allow_inf_nan=False)


class TaskResult(_Model):
    id: str
    kind: str
    status: str
    team: list[str]
    start_time: Finite | None
    finish_time: Finite | None
    meet_point: tuple[Finite, Finite] | None
    reason: str = ""


class RobotResult(_Model):
    id: str
    route: list[TimedPoint]


class Results(_Model):
    scenario: str
    seed: int
    objective: str
    clearing: str
    makespan: Finite
    total_time: Finite
    tasks: list[TaskResult]
    robots: list[RobotResult]
    box_routes: dict[str, list[TimedPoint]] = Field(default_factory=dict)


def validate_results(results: Mapping[str, Any]) -> Results:
    """``results`` as a :class:`Results` model, or :class:`ResultsError` saying what is wrong.

    Beyond the shape: ids are unique, routes run forward in time, and ``makespan``/``total_time``
    agree with the done tasks' finish times.
    """
    try:
        model = Results.model_validate(results)
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        where = ".".join(str(p) for p in first["loc"]) or "<document>"
        raise ResultsError(f"results: {where}: {first['msg']}") from None
    problems = results_problems(model)
    if problems:
        raise ResultsError("results: " + "; ".join(problems))
    return model


def results_problems(model: Results) -> list[str]:
    """Ways ``model`` contradicts itself (empty when consistent)."""
    problems: list[str] = []
    task_ids = [t.id for t in model.tasks]
    robot_ids = [r.id for r in model.robots]
    for label, ids in (("task", task_ids), ("robot", robot_ids)):
        dupes = sorted({i for i in ids if ids.count(i) > 1})
        if dupes:
            problems.append(f"duplicate {label} ids {dupes}")
    done = [t for t in model.tasks if t.status == "done"]
    for t in done:
        if t.finish_time is None:
            problems.append(f"task {t.id!r} is done but has no finish_time")
        elif t.start_time is not None and t.start_time > t.finish_time + TOLERANCE:
            problems.append(f"task {t.id!r} finishes ({t.finish_time}) before it starts")
    finishes = [t.finish_time for t in done if t.finish_time is not None]
    makespan = max(finishes, default=0.0)
    total = math.fsum(finishes)
    if abs(model.makespan - makespan) > TOLERANCE:
        problems.append(f"makespan {model.makespan} != latest done finish time {makespan}")
    if abs(model.total_time - total) > TOLERANCE * max(1, len(finishes)):
        problems.append(f"total_time {model.total_time} != sum of done finish times {total}")
    routes = [(f"robot {r.id!r}", r.route) for r in model.robots]
    routes += [(f"box {k!r}", v) for k, v in model.box_routes.items()]
    for label, route in routes:
        for (t0, _, _), (t1, _, _) in itertools.pairwise(route):
            if t1 < t0 - TOLERANCE:
                problems.append(f"{label} route goes back in time ({t0} -> {t1})")
                break
    return problems


def write_results(results: Mapping[str, Any], path: str | Path) -> Path:
    """Check ``results`` (:func:`validate_results`) and write it to ``path`` as indented JSON."""
    validate_results(results)
    path = Path(path)
    if path.parent != Path():
        path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(results, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return path


def read_results(path: str | Path) -> dict[str, Any]:
    """Read and check a results file written by :func:`write_results`."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ResultsError(f"{path}: cannot read results: {exc}") from None
    try:
        validate_results(data)
    except ResultsError as exc:
        raise ResultsError(f"{path}: {exc}") from None
    return dict(data)


# ----------------------------------------------------------------------------- summaries


def route_length(route: Sequence[Sequence[float]]) -> float:
    """Metres travelled along a timed route ``[[t, x, y], ...]``."""
    return math.fsum(math.hypot(b[1] - a[1], b[2] - a[2]) for a, b in itertools.pairwise(route))


def status_counts(results: Mapping[str, Any]) -> dict[str, int]:
    """Number of tasks per status, e.g. ``{"done": 9, "failed": 1}``."""
    counts: dict[str, int] = {}
    for task in results.get("tasks", []):
        counts[task["status"]] = counts.get(task["status"], 0) + 1
    return counts


def _fmt_time(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def _fmt_point(value: Sequence[float] | None) -> str:
    return "-" if value is None else f"({value[0]:.1f}, {value[1]:.1f})"


_STATUS_STYLE = {"done": "green", "failed": "red", "cancelled": "yellow"}


def print_results_table(results: Mapping[str, Any], console: Any = None) -> None:
    """Print the tasks, the robots and the objective values of ``results`` with rich.

    ``console`` is a :class:`rich.console.Console` (default: a new one on stdout).
    """
    from rich import box
    from rich.console import Console
    from rich.table import Table

    console = console or Console()
    title = (
        f"{results.get('scenario', '?')} (seed {results.get('seed', '?')}) — "
        f"{results.get('clearing', '?')} clearing, objective {results.get('objective', '?')}"
    )
    tasks = Table(title=title, title_justify="left", box=box.SIMPLE_HEAD)
    tasks.add_column("task", no_wrap=True)
    tasks.add_column("kind", no_wrap=True)
    tasks.add_column("status", no_wrap=True)
    tasks.add_column("team", no_wrap=True)
    tasks.add_column("start s", justify="right", no_wrap=True)
    tasks.add_column("finish s", justify="right", no_wrap=True)
    tasks.add_column("meet point", justify="right", no_wrap=True)
    for task in results.get("tasks", []):
        style = _STATUS_STYLE.get(task["status"], "")
        tasks.add_row(
            task["id"],
            task["kind"],
            f"[{style}]{task['status']}[/]" if style else task["status"],
            " + ".join(task.get("team") or []) or "-",
            _fmt_time(task.get("start_time")),
            _fmt_time(task.get("finish_time")),
            _fmt_point(task.get("meet_point")),
        )
    console.print(tasks)
    # Reasons can be long: below the table, so the columns stay readable on 80 columns.
    for task in results.get("tasks", []):
        if task.get("reason"):
            console.print(f"  {task['id']} ({task['status']}): {task['reason']}", highlight=False)

    robots = Table(title="robots", title_justify="left", box=box.SIMPLE_HEAD)
    for name in ("robot", "tasks", "distance (m)", "last move (s)"):
        robots.add_column(name, justify="left" if name == "robot" else "right")
    for robot in results.get("robots", []):
        route = robot.get("route") or []
        count = sum(1 for t in results.get("tasks", []) if robot["id"] in (t.get("team") or []))
        robots.add_row(
            robot["id"],
            str(count),
            f"{route_length(route):.2f}",
            _fmt_time(route[-1][0] if route else None),
        )
    console.print(robots)

    counts = status_counts(results)
    summary = ", ".join(f"{n} {s}" for s, n in sorted(counts.items())) or "no tasks"
    console.print(
        f"makespan [bold]{results.get('makespan', 0.0):.2f} s[/]   "
        f"total time [bold]{results.get('total_time', 0.0):.2f} s[/]   tasks: {summary}"
    )
