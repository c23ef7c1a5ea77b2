"""Where one ``simulate`` spends its CPU time, per phase: ``python -m launch_scripts.bench.phases``.

A stack-attributed timer: the entry points of each phase (below) are wrapped, and each wrapped
call is charged its CPU time minus the time of the wrapped calls inside it, so the phases add up
to the run (``rest``: what no entry point covers).  Cheaper to run than cProfile, and it does not
inflate code that makes many small calls, so the shares are those of an unprofiled run.

With ``--baseline DIR`` the same run is measured first on the code in ``DIR`` (another checkout
of this repository, e.g. ``git worktree add ../before main``), then on this code, each in a
fresh process, alternating ``--repeat`` times; the table gives the median CPU seconds of both and
their ratio.  The instance is generated as :mod:`launch_scripts.bench.scaling` makes it.  Nothing
here asserts; the machine may be shared, so compare the two columns of one run only.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from launch_scripts.bench.tables import markdown_table, print_table

PHASES: tuple[tuple[str, str, str, str], ...] = (
    # (phase, module, class or "", function): the first entry of a phase names it
    ("geometry (paths, distances)", "agents.routes", "Geometry", "distance"),
    ("geometry (paths, distances)", "agents.routes", "Geometry", "path"),
    ("schedule insertion", "agents.schedule", "Schedule", "best_insertion"),
    ("schedule insertion", "agents.schedule", "Schedule", "insertion_at"),
    ("schedule insertion", "agents.schedule", "Schedule", "commit"),
    ("schedule insertion", "agents.schedule", "Schedule", "remove"),
    ("route improvement", "agents.robot", "", "improve_route"),
    ("robot agent (bids, envelopes)", "agents.robot", "RobotAgent", "handle"),
    ("auctioneer", "auctioneer.auctioneer", "Auctioneer", "handle"),
    ("gate: admit (decode, validate)", "protocol.authority", "Gate", "admit"),
    ("sim: loop, log record, send", "launch_scripts.drive.sim", "EventLoop", "run"),
)


def _wrap_phases(charged: dict[str, float]) -> None:
    import importlib

    clock = time.process_time
    stack: list[list[Any]] = []  # per open call: [phase, CPU s of wrapped calls inside it]

    def wrap(phase: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            start = clock()
            stack.append([phase, 0.0])
            try:
                return fn(*args, **kwargs)
            finally:
                _, inner = stack.pop()
                spent = clock() - start
                charged[phase] = charged.get(phase, 0.0) + spent - inner
                if stack:
                    stack[-1][1] += spent

        return timed

    for phase, module_name, owner_name, name in PHASES:
        module = importlib.import_module(module_name)
        owner = getattr(module, owner_name) if owner_name else module
        if hasattr(owner, name):  # an older checkout may lack an entry point
            setattr(owner, name, wrap(phase, getattr(owner, name)))


def measure(size_text: str, seed: int) -> dict[str, Any]:
    """One ``simulate`` of the generated instance: CPU s per phase, in all, and of the log."""
    from launch_scripts.bench.market import make_scenario
    from launch_scripts.bench.scaling import parse_size
    from launch_scripts.drive.sim import simulate

    charged: dict[str, float] = {}
    _wrap_phases(charged)
    simulate(make_scenario(parse_size("3x8-visit"), 1))  # imports and first-call costs
    charged.clear()
    scenario = make_scenario(parse_size(size_text), seed)
    start = time.process_time()
    outcome = simulate(scenario)
    total = time.process_time() - start
    start = time.process_time()
    _ = outcome.log_text
    log = time.process_time() - start
    return {"phases": charged, "total": total, "log": log, "messages": outcome.stats.messages}


def run_child(code_dir: str | None, size_text: str, seed: int) -> dict[str, Any]:
    """:func:`measure` in a fresh process, on the code in ``code_dir`` (``None``: this code)."""
    from launch_scripts.bench.checkouts import run_child as run_file

    # this file, run on the other code (which may not have it): it imports the phases from there
    return run_file(__file__, ["phases", "--child", size_text, str(seed)], code_dir)


def _median(runs: list[dict[str, Any]], phase: str | None) -> float:
    if phase is None:
        return float(statistics.median(r["total"] for r in runs))
    return float(statistics.median(r["phases"].get(phase, 0.0) for r in runs))


def table_rows(this: list[dict[str, Any]], base: list[dict[str, Any]] | None) -> list[list[str]]:
    names = list(dict.fromkeys(p for p, *_ in PHASES))
    rows: list[list[str]] = []
    for label, phase in [*((n, n) for n in names), ("rest", ""), ("simulate", None)]:
        if phase == "":  # per run, then the median (a difference of medians can be < 0)
            now = _median_rest(this, names)
            before = None if base is None else _median_rest(base, names)
        else:
            now = _median(this, phase)
            before = None if base is None else _median(base, phase)
        row = [label, f"{now:.2f}"]
        if base is not None:
            assert before is not None
            ratio = f"{before / now:.1f}x" if now > 0.005 else "-"
            row = [label, f"{before:.2f}", f"{now:.2f}", ratio]
        rows.append(row)
    logs = [f"{_median_of(this, 'log'):.2f}"]
    if base is not None:
        logs = [f"{_median_of(base, 'log'):.2f}", *logs, ""]
    rows.append(["log rendered afterwards", *logs])
    return rows


def _median_rest(runs: list[dict[str, Any]], names: list[str]) -> float:
    return float(statistics.median(r["total"] - sum(r["phases"].get(n, 0.0) for n in names) for r in runs))


def _median_of(runs: list[dict[str, Any]], key: str) -> float:
    return float(statistics.median(r[key] for r in runs))


def main(argv: Sequence[str] | None = None) -> int:
    args_in = list(sys.argv[1:] if argv is None else argv)
    if args_in[:1] == ["--child"]:
        print(json.dumps(measure(args_in[1], int(args_in[2]))))
        return 0
    parser = argparse.ArgumentParser(
        prog="python -m launch_scripts.bench.phases", description=__doc__.split("\n\n")[0]
    )
    from launch_scripts.bench.checkouts import add_arguments, check_arguments

    add_arguments(parser, "10x100-visit")
    args = parser.parse_args(args_in)
    check_arguments(parser, args)
    this: list[dict[str, Any]] = []
    base: list[dict[str, Any]] | None = None if args.baseline is None else []
    for _ in range(args.repeat):
        if base is not None:
            base.append(run_child(args.baseline, args.size, args.seed))
        this.append(run_child(None, args.size, args.seed))
    headers = (
        ["phase", "CPU s"] if base is None else ["phase", "CPU s baseline", "CPU s this", "baseline / this"]
    )
    rows = table_rows(this, base)
    title = f"simulate {args.size} seed {args.seed}: exclusive CPU s per phase (median of {args.repeat})"
    if base is not None and base[0]["messages"] != this[0]["messages"]:
        title += f"; messages {base[0]['messages']} -> {this[0]['messages']}"
    print_table(headers, rows, title, left=(0,), title_justify="left")
    if args.markdown:
        print(markdown_table(headers, rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
