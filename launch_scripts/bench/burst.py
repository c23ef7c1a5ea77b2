"""A burst of tasks on the live swarm: ``python -m launch_scripts.bench.burst``.

Every task is released at once (``release_at = 0``, all known to the auctioneer at start) on
``--robots`` robot processes (the real processes of ``meetmarket run``: a hub, the auctioneer,
one OS process per robot; visits in the 40 x 30 m warehouse of :mod:`launch_scripts.bench.live`),
and the table gives the wall time from the first call for bids, as seen at the hub, to the moment
every task has had its first award (trade moves after that do not count), against its baseline in
the same run: the bid window times the number of awards, what a market that spends one whole
window per award cannot beat.  Also the rounds, the awards per round, the late bids and the
messages per task; one row per market clock (``--clock hold free``: both, in the same run).
``--floors 0 8`` runs each with bidding with floors off (0) and at ``k = 8`` (``[market]
floors``, the default), one after the other.  ``--pipeline on off`` runs each clock with and without
``pipeline_rounds`` (the next call sent with the awards, or after their acks), one after the
other; a second table splits each run's
rounds, as seen at the hub, into the robots' pricing (call -> last ``bids`` frame), the
clearing (-> first award: the auctioneer takes in the bids, clears, the award's trip) and the
step to the next call (-> next call: the acks' round trip without pipelining, about nothing
with it), and the CPU seconds of every process of the run (hub, auctioneer, robots: the whole
run, start-up and trades included; they do not depend on the load, wall times do).  Nothing
here asserts; it measures and prints.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from auctioneer.config import DEFAULT_FLOORS
from launch_scripts.bench.floors_flag import add_floors_flag, check_floors_flag


def round_phases(rounds: Sequence[tuple[float, str, str, str]]) -> dict[str, float]:
    """Wall seconds of the auction rounds (``a<n>``) seen at the hub, summed over the rounds:
    ``pricing`` (call -> its last ``bids`` frame), ``clearing`` (-> its first award),
    ``to next call`` (-> the next round's call; for the last round, 0) and ``total``."""
    calls: dict[str, float] = {}
    priced: dict[str, float] = {}
    awarded: dict[str, float] = {}
    for wall, kind, _, auction in rounds:
        if not auction.startswith("a"):
            continue  # trade rounds and re-auctions
        if kind == "call_for_bids":
            calls.setdefault(auction, wall)
        elif kind == "bids":
            priced[auction] = max(wall, priced.get(auction, wall))
        elif kind == "award":
            awarded.setdefault(auction, wall)
    order = sorted(calls, key=lambda a: calls[a])
    phases = {"pricing": 0.0, "clearing": 0.0, "to next call": 0.0, "total": 0.0}
    for i, auction in enumerate(order):
        start = calls[auction]
        done = priced.get(auction, start)
        award = awarded.get(auction, done)
        end = calls[order[i + 1]] if i + 1 < len(order) else award
        phases["pricing"] += done - start
        phases["clearing"] += award - done
        phases["to next call"] += end - award
        phases["total"] += end - start
    return phases


def run_burst(
    robots: int,
    tasks: int,
    window: float,
    time_scale: float,
    seed: int,
    *,
    free_clock: bool = False,
    pipeline: bool = True,
    floors: int = DEFAULT_FLOORS,
) -> tuple[list[str], list[str]]:
    """One burst; the two table rows (strings)."""
    from launch_scripts.bench.live import bench_scenario, late_bids
    from launch_scripts.swarm.launcher import SwarmOptions, run_swarm

    with tempfile.TemporaryDirectory(prefix="mmburst-") as tmp:
        folder = Path(tmp)
        path = bench_scenario(robots, tasks, window, seed, folder)
        if not pipeline:
            path.write_text(path.read_text().replace("[market]\n", "[market]\npipeline_rounds = false\n", 1))
        path.write_text(path.read_text().replace("[market]\n", f"[market]\nfloors = {floors}\n", 1))
        started = time.time()
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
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
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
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
        label = ("free" if free_clock else "hold") + ("" if pipeline else ", acks first")
        label += f", floors {floors}"
        phases = round_phases(watch.rounds)
        kinds = [kind for _, kind, _, auction in watch.rounds if auction.startswith("a")]
        breakdown = [
            label,
            str(rounds),
            *(f"{phases[k]:.2f}" for k in ("total", "pricing", "clearing", "to next call")),
            f"{phases['total'] / max(1, rounds) * 1000:.0f}",
            str(kinds.count("bids")),
            str(len(kinds)),
            f"{cpu:.1f}",
            f"{os.getloadavg()[0]:.1f}",
        ]
        return [
            label,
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
        ], breakdown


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
PHASE_HEADERS = (
    "clock",
    "rounds",
    "rounds s",
    "pricing s",
    "clearing s",
    "to next call s",
    "ms / round",
    "bids frames",
    "round msgs",
    "run CPU s",
    "load",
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
    parser.add_argument(
        "--pipeline",
        nargs="+",
        choices=("on", "off"),
        default=["on"],
        help="pipeline_rounds: the next call with the awards (on) or after their acks (off)",
    )
    add_floors_flag(parser)
    args = parser.parse_args(argv)
    check_floors_flag(parser, args)
    if args.robots < 1 or args.tasks < 1:
        parser.error(f"--robots and --tasks must be >= 1, got {args.robots} and {args.tasks}")
    if not (args.window > 0 and args.time_scale > 0):
        parser.error(f"--window and --time-scale must be > 0, got {args.window}, {args.time_scale}")
    print(f"burst of {args.tasks} tasks on {args.robots} robots ...", file=sys.stderr, flush=True)
    runs = [
        run_burst(
            args.robots,
            args.tasks,
            args.window,
            args.time_scale,
            args.seed,
            free_clock=clock == "free",
            pipeline=pipeline == "on",
            floors=floors,
        )
        for clock in args.clock
        for pipeline in args.pipeline
        for floors in args.floors
    ]
    print(f"load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for headers, rows in ((HEADERS, [r[0] for r in runs]), (PHASE_HEADERS, [r[1] for r in runs])):
        print("| " + " | ".join(headers) + " |")
        print("|" + "---:|" * len(headers))
        for row in rows:
            print("| " + " | ".join(row) + " |")
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
