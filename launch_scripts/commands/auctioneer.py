"""``meetmarket auctioneer --scenario F``: run the auctioneer of a live swarm in this process.

It waits for every robot of the scenario to show its liveliness token (``--wait-robots``), fixes
the market clock, runs the market over zenoh until every task is done, failed or cancelled, and
writes the results JSON (``--out``, the same format as ``meetmarket simulate``, plus a ``live``
section) or prints it on stdout.  Logs are JSON lines on stderr.

It needs credentials (``--keys DIR`` from ``meetmarket keys``: it then connects to the hub those
keys name, as the ``auctioneer`` identity, a client of that hub), or ``--insecure``: then, alone on
a machine, it listens on ``tcp/127.0.0.1:7447`` so robots started with ``meetmarket agent
--insecure --id r1 --scenario F`` find it; across machines run ``meetmarket hub --insecure --listen
tcp/0.0.0.0:PORT`` and give every piece ``--connect tcp/HUB:PORT`` (they become clients of the
hub).  While robots are missing it logs ``robots_not_heard`` with what to check.  Every frame it
receives passes :class:`protocol.authority.Gate` first.

With ``--state FILE`` it keeps a durable ledger of the market (:mod:`launch_scripts.drive.ledger`,
SQLite in WAL mode), written before anything the market decides is sent.  Started again on the
same file (after ``kill -9``, say) it resumes the same run: the same clock, auction and message
ids continuing, the robots re-synced, and the results cover the whole run.  It refuses to start
(exit 4) while another auctioneer is live on the swarm or holds the ledger, and stands down
(exit 4) when it hears an auctioneer life that outranks its own.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
"""Where a stand-alone auctioneer listens and a stand-alone robot connects."""
DEFAULT_TIME_SCALE = 10.0
"""Market seconds per wall second (robots move ten times faster than real time)."""


def add_clock_arguments(parser: argparse.ArgumentParser) -> None:
    """``--free-clock`` and ``--hold-limit`` (``auctioneer`` and ``run``)."""
    from launch_scripts.runtime.clock_hold import DEFAULT_LIMIT as DEFAULT_HOLD_LIMIT

    parser.add_argument(
        "--free-clock",
        action="store_true",
        help="let the market clock run while the market deliberates (default: it stands still "
        "from a call for bids until its awards are acknowledged, so bidding takes no market "
        "time, as in `meetmarket simulate`; bids close at the bid window)",
    )
    parser.add_argument(
        "--hold-limit",
        type=float,
        default=DEFAULT_HOLD_LIMIT,
        metavar="S",
        help=f"wall seconds a round may hold the clock without a message from any robot "
        f"(default {DEFAULT_HOLD_LIMIT:g}; 12 times that in all); a round still waiting then "
        "lets it run and clears with the bids it has",
    )


def check_clock_arguments(args: argparse.Namespace) -> str | None:
    """Why the clock flags are unusable, or ``None``."""
    from launch_scripts.runtime.flag_ranges import seconds_problem

    return seconds_problem("--hold-limit", args.hold_limit)


def add_common_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags shared by ``auctioneer`` and ``agent``: the scenario, the swarm, logging."""
    parser.add_argument(
        "--scenario",
        required=True,
        metavar="FILE",
        help="the scenario TOML file (or the name of a bundled one)",
    )
    parser.add_argument(
        "--robots",
        type=int,
        default=None,
        metavar="N",
        help="use N robots: the scenario's first N, or more generated at free positions "
        "(every process of the swarm must be given the same N)",
    )
    parser.add_argument("--swarm", default=None, metavar="ID", help="swarm id (default: the scenario's name)")
    parser.add_argument("--log-level", default="info", choices=("debug", "info", "warning"))
    parser.add_argument("--parent-pid", type=int, default=None, help=argparse.SUPPRESS)
    from launch_scripts.runtime.security import add_security_arguments

    add_security_arguments(parser)
    add_faults_argument(parser)


def add_faults_argument(parser: argparse.ArgumentParser) -> None:
    """``--faults SPEC`` (``simulate``, ``run``, ``auctioneer``, ``agent``)."""
    parser.add_argument(
        "--faults",
        metavar="SPEC",
        default=None,
        help="drop, duplicate and delay a seeded fraction of the frames this sends, e.g. "
        "drop=0.1,duplicate=0.1,delay=0.05:200ms,seed=7 (delays in ms or s: market s in the "
        "simulator, wall s live); the market then confirms and re-sends every frame whose loss "
        "matters (receipted delivery: give every piece of a swarm the option)",
    )


def faults_from_args(args: argparse.Namespace) -> Any:
    """The :class:`~launch_scripts.drive.faults.FaultPlan` of ``--faults``, or ``None``; a
    ``ValueError`` naming the option and its value if it is not one."""
    from launch_scripts.drive.faults import FaultSpecError, parse_faults

    if getattr(args, "faults", None) is None:
        return None
    try:
        return parse_faults(args.faults)
    except FaultSpecError as error:
        raise ValueError(f"--faults {args.faults!r}: {error}") from None


def make_gate(scenario: Any, me: str, swarm: str) -> Any:
    """The :class:`~protocol.authority.Gate` of identity ``me``: the scenario's robots are the
    roster, ``[market] open_joining`` lets others in."""
    from protocol.authority import Gate, limits_for

    return Gate(
        swarm,
        me,
        roster=scenario.robot_ids,
        open_joining=scenario.market.open_joining,
        limits=limits_for(len(scenario.tasks)),
    )


def secure(args: argparse.Namespace, identity: str, swarm: str) -> tuple[Any, bool]:
    """Apply ``--keys``/``--insecure`` (see :mod:`launch_scripts.runtime.security`) and build
    the zenoh config: the config and whether it is insecure (the caller warns with
    :func:`warn_insecure` once every flag is checked, so a bad one is the only line printed).
    Raises ``CredentialsError`` or ``ZenohConfigError``."""
    from launch_scripts.runtime.security import apply_credentials
    from launch_scripts.runtime.zenoh_config import config_from_args

    insecure = apply_credentials(args, identity, swarm) is None
    return config_from_args(args), insecure


def warn_insecure(command: str) -> None:
    """The one warning line of a piece started with ``--insecure``."""
    from launch_scripts.runtime.security import INSECURE_WARNING

    print(f"meetmarket {command}: {INSECURE_WARNING}", file=sys.stderr, flush=True)


def configure(parser: argparse.ArgumentParser) -> None:
    from launch_scripts.runtime.zenoh_config import add_zenoh_arguments

    add_common_arguments(parser)
    parser.add_argument(
        "--time-scale",
        type=float,
        default=DEFAULT_TIME_SCALE,
        metavar="X",
        help=f"market seconds per wall second (default {DEFAULT_TIME_SCALE:g}); the robots "
        "learn it from the auctioneer",
    )
    parser.add_argument("--out", metavar="FILE", help="write the results JSON here (else stdout)")
    parser.add_argument(
        "--state",
        metavar="FILE",
        help="keep the market's durable ledger in FILE (SQLite); if FILE holds a run, resume it",
    )
    parser.add_argument(
        "--state-sync",
        choices=("normal", "full"),
        default="normal",
        help="normal: the ledger survives this process dying (kill -9); full: also the machine "
        "(power cut), for an fsync per commit (default normal)",
    )
    parser.add_argument(
        "--wait-robots",
        type=float,
        default=60.0,
        metavar="S",
        help="seconds to wait for every robot's liveliness token before starting (default 60)",
    )
    add_clock_arguments(parser)
    add_zenoh_arguments(parser, default_listen=[DEFAULT_ENDPOINT])


def load_live_scenario(args: argparse.Namespace) -> Any:
    """The scenario named by ``--scenario`` with ``--robots`` applied (errors: ScenarioError)."""
    from launch_scripts.scenario.robot_count import scenario_with_robot_count
    from launch_scripts.scenario.schema import load_scenario, resolve_scenario_path

    scenario = load_scenario(resolve_scenario_path(args.scenario))
    if args.robots is not None:
        scenario = scenario_with_robot_count(scenario, args.robots)
    return scenario


def _fail(message: str, code: int = 2) -> int:
    print(f"meetmarket auctioneer: error: {message}", file=sys.stderr)
    return code


def run(args: argparse.Namespace) -> int:
    from launch_scripts.commands.outputs import output_problem
    from launch_scripts.runtime.credentials import CredentialsError
    from launch_scripts.runtime.flag_ranges import seconds_problem, time_scale_problem
    from launch_scripts.runtime.live import configure_logging, run_auctioneer_node
    from launch_scripts.runtime.zenoh_config import ZenohConfigError
    from launch_scripts.scenario.schema import ScenarioError

    problem = time_scale_problem("--time-scale", args.time_scale) or seconds_problem(
        "--wait-robots", args.wait_robots, zero=True
    )
    if problem is not None:
        return _fail(problem)
    problem = check_clock_arguments(args)
    if problem is not None:
        return _fail(problem)
    try:
        faults = faults_from_args(args)
    except ValueError as error:
        return _fail(str(error))
    try:
        scenario = load_live_scenario(args)
    except ScenarioError as error:
        return _fail(str(error))
    except ValueError as error:  # --robots out of range
        return _fail(str(error))
    problem = None if args.out is None else output_problem("--out", args.out)
    if problem is None and args.state is not None:  # a directory, or under a file
        problem = output_problem("--state", args.state)
    if problem is not None:  # found now, not after the whole market
        return _fail(problem)
    from launch_scripts.commands.titles import set_process_title

    swarm = args.swarm or scenario.name
    set_process_title("auctioneer", swarm=swarm)
    try:
        config, insecure = secure(args, "auctioneer", swarm)
    except (ZenohConfigError, CredentialsError) as error:
        return _fail(str(error))

    from launch_scripts.drive.build import build_auctioneer
    from launch_scripts.drive.ledger import Ledger, LedgerBusy, LedgerError, scenario_digest
    from launch_scripts.runtime.live import EXIT_FENCED

    ledger = None
    time_scale = args.time_scale
    if args.state:
        try:
            digest = scenario_digest(scenario.to_toml())
            ledger = Ledger(args.state, swarm=swarm, digest=digest, sync=args.state_sync)
        except LedgerBusy as error:
            return _fail(str(error), EXIT_FENCED)
        except LedgerError as error:
            return _fail(str(error))
        kept = ledger.life().time_scale
        if kept is not None and kept != time_scale:
            print(
                f"meetmarket auctioneer: resuming at the ledger's time scale {kept:g} (not {time_scale:g})",
                file=sys.stderr,
            )
            time_scale = kept
    if insecure:  # every flag and the ledger are good: the warning is not printed above an error
        warn_insecure("auctioneer")
    # Receipted delivery re-sends on market-time timers, which a held clock stops while the
    # market waits for the very frames to re-send: with faults the clock runs free.
    hold = not args.free_clock and faults is None
    machine = build_auctioneer(scenario, swarm=swarm, time_scale=time_scale, hold=hold)
    logger = configure_logging("auctioneer", args.log_level)
    gate = make_gate(scenario, "auctioneer", swarm)
    started = time.time()
    try:
        report = run_auctioneer_node(
            machine,
            swarm=swarm,
            config=config,
            expected_robots=scenario.robot_ids,
            time_scale=time_scale,
            logger=logger,
            finished=lambda: bool(machine.finished),
            wait_robots=args.wait_robots,
            parent_pid=args.parent_pid,
            gate=gate,
            ledger=ledger,
            deliberation=(lambda: machine.deliberation) if hold else None,
            hold_limit=args.hold_limit,
            faults=faults,
        )
    except ZenohConfigError as error:
        return _fail(str(error))
    finally:
        if ledger is not None:
            ledger.close()
    if report.reason == "fenced":
        return _fail("another auctioneer is live on this swarm; this one stands down", EXIT_FENCED)
    if report.reason != "finished":
        return report.exit_code or 1
    from auctioneer.results import results_document
    from launch_scripts.evaluation.results import ResultsError, results_text, write_text_atomically

    live = {
        "swarm": swarm,
        "time_scale": time_scale,
        "bid_window_wall": scenario.market.bid_window,
        "clock": "hold" if hold else "free",
        "wall_seconds": round(time.time() - started, 3),
        "auctioneer": report.stats,
    }
    try:
        document = results_document(
            machine.results(),
            scenario=scenario.name,
            seed=scenario.seed,
            live=live,
            delivery=delivery if isinstance(delivery := report.stats.get("delivery"), dict) else None,
        )
        text = results_text(document)
    except (ResultsError, ValueError) as error:
        return _fail(f"the market produced invalid results: {error}", 1)
    if args.out:
        try:
            write_text_atomically(Path(args.out), text)
        except OSError as error:  # it went away during the run: the results go to stdout instead
            sys.stdout.write(text)
            return _fail(
                f"--out {args.out}: cannot write it ({error.strerror}); the results are on stdout", 1
            )
    else:
        sys.stdout.write(text)
    return 0
