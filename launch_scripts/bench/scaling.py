"""How ``simulate`` time grows with robots and tasks: ``python -m launch_scripts.bench.scaling``.

Prints one table.  For each size (robots x tasks, visit-only or mixed) a scenario is generated
exactly as :mod:`launch_scripts.bench.market` makes them (same generator, same world size for the
same task count; seed 0 unless ``--seed``), and the market runs once in the simulator, in a fresh
child process under ``--budget`` wall seconds (imports are paid before the clock starts, as in the
market benchmark).  Columns:

- ``sim s`` / ``CPU s``: wall and CPU seconds of the ``simulate`` call;
- ``log s``: CPU seconds to render the event log afterwards (``SimResult.log_text``; the
  simulator keeps delivered frames and renders their lines when the log is read, so a run that
  never reads its log does not pay for it);
- ``CPU ms / task``, ``messages / task``; ``bids priced``: the single-robot bids the robots
  priced and sent in auction rounds (their ``bid`` log lines; trade quotes not counted);
- ``--floors 0 8``: each size with bidding with floors off (0) and at ``k = 8`` (the default),
  one after the other (``[market] floors``), the ``floors`` column says which;
- ``x first``: CPU seconds against the first size of the run (the baseline measured in the same
  run), and ``x per x tasks``: that ratio over the growth in tasks (1.0: linear in tasks).

Nothing here asserts; it measures and prints.  The machine is shared: read the CPU columns.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from auctioneer.config import DEFAULT_FLOORS
from launch_scripts.bench.floors_flag import add_floors_flag, check_floors_flag
from launch_scripts.bench.market import Size, make_scenario
from launch_scripts.bench.tables import add_markdown_argument, markdown_table, print_table

DEFAULT_SIZES = (
    "10x40-mixed",
    "10x100-visit",
    "20x100-visit",
    "10x200-visit",
    "20x200-visit",
    "50x500-visit",
)

_OBSTACLES = {40: 20, 100: 30, 200: 40, 500: 53}
"""Obstacles per task count, as the market benchmark's sizes (worlds of 20-40 m a side)."""


def parse_size(text: str) -> Size:
    """``"10x100-visit"`` or ``"10x40-mixed"`` -> a :class:`Size` (a world sized by its tasks)."""
    try:
        shape, mix = text.split("-")
        robots, tasks = (int(n) for n in shape.split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size {text!r} is not ROBOTSxTASKS-visit or -mixed") from None
    if mix not in ("visit", "mixed") or robots < 1 or tasks < 1:
        raise argparse.ArgumentTypeError(f"size {text!r} is not ROBOTSxTASKS-visit or -mixed")
    obstacles = next((o for t, o in sorted(_OBSTACLES.items()) if tasks <= t), 60)
    return Size(robots, tasks, mix, obstacles, "none")


@dataclass(frozen=True)
class Timing:
    """One simulate run (seconds) and its size."""

    wall: float
    cpu: float
    log_cpu: float
    messages: int
    done: int
    tasks: int
    bids: int = 0


def run_once(size: Size, seed: int, floors: int = DEFAULT_FLOORS) -> Timing:
    from auctioneer.lifecycle import TaskState
    from launch_scripts.drive.sim import simulate

    scenario = make_scenario(size, seed).with_market(floors=floors)
    clock, cpu = time.perf_counter(), time.process_time()
    outcome = simulate(scenario)
    wall, cpu = time.perf_counter() - clock, time.process_time() - cpu
    log_start = time.process_time()
    text = outcome.log_text
    log_cpu = time.process_time() - log_start
    bids = sum(
        1 for line in text.splitlines() if '"event":"bid"' in line and '"who":"auctioneer"' not in line
    )
    tasks = outcome.document.tasks
    done = sum(1 for t in tasks if t.status is TaskState.DONE)
    return Timing(wall, cpu, log_cpu, outcome.stats.messages, done, len(tasks), bids)


def _child(size: Size, seed: int, floors: int, conn: Any) -> None:
    import launch_scripts.drive.sim  # noqa: F401  (imports before the clock, as in the market bench)

    try:
        conn.send(("done", run_once(size, seed, floors)))
    except Exception as exc:  # reported in the table
        conn.send(("error", f"{type(exc).__name__}: {exc}"))


def timed(size: Size, seed: int, budget: float, floors: int = DEFAULT_FLOORS) -> tuple[Timing | None, str]:
    from launch_scripts.bench.child import stream_child

    got: list[Timing] = []

    def on_message(msg: tuple[Any, ...]) -> bool:
        got.append(msg[1])
        return False

    note = stream_child(
        _child, (size, seed, floors), budget, on_message, lambda: f"cut off after {budget:g} s"
    )
    return (got[0] if got else None), note or ""


HEADERS = (
    "robots",
    "tasks",
    "mix",
    "floors",
    "sim s",
    "CPU s",
    "log s",
    "CPU ms / task",
    "messages / task",
    "bids priced",
    "done",
    "x first",
    "x per x tasks",
)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m launch_scripts.bench.scaling", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "--sizes",
        nargs="+",
        type=parse_size,
        metavar="SIZE",
        help=f"ROBOTSxTASKS-visit or -mixed (default: {' '.join(DEFAULT_SIZES)})",
    )
    parser.add_argument("--seed", type=int, default=0, help="the generator's seed (default 0)")
    parser.add_argument(
        "--budget", type=float, default=900.0, help="wall seconds one run may take (default 900)"
    )
    add_markdown_argument(parser)
    add_floors_flag(parser)
    args = parser.parse_args(argv)
    check_floors_flag(parser, args)
    if not args.budget > 0:
        parser.error(f"--budget must be > 0 s, got {args.budget}")
    sizes = args.sizes or [parse_size(s) for s in DEFAULT_SIZES]
    rows: list[list[str]] = []
    notes: list[str] = []
    first: tuple[float, int] | None = None
    for size, floors in ((size, k) for size in sizes for k in args.floors):
        print(f"{size.robots}x{size.tasks} {size.mix} floors {floors} ...", file=sys.stderr, flush=True)
        run, note = timed(size, args.seed, args.budget, floors)
        if run is None:
            notes.append(f"{size.robots}x{size.tasks} {size.mix} floors {floors}: {note}")
            rows.append([str(size.robots), str(size.tasks), size.mix, str(floors), *["-"] * 9])
            continue
        if first is None:
            first = (run.cpu, size.tasks)
        growth = run.cpu / first[0] if first[0] > 0 else float("nan")
        per_task = growth / (size.tasks / first[1])
        rows.append(
            [
                str(size.robots),
                str(size.tasks),
                size.mix,
                str(floors),
                f"{run.wall:.2f}",
                f"{run.cpu:.2f}",
                f"{run.log_cpu:.2f}",
                f"{1000 * run.cpu / run.tasks:.1f}",
                f"{run.messages / run.tasks:.1f}",
                str(run.bids),
                f"{run.done}/{run.tasks}",
                f"{growth:.2f}x",
                f"{per_task:.2f}",
            ]
        )
    print_table(
        HEADERS,
        rows,
        "simulate time by robots and tasks (one run each, seed "
        f"{args.seed}; ratios against the first size of this run)",
        left=(2,),
        title_justify="left",
    )
    for note in notes:
        print(f"note: {note}")
    if args.markdown:
        print(markdown_table(HEADERS, rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
