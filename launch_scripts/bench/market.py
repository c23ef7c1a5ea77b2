"""Benchmark of the market's allocations and cost: ``python -m launch_scripts.bench.market``.

Prints one table; every number in it is measured in the same run on the same instances.  For each
size (robots x tasks, a task mix) and seed, a scenario is generated
(:func:`launch_scripts.scenario.generate.generate_scenario`: a 20-40 m world with random obstacles;
with ``--family``, one of the held-out world families of :mod:`launch_scripts.bench.world_families`,
one row per family and size) and

- the market runs in the simulator (``meetmarket simulate``: sequential clearing, team bids on,
  objective ``makespan``); its makespan is divided by the reference's;
- on the same instance, the market with objective ``total-time``, against the reference's total
  time (only where the reference is the exact optimum of that objective);
- the single-robot-only market (team bids off, the Open-RMF way) as the baseline, where the
  instance has tasks a pair can bid for (on visit-only instances no robot ever invites a partner,
  so the two markets are the same run);
- with ``--before``, the market as it was before its team-ordering and insertion options
  (:data:`BEFORE`: plain SSI order, new work never before a meeting, team tasks only appended),
  on the same instance in the same run; with ``--before-what team-trades`` that column is
  instead the market with team trades on (:data:`TEAM_TRADES`), against the default without,
  and with ``--before-what recreate`` the market without recreations (:data:`NO_RECREATE`), against
  the default with them; with ``--before-what detours`` the market whose recreations make no
  detours around their best plan (:data:`NO_DETOURS`); with ``--before-what exchanges`` the
  market whose recreations replay no exchanges of their best plan (:data:`NO_EXCHANGES`); with
  ``--before-what kicks`` the market whose recreations make no kicks once their exchanges
  converge (:data:`NO_KICKS`, ``recreate_kicks`` 0; 24 by default);
  with ``--before-what line-shifts``, the market without line shifts (:data:`NO_LINE_SHIFTS`);
  with ``--before-what swaps``, the market without swaps after a stall
  (:data:`NO_STALLED_SWAPS`: above ``swap_limit`` tradable tasks, single moves only);
- the reference: the exact optimum (:func:`launch_scripts.evaluation.offline.exhaustive_optimum`) on the
  tiny sizes; OR-Tools' min-max routing (:mod:`launch_scripts.evaluation.ortools_reference`, guided local
  search for ``--ortools-seconds``) on visit-only sizes, the better of two searches: one from its own
  first solution ("cold"), one started from the market's plan ("warm", so the reference is never
  worse than the market and the ratio says how much the offline tool still improves on the
  market's answer); the ``cold / ref`` column shows how far the cold search alone got, which on
  a loaded machine or a large instance can be far behind the market; on larger mixed sizes, where no offline
  solver knows two-robot tasks, the greedy nearest-robot plan
  (:func:`launch_scripts.evaluation.offline.greedy_nearest`), marked as such.

Columns: ratios (median and worst over seeds); ``sim s``: wall seconds of the market's
``simulate`` call (median; the machine is shared, so wall times are noisy; the CPU seconds of
the same call, in brackets, move much less with the load); messages per task
(every delivered message / tasks); trades made (from the results' ``trades`` if the market reports
them, else 0).  Each market run happens in its own process under ``--budget`` seconds, so a size
too slow for the current code is cut off and noted instead of hanging the benchmark.
Nothing here asserts; it measures and prints.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from launch_scripts.bench.arguments import add_seed_arguments
from launch_scripts.bench.tables import add_markdown_argument, markdown_table, print_table
from launch_scripts.bench.world_families import FAMILIES


@dataclass(frozen=True)
class Size:
    """One benchmark size: ``robots`` x ``tasks`` of a task ``mix`` in a world of ``obstacles``."""

    robots: int
    tasks: int
    mix: str  # "mixed" or "visit"
    obstacles: int
    reference: str  # "optimum", "ortools" or "greedy"
    family: str = ""
    """A held-out world family of :mod:`launch_scripts.bench.world_families`; ``""`` is the
    benchmark's own generator."""

    @property
    def label(self) -> str:
        label = f"{self.robots}x{self.tasks} {'visit-only' if self.mix == 'visit' else self.mix}"
        return f"{label}, {self.family}" if self.family else label


# Obstacle counts give worlds of about 20 m (13 obstacles) to 40 m (53) a side.
SIZES: dict[str, Size] = {
    "3x5-mixed": Size(3, 5, "mixed", 13, "optimum"),
    "3x8-visit": Size(3, 8, "visit", 13, "optimum"),
    "10x40-mixed": Size(10, 40, "mixed", 20, "greedy"),
    "10x100-visit": Size(10, 100, "visit", 30, "ortools"),
    "20x200-visit": Size(20, 200, "visit", 40, "ortools"),
    "50x500-visit": Size(50, 500, "visit", 53, "ortools"),
}
QUICK_SIZES: dict[str, Size] = {
    "2x3-mixed": Size(2, 3, "mixed", 3, "optimum"),
    "2x4-visit": Size(2, 4, "visit", 3, "ortools"),
}


BEFORE: dict[str, Any] = {
    "team_first": False,
    "meetings_last": False,
    "insert_before_meetings": False,
    "pair_slots": 1,
}
"""The market options that give the allocation of the market before team ordering and insertion."""

TEAM_TRADES: dict[str, Any] = {"team_trading": True}
"""The market with team trades (held team tasks re-auctioned; an option, off by default)."""

NO_RECREATE: dict[str, Any] = {"recreate": False}
"""The market without recreations of held tasks (compound moves; on by default where at most
``recreate_limit`` tasks are held)."""

NO_DETOURS: dict[str, Any] = {"recreate_detours": 0}
"""The market whose recreations make no detours around their best plan (``recreate_detours``)."""

NO_EXCHANGES: dict[str, Any] = {"recreate_exchanges": 0}
"""The market whose recreations replay no exchanges of their best plan (``recreate_exchanges``)."""

NO_KICKS: dict[str, Any] = {"recreate_kicks": 0}
"""The market whose recreations make no kicks once their exchanges converge (``recreate_kicks``
0; 24 by default since a withdrawn push is offered again from where its box was left)."""


NO_LARGE_RUINS: dict[str, Any] = {"string_ruin_idle": 0.0}
"""The market without string ruins above ``string_ruin_limit`` held tasks (``string_ruin_idle = 0``)."""

NO_LINE_SHIFTS: dict[str, Any] = {"line_shifts": 0}
"""The market without line shifts (:mod:`auctioneer.line_shifts`; ``line_shifts = 0``)."""

NO_STALLED_SWAPS: dict[str, Any] = {"swaps_after_stall": False}
"""The market before swaps after a stall: above ``swap_limit`` tradable tasks, single moves only."""

BASELINES: dict[str, dict[str, Any]] = {
    "ordering": BEFORE,
    "team-trades": TEAM_TRADES,
    "recreate": NO_RECREATE,
    "detours": NO_DETOURS,
    "exchanges": NO_EXCHANGES,
    "kicks": NO_KICKS,
    "large-ruins": NO_LARGE_RUINS,
    "line-shifts": NO_LINE_SHIFTS,
    "swaps": NO_STALLED_SWAPS,
}
"""What ``--before`` compares with (``--before-what``)."""


@dataclass(frozen=True)
class MarketRun:
    """One simulated market run (times in seconds)."""

    makespan: float
    total_time: float
    wall: float
    cpu: float
    messages: int
    trades: int
    done: int
    tasks: int
    routes: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """Robot id -> the single-robot tasks it did, in the order it started them."""


@dataclass
class Outcome:
    """Everything measured on one instance; ``None`` where not measured, with ``notes``."""

    market: MarketRun | None = None
    market_total: MarketRun | None = None
    single: MarketRun | None = None
    before: MarketRun | None = None
    ref_makespan: float | None = None
    ref_total: float | None = None
    ref_wall: float | None = None
    ref_name: str = ""
    ref_cold: float | None = None
    """OR-Tools' makespan from its own first solution (``ref_makespan`` is the better of it and
    the search warm-started from the market's plan)."""
    notes: list[str] = field(default_factory=list)


def make_scenario(size: Size, seed: int, **market: Any) -> Any:
    if size.family:
        from launch_scripts.bench.world_families import family_scenario

        return family_scenario(
            size.family, seed, size.robots, size.tasks, mix=size.mix, obstacles=size.obstacles, **market
        )
    from launch_scripts.scenario.generate import generate_scenario

    return generate_scenario(
        seed,
        size.robots,
        size.tasks,
        visit_only=size.mix == "visit",
        obstacles=size.obstacles,
        **market,
    )


def run_market(
    size: Size, seed: int, objective: str, team_bids: bool, options: dict[str, Any] | None = None
) -> MarketRun:
    """Simulate the market on the instance (wall and CPU time cover ``simulate`` only), with
    market ``options`` on top of the generated scenario's."""
    from auctioneer.lifecycle import TaskState
    from launch_scripts.drive.sim import simulate

    scenario = make_scenario(size, seed, objective=objective, team_bids=team_bids)
    if options:
        scenario = scenario.with_market(**options)
    clock, cpu = time.perf_counter(), time.process_time()
    outcome = simulate(scenario)
    wall, cpu = time.perf_counter() - clock, time.process_time() - cpu
    results = outcome.document
    done = sum(1 for t in results.tasks if t.status is TaskState.DONE)
    routes: dict[str, list[str]] = {}
    singles = (t for t in results.tasks if len(t.team) == 1 and t.start_time is not None)
    for task in sorted(singles, key=lambda t: (t.start_time, t.id)):
        routes.setdefault(task.team[0], []).append(task.id)
    return MarketRun(
        makespan=results.makespan,
        total_time=results.total_time,
        wall=wall,
        cpu=cpu,
        messages=outcome.stats.messages,
        trades=len(results.trades),
        done=done,
        tasks=len(results.tasks),
        routes={robot: tuple(order) for robot, order in routes.items()},
    )


def _market_child(
    size: Size, seed: int, objective: str, team_bids: bool, options: dict[str, Any] | None, conn: Any
) -> None:
    try:
        conn.send(("done", run_market(size, seed, objective, team_bids, options)))
    except Exception as exc:  # reported in the table, not raised in a child nobody watches
        conn.send(("error", f"{type(exc).__name__}: {exc}"))


def market_within(
    size: Size,
    seed: int,
    objective: str,
    team_bids: bool,
    budget: float | None,
    options: dict[str, Any] | None = None,
) -> tuple[MarketRun | None, str]:
    """:func:`run_market` in a child process under ``budget`` s (in this process if ``None``)."""
    if budget is None:
        return run_market(size, seed, objective, team_bids, options), ""
    from launch_scripts.bench.child import stream_child

    got: list[MarketRun] = []

    def on_message(msg: tuple[Any, ...]) -> bool:
        got.append(msg[1])
        return False

    note = stream_child(
        _market_child,
        (size, seed, objective, team_bids, options),
        budget,
        on_message,
        lambda: f"market ({objective}{'' if team_bids else ', single-only'}) over {budget:g} s",
    )
    return (got[0] if got else None), note or ""


def run_reference(size: Size, seed: int, ortools_seconds: float) -> tuple[float, float, float, str]:
    """(makespan, total time or nan, wall s, name) of the size's reference plan."""
    scenario = make_scenario(size, seed)
    clock = time.perf_counter()
    if size.reference == "ortools":
        from launch_scripts.evaluation.ortools_reference import plan_visits

        plan = plan_visits(scenario, time_limit=ortools_seconds)
        return plan.makespan, math.nan, time.perf_counter() - clock, "OR-Tools"
    from launch_scripts.evaluation.offline import exhaustive_optimum, greedy_nearest

    if size.reference == "greedy":
        greedy = greedy_nearest(scenario, "makespan")
        return greedy.makespan, math.nan, time.perf_counter() - clock, "greedy"
    best = exhaustive_optimum(scenario, "makespan")
    best_total = exhaustive_optimum(scenario, "total-time")
    name = "optimum" if best.exact and best_total.exact else "optimum (node limit hit)"
    return best.makespan, best_total.total_time, time.perf_counter() - clock, name


def warm_reference(size: Size, seed: int, ortools_seconds: float, market: MarketRun) -> tuple[float, float]:
    """(makespan, wall s) of OR-Tools' search started from the market's plan on the instance."""
    from launch_scripts.evaluation.ortools_reference import plan_visits

    clock = time.perf_counter()
    plan = plan_visits(make_scenario(size, seed), time_limit=ortools_seconds, start_from=market.routes)
    return plan.makespan, time.perf_counter() - clock


def ortools_available() -> bool:
    try:
        import ortools.constraint_solver.pywrapcp  # noqa: F401
    except ImportError:
        return False
    return True


def measure(
    size: Size,
    seed: int,
    *,
    ortools_seconds: float,
    budget: float | None,
    have_ortools: bool,
    before: bool = False,
    before_options: dict[str, Any] | None = None,
) -> Outcome:
    out = Outcome()
    if size.reference == "ortools" and not have_ortools:
        out.notes.append("ortools not installed (pip install '.[bench]'): no reference")
    else:
        try:
            ms, tt, wall, name = run_reference(size, seed, ortools_seconds)
            out.ref_makespan, out.ref_wall, out.ref_name = ms, wall, name
            out.ref_total = None if math.isnan(tt) else tt
        except Exception as exc:
            out.notes.append(f"reference failed: {type(exc).__name__}: {exc}")
    out.market, note = market_within(size, seed, "makespan", True, budget)
    if note:
        out.notes.append(note)
    if out.ref_total is not None:
        out.market_total, note = market_within(size, seed, "total-time", True, budget)
        if note:
            out.notes.append(note)
    if out.ref_name == "OR-Tools" and out.market is not None and out.market.done == out.market.tasks:
        try:
            warm, wall = warm_reference(size, seed, ortools_seconds, out.market)
            out.ref_cold = out.ref_makespan
            out.ref_makespan = min(warm, out.ref_makespan or math.inf)
            out.ref_wall = (out.ref_wall or 0.0) + wall
        except Exception as exc:
            out.notes.append(f"warm-started reference failed: {type(exc).__name__}: {exc}")
    if size.mix != "visit":
        out.single, note = market_within(size, seed, "makespan", False, budget)
        if note:
            out.notes.append(note)
    if before:
        out.before, note = market_within(size, seed, "makespan", True, budget, before_options or BEFORE)
        if note:
            out.notes.append(note)
    return out


# ----------------------------------------------------------------------------- table

HEADERS = (
    "size",
    "reference",
    "seeds",
    "makespan / ref (median, worst)",
    "total time / ref (median, worst)",
    "single-only makespan / ref",
    "before / ref",
    "cold / ref",
    "done",
    "sim s (CPU s)",
    "msgs / task",
    "trades",
    "ref s",
)


def _ratios(values: Sequence[tuple[float | None, float | None]]) -> list[float]:
    return [a / b for a, b in values if a is not None and b is not None and b > 0.0]


def _fmt_ratios(ratios: list[float]) -> str:
    if not ratios:
        return "-"
    return f"{statistics.median(ratios):.3f}x, {max(ratios):.3f}x"


def _median(values: Sequence[float], fmt: str) -> str:
    return format(statistics.median(values), fmt) if values else "-"


def _before_cpu(outcomes: Sequence[Outcome]) -> str:
    """The before runs' median CPU s of ``simulate``, to set against the market's."""
    cpus = [o.before.cpu for o in outcomes if o.before is not None]
    return f" ({_median(cpus, '.2f')} CPU s)" if cpus else ""


def table_row(size: Size, outcomes: Sequence[Outcome]) -> list[str]:
    markets = [o.market for o in outcomes if o.market is not None]
    makespan = _ratios([(o.market.makespan if o.market else None, o.ref_makespan) for o in outcomes])
    total = _ratios([(o.market_total.total_time if o.market_total else None, o.ref_total) for o in outcomes])
    single = _ratios([(o.single.makespan if o.single else None, o.ref_makespan) for o in outcomes])
    before = _ratios([(o.before.makespan if o.before else None, o.ref_makespan) for o in outcomes])
    if size.mix == "visit":
        single_text = "= market (no pair tasks)"
    else:
        single_done = [o.single for o in outcomes if o.single is not None]
        incomplete = sum(1 for s in single_done if s.done < s.tasks)
        single_text = _fmt_ratios(single)
        if incomplete:
            single_text += f" ({incomplete} incomplete)"
    done = f"{sum(m.done for m in markets)}/{sum(m.tasks for m in markets)}" if markets else "-"
    names = sorted({o.ref_name for o in outcomes if o.ref_name}) or ["-"]
    return [
        size.label,
        ", ".join(names),
        str(len(outcomes)),
        _fmt_ratios(makespan),
        _fmt_ratios(total),
        single_text,
        _fmt_ratios(before) + _before_cpu(outcomes),
        _fmt_ratios(_ratios([(o.ref_cold, o.ref_makespan) for o in outcomes])),
        done,
        f"{_median([m.wall for m in markets], '.2f')} ({_median([m.cpu for m in markets], '.2f')})",
        _median([m.messages / m.tasks for m in markets], ".1f"),
        str(sum(m.trades for m in markets)) if markets else "-",
        _median([o.ref_wall for o in outcomes if o.ref_wall is not None], ".1f"),
    ]


def _size_arg(text: str) -> str:
    if text not in SIZES and text not in QUICK_SIZES:
        raise argparse.ArgumentTypeError(
            f"unknown size {text!r}; choose from {', '.join([*SIZES, *QUICK_SIZES])}"
        )
    return text


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m launch_scripts.bench.market", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "--sizes",
        nargs="+",
        type=_size_arg,
        metavar="SIZE",
        help=f"sizes to run (default: all of {', '.join(SIZES)})",
    )
    add_seed_arguments(parser, seeds=3, note=": held-out instances start past the tuned ones")
    parser.add_argument(
        "--large-seeds",
        type=int,
        default=1,
        metavar="N",
        help="instances for sizes of more than 200 tasks (default 1)",
    )
    parser.add_argument(
        "--ortools-seconds",
        type=float,
        default=30.0,
        help="OR-Tools' guided local search time limit per instance (default 30)",
    )
    parser.add_argument(
        "--budget",
        type=float,
        default=1800.0,
        help="wall seconds one market run may take before it is cut off (default 1800)",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="a smoke run: tiny sizes, one seed, 1 s of OR-Tools, everything in this process",
    )
    parser.add_argument(
        "--before",
        action="store_true",
        help="also run the market without team ordering and insertion (BEFORE), same instances",
    )
    parser.add_argument(
        "--before-what",
        choices=sorted(BASELINES),
        default="ordering",
        help="what --before runs: the market before team ordering and insertion (default), "
        "the market with team trades on (team-trades), without recreations (recreate), with recreations "
        "but no detours (detours), no exchanges (exchanges) or with kicks (kicks), "
        "without string ruins above their size limit (large-ruins), without line shifts (line-shifts), "
        "or without swaps after a stall (swaps)",
    )
    parser.add_argument(
        "--family",
        nargs="+",
        choices=list(FAMILIES),
        metavar="FAMILY",
        help="held-out world families to run every size in, one row each "
        f"(launch_scripts/bench/world_families.py: {', '.join(FAMILIES)}); "
        "default: the benchmark's own generator",
    )
    add_markdown_argument(parser)
    args = parser.parse_args(argv)
    if args.first_seed < 0:
        parser.error(f"--first-seed must be >= 0, got {args.first_seed}")
    if args.seeds < 1 or args.large_seeds < 1:
        parser.error(f"--seeds and --large-seeds must be >= 1, got {args.seeds}, {args.large_seeds}")
    if not (args.ortools_seconds > 0 and math.isfinite(args.ortools_seconds)):
        parser.error(f"--ortools-seconds must be a positive number, got {args.ortools_seconds}")
    if not (args.budget > 0):
        parser.error(f"--budget must be > 0 s, got {args.budget}")
    every = {**SIZES, **QUICK_SIZES}
    if args.quick:
        names = args.sizes or list(QUICK_SIZES)
        seeds, large_seeds, ortools_seconds, budget = 1, 1, 1.0, None
    else:
        names = args.sizes or list(SIZES)
        seeds, large_seeds = args.seeds, args.large_seeds
        ortools_seconds, budget = args.ortools_seconds, args.budget
    have_ortools = ortools_available()
    rows: list[list[str]] = []
    notes: list[str] = []
    families = args.family or [""]
    for name, family in [(n, f) for n in names for f in families]:
        size = dataclasses.replace(every[name], family=family)
        count = large_seeds if size.tasks > 200 else seeds
        outcomes = []
        for seed in range(args.first_seed, args.first_seed + count):
            print(f"{size.label}, seed {seed} ...", file=sys.stderr, flush=True)
            outcome = measure(
                size,
                seed,
                ortools_seconds=ortools_seconds,
                budget=budget,
                have_ortools=have_ortools,
                before=args.before,
                before_options=BASELINES[args.before_what],
            )
            notes += [f"{size.label} seed {seed}: {n}" for n in outcome.notes]
            outcomes.append(outcome)
        rows.append(table_row(size, outcomes))
    print_table(
        HEADERS,
        rows,
        "Market (simulate, sequential clearing, team bids) against the reference, same instances, "
        f"same run; OR-Tools {ortools_seconds:g} s; wall times on a shared machine are noisy",
        left=(0, 1),
        width=200,
        title_justify="left",
    )
    for note in notes:
        print(f"note: {note}")
    if args.markdown:
        print(markdown_table(HEADERS, rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
