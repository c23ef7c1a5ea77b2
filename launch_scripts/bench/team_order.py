"""Team-order rules on and off, same instances: ``python -m launch_scripts.bench.team_order``.

For each size (robots x tasks of a task mix in a world of some obstacles,
:func:`launch_scripts.scenario.generate.generate_scenario`) and seed, the simulator runs the
market (objective ``makespan``, sequential clearing) with the default options and with each rule
switched off alone: ``team_first`` (team tasks awarded before single-robot work) and
``meetings_last`` (a task that is only a meeting awarded after the other work).  The table gives
per size the default's makespan over each variant's (median, best and worst over the seeds; below
1 means the rule helps) and how many instances each finished; ``--per-seed`` also prints every
instance's makespans.  Nothing here asserts; it measures and prints.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Sequence
from typing import Any

from launch_scripts.bench.arguments import add_seed_arguments

VARIANTS: dict[str, dict[str, Any]] = {
    "default": {},
    "team_first off": {"team_first": False},
    "meetings_last off": {"meetings_last": False},
}


def makespan(scenario: Any, options: dict[str, Any]) -> tuple[float, bool, float]:
    """The market's makespan (s), whether every task is done, and the CPU seconds it took."""
    from auctioneer.lifecycle import TaskState
    from launch_scripts.drive.sim import simulate

    clock = time.process_time()
    result = simulate(scenario.with_market(objective="makespan", clearing="sequential", **options))
    done = [t for t in result.document.tasks if t.status is TaskState.DONE]
    finish = max((t.finish_time or 0.0 for t in done), default=0.0)
    return finish, len(done) == len(scenario.tasks), time.process_time() - clock


def _size(text: str) -> tuple[int, int, str, int]:
    parts = text.split(":")
    rt, mix = parts[0], parts[1] if len(parts) > 1 else "mixed"
    obstacles = int(parts[2]) if len(parts) > 2 else 3
    r, _, t = rt.partition("x")
    if not (r.isdigit() and t.isdigit()) or mix not in ("mixed", "push", "coalition"):
        raise ValueError(f"--sizes: {text!r} is not ROBOTSxTASKS[:mixed|push|coalition[:OBSTACLES]]")
    return int(r), int(t), mix, obstacles


def add_instance_arguments(parser: argparse.ArgumentParser, sizes: str, seeds: int, first_seed: int) -> None:
    """``--sizes``, ``--seeds``, ``--first-seed`` and ``--per-seed``, with these defaults."""
    parser.add_argument(
        "--sizes",
        default=sizes,
        help="ROBOTSxTASKS[:mixed|push|coalition[:OBSTACLES]], comma separated (default %(default)s)",
    )
    add_seed_arguments(parser, seeds, first_seed)
    parser.add_argument("--per-seed", action="store_true", help="also print every instance's makespans")


def parsed_sizes(parser: argparse.ArgumentParser, text: str) -> list[tuple[int, int, str, int]]:
    """``--sizes`` as (robots, tasks, mix, obstacles); a bad one ends the program with its usage."""
    try:
        return [_size(part) for part in text.split(",")]
    except ValueError as exc:
        parser.error(str(exc))


def generated_instance(seed: int, size: tuple[int, int, str, int]) -> Any:
    """The generated scenario of one ``--sizes`` entry (robots, tasks, mix, obstacles)."""
    from launch_scripts.scenario.generate import generate_scenario

    robots, tasks, mix, obstacles = size
    return generate_scenario(
        seed, robots, tasks, push_heavy=mix == "push", coalition=mix == "coalition", obstacles=obstacles
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_instance_arguments(parser, "6x20:mixed:13,10x40:mixed:20", seeds=3, first_seed=0)
    args = parser.parse_args(argv)
    sizes = parsed_sizes(parser, args.sizes)
    others = [name for name in VARIANTS if name != "default"]
    header = ["size", "seeds", "default finished", *[f"default / {name}" for name in others]]
    header += [f"{name} finished" for name in others]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for robots, tasks, mix, obstacles in sizes:
        runs: dict[str, list[tuple[float, bool, float]]] = {name: [] for name in VARIANTS}
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            scenario = generated_instance(seed, (robots, tasks, mix, obstacles))
            for name, options in VARIANTS.items():
                runs[name].append(makespan(scenario, options))
            if args.per_seed:
                cells = [
                    f"{name} {runs[name][-1][0]:.2f} s ({runs[name][-1][2]:.1f} CPU s)" for name in VARIANTS
                ]
                print(f"{robots}x{tasks} {mix} seed {seed}: " + ", ".join(cells), flush=True)
        cells = [f"{robots}x{tasks} {mix}", str(args.seeds), f"{sum(ok for _, ok, _ in runs['default'])}"]
        for name in others:
            ratios = [d[0] / o[0] for d, o in zip(runs["default"], runs[name], strict=True) if d[1] and o[1]]
            cells.append(
                f"{statistics.median(ratios):.3f} ({min(ratios):.3f} .. {max(ratios):.3f})" if ratios else "-"
            )
        cells += [f"{sum(ok for _, ok, _ in runs[name])}" for name in others]
        lines.append("| " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    print()
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
