"""The results JSON shared by ``meetmarket simulate``, ``auctioneer`` and ``run``: writing and
printing it.

The format and its model are :mod:`auctioneer.results` (docs/CONTRACTS.md "Results JSON"): every
document is checked against it before it is written, and read through it before it is printed.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from auctioneer.results import Results, ResultsError, validate_results

__all__ = [
    "EXIT_ERROR",
    "EXIT_OK",
    "EXIT_TASKS_FAILED",
    "EXIT_USAGE",
    "Results",
    "ResultsError",
    "exit_code_for",
    "print_results_table",
    "results_text",
    "route_length",
    "status_counts",
    "validate_results",
    "write_results",
]


EXIT_OK = 0
"""``run``/``simulate``: every task is done or cancelled."""
EXIT_ERROR = 1
"""The run could not complete (a process died, a timeout, tasks left open)."""
EXIT_USAGE = 2
"""Bad input: a scenario, a flag, missing credentials."""
EXIT_TASKS_FAILED = 3
"""The market finished but some tasks failed (the table and the results JSON are still written)."""


def exit_code_for(results: Mapping[str, Any] | Results) -> int:
    """:data:`EXIT_TASKS_FAILED` if any task of ``results`` failed, else :data:`EXIT_OK`."""
    if isinstance(results, Results):
        failed = any(task.status == "failed" for task in results.tasks)
    else:
        failed = any(task.get("status") == "failed" for task in results.get("tasks", ()))
    return EXIT_TASKS_FAILED if failed else EXIT_OK


def results_text(results: Mapping[str, Any] | Results) -> str:
    """``results``, checked (:func:`validate_results`), as indented JSON text."""
    return json.dumps(validate_results(results).to_json(), indent=2, allow_nan=False) + "\n"


def write_results(results: Mapping[str, Any] | Results, path: str | Path) -> Path:
    """Check ``results`` and write it to ``path`` as indented JSON (:func:`write_text_atomically`)."""
    text = results_text(results)
    path = Path(path)
    write_text_atomically(path, text)
    return path


def write_text_atomically(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a reader never sees half a file and a failed write
    (a full disk, a file size limit) leaves a file that was there as it was: a partial file
    beside it, then a rename.  A path that is not a regular file (``/dev/stdout``, a fifo) is
    written in place.  An ``OSError`` names ``path``: a write that failed at a flush had none,
    and the commands printed "cannot write None"."""
    target = Path(os.path.realpath(path))  # through a symlink, as a plain write would go
    target.parent.mkdir(parents=True, exist_ok=True)
    in_place = target.exists() and not target.is_file()
    partial = target if in_place else target.with_name(f".{target.name}.{os.getpid()}.partial")
    try:
        partial.write_text(text, encoding="utf-8")
        if not in_place:
            os.replace(partial, target)
    except OSError as error:
        if not in_place:
            with contextlib.suppress(OSError):
                partial.unlink()
        raise OSError(error.errno, error.strerror, str(path)) from None


# ----------------------------------------------------------------------------- summaries


def route_length(route: Sequence[Sequence[float]]) -> float:
    """Metres travelled along a timed route ``[[t, x, y], ...]``."""
    return math.fsum(math.hypot(b[1] - a[1], b[2] - a[2]) for a, b in itertools.pairwise(route))


def status_counts(results: Mapping[str, Any] | Results) -> dict[str, int]:
    """Number of tasks per status, e.g. ``{"done": 9, "failed": 1}``."""
    counts: dict[str, int] = {}
    for task in _read(results).tasks:
        counts[task.status.value] = counts.get(task.status.value, 0) + 1
    return counts


def _read(results: Mapping[str, Any] | Results) -> Results:
    return results if isinstance(results, Results) else Results.model_validate(results)


def _fmt_time(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def _fmt_point(value: Sequence[float] | None) -> str:
    return "-" if value is None else f"({value[0]:.1f}, {value[1]:.1f})"


def printable(text: str) -> str:
    """``text`` with every character that is not printable (ANSI escapes, NUL, bidirectional
    overrides, zero-width characters, line breaks) shown as its Python escape, e.g. ``\\x1b``."""
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in text)


_STATUS_STYLE = {"done": "green", "failed": "red", "cancelled": "yellow"}


def print_results_table(results: Mapping[str, Any] | Results, console: Any = None) -> None:
    """Print the tasks, the robots and the objective values of ``results`` with rich.

    ``console`` is a :class:`rich.console.Console` (default: a new one on stdout).
    """
    from rich import box
    from rich.console import Console
    from rich.table import Table

    doc = _read(results)
    console = console or Console()
    title = f"{doc.scenario} (seed {doc.seed}) — {doc.clearing} clearing, objective {doc.objective}"
    tasks = Table(title=title, title_justify="left", box=box.SIMPLE_HEAD)
    tasks.add_column("task", no_wrap=True)
    tasks.add_column("kind", no_wrap=True)
    tasks.add_column("status", no_wrap=True)
    tasks.add_column("team", no_wrap=True)
    tasks.add_column("start s", justify="right", no_wrap=True)
    tasks.add_column("finish s", justify="right", no_wrap=True)
    tasks.add_column("meet point", justify="right", no_wrap=True)
    for task in doc.tasks:
        status = task.status.value
        style = _STATUS_STYLE.get(status, "")
        tasks.add_row(
            task.id,
            task.kind,
            f"[{style}]{status}[/]" if style else status,
            " + ".join(task.team) or "-",
            _fmt_time(task.start_time),
            _fmt_time(task.finish_time),
            _fmt_point(task.meet_point),
        )
    console.print(tasks)
    # Reasons can be long: below the table, so the columns stay readable on 80 columns.  A
    # reason may quote a robot's own words (a failure report): plain text, never rich markup
    # (``[/x]`` raised before the results were written) or terminal control sequences.
    for task in doc.tasks:
        if task.reason:
            line = f"  {task.id} ({task.status.value}): {printable(task.reason)}"
            console.print(line, highlight=False, markup=False)

    robots = Table(title="robots", title_justify="left", box=box.SIMPLE_HEAD)
    for name in ("robot", "tasks", "distance (m)", "last move (s)"):
        robots.add_column(name, justify="left" if name == "robot" else "right")
    for robot in doc.robots:
        route = robot.route
        count = sum(1 for t in doc.tasks if robot.id in t.team)
        robots.add_row(
            robot.id,
            str(count),
            f"{route_length(route):.2f}",
            _fmt_time(route[-1][0] if route else None),
        )
    console.print(robots)

    counts = status_counts(doc)
    summary = ", ".join(f"{n} {s}" for s, n in sorted(counts.items())) or "no tasks"
    console.print(
        f"makespan [bold]{doc.makespan:.2f} s[/]   "
        f"total time [bold]{doc.total_time:.2f} s[/]   tasks: {summary}"
    )
