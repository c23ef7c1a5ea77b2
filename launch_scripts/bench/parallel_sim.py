"""Serial against parallel ``simulate``: ``python -m launch_scripts.bench.parallel_sim``.

For each size, the same generated instance (as :mod:`launch_scripts.bench.scaling` makes it) is
simulated with ``--workers 1`` (the baseline) and with each of ``--workers N``, each run in a fresh
process, alternating, ``--repeat`` times.  Per run: the wall time of ``simulate``, its CPU time
in the parent and in its worker processes (``RUSAGE_CHILDREN`` once they are joined), and the
round trips to the workers; the table gives medians and the wall-time ratio to the serial run of
the same repeat.  Every parallel run's results JSON and event log are compared with the serial
ones (``same``).  The load average is printed before and after: a shared machine slows the
parallel runs' round trips more than the serial run, so compare the columns of one run only.

With ``--baseline DIR`` (another checkout of this repository) every run is made on that code
too, in the same order right before this code's, and each row says which code it is; ``vs
baseline`` is the baseline's wall time over this code's for the same workers and repeat (the
median of those ratios), and ``same`` also compares every run with the baseline's serial run.

``waited CPU s`` is what the parent would wait for its workers if every process had a CPU (per
round, the workers' CPU beyond the parent's own meanwhile: ``SimResult.waited_cpu``), and
``idle-machine model`` the wall-time ratio that gives from CPU times alone, (parent CPU +
waited) / serial CPU: what an idle machine would show, less ~0.1 ms per round trip.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import resource
import statistics
import sys
import time
from collections.abc import Sequence
from typing import Any

from launch_scripts.bench.tables import add_markdown_argument, markdown_table, print_table

DEFAULT_SIZES = ("10x100-visit", "10x40-mixed", "20x200-visit", "50x500-visit")


def measure(size_text: str, seed: int, workers: int) -> dict[str, Any]:
    """One ``simulate`` (after a small warm-up run in this process): wall and CPU seconds."""
    from launch_scripts.bench.market import make_scenario
    from launch_scripts.bench.scaling import parse_size
    from launch_scripts.drive.sim import simulate

    simulate(make_scenario(parse_size("3x8-visit"), 1))  # imports and first-call costs
    scenario = make_scenario(parse_size(size_text), seed)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu, wall = time.process_time(), time.perf_counter()
    outcome = simulate(scenario, workers=workers)
    wall = time.perf_counter() - wall
    cpu = time.process_time() - cpu
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    child_cpu = (after.ru_utime + after.ru_stime) - (children.ru_utime + children.ru_stime)
    digest = hashlib.sha256(json.dumps(outcome.results, sort_keys=True).encode())
    digest.update(outcome.log_text.encode())
    return {
        "wall": wall,
        "cpu": cpu,
        "child_cpu": child_cpu,
        "rounds": outcome.rounds,
        "waited": outcome.waited_cpu,
        "digest": digest.hexdigest(),
    }


def run_child(size_text: str, seed: int, workers: int, code_dir: str | None = None) -> dict[str, Any]:
    """:func:`measure` in a fresh process, on the code in ``code_dir`` (``None``: this code)."""
    from launch_scripts.bench.checkouts import run_child as run_file

    return run_file(__file__, ["parallel_sim", "--child", size_text, str(seed), str(workers)], code_dir)


def _model(run: dict[str, Any], serial: dict[str, Any]) -> float:
    """The wall-time ratio to serial on a machine with a CPU per process, from CPU times alone:
    the parent's CPU plus what it waited for its workers, over the serial run's CPU (round-trip
    latency left out: ~0.1 ms each on an idle machine, the ``rounds`` column)."""
    return float(run["cpu"] + run["waited"]) / float(serial["cpu"])


def _load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "--child":
        size_text, seed, workers = argv[1], int(argv[2]), int(argv[3])
        print(json.dumps(measure(size_text, seed, workers)))
        return 0
    from launch_scripts.bench.checkouts import add_sizes_argument, check_sizes

    parser = argparse.ArgumentParser(prog="parallel_sim", description=__doc__.splitlines()[0])
    add_sizes_argument(parser, DEFAULT_SIZES)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--workers", type=int, nargs="+", default=[2], help="parallel worker counts (default 2)"
    )
    parser.add_argument("--repeat", type=int, default=1, help="runs of each (default 1)")
    parser.add_argument("--baseline", metavar="DIR", help="another checkout to measure too, in the same run")
    add_markdown_argument(parser)
    args = parser.parse_args(argv)
    check_sizes(parser, args.sizes)
    if args.repeat < 1 or any(w < 2 for w in args.workers):
        parser.error("--repeat must be >= 1 and every --workers >= 2")
    if args.baseline is not None and not os.path.isdir(os.path.join(args.baseline, "launch_scripts")):
        parser.error(f"--baseline {args.baseline!r} is not a checkout of this repository")
    codes: list[tuple[str, str | None]] = [("this", None)]
    if args.baseline is not None:
        codes.insert(0, ("baseline", args.baseline))
    print(f"before: {_load()}")
    headers = [
        "size",
        *(["code"] if args.baseline is not None else []),
        "workers",
        "wall s",
        "ratio to serial",
        "parent CPU s",
        "workers' CPU s",
        "waited CPU s",
        "idle-machine model",
        "rounds",
        "same",
        *(["vs baseline"] if args.baseline is not None else []),
    ]
    rows: list[list[str]] = []
    for size in args.sizes:
        counts = [1, *args.workers]
        runs: dict[tuple[str, int], list[dict[str, Any]]] = {(c, w): [] for c, _ in codes for w in counts}
        for _ in range(args.repeat):
            for workers in counts:
                for code, code_dir in codes:
                    runs[code, workers].append(run_child(size, args.seed, workers, code_dir))
        for (code, workers), done in runs.items():
            serial = runs[code, 1]
            ratios = [run["wall"] / base["wall"] for run, base in zip(done, serial, strict=True)]
            same = all(run["digest"] == serial[0]["digest"] for run in done)
            pairs = list(zip(done, serial, strict=True))
            against: list[str] = []
            if args.baseline is not None:
                before = runs["baseline", workers]
                speedup = [b["wall"] / r["wall"] for r, b in zip(done, before, strict=True)]
                against = [f"{statistics.median(speedup):.2f}"]
                same = same and all(run["digest"] == runs["baseline", 1][0]["digest"] for run in done)
            rows.append(
                [
                    size,
                    *([code] if args.baseline is not None else []),
                    str(workers),
                    f"{statistics.median(r['wall'] for r in done):.2f}",
                    f"{statistics.median(ratios):.2f}",
                    f"{statistics.median(r['cpu'] for r in done):.2f}",
                    f"{statistics.median(r['child_cpu'] for r in done):.2f}",
                    f"{statistics.median(r['waited'] for r in done):.2f}",
                    f"{statistics.median(_model(run, base) for run, base in pairs):.2f}",
                    str(done[0]["rounds"]),
                    "yes" if same else "NO",
                    *against,
                ]
            )
    title = f"simulate serial vs parallel, seed {args.seed} (median of {args.repeat})"
    print_table(headers, rows, title)
    print(f"after: {_load()}")
    if args.markdown:
        print(markdown_table(headers, rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
