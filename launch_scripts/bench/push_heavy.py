"""Team bids against single-only on push-heavy instances: ``python -m launch_scripts.bench.push_heavy``.

The instances and settings of ``meetmarket experiment --robots 4 --tasks 8 --push-heavy
--objective makespan --no-optimum`` (:func:`launch_scripts.scenario.generate.generate_scenario`
with ``push_heavy``: mostly slow box pushes that one robot can move and two move faster;
sequential clearing, objective ``makespan``).  Every market runs in the simulator on the same
instances in the same run; per market the makespan over the single-only market's (team bids
off, the default options otherwise) on each instance, median and mean over the seeds, how much
lower that is at the median, and the CPU seconds of all its runs with their ratio to the default
team market's.  A market with an option for team tasks only (team trades, joint re-auctions) is
also given against single-only with the same options where they move single tasks too
(``recreate``, on by default where at most ``recreate_limit`` tasks are held: "no recreate"
turns it off for both), so an option is not credited with what it does for single-robot work
alone.
Nothing here asserts; it measures and prints.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Sequence
from typing import Any

from launch_scripts.bench.arguments import add_seed_arguments
from launch_scripts.bench.tables import add_markdown_argument, print_tables

MARKETS: dict[str, dict[str, Any]] = {
    "single-only": {"team_bids": False},
    "single-only, no recreate": {"team_bids": False, "recreate": False},
    "team bids, no recreate": {"recreate": False},
    "team bids, no detours": {"recreate_detours": 0, "recreate_exchanges": 0},
    "team bids, no exchanges": {"recreate_exchanges": 0},
    "team bids, no kicks": {"recreate_kicks": 0},
    "team bids (default)": {},
    "team bids, team trades": {"team_trading": True},
    "team bids, team trades + joint": {"team_trading": True, "joint_team_trades": True},
    "team bids, all three": {"team_trading": True, "joint_team_trades": True, "recreate": True},
}
"""The markets compared (options on top of the scenario's market)."""

HEADERS = [
    "market",
    "makespan / single-only (median, mean)",
    "lower than single-only (median)",
    "makespan (median) s",
    "CPU s",
    "CPU / team default",
]


def run(scenario: Any, options: dict[str, Any]) -> tuple[float, float]:
    """The makespan (s) and CPU seconds of one simulated market."""
    from launch_scripts.drive.sim import simulate

    clock = time.process_time()
    results = simulate(scenario.with_market(objective="makespan", clearing="sequential", **options)).document
    return results.makespan, time.process_time() - clock


def measure(
    seeds: Sequence[int], robots: int, tasks: int, names: Sequence[str], per_seed: bool
) -> list[list[str]]:
    """One row per market of ``names`` (single-only first: the reference)."""
    from launch_scripts.scenario.generate import generate_scenario

    makespans: dict[str, list[float]] = {name: [] for name in names}
    cpu: dict[str, float] = dict.fromkeys(names, 0.0)
    for seed in seeds:
        scenario = generate_scenario(seed, robots, tasks, push_heavy=True)
        for name in names:
            makespan, seconds = run(scenario, MARKETS[name])
            makespans[name].append(makespan)
            cpu[name] += seconds
        if per_seed:
            print(f"seed {seed}: " + ", ".join(f"{n} {makespans[n][-1]:.2f}" for n in names), flush=True)
    single = makespans["single-only"]
    rows = []
    for name in names:
        ratios = [m / s for m, s in zip(makespans[name], single, strict=True)]
        median = statistics.median(ratios)
        base = cpu.get("team bids (default)")
        rows.append(
            [
                name,
                f"{median:.3f}, {statistics.mean(ratios):.3f}",
                f"{100 * (1 - median):.1f} %",
                f"{statistics.median(makespans[name]):.2f}",
                f"{cpu[name]:.1f}",
                "-" if not base else f"{cpu[name] / base:.1f}x",
            ]
        )
    return rows


def add_instance_arguments(parser: argparse.ArgumentParser) -> None:
    """``--seeds``, ``--first-seed``, ``--robots`` and ``--tasks`` of the push-heavy instances."""
    add_seed_arguments(parser, seeds=10, per_size=False)
    parser.add_argument("--robots", type=int, default=4)
    parser.add_argument("--tasks", type=int, default=8)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m launch_scripts.bench.push_heavy", description=__doc__)
    add_instance_arguments(parser)
    parser.add_argument(
        "--markets",
        nargs="+",
        choices=list(MARKETS),
        default=list(MARKETS),
        metavar="MARKET",
        help=f"markets to run, single-only always (default all: {'; '.join(MARKETS)})",
    )
    parser.add_argument("--per-seed", action="store_true", help="print each seed's makespans")
    add_markdown_argument(parser)
    args = parser.parse_args(argv)
    names = ["single-only", *(n for n in args.markets if n != "single-only")]
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    rows = measure(seeds, args.robots, args.tasks, names, args.per_seed)
    last = args.first_seed + args.seeds - 1
    print_tables(
        HEADERS,
        rows,
        f"push-heavy {args.robots}x{args.tasks}, seeds {args.first_seed}-{last}",
        markdown=args.markdown,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
