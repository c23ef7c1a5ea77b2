"""Team trades on and off, same instances: ``python -m launch_scripts.bench.team_trades``.

The simulator runs each instance with the scenario's market as it is (``team_trading`` off, the
default) and with ``team_trading`` on: the bundled scenarios (``--bundled``), and per size
generated instances (:func:`launch_scripts.scenario.generate.generate_scenario`; sequential
clearing, objective ``makespan``), every task released at the start, and the same instances with
about a third of their tasks released at seeded times in 2-20 s (``--released``;
:func:`~launch_scripts.scenario.generate.released_over_time`), the case in which a move made now
can be the worse start for a task released later.  Per row: the makespan with team trades over
the one without (mean, best, worst), on how many instances it is worse or better, the team trades
made, and the CPU seconds of both markets with their ratio.  With ``--compound`` the market "on"
also makes the compound moves (joint re-auctions, recreations; :data:`COMPOUND`), and "off"
makes none (:data:`NO_COMPOUND`: recreations are on by default).  Nothing here asserts; it
measures.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Sequence
from typing import Any

from launch_scripts.bench.team_order import add_instance_arguments, generated_instance, parsed_sizes

COMPOUND: dict[str, Any] = {"joint_team_trades": True, "recreate": True}
"""What ``--compound`` adds to the market with team trades: joint re-auctions and recreations."""

NO_COMPOUND: dict[str, Any] = {"recreate": False}
"""The market "off" with ``--compound``: without recreations (on by default in small markets),
so the compound moves are measured against a market that makes none."""


def run(scenario: Any, team_trading: bool, compound: bool = False) -> tuple[float, int, float]:
    """The makespan (s), the team trades made and the CPU seconds of one simulated market
    (with ``compound``: the compound moves too, :data:`COMPOUND`, or without team trades none of
    them, :data:`NO_COMPOUND`)."""
    from launch_scripts.drive.sim import simulate

    clock = time.process_time()
    extra = (COMPOUND if team_trading else NO_COMPOUND) if compound else {}
    results = simulate(scenario.with_market(team_trading=team_trading, **extra)).document
    cpu = time.process_time() - clock
    team_moves = sum(1 for t in results.trades if t.trade.startswith("p"))  # re-auctions are p<n>
    return results.makespan, team_moves, cpu


def row(label: str, scenarios: Sequence[Any], per_seed: bool, compound: bool = False) -> list[str]:
    """One table row: team trades on against off over ``scenarios``."""
    ratios: list[float] = []
    worse = better = moves = 0
    cpu_off = cpu_on = 0.0
    for scenario in scenarios:
        off, _, c_off = run(scenario, False, compound)
        on, made, c_on = run(scenario, True, compound)
        ratios.append(on / off)
        worse += on > off + 1e-6
        better += on < off - 1e-6
        moves += made
        cpu_off += c_off
        cpu_on += c_on
        if per_seed:
            print(f"{label} {scenario.name}: off {off:.3f} s, on {on:.3f} s ({made} team trades)", flush=True)
    return [
        label,
        str(len(scenarios)),
        f"{statistics.mean(ratios):.4f} ({min(ratios):.3f} .. {max(ratios):.3f})",
        str(worse),
        str(better),
        str(moves),
        f"{cpu_off:.1f}",
        f"{cpu_on:.1f}",
        f"{cpu_on / cpu_off:.2f}x" if cpu_off > 0 else "-",
    ]


def main(argv: Sequence[str] | None = None) -> int:
    from launch_scripts.scenario.generate import released_over_time
    from launch_scripts.scenario.schema import bundled_scenario_path, bundled_scenarios, load_scenario

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_instance_arguments(parser, "4x8:push,5x10:push,4x8:mixed", seeds=10, first_seed=10)
    parser.add_argument("--bundled", action="store_true", help="also the bundled scenarios")
    parser.add_argument(
        "--released", action="store_true", help="also each size with tasks released over time"
    )
    parser.add_argument(
        "--compound",
        action="store_true",
        help="'on' is team trades with joint re-auctions and recreations (the compound moves)",
    )
    args = parser.parse_args(argv)
    sizes = parsed_sizes(parser, args.sizes)
    header = [
        "instances",
        "n",
        "makespan on / off (mean, best .. worst)",
        "worse",
        "better",
        "team trades",
        "CPU s off",
        "CPU s on",
        "CPU on / off",
    ]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]

    def add(cells: list[str]) -> None:
        lines.append("| " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)

    if args.bundled:
        scenarios = [load_scenario(bundled_scenario_path(name)) for name in bundled_scenarios()]
        add(row("bundled", scenarios, args.per_seed, args.compound))
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    for size in sizes:
        generated = [generated_instance(seed, size) for seed in seeds]
        label = f"{size[0]}x{size[1]} {size[2]}"
        add(row(label, generated, args.per_seed, args.compound))
        if args.released:
            dynamic = [released_over_time(s, seed) for s, seed in zip(generated, seeds, strict=True)]
            add(row(f"{label}, released over time", dynamic, args.per_seed, args.compound))
    print()
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
