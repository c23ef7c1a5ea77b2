"""A burst of tasks on the live swarm: ``python -m launch_scripts.bench.burst``.

Every task is released at once (``release_at = 0``, all known to the auctioneer at start) on
``--robots`` robot processes (the real processes of ``meetmarket run``: a hub, the auctioneer,
one OS process per robot; visits in the 40 x 30 m warehouse of :mod:`launch_scripts.bench.live`),
and the table gives the wall time from the first call for bids, as seen at the hub, to the last
award of the burst, against its baseline in the same run: the bid window times the number of
awards, what a market that spends one whole window per award cannot beat.  Also the rounds, the
awards per round, the late bids and the messages per task.  Nothing here asserts; it measures and
prints (wall times on a shared machine are noisy).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path


def run_burst(robots: int, tasks: int, window: float, time_scale: float, seed: int) -> list[str]:
    """One burst; the table row (strings)."""
    from launch_scripts.bench.live import bench_scenario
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
        )
        outcome = run_swarm(options)
        wall = time.time() - started
        watch = outcome.watch
        awards = watch.awards
        first_call = min(watch.announced.values()) if watch.announced else None
        last_award = max((a.wall for a in awards), default=None)
        burst = None if first_call is None or last_award is None else last_award - first_call
        awarded = len({a.task_id for a in awards})
        rounds = len({a.auction_id for a in awards})
        baseline = window * awarded
        statuses = [t["status"] for t in outcome.results["tasks"]]
        late = sum(n for r, n in outcome.results.get("refusals", {}).items() if "late" in r)
        return [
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
    "robots",
    "tasks",
    "window ms",
    "first call -> last award s",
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
    args = parser.parse_args(argv)
    if args.robots < 1 or args.tasks < 1:
        parser.error(f"--robots and --tasks must be >= 1, got {args.robots} and {args.tasks}")
    if not (args.window > 0 and args.time_scale > 0):
        parser.error(f"--window and --time-scale must be > 0, got {args.window}, {args.time_scale}")
    print(f"burst of {args.tasks} tasks on {args.robots} robots ...", file=sys.stderr, flush=True)
    row = run_burst(args.robots, args.tasks, args.window, args.time_scale, args.seed)
    print("| " + " | ".join(HEADERS) + " |")
    print("|" + "---:|" * len(HEADERS))
    print("| " + " | ".join(row) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
