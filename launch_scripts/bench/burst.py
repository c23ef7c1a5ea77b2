"""A burst of tasks on the live swarm: ``python -m launch_scripts.bench.burst``.

Every task is released at once (``release_at = 0``, all known to the auctioneer at start) on
``--robots`` robot processes (the real processes of ``meetmarket run``: a hub, the auctioneer,
one OS process per robot; visits in the 40 x 30 m warehouse of :mod:`launch_scripts.bench.live`),
and the table gives the wall time from the first call for bids, as seen at the hub, to the moment
every task has had its first award (trade moves after that do not count), against its baseline in
the same run: the bid window times the number of awards, what a market that spends one whole
window per award cannot beat.  Also the rounds, the awards per round, the late bids and the
messages per task; one row per market clock (``--clock hold free``: both, in the same run).
Nothing here asserts; it measures and prints (wall times on a shared machine are noisy).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path


def run_burst(
    robots: int, tasks: int, window: float, time_scale: float, seed: int, *, free_clock: bool = False
) -> list[str]:
    """One burst; the table row (strings)."""
    from launch_scripts.bench.live import bench_scenario, late_bids
    from launch_scripts.swarm.launcher import SwarmOptions, run_swarm

    with tempfile.TemporaryDirectory(prefix="mmburst-") as tmp:
        folder = Path(tmp)
        path = bench_scenario(robots, tasks, window, seed, folder)
        started = time.time()
        options = SwarmOptions(
            scenario_path=path,
            time_scale=time_scale,
            wait_robots=300.0,
            timeout=1800.0,
            progress=False,
            log_dir=folder / "logs",
            free_clock=free_clock,
        )
        outcome = run_swarm(options)
        wall = time.time() - started
        watch = outcome.watch
        # A task's first award (auction rounds "a<n>"; trade rounds "t<n>" move tasks later).
        firsts: dict[str, float] = {}
        for award in watch.awards:
            if award.auction_id.startswith("a"):
                firsts.setdefault(award.task_id, award.wall)
        first_call = min(watch.announced.values()) if watch.announced else None
        last_award = max(firsts.values(), default=None)
        burst = None if first_call is None or last_award is None else last_award - first_call
        awarded = len(firsts)
        rounds = len({a.auction_id for a in watch.awards if a.auction_id.startswith("a")})
        baseline = window * awarded
        statuses = [t["status"] for t in outcome.results["tasks"]]
        late = late_bids(outcome.results)
        return [
            "free" if free_clock else "hold",
            str(robots),
            str(tasks),
            f"{window * 1000:.0f}",
            "-" if burst is None else f"{burst:.2f}",
            f"{baseline:.2f}",
            "-" if burst is None or baseline <= 0 else f"{burst / baseline:.2f}",
            str(rounds),
            f"{awarded / rounds:.2f}" if rounds else "-",
            f"{sum(watch.messages.values()) / max(1, tasks):.1f}",
            str(late),
            f"{statuses.count('done')}/{tasks}",
            f"{wall:.1f}",
        ]


HEADERS = (
    "clock",
    "robots",
    "tasks",
    "window ms",
    "first call -> every task awarded s",
    "window x awards s",
    "ratio",
    "rounds",
    "awards / round",
    "msgs / task",
    "late bids",
    "done",
    "run wall s",
)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m launch_scripts.bench.burst", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--robots", type=int, default=20, help="robot processes (default 20)")
    parser.add_argument("--tasks", type=int, default=100, help="tasks released at once (default 100)")
    parser.add_argument("--window", type=float, default=0.2, help="bid window, wall s (default 0.2)")
    parser.add_argument("--time-scale", type=float, default=10.0, help="market s per wall s (default 10)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--clock", nargs="+", choices=("hold", "free"), default=["hold", "free"], help="market clocks to run"
    )
    args = parser.parse_args(argv)
    if args.robots < 1 or args.tasks < 1:
        parser.error(f"--robots and --tasks must be >= 1, got {args.robots} and {args.tasks}")
    if not (args.window > 0 and args.time_scale > 0):
        parser.error(f"--window and --time-scale must be > 0, got {args.window}, {args.time_scale}")
    print(f"burst of {args.tasks} tasks on {args.robots} robots ...", file=sys.stderr, flush=True)
    rows = [
        run_burst(
            args.robots, args.tasks, args.window, args.time_scale, args.seed, free_clock=clock == "free"
        )
        for clock in args.clock
    ]
    print(f"load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print("| " + " | ".join(HEADERS) + " |")
    print("|" + "---:|" * len(HEADERS))
    for row in rows:
        print("| " + " | ".join(row) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
