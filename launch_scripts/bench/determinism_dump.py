"""The byte-identity dump: a fixed set of simulated runs written as files, to compare checkouts.

``python -m launch_scripts.bench.determinism_dump DIR [--compare BASE] [--only NAME ...]``

A change meant to leave every plan as it is (a faster kernel, a refactor) must leave the
simulator's output unchanged to the byte: the same scenario gives the same results and the same
event log.  This writes, for each of :data:`RUNS` (the bundled scenarios, and generated instances
of three sizes with fixed seeds), ``NAME.json`` (the results, ``docs/CONTRACTS.md``) and
``NAME.log`` (the event log) into ``DIR``.  Run it on the checkout before the change and after;
``--compare BASE`` then names every file of ``DIR`` that differs from (or is missing in) ``BASE``,
and exits 1 if any does.  A change that is meant to alter plans says which files differ and why.

Every run is serial (``workers=1``), so the dump does not depend on the machine's cores.
"""

from __future__ import annotations

import argparse
import filecmp
import sys
from pathlib import Path

from launch_scripts.bench.market import make_scenario
from launch_scripts.bench.scaling import parse_size
from launch_scripts.drive.sim import simulate
from launch_scripts.evaluation.results import write_results
from launch_scripts.scenario.schema import Scenario, load_scenario, resolve_scenario_path

BUNDLED = ("coalition", "corridor", "push_heavy", "small", "warehouse")
"""The bundled scenarios dumped (every one: each exercises other task kinds and options)."""

GENERATED = (("3x5-mixed", 0), ("6x20-mixed", 1), ("10x60-visit", 2))
"""Generated instances dumped (size, seed): mixed teams with recreations, and a visit-only market
large enough for trades, chains and string ruins."""

RUNS = BUNDLED + tuple(size for size, _ in GENERATED)
"""Every run's name, in the order written."""


def scenario_of(name: str) -> Scenario:
    """The scenario of run ``name`` (one of :data:`RUNS`)."""
    for size, seed in GENERATED:
        if size == name:
            generated: Scenario = make_scenario(parse_size(size), seed)
            return generated
    return load_scenario(resolve_scenario_path(name))


def dump(out: Path, names: tuple[str, ...] = RUNS) -> list[str]:
    """Simulate each of ``names`` and write its ``.json`` and ``.log`` into ``out``; the names of
    the runs that did not finish (their files are written all the same)."""
    out.mkdir(parents=True, exist_ok=True)
    unfinished = []
    for name in names:
        outcome = simulate(scenario_of(name), workers=1)
        outcome.write_log(out / f"{name}.log")
        write_results(outcome.results, out / f"{name}.json")
        if not outcome.finished:
            unfinished.append(name)
    return unfinished


def differences(out: Path, base: Path, names: tuple[str, ...] = RUNS) -> list[str]:
    """The files of the runs ``names`` in ``out`` that are not byte-identical to ``base``'s (a file
    missing on either side counts)."""
    differ = []
    for name in names:
        for suffix in (".json", ".log"):
            mine, theirs = out / f"{name}{suffix}", base / f"{name}{suffix}"
            if not (mine.is_file() and theirs.is_file() and filecmp.cmp(mine, theirs, shallow=False)):
                differ.append(mine.name)
    return differ


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m launch_scripts.bench.determinism_dump",
        description="write the byte-identity dump (results and event log of fixed runs) into DIR",
    )
    parser.add_argument("dir", type=Path, metavar="DIR", help="where the files go (made if missing)")
    parser.add_argument("--compare", type=Path, metavar="BASE", help="a dump to compare with, file by file")
    parser.add_argument(
        "--only", nargs="+", choices=RUNS, metavar="NAME", help=f"these runs only: {', '.join(RUNS)}"
    )
    args = parser.parse_args(argv)
    if args.dir.exists() and not args.dir.is_dir():
        parser.error(f"DIR {str(args.dir)!r} is not a folder")
    if args.compare is not None and not args.compare.is_dir():
        parser.error(f"--compare {str(args.compare)!r} is not a folder")
    names = tuple(args.only) if args.only else RUNS
    unfinished = dump(args.dir, names)
    for name in unfinished:
        print(f"{name}: the market did not finish", file=sys.stderr)
    if args.compare is None:
        print(f"{2 * len(names)} files written to {args.dir}")
        return 0
    differ = differences(args.dir, args.compare, names)
    for name in differ:
        print(f"differs: {name}")
    print(f"{2 * len(names) - len(differ)} of {2 * len(names)} files byte-identical to {args.compare}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
