"""``meetmarket simulate SCENARIO``: run a scenario in the deterministic simulator.

Prints a results table, and on request writes the results JSON (``--out``), the event log
(``--log``, one JSON object per line) and a picture of the routes (``--plot``).  A bad scenario, or
an output path it cannot write (checked before the run), is one line on stderr and exit code 2.

Exit codes (:mod:`launch_scripts.evaluation.results`): 0 every task done or cancelled; 3 some
tasks failed (the table and files are still written); 1 the simulation could not finish; 2 bad
input.
"""

from __future__ import annotations

import argparse
import sys

from launch_scripts.scenario.schema import (
    ScenarioError,
    bundled_scenarios,
    load_scenario,
    resolve_scenario_path,
)


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "scenario",
        nargs="?",
        help="a scenario TOML file, or the name of a bundled one "
        f"({', '.join(bundled_scenarios())}); default: warehouse",
    )
    parser.add_argument("--out", metavar="FILE", help="write the results JSON here")
    parser.add_argument("--plot", metavar="FILE", help="draw routes and meet points to this PNG")
    parser.add_argument("--log", metavar="FILE", help="write the event log (JSON lines) here")
    parser.add_argument(
        "--clearing", choices=("sequential", "combinatorial", "regret"), help="override [market] clearing"
    )
    parser.add_argument("--objective", choices=("makespan", "total-time"), help="override [market] objective")
    parser.add_argument(
        "--team-bids",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="override [market] team_bids",
    )
    parser.add_argument("--quiet", action="store_true", help="do not print the results table")
    parser.add_argument(
        "--workers",
        type=_workers,
        default="auto",
        metavar="N",
        help="run the robots in N worker processes (the same results and log to the byte); "
        "1: all in this process; auto (default): 2 for a large instance when a CPU is idle, else 1",
    )
    from launch_scripts.commands.auctioneer import add_faults_argument

    add_faults_argument(parser)


def _workers(text: str) -> int | str:
    if text == "auto":
        return text
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"--workers must be an integer >= 1 or auto, got {text!r}")
    return value


def _fail(message: str, code: int) -> int:
    print(f"meetmarket simulate: error: {message}", file=sys.stderr)
    return code


def run(args: argparse.Namespace) -> int:
    from launch_scripts.commands.auctioneer import faults_from_args
    from launch_scripts.commands.outputs import output_problem, results_kept
    from launch_scripts.drive.sim import SimulationError, simulate
    from launch_scripts.evaluation.results import (
        ResultsError,
        exit_code_for,
        print_results_table,
        write_results,
    )

    try:
        faults = faults_from_args(args)
    except ValueError as exc:
        return _fail(str(exc), 2)
    try:
        scenario = load_scenario(resolve_scenario_path(args.scenario))
    except ScenarioError as exc:
        return _fail(str(exc), 2)
    overrides = {
        key: value
        for key, value in (
            ("clearing", args.clearing),
            ("objective", args.objective),
            ("team_bids", args.team_bids),
        )
        if value is not None
    }
    if overrides:
        scenario = scenario.with_market(**overrides)
    for option, path, image in (
        ("--out", args.out, False),
        ("--log", args.log, False),
        ("--plot", args.plot, True),
    ):
        problem = None if path is None else output_problem(option, path, image=image)
        if problem is not None:
            return _fail(problem, 2)

    try:
        outcome = simulate(scenario, faults, workers=args.workers)
    except SimulationError as exc:
        return _fail(f"simulation of {scenario.source} failed: {exc}", 1)

    if not args.quiet:
        from rich.console import Console

        print_results_table(outcome.results, Console())
    try:
        if args.log:
            outcome.write_log(args.log)
        if args.out:
            write_results(outcome.results, args.out)
        if args.plot:
            from launch_scripts.plots.routes import plot_routes

            plot_routes(scenario, outcome.results, args.plot)
    except OSError as exc:
        return _fail(
            f"cannot write {exc.filename}: {exc.strerror}{results_kept(exc, args.out, outcome.results)}", 2
        )
    except ResultsError as exc:
        return _fail(f"the simulator produced invalid results: {exc}", 1)
    if not outcome.finished:
        return _fail(
            f"the run stopped at t={outcome.end_time:.2f} s with tasks still open "
            f"([sim] horizon = {scenario.sim.horizon:g} s, or no event left)",
            1,
        )
    return exit_code_for(outcome.results)
