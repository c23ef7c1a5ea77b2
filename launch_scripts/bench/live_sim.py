"""Live swarm vs simulator on the bundled scenarios: ``python -m launch_scripts.bench.live_sim``.

For each scenario it runs ``meetmarket simulate`` (the baseline: bidding takes no market time)
and ``meetmarket run`` with the real processes (hub, auctioneer, one OS process per robot) at the
default settings, on the held clock (the default) and, with ``--free-clock``, on a clock that runs
while the market deliberates; all in the same run.  The table gives, per run, the makespan and
its ratio to the simulator's, how many tasks went to a different team than in the simulator,
rounds, late bids (bids and team replies refused as late or for a closed auction), the wall
seconds of the run and, on the held clock, the wall seconds it stood still and the rounds that
reached the hold limit.  Nothing here asserts; it measures and prints (wall times on a shared
machine are noisy: the load is printed with the table).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from launch_scripts.bench.live import late_bids


def teams(results: dict[str, Any]) -> dict[str, tuple[str, tuple[str, ...]]]:
    return {t["id"]: (t["status"], tuple(t["team"])) for t in results["tasks"]}


def live_run(scenario: str, *, free_clock: bool, time_scale: float, folder: Path) -> dict[str, Any]:
    """One ``meetmarket run`` of ``scenario``; its results document."""
    from launch_scripts.scenario.schema import resolve_scenario_path
    from launch_scripts.swarm.launcher import SwarmOptions, run_swarm

    options = SwarmOptions(
        scenario_path=resolve_scenario_path(scenario),
        time_scale=time_scale,
        progress=False,
        free_clock=free_clock,
        log_dir=folder / f"{scenario}-{'free' if free_clock else 'hold'}",
    )
    outcome = run_swarm(options)
    return dict(outcome.results)


def row(name: str, clock: str, sim: dict[str, Any], live: dict[str, Any] | None, wall: float) -> list[str]:
    if live is None or "makespan" not in live:
        return [name, clock, f"{sim['makespan']:.2f}", "-", "-", "failed", "-", "-", f"{wall:.1f}", "-", "-"]
    base, got = teams(sim), teams(live)
    differ = sum(1 for task, team in base.items() if got.get(task) != team)
    late = late_bids(live)
    hold = live.get("live", {}).get("auctioneer", {}).get("clock_hold")
    return [
        name,
        clock,
        f"{sim['makespan']:.2f}",
        f"{live['makespan']:.2f}",
        f"{live['makespan'] / sim['makespan']:.4f}" if sim["makespan"] else "-",
        f"{differ}/{len(base)}",
        str(live.get("rounds", "-")),
        str(late),
        f"{wall:.1f}",
        "-" if hold is None else f"{hold['held_wall_s']:.1f}",
        "-" if hold is None else str(hold["overruns"]),
    ]


HEADER = [
    "scenario",
    "clock",
    "sim makespan s",
    "live makespan s",
    "live / sim",
    "teams differing",
    "rounds",
    "late bids",
    "wall s",
    "held wall s",
    "hold overruns",
]


def main(argv: Sequence[str] | None = None) -> int:
    from launch_scripts.bench.tables import print_table
    from launch_scripts.drive.sim import simulate
    from launch_scripts.scenario.schema import bundled_scenarios, load_scenario, resolve_scenario_path
    from launch_scripts.swarm.launcher import SwarmOptions

    parser = argparse.ArgumentParser(prog="python -m launch_scripts.bench.live_sim", description=__doc__)
    parser.add_argument("--scenarios", nargs="+", default=list(bundled_scenarios()), metavar="NAME")
    parser.add_argument("--time-scale", type=float, default=SwarmOptions.time_scale)
    parser.add_argument("--no-free", action="store_true", help="skip the free-clock runs")
    args = parser.parse_args(argv)
    rows = []
    load = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="mmlivesim-") as tmp:
        for name in args.scenarios:
            sim: dict[str, Any] = dict(simulate(load_scenario(resolve_scenario_path(name))).results)
            for free in (False, True) if not args.no_free else (False,):
                started = time.time()
                try:
                    live: dict[str, Any] | None = live_run(
                        name, free_clock=free, time_scale=args.time_scale, folder=Path(tmp)
                    )
                except Exception as error:  # a failed run is a row, not the end of the table
                    print(f"{name} ({'free' if free else 'hold'}): {error}", file=sys.stderr)
                    live = None
                rows.append(row(name, "free" if free else "hold", sim, live, time.time() - started))
    title = (
        f"live (time scale {args.time_scale:g}) vs simulate, bundled scenarios; "
        f"load {load[0]:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    )
    print_table(HEADER, rows, title, left=(0, 1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
