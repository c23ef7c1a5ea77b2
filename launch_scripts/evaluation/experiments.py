"""``meetmarket experiment``: the market against baselines and the optimum on generated scenarios.

For each seed a random scenario is generated (:mod:`launch_scripts.scenario.generate`) and solved by

- ``market-seq``: the market in the simulator, sequential clearing (SSI), team bids on;
- ``market-comb``: the same with combinatorial clearing (set-packing MILP per round);
- ``single-only``: the market without team bids, sequential clearing: every robot bids for
  itself alone, the way Open-RMF's dispatcher allocates (tasks that need two robots fail);
- ``greedy``: each task in turn to the nearest robot (or nearest two), see
  :func:`launch_scripts.evaluation.offline.greedy_nearest`;
- ``optimum``: exhaustive search over every assignment of tasks to robots or pairs and every
  order (:func:`launch_scripts.evaluation.offline.exhaustive_optimum`), on instances of <= 4 robots and
  <= 6 tasks.

Each market method runs once per objective (``makespan`` and/or ``total-time``); the optimum is
computed for each objective.  The table gives, per method, how many instances it finished
completely, the median makespan and total time (s) and the median (and worst) ratio to the
optimum over the instances it finished.  Results go to ``--out``: ``experiment.json`` (every
run), ``experiment.png`` (ratios to the optimum, or without one the methods' makespans and total
times per instance, and team bids against single-only; never an empty chart) and the generated
scenarios as TOML, so any instance can be re-run with ``meetmarket simulate``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

OPTIMUM_LIMITS = (4, 6)
"""Largest (robots, tasks) for which the exhaustive optimum is computed."""

MARKET_METHODS = ("market-seq", "market-comb", "single-only")
METHODS = (*MARKET_METHODS, "greedy", "optimum")
OBJECTIVES = ("makespan", "total-time")


@dataclass(frozen=True)
class Run:
    """One method on one instance under one objective (times in seconds)."""

    seed: int
    scenario: str
    objective: str
    method: str
    makespan: float
    total_time: float
    done: int
    tasks: int
    seconds: float
    exact: bool = True

    @property
    def complete(self) -> bool:
        return self.done == self.tasks


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seeds", type=int, default=10, metavar="N", help="instances (default 10)")
    parser.add_argument("--first-seed", type=int, default=0, metavar="S", help="first seed")
    parser.add_argument("--robots", type=int, default=3, metavar="R", help="robots (default 3)")
    parser.add_argument("--tasks", type=int, default=5, metavar="T", help="tasks (default 5)")
    parser.add_argument(
        "--push-heavy",
        action="store_true",
        help="mostly slow box pushes, each movable by one robot (team bids vs single-only)",
    )
    parser.add_argument(
        "--objective",
        choices=(*OBJECTIVES, "both"),
        default="both",
        help="team objective of the runs (default both)",
    )
    parser.add_argument(
        "--no-optimum", action="store_true", help="skip the exhaustive search (large instances)"
    )
    parser.add_argument(
        "--node-limit",
        type=int,
        default=3_000_000,
        help="search nodes before the optimum gives up (it is then marked inexact)",
    )
    parser.add_argument("--out", metavar="DIR", default="experiment-out", help="output folder")


MAX_SEEDS = 1_000_000
"""The most instances one experiment runs (a larger count is a typo, not a plan)."""


def _fail(message: str) -> int:
    print(f"meetmarket experiment: error: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    from launch_scripts.scenario.limits import MAX_ROBOTS, MAX_TASKS

    if not 1 <= args.seeds <= MAX_SEEDS:
        return _fail(f"--seeds must be 1..{MAX_SEEDS}, got {args.seeds}")
    if args.first_seed < 0:
        return _fail(f"--first-seed must be >= 0, got {args.first_seed}")
    if not (1 <= args.robots <= MAX_ROBOTS and 1 <= args.tasks <= MAX_TASKS):
        return _fail(
            f"--robots must be 1..{MAX_ROBOTS} and --tasks 1..{MAX_TASKS} (what a scenario accepts), "
            f"got {args.robots} and {args.tasks}"
        )
    if args.node_limit < 1:
        return _fail(f"--node-limit must be >= 1, got {args.node_limit}")
    objectives = OBJECTIVES if args.objective == "both" else (args.objective,)
    with_optimum = not args.no_optimum
    if with_optimum and (args.robots > OPTIMUM_LIMITS[0] or args.tasks > OPTIMUM_LIMITS[1]):
        print(
            f"note: no exhaustive optimum above {OPTIMUM_LIMITS[0]} robots / "
            f"{OPTIMUM_LIMITS[1]} tasks; comparing the methods only",
            file=sys.stderr,
        )
        with_optimum = False
    out = Path(args.out)
    try:
        (out / "scenarios").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return _fail(f"cannot create {out}: {exc.strerror}")

    from rich.console import Console
    from rich.progress import Progress

    console = Console()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    runs: list[Run] = []
    with Progress(console=Console(stderr=True), transient=True) as progress:
        job = progress.add_task("instances", total=len(seeds))
        for seed in seeds:
            runs.extend(
                run_instance(
                    seed,
                    args.robots,
                    args.tasks,
                    push_heavy=args.push_heavy,
                    objectives=objectives,
                    with_optimum=with_optimum,
                    node_limit=args.node_limit,
                    save_dir=out / "scenarios",
                )
            )
            progress.advance(job)

    title = (
        f"{args.seeds} generated {'push-heavy' if args.push_heavy else 'mixed'} scenarios, "
        f"{args.robots} robots, {args.tasks} tasks (seeds {seeds.start}..{seeds.stop - 1})"
    )
    print_summary(runs, title, console)
    (out / "experiment.json").write_text(
        json.dumps(
            {
                "robots": args.robots,
                "tasks": args.tasks,
                "push_heavy": args.push_heavy,
                "seeds": list(seeds),
                "runs": [asdict(r) for r in runs],
                "summary": summarise(runs),
            },
            indent=2,
        )
        + "\n",
        encoding="utf-8",
    )
    figure = plot_summary(runs, title, out / "experiment.png")
    wrote = (
        f"{out / 'experiment.json'}, {figure} and the scenarios"
        if figure
        else (f"{out / 'experiment.json'} and the scenarios (no figure: no method finished an instance)")
    )
    console.print(f"wrote {wrote}")
    return 0


# ----------------------------------------------------------------------------- one instance


def run_instance(
    seed: int,
    robots: int,
    tasks: int,
    *,
    push_heavy: bool = False,
    objectives: Sequence[str] = OBJECTIVES,
    with_optimum: bool = True,
    node_limit: int = 3_000_000,
    save_dir: Path | None = None,
    methods: Iterable[str] = METHODS,
) -> list[Run]:
    """Every method of ``methods`` on the scenario generated for ``seed``, per objective."""
    from auctioneer.lifecycle import TaskState
    from launch_scripts.drive.sim import simulate
    from launch_scripts.evaluation.offline import TaskTimer, exhaustive_optimum, greedy_nearest
    from launch_scripts.scenario.generate import generate_scenario

    scenario = generate_scenario(seed, robots, tasks, push_heavy=push_heavy)
    if save_dir is not None:
        (save_dir / f"{scenario.name}.toml").write_text(scenario.to_toml(), encoding="utf-8")
    wanted = set(methods)
    timer = TaskTimer(scenario)
    runs: list[Run] = []

    def record(objective: str, method: str, solve: Callable[[], tuple[float, float, int, bool]]) -> None:
        clock = time.perf_counter()
        makespan, total, done, exact = solve()
        runs.append(
            Run(
                seed=seed,
                scenario=scenario.name,
                objective=objective,
                method=method,
                makespan=makespan,
                total_time=total,
                done=done,
                tasks=len(scenario.tasks),
                seconds=time.perf_counter() - clock,
                exact=exact,
            )
        )

    settings = {
        "market-seq": {"clearing": "sequential", "team_bids": True},
        "market-comb": {"clearing": "combinatorial", "team_bids": True},
        "single-only": {"clearing": "sequential", "team_bids": False},
    }
    for objective in objectives:
        for method, market in settings.items():
            if method not in wanted:
                continue

            def market_run(
                market: dict[str, Any] = market, objective: str = objective
            ) -> tuple[float, float, int, bool]:
                result = simulate(scenario.with_market(objective=objective, **market)).document
                done = sum(1 for t in result.tasks if t.status is TaskState.DONE)
                return result.makespan, result.total_time, done, True

            record(objective, method, market_run)
        if "greedy" in wanted:

            def greedy_run(objective: str = objective) -> tuple[float, float, int, bool]:
                plan = greedy_nearest(scenario, objective, timer=timer)  # type: ignore[arg-type]
                return plan.makespan, plan.total_time, len(plan.steps), True

            record(objective, "greedy", greedy_run)
        if with_optimum and "optimum" in wanted:

            def optimum_run(objective: str = objective) -> tuple[float, float, int, bool]:
                plan = exhaustive_optimum(
                    scenario,
                    objective,  # type: ignore[arg-type]
                    timer=timer,
                    node_limit=node_limit,
                )
                return plan.makespan, plan.total_time, len(plan.steps), plan.exact

            record(objective, "optimum", optimum_run)
    return runs


# ----------------------------------------------------------------------------- summaries


def _median(values: Sequence[float]) -> float | None:
    return statistics.median(values) if values else None


def summarise(runs: Sequence[Run]) -> dict[str, Any]:
    """Per objective and method: instances done completely, medians, ratios to the optimum,
    and team bids (``market-seq``) against ``single-only``."""
    summary: dict[str, Any] = {}
    for objective in sorted({r.objective for r in runs}, key=OBJECTIVES.index):
        mine = [r for r in runs if r.objective == objective]
        optimum = {r.seed: r for r in mine if r.method == "optimum" and r.exact and r.complete}
        # The total-time ratio compares with the total-time optimum, the makespan ratio with the
        # makespan optimum, whichever objective the method ran under.
        opt_any = {(r.objective, r.seed): r for r in runs if r.method == "optimum" and r.exact and r.complete}
        per_method: dict[str, Any] = {}
        for method in METHODS:
            these = [r for r in mine if r.method == method]
            if not these:
                continue
            complete = [r for r in these if r.complete]
            mk_ratios = [
                r.makespan / opt.makespan
                for r in complete
                if (opt := opt_any.get(("makespan", r.seed))) and opt.makespan > 0
            ]
            tt_ratios = [
                r.total_time / opt.total_time
                for r in complete
                if (opt := opt_any.get(("total-time", r.seed))) and opt.total_time > 0
            ]
            per_method[method] = {
                "instances": len(these),
                "complete": len(complete),
                "makespan_median": _median([r.makespan for r in complete]),
                "total_time_median": _median([r.total_time for r in complete]),
                "makespan_ratio_median": _median(mk_ratios),
                "makespan_ratio_max": max(mk_ratios, default=None),
                "total_time_ratio_median": _median(tt_ratios),
                "total_time_ratio_max": max(tt_ratios, default=None),
                "seconds_median": _median([r.seconds for r in these]),
            }
        team = {r.seed: r for r in mine if r.method == "market-seq" and r.complete}
        single = {r.seed: r for r in mine if r.method == "single-only" and r.complete}
        both = sorted(team.keys() & single.keys())
        team_vs_single = None
        if both:
            mk = [team[s].makespan / single[s].makespan for s in both if single[s].makespan > 0]
            tt = [team[s].total_time / single[s].total_time for s in both if single[s].total_time]
            team_vs_single = {
                "instances": len(both),
                "makespan_ratio_median": _median(mk),
                "total_time_ratio_median": _median(tt),
                "makespan_reduction_median": None if not mk else 1.0 - statistics.median(mk),
                "makespan_median_team": _median([team[s].makespan for s in both]),
                "makespan_median_single": _median([single[s].makespan for s in both]),
            }
        summary[objective] = {
            "methods": per_method,
            "optimum_exact": len(optimum),
            "team_vs_single": team_vs_single,
        }
    return summary


def _fmt(value: float | None, digits: int = 2, suffix: str = "") -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.{digits}f}{suffix}"


def print_summary(runs: Sequence[Run], title: str, console: Any = None) -> None:
    """The experiment table (rich), one per objective, and the team-bids line."""
    from rich import box
    from rich.console import Console
    from rich.table import Table

    console = console or Console()
    for objective, part in summarise(runs).items():
        table = Table(
            title=f"{title}\nobjective {objective}: medians (s) and ratios to the optimum",
            title_justify="left",
            box=box.SIMPLE_HEAD,
            pad_edge=False,
        )
        table.add_column("method", no_wrap=True)
        table.add_column("done", justify="right")
        table.add_column("makespan", justify="right")
        table.add_column("÷opt", justify="right")
        table.add_column("max", justify="right")
        table.add_column("total", justify="right")
        table.add_column("÷opt", justify="right")
        table.add_column("max", justify="right")
        table.add_column("cpu s", justify="right")
        for method, row in part["methods"].items():
            table.add_row(
                method,
                f"{row['complete']}/{row['instances']}",
                _fmt(row["makespan_median"], 1),
                _fmt(row["makespan_ratio_median"], 3),
                _fmt(row["makespan_ratio_max"], 3),
                _fmt(row["total_time_median"], 1),
                _fmt(row["total_time_ratio_median"], 3),
                _fmt(row["total_time_ratio_max"], 3),
                _fmt(row["seconds_median"], 2),
            )
        console.print(table)
        tvs = part["team_vs_single"]
        if tvs:
            console.print(
                f"  team bids vs single-only (market-seq / single-only, {tvs['instances']} "
                f"instances both finished): makespan x{_fmt(tvs['makespan_ratio_median'], 3)} "
                f"(median; {_fmt(100 * tvs['makespan_reduction_median'], 1)} % lower), "
                f"total time x{_fmt(tvs['total_time_ratio_median'], 3)}",
                highlight=False,
            )
        console.print(
            "  done: instances with every task done; medians and ratios over those; makespan "
            "÷ the min-makespan optimum, total ÷ the min-total optimum",
            highlight=False,
            style="dim",
        )


def plot_summary(runs: Sequence[Run], title: str, path: Path) -> Path | None:
    """Write the experiment figure (:func:`summary_figure`) to ``path``; ``None`` (and no file)
    when no method finished any instance: there would be nothing to draw."""
    import matplotlib.pyplot as plt

    fig = summary_figure(runs, title)
    if fig is None:
        return None
    try:
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)
    return path


def summary_figure(runs: Sequence[Run], title: str) -> Any:
    """The experiment figure as a matplotlib ``Figure``, or ``None`` when it would be empty.

    Per objective: box plots of each method's ratio to the optimum when an optimum was computed;
    otherwise (``--no-optimum``, or no exact optimum) the methods' makespans and total times side
    by side for every instance (grouped bars; a cross at 0 marks a run that did not finish).
    Last, team bids against single-only, when both finished an instance.  Only panels with data
    are drawn.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    objectives = sorted({r.objective for r in runs}, key=OBJECTIVES.index)
    panels: list[tuple[str, Callable[[Any], None]]] = []
    for objective in objectives:
        ratio_panel = _ratio_panel(runs, objective)
        if ratio_panel is not None:
            panels.append(ratio_panel)
            continue
        for metric in ("makespan", "total_time"):
            instance_panel = _instance_panel(runs, objective, metric)
            if instance_panel is not None:
                panels.append(instance_panel)
    team_panel = _team_panel(runs, objectives)
    if team_panel is not None:
        panels.append(team_panel)
    if not panels:
        return None
    columns = min(3, len(panels))
    rows = math.ceil(len(panels) / columns)
    fig, grid = plt.subplots(rows, columns, figsize=(5.2 * columns, 4.4 * rows), squeeze=False)
    axes = [ax for row in grid for ax in row]
    for ax, (panel_title, draw) in zip(axes, panels, strict=False):
        draw(ax)
        ax.set_title(panel_title)
    for ax in axes[len(panels) :]:
        fig.delaxes(ax)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def _metric(objective: str) -> str:
    return "makespan" if objective == "makespan" else "total_time"


def _ratio_panel(runs: Sequence[Run], objective: str) -> tuple[str, Callable[[Any], None]] | None:
    metric = _metric(objective)
    opt = {
        r.seed: getattr(r, metric)
        for r in runs
        if r.method == "optimum" and r.objective == objective and r.exact and r.complete
    }
    labels, data = [], []
    for method in METHODS[:-1]:
        ratios = [
            getattr(r, metric) / opt[r.seed]
            for r in runs
            if r.method == method and r.objective == objective and r.complete and opt.get(r.seed)
        ]
        if ratios:
            labels.append(method)
            data.append(ratios)
    if not data:
        return None

    def draw(ax: Any) -> None:
        ax.boxplot(data, showmeans=True)
        ax.set_xticks(range(1, len(labels) + 1), labels, rotation=20)
        ax.axhline(1.0, color="green", lw=1, ls="--")
        ax.axhline(1.1, color="orange", lw=1, ls=":")

    return f"{metric.replace('_', ' ')} / optimum ({objective})", draw


def _instance_panel(
    runs: Sequence[Run], objective: str, metric: str
) -> tuple[str, Callable[[Any], None]] | None:
    mine = [r for r in runs if r.objective == objective and r.method != "optimum"]
    if not any(r.complete for r in mine):
        return None
    seeds = sorted({r.seed for r in mine})
    methods = [m for m in METHODS if any(r.method == m for r in mine)]
    width = 0.8 / len(methods)

    def draw(ax: Any) -> None:
        for k, method in enumerate(methods):
            offset = (k - (len(methods) - 1) / 2) * width
            done = [r for r in mine if r.method == method and r.complete]
            failed = [r for r in mine if r.method == method and not r.complete]
            ax.bar(
                [seeds.index(r.seed) + offset for r in done],
                [getattr(r, metric) for r in done],
                width=width,
                label=method,
                color=f"C{k}",
            )
            if failed:
                ax.scatter(
                    [seeds.index(r.seed) + offset for r in failed],
                    [0.0] * len(failed),
                    marker="x",
                    color=f"C{k}",
                    label=f"{method}: not finished",
                )
        ax.set_xticks(range(len(seeds)), [f"seed {s}" for s in seeds], rotation=20)
        ax.set_ylabel(f"{metric.replace('_', ' ')} (s)")
        ax.legend(fontsize=7)

    return f"{metric.replace('_', ' ')} per instance ({objective})", draw


def _team_panel(runs: Sequence[Run], objectives: Sequence[str]) -> tuple[str, Callable[[Any], None]] | None:
    labels, data = [], []
    for objective in objectives:
        metric = _metric(objective)
        team = {
            r.seed: getattr(r, metric)
            for r in runs
            if r.method == "market-seq" and r.objective == objective and r.complete
        }
        single = {
            r.seed: getattr(r, metric)
            for r in runs
            if r.method == "single-only" and r.objective == objective and r.complete
        }
        ratios = [team[s] / single[s] for s in sorted(team.keys() & single.keys()) if single[s] > 0]
        if ratios:
            labels.append(objective)
            data.append(ratios)
    if not data:
        return None

    def draw(ax: Any) -> None:
        ax.boxplot(data, showmeans=True)
        ax.set_xticks(range(1, len(labels) + 1), labels)
        ax.axhline(1.0, color="black", lw=1, ls="--")
        ax.axhline(0.75, color="orange", lw=1, ls=":")

    return "team bids / single-only", draw
