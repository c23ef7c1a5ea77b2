"""``meetmarket agent --id r1 --scenario F``: run one robot of a live swarm in this process.

The robot holds its liveliness token (``meetmarket/<swarm>/robot/<id>/alive``), waits for the
auctioneer's market clock, bids, executes its awards on the scaled wall clock and reports
progress.  It exits on SIGINT/SIGTERM, or when the auctioneer closes the market (``--stay`` keeps
it running for the next one).  When the auctioneer vanishes without closing the market (it
crashed) the robot goes on with its committed work and waits ``--patience`` seconds for it to come
back (restarted from its ledger) before it gives up (exit 1).  Logs are JSON lines on stderr.

With ``--keys DIR`` it speaks as identity ``--id`` through the hub those keys name (a client of
that hub); with ``--insecure`` and alone on a machine it connects to ``tcp/127.0.0.1:7447`` (where
an insecure ``meetmarket auctioneer`` listens); give ``--connect tcp/HOST:PORT`` to join a swarm
elsewhere (a client of that hub).  While no clock has come it logs ``no_clock_yet`` with what to
check.  Every frame it receives passes :class:`protocol.authority.Gate` first.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Callable
from typing import Any


def configure(parser: argparse.ArgumentParser) -> None:
    from launch_scripts.commands.auctioneer import DEFAULT_ENDPOINT, add_common_arguments
    from launch_scripts.runtime.zenoh_config import add_zenoh_arguments

    parser.add_argument("--id", required=True, metavar="ROBOT", help="this robot's id")
    add_common_arguments(parser)
    parser.add_argument(
        "--clock-timeout",
        type=float,
        default=None,
        metavar="S",
        help="give up if no auctioneer has published the market clock after S seconds (default: wait)",
    )
    parser.add_argument(
        "--patience",
        type=float,
        default=None,
        metavar="S",
        help="wall seconds to keep working and wait for a vanished auctioneer before giving up "
        "(default: the scenario's [market] patience, 30)",
    )
    parser.add_argument(
        "--stay",
        action="store_true",
        help="keep running when the auctioneer leaves (default: exit with it)",
    )
    add_zenoh_arguments(parser, default_connect=[DEFAULT_ENDPOINT])


def warm_up(geometry: Any, start: Any, scenario: Any) -> None:
    """Plan the paths the first call for bids will ask for, before the robot shows its token.

    A robot's first pricing plans a path from its start to every task (tens of ms for 50 tasks);
    fifty robots doing that at once on two cores miss a 0.2 s bid window.  A robot whose
    liveliness token is up is ready to bid at once.
    """
    from meetpoint import GeometryError

    for task in scenario.protocol_tasks():
        for a, b in _warm_pairs(start, task):
            with contextlib.suppress(GeometryError):
                geometry.distance(a, b)


def _warm_pairs(start: Any, task: Any) -> list[tuple[Any, Any]]:
    if task.kind == "visit":
        return [(start, tuple(task.location))]
    if task.kind == "push":
        return [(start, tuple(task.box)), (tuple(task.box), tuple(task.goal))]
    return []


def _fail(message: str, code: int = 2) -> int:
    print(f"meetmarket agent: error: {message}", file=sys.stderr)
    return code


def run(args: argparse.Namespace, adapt: Callable[[Any], Any] | None = None) -> int:
    """The command; ``adapt`` (for tests) wraps the robot's state machine once it is built."""
    from launch_scripts.commands.auctioneer import load_live_scenario
    from launch_scripts.scenario.schema import ScenarioError

    try:
        scenario = load_live_scenario(args)
    except (ScenarioError, ValueError) as error:
        return _fail(str(error))
    return run_loaded(scenario, args, adapt)


def run_loaded(scenario: Any, args: argparse.Namespace, adapt: Callable[[Any], Any] | None = None) -> int:
    """Run robot ``args.id`` of an already loaded ``scenario`` (also used by the robot host);
    ``adapt`` wraps the state machine (a test's deliberately broken robot)."""
    from launch_scripts.commands.auctioneer import faults_from_args, make_gate, secure, warn_insecure
    from launch_scripts.runtime.credentials import CredentialsError
    from launch_scripts.runtime.flag_ranges import seconds_problem
    from launch_scripts.runtime.live import MarketClock, configure_logging, run_robot_node
    from launch_scripts.runtime.zenoh_config import ZenohConfigError

    patience = scenario.market.patience if args.patience is None else args.patience
    problem = seconds_problem("--patience", patience) or seconds_problem(
        "--clock-timeout", args.clock_timeout
    )
    if problem is not None:
        return _fail(problem)
    try:
        faults = faults_from_args(args)
    except ValueError as error:
        return _fail(str(error))
    if args.id not in scenario.robot_ids:
        return _fail(
            f"--id {args.id!r} is not a robot of {scenario.source}; its robots are "
            f"{', '.join(scenario.robot_ids)}"
        )
    swarm = args.swarm or scenario.name
    try:
        config, insecure = secure(args, args.id, swarm)
    except (ZenohConfigError, CredentialsError) as error:
        return _fail(str(error))
    if insecure:
        warn_insecure("agent")

    from agents.robot import RobotAgent
    from agents.routes import Geometry
    from launch_scripts.commands.titles import set_process_title
    from launch_scripts.drive.build import build_robot

    swarm = args.swarm or scenario.name
    set_process_title("agent", args.id, swarm)  # also in a robot forked by the robot host
    geometry = Geometry(scenario.world)
    x, y = scenario.robot(args.id).position
    warm_up(geometry, (float(x), float(y)), scenario)

    def make_robot(clock: MarketClock) -> RobotAgent:
        # The robot's timing margins are market times: known only with the clock's time scale
        # (and none when the clock holds for the awards).
        robot = build_robot(
            scenario, args.id, swarm=swarm, time_scale=clock.time_scale, geometry=geometry, hold=clock.holds
        )
        return robot if adapt is None else adapt(robot)

    logger = configure_logging(args.id, args.log_level)
    try:
        report = run_robot_node(
            make_robot,
            swarm=swarm,
            robot_id=args.id,
            config=config,
            logger=logger,
            parent_pid=args.parent_pid,
            clock_timeout=args.clock_timeout,
            stay_after_market=args.stay,
            patience=patience,
            gate=make_gate(scenario, args.id, swarm),
            faults=faults,
        )
    except ZenohConfigError as error:
        return _fail(str(error))
    return report.exit_code
