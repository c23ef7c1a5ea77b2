"""``simulate``'s CPU time on this code and another checkout, run in lockstep:
``python -m launch_scripts.bench.lockstep --baseline DIR``.

On a shared machine the CPU time of one run moves by 10-50 % with the load of the minute (cache
and memory contention, frequency), so two codes measured one after the other, each in its own
process, are measured under different loads.  Here each code gets one long-lived process that
builds the instance and runs one warm-up ``simulate``; then the two are asked for one run each in
turn (the first of a pair alternating), so every pair of runs shares the same minute.  The table
gives, per instance, the median and least CPU seconds of each code and the median of the pairs'
ratios (this code / the baseline), with the load average before and after.  The instance is
generated as :mod:`launch_scripts.bench.scaling` makes it, with ``workers=1``.  Nothing here
asserts; compare the columns of one run only.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from collections.abc import Sequence

from launch_scripts.bench.checkouts import add_sizes_argument, check_sizes, code_environment
from launch_scripts.bench.tables import add_markdown_argument, print_tables

_CHILD = """
import json, sys, time
from launch_scripts.bench.market import make_scenario
from launch_scripts.bench.scaling import parse_size
from launch_scripts.drive.sim import simulate
scenario = make_scenario(parse_size(sys.argv[1]), int(sys.argv[2]))
simulate(scenario, workers=1)
print("ready", flush=True)
for _ in sys.stdin:
    cpu = time.process_time()
    simulate(scenario, workers=1)
    print(json.dumps(time.process_time() - cpu), flush=True)
"""
"""One code's process: the instance built and warmed up, then one measured run per input line.
Only names every checkout has (``make_scenario``, ``parse_size``, ``simulate``)."""


class _Code:
    """One code's process (``code_dir``: a checkout, ``None``: this code) for one instance."""

    def __init__(self, code_dir: str | None, size: str, seed: int) -> None:
        env, cwd = code_environment(code_dir)
        self.name = code_dir or "this code"
        self.proc = subprocess.Popen(
            [sys.executable, "-c", _CHILD, size, str(seed)],
            env=env,
            cwd=cwd,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        self.cpu: list[float] = []
        if self._line() != "ready":
            raise SystemExit(f"lockstep: {self.name} could not build {size} seed {seed}")

    def _line(self) -> str:
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        if not line:
            raise SystemExit(f"lockstep: the run on {self.name} failed (its process ended)")
        return line.strip()

    def run(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write("run\n")
        self.proc.stdin.flush()
        self.cpu.append(float(json.loads(self._line())))

    def close(self) -> None:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait()


def measure(baseline: str, size: str, seed: int, runs: int) -> list[str]:
    """One table row: ``runs`` pairs of runs of ``size`` seed ``seed`` on both codes."""
    load = os.getloadavg()[0]
    codes = [_Code(baseline, size, seed), _Code(None, size, seed)]
    try:
        for i in range(runs):
            for code in codes if i % 2 == 0 else codes[::-1]:
                code.run()
    finally:
        for code in codes:
            code.close()
    before, after = codes[0].cpu, codes[1].cpu
    ratios = [b / a for a, b in zip(before, after, strict=True)]
    return [
        f"{size} seed {seed}",
        f"{statistics.median(before):.3f} ({min(before):.3f})",
        f"{statistics.median(after):.3f} ({min(after):.3f})",
        f"{statistics.median(ratios):.3f}",
        str(runs),
        f"{load:.1f} / {os.getloadavg()[0]:.1f}",
    ]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m launch_scripts.bench.lockstep",
        description="simulate's CPU time on this code and a baseline checkout, in lockstep",
    )
    parser.add_argument("--baseline", metavar="DIR", required=True, help="the other checkout")
    add_sizes_argument(parser, ("10x100-visit",))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="generator seeds (default 0)")
    parser.add_argument("--runs", type=int, default=5, help="measured runs of each code (default 5)")
    add_markdown_argument(parser)
    args = parser.parse_args(argv)
    check_sizes(parser, args.sizes)
    if args.runs < 1:
        parser.error(f"--runs must be >= 1, got {args.runs}")
    if not os.path.isdir(os.path.join(args.baseline, "launch_scripts")):
        parser.error(f"--baseline {args.baseline!r} is not a checkout of this repository")
    rows = [measure(args.baseline, size, seed, args.runs) for size in args.sizes for seed in args.seeds]
    headers = [
        "instance",
        "baseline CPU s, median (least)",
        "this code",
        "this / baseline (median of pairs)",
        "runs",
        "load before / after",
    ]
    print_tables(headers, rows, "simulate, two codes in lockstep", markdown=args.markdown, left={0})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
