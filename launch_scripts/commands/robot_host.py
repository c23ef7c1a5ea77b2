"""A zygote for robot processes: load once, then fork one OS process per robot.

``python -m launch_scripts.commands.robot_host --scenario F --ids r1 r2 ... --log-dir D [agent flags]``

Starting a robot means importing numpy, shapely, pydantic and the market code and validating the
scenario (its geometry included): about a second of CPU per process.  With 50 robots on two cores
that is half a minute before the market can open, and 50 private copies of the same Python heap.
This host does that work once and forks a child per robot, which then runs exactly what
``meetmarket agent`` runs (:func:`launch_scripts.commands.agent.run_loaded`): its own zenoh session,
token and worker.  The children share the host's pages copy-on-write (``gc.freeze`` keeps the
garbage collector from touching them), so each costs a few MB of its own memory.

Forking is safe here because this process never opens a zenoh session — it never even imports
zenoh (checked before every fork).  A fork hangs only when the parent ever opened a session;
each child opens its own after the fork.

Protocol with the launcher, one JSON object per line on stdout:
``{"robot": "r1", "pid": 1234}`` when a child is forked, ``{"robot": "r1", "exit": code}`` when
it ends (``-9`` for ``kill -9``, like ``subprocess``), ``{"host": "done"}`` at the end.
SIGTERM/SIGINT are forwarded to every child (SIGKILL after a grace period); the host exits when
its last child has; when its own parent dies it stops the children and exits.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import gc
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

from launch_scripts.runtime.forking import emit, exit_code, fork_child

GRACE_SECONDS = 3.0


def configure(parser: argparse.ArgumentParser) -> None:
    from launch_scripts.commands.auctioneer import add_common_arguments
    from launch_scripts.runtime.zenoh_config import add_zenoh_arguments

    parser.add_argument("--ids", nargs="+", action="extend", required=True, metavar="ROBOT")
    parser.add_argument("--log-dir", type=Path, required=True, metavar="DIR")
    add_common_arguments(parser)
    parser.add_argument("--clock-timeout", type=float, default=None)
    parser.add_argument("--stay", action="store_true")
    parser.add_argument("--patience", type=float, default=None)
    add_zenoh_arguments(parser)


def _child(robot: str, scenario: Any, args: argparse.Namespace, log_path: Path) -> int:
    """In the forked child: become robot ``robot`` (own session, own log file)."""
    from launch_scripts.commands.agent import run_loaded

    os.setsid()  # its own process group, like a subprocess started in a new session
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGCHLD):
        signal.signal(sig, signal.SIG_DFL)
    fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    sys.stdout = os.fdopen(1, "w", buffering=1)
    sys.stderr = os.fdopen(2, "w", buffering=1)
    gc.unfreeze()
    child_args = argparse.Namespace(**vars(args))
    child_args.id = robot
    child_args.parent_pid = os.getppid()  # the host: if it dies, the robot goes too
    return run_loaded(scenario, child_args)


def run(args: argparse.Namespace) -> int:
    from launch_scripts.commands.auctioneer import load_live_scenario
    from launch_scripts.drive.signals import stop_on_signals
    from launch_scripts.scenario.schema import ScenarioError

    try:
        scenario = load_live_scenario(args)
    except (ScenarioError, ValueError) as error:
        print(f"robot host: error: {error}", file=sys.stderr)
        return 2
    unknown = [r for r in args.ids if r not in scenario.robot_ids]
    if unknown:
        print(f"robot host: error: no robots {unknown} in {scenario.source}", file=sys.stderr)
        return 2
    from launch_scripts.commands.titles import set_process_title

    set_process_title("robot-host", swarm=args.swarm or scenario.name)
    _ = scenario.world  # the visibility graph, built once and shared by every child
    import agents.robot  # noqa: F401 - preloaded for the children

    args.log_dir.mkdir(parents=True, exist_ok=True)
    children: dict[int, str] = {}
    stopping = {"at": None}  # when we began stopping the children (monotonic s)

    def stop() -> None:
        if stopping["at"] is None:
            stopping["at"] = time.monotonic()  # type: ignore[assignment]
            for pid in list(children):
                _signal(pid, signal.SIGTERM)

    with stop_on_signals(stop):
        gc.collect()
        gc.freeze()  # keep the collector off the pages the children share
        for robot in args.ids:
            if stopping["at"] is not None:
                break
            log_path = args.log_dir / f"{robot}.log"
            pid = fork_child("robot host", functools.partial(_child, robot, scenario, args, log_path))
            children[pid] = robot
            emit({"robot": robot, "pid": pid})

        parent = args.parent_pid
        while children:
            try:
                pid, status = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if pid:
                robot = children.pop(pid, None)
                if robot is not None:
                    emit({"robot": robot, "exit": exit_code(status)})
                continue
            if parent is not None and os.getppid() != parent:
                stop()
            started = stopping["at"]
            if started is not None and time.monotonic() - started > GRACE_SECONDS:
                for pid in list(children):
                    _signal(pid, signal.SIGKILL)
            time.sleep(0.02)
    emit({"host": "done"})
    return 0


def _signal(pid: int, sig: int) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, sig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m launch_scripts.commands.robot_host", description=__doc__.split("\n\n")[0]
    )
    configure(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
