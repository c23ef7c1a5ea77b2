"""Benchmark of fault injection and receipted delivery: ``python -m launch_scripts.bench.faults``.

One generated market (``--robots`` robots, ``--tasks`` visits in the live benchmark's 40 x 30 m
warehouse, sequential clearing, no team bids) is run, in the same invocation, under each fault
plan of ``--plans`` (default: none, ``drop=0`` i.e. receipted delivery without faults, 10 %
dropped + 10 % duplicated, and the same with 5 % delayed up to 200 ms):

- in the simulator: CPU seconds, frames on the bus per task (every frame put, receipts,
  re-sends and copies included: what a network would carry), tasks done, makespan over the
  clean run's;
- live (``meetmarket run``'s processes, with credentials): tasks allocated per second (tasks
  awarded / wall seconds from the first call for bids to the last award) and its ratio to the
  clean run of the same invocation, frames per task seen at the hub, tasks done, wall seconds.

Nothing here asserts; it measures and prints (the load of the machine is printed too).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from launch_scripts.bench.live import bench_scenario
from launch_scripts.bench.tables import markdown_table

DEFAULT_PLANS = (
    "none",
    "drop=0",
    "drop=0.1,duplicate=0.1,seed=7",
    "drop=0.1,duplicate=0.1,delay=0.05:200ms,seed=7",
)


@dataclass
class Outcome:
    plan: str
    done: int
    tasks: int
    frames_per_task: float
    seconds: float
    """CPU seconds (simulator) or wall seconds (live)."""
    tasks_per_s: float | None = None
    makespan: float | None = None


def run_sim(path: Path, plan: str) -> Outcome:
    from launch_scripts.drive.faults import parse_faults
    from launch_scripts.drive.sim import simulate
    from launch_scripts.scenario.schema import load_scenario

    scenario = load_scenario(path)
    faults = None if plan == "none" else parse_faults(plan)
    started = time.process_time()
    result = simulate(scenario, faults)
    cpu = time.process_time() - started
    # every frame put on the bus: admitted, refused (copies), and lost to injected drops
    dropped = (result.delivery or {}).get("dropped", 0)
    frames = result.stats.messages + result.stats.rejected + (dropped if isinstance(dropped, int) else 0)
    tasks = len(scenario.tasks)
    done = sum(1 for t in result.document.tasks if t.status == "done")
    return Outcome(plan, done, tasks, frames / tasks, cpu, makespan=result.document.makespan)


def run_live(path: Path, plan: str, time_scale: float, logs: Path) -> Outcome:
    from launch_scripts.scenario.schema import load_scenario
    from launch_scripts.swarm.launcher import SwarmOptions, run_swarm

    options = SwarmOptions(
        scenario_path=path,
        time_scale=time_scale,
        wait_robots=300.0,
        timeout=900.0,
        log_dir=logs / plan.replace(",", "_").replace(":", "-"),
        faults=None if plan == "none" else plan,
    )
    started = time.time()
    outcome = run_swarm(options, on_update=lambda watch, scenario: None)
    wall = time.time() - started
    watch = outcome.watch
    tasks = len(load_scenario(path).tasks)
    rate = None
    if watch.awards and watch.announced:
        span = max(a.wall for a in watch.awards) - min(watch.announced.values())
        rate = len({a.task_id for a in watch.awards}) / span if span > 0 else None
    done = [t["status"] for t in outcome.results["tasks"]].count("done")
    frames = sum(watch.messages.values())
    return Outcome(plan, done, tasks, frames / tasks, wall, tasks_per_s=rate)


def _fmt(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def sim_table(rows: list[Outcome]) -> str:
    clean = rows[0]
    body = [
        [
            r.plan,
            f"{r.done}/{r.tasks}",
            _fmt(r.frames_per_task, 1),
            _fmt(r.frames_per_task / clean.frames_per_task),
            _fmt(r.seconds),
            _fmt(r.seconds / clean.seconds),
            _fmt(None if r.makespan is None or not clean.makespan else r.makespan / clean.makespan, 3),
        ]
        for r in rows
    ]
    headers = ["faults", "done", "frames/task", "x clean", "CPU s", "x clean", "makespan x clean"]
    return markdown_table(headers, body)


def live_table(rows: list[Outcome]) -> str:
    clean = rows[0]
    body = [
        [
            r.plan,
            f"{r.done}/{r.tasks}",
            _fmt(r.tasks_per_s),
            _fmt(
                None if r.tasks_per_s is None or not clean.tasks_per_s else r.tasks_per_s / clean.tasks_per_s
            ),
            _fmt(r.frames_per_task, 1),
            _fmt(r.frames_per_task / clean.frames_per_task),
            _fmt(r.seconds, 1),
        ]
        for r in rows
    ]
    headers = ["faults", "done", "tasks/s", "x clean", "frames/task", "x clean", "wall s"]
    return markdown_table(headers, body)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", type=int, default=10)
    parser.add_argument("--tasks", type=int, default=30)
    parser.add_argument("--window", type=float, default=0.5, help="bid window (wall s)")
    parser.add_argument("--time-scale", type=float, default=20.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--plans", nargs="+", default=list(DEFAULT_PLANS), help="'none' is the clean run")
    parser.add_argument("--no-live", action="store_true", help="the simulator only")
    args = parser.parse_args(argv)
    if args.plans[0] != "none":
        args.plans.insert(0, "none")  # every ratio is to a clean run of this invocation
    with tempfile.TemporaryDirectory(prefix="mmf-") as tmp:
        folder = Path(tmp)
        path = bench_scenario(args.robots, args.tasks, args.window, args.seed, folder)
        print(
            f"{args.robots} robots, {args.tasks} visits, bid window {args.window} s; load {os.getloadavg()}"
        )
        print("\nsimulator\n")
        print(sim_table([run_sim(path, plan) for plan in args.plans]), flush=True)
        if not args.no_live:
            print(f"\nlive (time scale {args.time_scale:g}, credentials on)\n")
            rows = [run_live(path, plan, args.time_scale, folder / "logs") for plan in args.plans]
            print(live_table(rows))
        print(f"\nload after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
