"""How much team gain push-heavy instances allow: ``python -m launch_scripts.bench.push_reference``.

The instances of :mod:`launch_scripts.bench.push_heavy` (``meetmarket experiment --robots 4
--tasks 8 --push-heavy``).  Per seed, in the same run: the single-only market and the team
market(s) in the simulator, and an offline reference: the branch and bound of
:func:`launch_scripts.evaluation.offline.exhaustive_optimum` (every assignment of the tasks to a
robot or a pair and every order, pairs priced by the agents' own :func:`agents.pricing.quote_pair`,
so through the robots' meet-point solver), started with the best team market's makespan as
its upper bound and stopped after ``--nodes`` nodes, then an iterated local search
(:func:`launch_scripts.evaluation.plan_search.iterated_local_search`, ``--evaluations`` plans)
from the best market's plan and the branch and bound's.  Exact when the branch and bound
finishes under the limit (``exact``); otherwise the best plan either found is an upper bound on
the optimum, and with nothing better found the reference is the market's own makespan.

Per market the median over seeds of its makespan over single-only's, and the same for the
reference: the team gain the reference shows possible.  ``--per-seed`` prints each seed's
makespans and, where the reference is better, which tasks it gives another team than the
market (``task: market team -> reference team``) and each robot's order of tasks in both.
Nothing here asserts; it measures and prints.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from launch_scripts.bench.push_heavy import MARKETS, add_instance_arguments
from launch_scripts.bench.tables import add_markdown_argument, print_tables

if TYPE_CHECKING:  # the search (and the robots' pricing it imports) loads only when it runs
    from launch_scripts.evaluation.plan_search import Plan

HEADERS = [
    "plan",
    "seeds",
    "makespan / single-only (median, mean)",
    "lower than single-only (median)",
    "makespan (median) s",
    "CPU s",
]


def market_plan(
    scenario: Any, options: dict[str, Any]
) -> tuple[float, dict[str, tuple[str, ...]], dict[str, list[str]], float, Plan]:
    """One simulated market: makespan (s), task -> team, robot -> its tasks in start order, CPU s,
    and its plan in finish order."""
    from launch_scripts.drive.sim import simulate

    clock = time.process_time()
    doc = simulate(scenario.with_market(objective="makespan", clearing="sequential", **options)).document
    seconds = time.process_time() - clock
    teams = {t.id: tuple(sorted(t.team)) for t in doc.tasks}
    orders: dict[str, list[str]] = {}
    for t in sorted(doc.tasks, key=lambda t: (t.start_time if t.start_time is not None else math.inf, t.id)):
        for r in t.team:
            orders.setdefault(r, []).append(t.id)
    done = sorted(
        (t for t in doc.tasks if t.finish_time is not None and t.team),
        key=lambda t: (t.finish_time, t.id),
    )
    plan = tuple((t.id, tuple(t.team)) for t in done)
    return doc.makespan, teams, orders, seconds, plan


def reference_plan(
    scenario: Any, upper: float, nodes: int, start: Plan, evaluations: int
) -> tuple[float | None, bool, dict[str, tuple[str, ...]], dict[str, list[str]], float, str]:
    """The offline branch and bound below ``upper`` (s), then the local search from ``start``
    (the market's plan) and the branch and bound's: the best makespan (``None``: nothing better
    found), whether it is exact, task -> team, robot -> tasks in start order, CPU s, and which
    search found it (``bnb``, or the local search with what its best plan cost)."""
    from launch_scripts.evaluation.offline import TaskTimer, exhaustive_optimum
    from launch_scripts.evaluation.plan_search import iterated_local_search

    clock = time.process_time()
    timer = TaskTimer(scenario)
    plan = exhaustive_optimum(scenario, "makespan", timer=timer, upper_bound=upper, node_limit=nodes)
    found = "bnb"
    if not plan.exact and evaluations > 0:
        starts = [start] + ([tuple((s.task_id, s.team) for s in plan.steps)] if plan.steps else [])
        walked = iterated_local_search(scenario, starts, timer=timer, evaluations=evaluations)
        if walked.steps and (not plan.steps or walked.value() < plan.value() - 1e-9):
            at = walked.stats
            plan = walked
            found = (
                f"local search, best after {at['best_at_evaluation']:.0f} plans, "
                f"{at['best_at_pricings']:.0f} pricings"
            )
    seconds = time.process_time() - clock
    if not plan.steps or plan.value() >= upper - 1e-9:
        return None, plan.exact, {}, {}, seconds, found
    teams = {s.task_id: tuple(sorted(s.team)) for s in plan.steps}
    orders: dict[str, list[str]] = {}
    for s in sorted(plan.steps, key=lambda s: (s.start_time, s.task_id)):
        for r in s.team:
            orders.setdefault(r, []).append(s.task_id)
    return plan.value(), plan.exact, teams, orders, seconds, found


def describe(
    market: tuple[dict[str, tuple[str, ...]], dict[str, list[str]]],
    reference: tuple[dict[str, tuple[str, ...]], dict[str, list[str]]],
) -> str:
    """The reference's differences from the market's plan, one line."""
    (m_teams, m_orders), (r_teams, r_orders) = market, reference
    moved = [
        f"{t}: {'+'.join(m_teams.get(t, ()))} -> {'+'.join(r_teams[t])}"
        for t in sorted(r_teams)
        if m_teams.get(t) != r_teams[t]
    ]
    routes = "; ".join(
        f"{r} {' '.join(m_orders.get(r, []))} -> {' '.join(r_orders.get(r, []))}"
        for r in sorted(set(m_orders) | set(r_orders))
        if m_orders.get(r, []) != r_orders.get(r, [])
    )
    return f"teams [{', '.join(moved) or 'same'}]; orders [{routes or 'same'}]"


def measure(
    seeds: Sequence[int],
    robots: int,
    tasks: int,
    names: Sequence[str],
    nodes: int,
    per_seed: bool,
    evaluations: int = 0,
) -> list[list[str]]:
    """Rows: single-only, each team market of ``names``, the reference."""
    from launch_scripts.scenario.generate import generate_scenario

    makespans: dict[str, list[float]] = {n: [] for n in ["single-only", *names, "reference"]}
    cpu: dict[str, float] = dict.fromkeys(makespans, 0.0)
    exact = 0
    for seed in seeds:
        scenario = generate_scenario(seed, robots, tasks, push_heavy=True)
        single, _, _, seconds, _ = market_plan(scenario, MARKETS["single-only"])
        makespans["single-only"].append(single)
        cpu["single-only"] += seconds
        plans = {}
        for name in names:
            makespan, teams, orders, seconds, plan = market_plan(scenario, MARKETS[name])
            makespans[name].append(makespan)
            cpu[name] += seconds
            plans[name] = (makespan, teams, orders, plan)
        best_name = min(names, key=lambda n: plans[n][0])
        best, b_teams, b_orders, b_plan = plans[best_name]
        ref, is_exact, r_teams, r_orders, seconds, by = reference_plan(
            scenario, best, nodes, b_plan, evaluations
        )
        exact += is_exact
        cpu["reference"] += seconds
        makespans["reference"].append(best if ref is None else ref)
        if per_seed:
            line = f"seed {seed}: single-only {single:.2f}, " + ", ".join(
                f"{n} {plans[n][0]:.2f}" for n in names
            )
            found = "-" if ref is None else f"{ref:.2f}"
            line += f", reference {found} ({'exact' if is_exact else 'node limit'}; {by})"
            print(line, flush=True)
            if ref is not None:
                print(f"  vs {best_name}: " + describe((b_teams, b_orders), (r_teams, r_orders)), flush=True)
    first, last = seeds[0], seeds[-1]
    rows = []
    for name, values in makespans.items():
        ratios = [m / s for m, s in zip(values, makespans["single-only"], strict=True)]
        median = statistics.median(ratios)
        label = (
            name
            if name != "reference"
            else f"reference (offline, {nodes} nodes, {evaluations} plans searched; "
            f"exact on {exact}/{len(seeds)})"
        )
        rows.append(
            [
                label,
                f"{first}-{last}",
                f"{median:.3f}, {statistics.mean(ratios):.3f}",
                f"{100 * (1 - median):.1f} %",
                f"{statistics.median(values):.2f}",
                f"{cpu[name]:.1f}",
            ]
        )
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m launch_scripts.bench.push_reference", description=__doc__
    )
    add_instance_arguments(parser)
    parser.add_argument(
        "--nodes", type=int, default=10_000, help="node limit of the offline search (default 10000)"
    )
    parser.add_argument(
        "--evaluations",
        type=int,
        default=20_000,
        help="plans the local search after the branch and bound decodes (default 20000; 0: none)",
    )
    parser.add_argument(
        "--markets",
        nargs="+",
        choices=[n for n in MARKETS if not n.startswith("single-only")],
        default=["team bids (default)"],
        metavar="MARKET",
        help="team markets to run (default: the default team market); the reference starts below the best",
    )
    parser.add_argument(
        "--per-seed", action="store_true", help="print each seed's makespans and plan differences"
    )
    add_markdown_argument(parser)
    args = parser.parse_args(argv)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    if args.nodes < 0 or args.evaluations < 0:
        parser.error(f"--nodes and --evaluations must be >= 0 (got {args.nodes}, {args.evaluations})")
    rows = measure(seeds, args.robots, args.tasks, args.markets, args.nodes, args.per_seed, args.evaluations)
    title = f"push-heavy {args.robots}x{args.tasks}: markets and the offline reference"
    print_tables(HEADERS, rows, title, markdown=args.markdown)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
