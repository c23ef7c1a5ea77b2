"""Market against the exact optimum with a three-robot task: ``python -m launch_scripts.bench.coalition``.

For each size (3 or 4 robots, 3 to 5 tasks) and seed a mixed scenario is generated whose last task
needs three robots (:func:`launch_scripts.scenario.generate.generate_scenario` with ``coalition``:
a three-robot gathering on even seeds, a box only three robots can move on odd ones).  On each:

- the market runs in the simulator (objective ``makespan``, team bids on), once with sequential
  clearing and once with combinatorial clearing;
- the exact optimum (:func:`launch_scripts.evaluation.offline.exhaustive_optimum`: every
  assignment to single robots, pairs and teams of three or more, every order) is the reference.

With ``--compare`` the same seeds are also run without the three-robot task (the generator's
plain mix, the last task as drawn), so the market's own gap to the optimum is measured next to
the gap with a coalition task, on the same machine in the same run.

The table gives, per size, the market's makespan over the optimum's (median and worst over
seeds), how many instances the market finished, and the optimum's wall seconds (median).  An
instance whose optimum hit its node limit is left out of the ratios and counted.  Nothing here
asserts; it measures and prints.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Sequence
from typing import Any

from launch_scripts.bench.arguments import add_seed_arguments


def measure(
    robots: int, tasks: int, seed: int, node_limit: int, coalition: bool = True, before: bool = False
) -> dict[str, float | bool | str]:
    """One instance: the market's makespans (both clearings; with ``before`` also without its
    team ordering and insertion options, ``launch_scripts.bench.market.BEFORE``) and the exact
    optimum's."""
    from auctioneer.lifecycle import TaskState
    from launch_scripts.bench.market import BEFORE
    from launch_scripts.drive.sim import simulate
    from launch_scripts.evaluation.offline import exhaustive_optimum
    from launch_scripts.scenario.generate import generate_scenario

    scenario = generate_scenario(seed, robots, tasks, coalition=coalition)
    row: dict[str, float | bool | str] = {"team_task": scenario.tasks[-1].kind}
    runs: list[tuple[str, str, dict[str, Any]]] = [(c, c, {}) for c in ("sequential", "combinatorial")]
    if before:
        runs += [(f"before_{c}", c, BEFORE) for c in ("sequential", "combinatorial")]
    for name, clearing, options in runs:
        result = simulate(scenario.with_market(objective="makespan", clearing=clearing, **options))
        done = [t for t in result.document.tasks if t.status is TaskState.DONE]
        row[f"{name}_all_done"] = len(done) == len(scenario.tasks)
        row[name] = max((t.finish_time or 0.0 for t in done), default=0.0)
        team = next(t.team for t in result.document.tasks if t.id == scenario.tasks[-1].id)
        row[f"{name}_team_size"] = float(len(team))
    clock = time.perf_counter()
    plan = exhaustive_optimum(scenario, "makespan", node_limit=node_limit)
    row["optimum_seconds"] = time.perf_counter() - clock
    row["optimum"] = plan.makespan
    row["exact"] = plan.exact and not plan.failed
    return row


def _ratios(rows: Sequence[dict[str, float | bool | str]], clearing: str) -> list[float]:
    return [
        float(r[clearing]) / float(r["optimum"])
        for r in rows
        if r["exact"] and r[f"{clearing}_all_done"] and float(r["optimum"]) > 0.0
    ]


def _fmt(ratios: list[float]) -> str:
    if not ratios:
        return "-"
    return f"{statistics.median(ratios):.3f}x / {max(ratios):.3f}x"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_seed_arguments(parser, seeds=10)
    parser.add_argument(
        "--sizes", default="3x3,3x4,3x5,4x3,4x4", help="robots x tasks, comma separated (default %(default)s)"
    )
    parser.add_argument(
        "--compare", action="store_true", help="also run the seeds without the three-robot task"
    )
    parser.add_argument(
        "--before",
        action="store_true",
        help="also run the market without its team ordering and insertion options, same instances",
    )
    parser.add_argument(
        "--node-limit", type=int, default=400_000, help="exhaustive search nodes per instance"
    )
    args = parser.parse_args(argv)
    sizes = []
    for text in args.sizes.split(","):
        r, _, t = text.partition("x")
        if not (r.isdigit() and t.isdigit() and int(r) >= 3 and int(t) >= 1):
            parser.error(f"--sizes: {text!r} is not ROBOTSxTASKS with at least 3 robots")
        sizes.append((int(r), int(t)))
    header = [
        "size",
        "seq / opt (median / worst)",
        "comb / opt",
        "finished seq",
        "finished comb",
        "opt s",
        "inexact",
    ]
    if args.compare:
        header += ["without the team task: seq / opt", "comb / opt"]
    if args.before:
        header += ["before: seq / opt", "before: comb / opt"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    everything: list[dict[str, float | bool | str]] = []
    baseline: list[dict[str, float | bool | str]] = []
    for robots, tasks in sizes:
        seeds = range(args.first_seed, args.first_seed + args.seeds)
        rows = [measure(robots, tasks, seed, args.node_limit, before=args.before) for seed in seeds]
        everything += rows
        seq, comb = _ratios(rows, "sequential"), _ratios(rows, "combinatorial")
        cells = [
            f"{robots}x{tasks}",
            _fmt(seq),
            _fmt(comb),
            f"{sum(bool(r['sequential_all_done']) for r in rows)}/{len(rows)}",
            f"{sum(bool(r['combinatorial_all_done']) for r in rows)}/{len(rows)}",
            f"{statistics.median(float(r['optimum_seconds']) for r in rows):.2f}",
            str(sum(not r["exact"] for r in rows)),
        ]
        if args.compare:
            plain = [measure(robots, tasks, seed, args.node_limit, coalition=False) for seed in seeds]
            baseline += plain
            cells += [_fmt(_ratios(plain, "sequential")), _fmt(_ratios(plain, "combinatorial"))]
        if args.before:
            cells += [_fmt(_ratios(rows, "before_sequential")), _fmt(_ratios(rows, "before_combinatorial"))]
        lines.append("| " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    all_seq, all_comb = _ratios(everything, "sequential"), _ratios(everything, "combinatorial")
    last = f"| all | {_fmt(all_seq)} | {_fmt(all_comb)} | | | | |"
    if args.compare:
        last += f" {_fmt(_ratios(baseline, 'sequential'))} | {_fmt(_ratios(baseline, 'combinatorial'))} |"
    if args.before:
        last += (
            f" {_fmt(_ratios(everything, 'before_sequential'))} |"
            f" {_fmt(_ratios(everything, 'before_combinatorial'))} |"
        )
    lines.append(last)
    print()
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
