"""``simulate`` in fresh processes: ``python -m launch_scripts.bench.coldstart``.

For each instance (``--sizes``, seeds ``--seeds``) three measurements, each in its own fresh
process, alternating with the baseline's (``--baseline DIR``, another checkout) ``--repeat``
times:

- ``after warm-up``: as ``bench.parallel_sim`` times a run: imports and a small visit-only run
  first (``3x8-visit``), then the wall and CPU seconds of ``simulate`` alone; what is left in it
  of a fresh process is loading the compiled kernels and the run's first calls;
- ``process``: the whole process (interpreter start, imports, the instance built, ``simulate``),
  wall and CPU seconds as the parent sees them;
- ``CLI``: ``meetmarket simulate FILE --quiet --workers 1`` end to end, on the instance written
  as a scenario file; and once per repeat the bundled default scenario (``warehouse``).

Every run's results and log are compared with the baseline's (``same``).  The table gives
medians and the baseline's median over this code's (``baseline / this``, wall and CPU).  The
load average is printed before and after: compare the columns of one run only.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from typing import Any

from launch_scripts.bench.tables import add_markdown_argument, markdown_table, print_table

DEFAULT_SIZES = ("10x40-mixed", "10x100-visit")


def _digest(results: Any, log_text: str) -> str:
    h = hashlib.sha256(json.dumps(results, sort_keys=True).encode())
    h.update(log_text.encode())
    return h.hexdigest()


def child(kind: str, size_text: str, seed: int) -> dict[str, Any]:
    """One measurement in this (fresh) process: ``after warm-up`` or ``process``."""
    from launch_scripts.bench.market import make_scenario
    from launch_scripts.bench.scaling import parse_size
    from launch_scripts.drive.sim import simulate

    if kind == "after warm-up":
        simulate(make_scenario(parse_size("3x8-visit"), 1))  # imports and first-call costs
    scenario = make_scenario(parse_size(size_text), seed)
    cpu, wall = time.process_time(), time.perf_counter()
    outcome = simulate(scenario, workers=1)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return {"wall": wall, "cpu": cpu, "digest": _digest(outcome.results, outcome.log_text)}


def _timed(argv: list[str], code_dir: str | None) -> tuple[float, float, str]:
    """Run ``argv`` in a fresh process on ``code_dir``'s code: its wall and CPU seconds (the
    parent's view, interpreter start included) and its stdout."""
    from launch_scripts.bench.checkouts import code_environment  # the parent's: see its docstring

    env, cwd = code_environment(code_dir)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    wall = time.perf_counter()
    done = subprocess.run(argv, env=env, cwd=cwd, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - wall
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 3):
        tail = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise SystemExit(f"coldstart: {argv[1:4]} on {code_dir or 'this code'} failed: {tail}")
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return wall, cpu, done.stdout


def run_child(kind: str, size_text: str, seed: int, code_dir: str | None) -> dict[str, Any]:
    """:func:`child` in a fresh process on ``code_dir``'s code (``None``: this code)."""
    from launch_scripts.bench.checkouts import script_command

    argv = ["coldstart", "--child", kind, size_text, str(seed)]
    wall, cpu, out = _timed(script_command(__file__, argv), code_dir)
    result: dict[str, Any] = json.loads(out.strip().splitlines()[-1])
    if kind == "process":
        result["wall"], result["cpu"] = wall, cpu
    return result


def run_cli(scenario: str, out_dir: str, code_dir: str | None) -> dict[str, Any]:
    """``meetmarket simulate SCENARIO --quiet --workers 1`` in a fresh process, end to end."""
    results, log = os.path.join(out_dir, "results.json"), os.path.join(out_dir, "log.jsonl")
    argv = [sys.executable, "-m", "launch_scripts.cli", "simulate", scenario, "--quiet", "--workers", "1"]
    wall, cpu, _ = _timed([*argv, "--out", results, "--log", log], code_dir)
    with open(results, "rb") as r, open(log, "rb") as g:
        digest = hashlib.sha256(r.read() + b"\0" + g.read()).hexdigest()
    return {"wall": wall, "cpu": cpu, "digest": digest}


def _load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "--child":
        print(json.dumps(child(argv[1], argv[2], int(argv[3]))))
        return 0
    from launch_scripts.bench.checkouts import add_sizes_argument, check_repeat_and_baseline, check_sizes

    parser = argparse.ArgumentParser(prog="coldstart", description=__doc__.splitlines()[0])
    add_sizes_argument(parser, DEFAULT_SIZES)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="generator seeds (default 0)")
    parser.add_argument("--baseline", metavar="DIR", help="another checkout to measure too, in the same run")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each (default 1)")
    add_markdown_argument(parser)
    args = parser.parse_args(argv)
    from launch_scripts.bench.market import make_scenario
    from launch_scripts.bench.scaling import parse_size

    check_sizes(parser, args.sizes)
    check_repeat_and_baseline(parser, args)
    codes: list[tuple[str, str | None]] = [("this", None)]
    if args.baseline is not None:
        codes.insert(0, ("baseline", args.baseline))
    print(f"before: {_load()}")
    runs: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    with tempfile.TemporaryDirectory(prefix="coldstart-") as scratch:
        cases: list[tuple[str, int, str]] = []
        for size in args.sizes:
            for seed in args.seeds:
                path = os.path.join(scratch, f"{size}-{seed}.toml")
                with open(path, "w") as f:
                    f.write(make_scenario(parse_size(size), seed).to_toml())
                cases.append((size, seed, path))
        for _ in range(args.repeat):
            for size, seed, path in cases:
                for code, code_dir in codes:
                    case = f"{size} seed {seed}"
                    for kind in ("after warm-up", "process"):
                        runs.setdefault((case, kind, code), []).append(run_child(kind, size, seed, code_dir))
                    runs.setdefault((case, "CLI", code), []).append(run_cli(path, scratch, code_dir))
            for code, code_dir in codes:
                runs.setdefault(("warehouse (bundled)", "CLI", code), []).append(
                    run_cli("warehouse", scratch, code_dir)
                )
    headers = ["instance", "measured", "code", "wall s", "CPU s", "same"]
    if args.baseline is not None:
        headers += ["baseline / this (wall)", "(CPU)"]
    rows: list[list[str]] = []
    for (case, kind, code), done in runs.items():
        first = runs[case, kind, codes[0][0]][0]["digest"]
        wall = statistics.median(r["wall"] for r in done)
        cpu = statistics.median(r["cpu"] for r in done)
        row = [case, kind, code, f"{wall:.2f}", f"{cpu:.2f}"]
        row.append("yes" if all(r["digest"] == first for r in done) else "NO")
        if args.baseline is not None:
            before = runs[case, kind, "baseline"]
            row += [
                f"{statistics.median(r['wall'] for r in before) / wall:.2f}",
                f"{statistics.median(r['cpu'] for r in before) / cpu:.2f}",
            ]
        rows.append(row)
    print_table(headers, rows, f"simulate in fresh processes (median of {args.repeat})")
    print(f"after: {_load()}")
    if args.markdown:
        print(markdown_table(headers, rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
