"""``meetmarket run [SCENARIO]``: run a live swarm over zenoh — the main job.

One hub, one auctioneer process and one process per robot on this machine (see
:mod:`launch_scripts.swarm.launcher`), live progress while it runs, then the results table, the run
report (kills, robots lost, tasks re-awarded, message counts, latencies) and, with ``--out``, the
results JSON in the same format as ``meetmarket simulate`` (plus a ``live`` section).

Every run has credentials: a fresh set (``meetmarket keys``) in the run's private folder, unless
``--keys DIR`` names one; the hub listens with TLS on a free loopback port and applies the swarm's
access control.  ``--insecure`` runs without any (plain unix socket, for debugging with plain
zenoh tools), with a warning.

Exit codes (:mod:`launch_scripts.evaluation.results`): 0 every task done or cancelled; 3 the
market finished but some tasks failed (the table, report and ``--out`` are still written); 1 the
run failed (the logs are kept and named); 2 bad input; 130 interrupted (every process is stopped
first).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from launch_scripts.commands.auctioneer import DEFAULT_TIME_SCALE


def configure(parser: argparse.ArgumentParser) -> None:
    from launch_scripts.runtime.zenoh_config import DEFAULT_LEASE_MS
    from launch_scripts.scenario.schema import bundled_scenarios

    parser.add_argument(
        "scenario",
        nargs="?",
        default=None,
        help="a scenario TOML file, or the name of a bundled one "
        f"({', '.join(bundled_scenarios())}); default: warehouse",
    )
    parser.add_argument(
        "--robots",
        type=int,
        default=None,
        metavar="N",
        help="use N robots (the first N, or extra ones at free positions)",
    )
    parser.add_argument("--out", metavar="FILE", help="write the results JSON here")
    parser.add_argument(
        "--time-scale",
        type=float,
        default=DEFAULT_TIME_SCALE,
        metavar="X",
        help=f"market seconds per wall second (default {DEFAULT_TIME_SCALE:g})",
    )
    parser.add_argument(
        "--kill",
        action="append",
        default=[],
        metavar="ROBOT@T",
        help="kill -9 a robot process at market time T seconds, or as soon as it is mid-task "
        "(ROBOT@start: it reported a task started and not yet done); repeatable.  The "
        "scenario's [[robots]] fail_at does the same.  auctioneer@T kills the auctioneer: it is "
        "restarted from its ledger and resumes the run",
    )
    parser.add_argument(
        "--hang",
        action="append",
        default=[],
        metavar="ROBOT@T",
        help="like --kill, but stop the process (SIGSTOP): it keeps its socket open, so only its "
        "zenoh lease (--lease-ms) tells the swarm it is gone; ROBOT@T+W resumes it (SIGCONT) W wall "
        "seconds later: it rejoins under its id, the tasks re-auctioned meanwhile cancelled on it; "
        "auctioneer@T+W stops the auctioneer (a W is required: it must resume)",
    )
    parser.add_argument("--swarm", default=None, metavar="ID", help="swarm id (default: the scenario's name)")
    parser.add_argument(
        "--listen",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="where the hub listens (default: a private unix socket); e.g. tcp/0.0.0.0:7447 "
        "lets robots on other machines join with `meetmarket agent --connect ...`",
    )
    parser.add_argument(
        "--zenoh-config",
        type=Path,
        default=None,
        metavar="FILE",
        help="a zenoh JSON5 config file used by every process",
    )
    parser.add_argument(
        "--lease-ms",
        type=int,
        default=DEFAULT_LEASE_MS,
        metavar="MS",
        help=f"zenoh link lease (default {DEFAULT_LEASE_MS} ms)",
    )
    parser.add_argument(
        "--log-dir",
        type=Path,
        default=None,
        metavar="DIR",
        help="keep every process's log here (default: kept only on failure)",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=None,
        metavar="S",
        help="give up after S wall seconds (default: generous)",
    )
    parser.add_argument(
        "--robot-processes",
        choices=("zygote", "spawn"),
        default="zygote",
        help="zygote (default): one robot host loads the code and scenario once and forks a "
        "process per robot before any zenoh session exists; spawn: a `meetmarket agent` "
        "subprocess per robot (slower start, more memory)",
    )
    parser.add_argument(
        "--keys",
        type=Path,
        default=None,
        metavar="DIR",
        help="use these credentials (`meetmarket keys`; the hub listens where they say), not a fresh set",
    )
    parser.add_argument(
        "--insecure",
        action="store_true",
        help="no credentials: plain links, no access control on the hub (debugging only)",
    )
    from launch_scripts.commands.auctioneer import add_clock_arguments, add_faults_argument

    add_clock_arguments(parser)
    add_faults_argument(parser)
    parser.add_argument("--no-progress", action="store_true", help="no live progress display")
    parser.add_argument("--quiet", action="store_true", help="do not print the results table")


def _fail(message: str, code: int) -> int:
    print(f"meetmarket run: error: {message}", file=sys.stderr)
    return code


def _options(args: argparse.Namespace) -> Any:
    from launch_scripts.runtime.flag_ranges import lease_problem, seconds_problem, time_scale_problem
    from launch_scripts.runtime.zenoh_config import load_config_file
    from launch_scripts.scenario.schema import resolve_scenario_path
    from launch_scripts.swarm.launcher import Kill, SwarmOptions

    if args.robots is not None and args.robots < 1:
        raise ValueError(f"--robots must be at least 1, got {args.robots}")
    for problem in (
        time_scale_problem("--time-scale", args.time_scale),
        lease_problem("--lease-ms", args.lease_ms),
        seconds_problem("--timeout", args.timeout),
    ):
        if problem is not None:
            raise ValueError(problem)
    if args.keys is not None and args.insecure:
        raise ValueError("give either --keys DIR or --insecure, not both")
    if args.zenoh_config is not None and not args.insecure:
        raise ValueError(
            "--zenoh-config applies only with --insecure (credentials make each process's config)"
        )
    if args.keys is not None and args.listen:
        raise ValueError("--listen cannot be combined with --keys: the hub listens where the keys say")
    for endpoint in args.listen or ():
        if not args.insecure and not endpoint.startswith("tls/"):
            raise ValueError(f"--listen {endpoint!r}: with credentials the hub listens on tls/HOST:PORT")
    from launch_scripts.commands.auctioneer import check_clock_arguments

    problem = check_clock_arguments(args)
    if problem is not None:
        raise ValueError(problem)
    if args.zenoh_config is not None:
        load_config_file(args.zenoh_config)  # a bad file is reported here, once
    from launch_scripts.commands.auctioneer import faults_from_args

    faults_from_args(args)  # a bad value is reported here, once; every piece gets the text
    return SwarmOptions(
        scenario_path=resolve_scenario_path(args.scenario),
        robots=args.robots,
        time_scale=args.time_scale,
        swarm=args.swarm,
        kills=tuple(Kill.parse(k) for k in args.kill) + tuple(Kill.parse(k, hang=True) for k in args.hang),
        hub_listen=tuple(args.listen or ()),
        zenoh_config=args.zenoh_config,
        lease_ms=args.lease_ms,
        log_dir=args.log_dir,
        timeout=args.timeout,
        progress=not args.no_progress,
        robot_processes=args.robot_processes,
        keys=args.keys,
        insecure=args.insecure,
        free_clock=args.free_clock,
        hold_limit=args.hold_limit,
        faults=args.faults,
    )


class _Progress:
    """A rich progress bar of finished tasks, with the market clock and robots alive."""

    def __init__(self, console: Any, enabled: bool) -> None:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

        self.console = console
        self.progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[status]}"),
            console=console,
            transient=True,
            disable=not enabled,
        )
        self.task: Any = None

    def __enter__(self) -> _Progress:
        self.progress.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self.progress.__exit__(None, None, None)

    def update(self, watch: Any, scenario: Any) -> None:
        total = len(scenario.tasks)
        if self.task is None:
            self.task = self.progress.add_task("tasks", total=total, status="")
        now = watch.market_now()
        clock = "waiting for robots" if now is None else f"t={now:6.1f} s"
        status = (
            f"{clock}  robots {len(watch.alive)}/{len(scenario.robots)}  "
            f"awards {len(watch.awards)}  messages {sum(watch.messages.values())}"
        )
        self.progress.update(self.task, completed=len(watch.finished), status=status)

    def event(self, text: str) -> None:
        self.console.print(f"[dim]·[/] {text}", highlight=False)


def print_run_report(results: dict[str, Any], console: Any) -> None:
    """The live part of a run: kills, losses, re-awards, messages, latencies."""
    live = results.get("live", {})
    lat = live.get("announce_to_award_s", {})
    median = lat.get("median")
    line = (
        f"live: {len(live.get('robots', []))} robot processes, time scale "
        f"{live.get('time_scale')}, {live.get('wall_seconds')} s wall; "
        f"{live.get('messages_total')} messages ({live.get('messages_per_task')} per task)"
    )
    if median is not None:
        line += (
            f"; announce->award median {median * 1000:.0f} ms, p99 {lat['p99'] * 1000:.0f} ms"
            f" (bid window {live.get('bid_window_wall', 0) * 1000:.0f} ms)"
        )
    console.print(line, highlight=False)
    for robot in live.get("killed", []):
        lost = live.get("lost", {}).get(robot)
        console.print(f"  killed (kill -9): {robot}, lost at t={lost} s", highlight=False)
    for item in live.get("auctioneer_restarts", []):
        console.print(
            f"  auctioneer died at t={item['market_time']} s (exit {item['exit']}): restarted from "
            f"its ledger, resumed the run",
            highlight=False,
        )
    for robot in live.get("hung", []):
        lost = live.get("lost", {}).get(robot)
        console.print(f"  hung (SIGSTOP): {robot}, lost at t={lost} s (lease expired)", highlight=False)
    for item in live.get("reawards", []):
        console.print(
            f"  re-awarded: {item['task']} {'+'.join(item['from'])} -> "
            f"{'+'.join(item['to'])} at t={item['market_time']} s",
            highlight=False,
        )


def run(args: argparse.Namespace) -> int:
    from rich.console import Console

    from launch_scripts.commands.outputs import output_problem, results_kept
    from launch_scripts.evaluation.results import (
        ResultsError,
        exit_code_for,
        print_results_table,
        write_results,
    )
    from launch_scripts.runtime.folders import folder_problem
    from launch_scripts.runtime.security import INSECURE_WARNING
    from launch_scripts.runtime.zenoh_config import ZenohConfigError
    from launch_scripts.scenario.schema import ScenarioError
    from launch_scripts.swarm.launcher import Interrupted, SwarmError, plan_swarm, run_swarm

    try:
        options = _options(args)
    except (ValueError, ZenohConfigError) as error:
        return _fail(str(error), 2)
    problem = None if args.out is None else output_problem("--out", args.out)
    if problem is None and args.log_dir is not None:
        problem = folder_problem("--log-dir", args.log_dir, what="logs")
    if problem is not None:  # found now, not after the whole run: bad input, as any flag's
        return _fail(problem, 2)
    try:  # the scenario, --robots and --kill checked before any warning or process
        plan = plan_swarm(options)
    except (ScenarioError, ValueError) as error:
        return _fail(str(error), 2)
    console = Console()
    err_console = Console(stderr=True)
    if options.insecure:
        print(f"meetmarket run: {INSECURE_WARNING}", file=sys.stderr)
    try:
        with _Progress(err_console, options.progress and err_console.is_terminal) as progress:
            outcome = run_swarm(options, on_update=progress.update, on_event=progress.event, plan=plan)
    except Interrupted:
        return _fail("interrupted; every process was stopped", 130)
    except (SwarmError, ZenohConfigError) as error:
        return _fail(str(error), 1)
    except ValueError as error:  # e.g. --robots cannot be placed
        return _fail(str(error), 2)
    if not args.quiet:
        print_results_table(outcome.results, console)
        print_run_report(outcome.results, console)
    if args.out:
        try:
            write_results(outcome.results, args.out)
        except OSError as error:
            kept = results_kept(error, args.out, outcome.results)
            return _fail(f"cannot write {error.filename}: {error.strerror}{kept}", 2)
        except ResultsError as error:
            return _fail(f"the auctioneer produced invalid results: {error}", 1)
    return exit_code_for(outcome.results)
