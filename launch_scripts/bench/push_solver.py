"""The box-push solver on the questions a market asks it: ``python -m launch_scripts.bench.push_solver``.

One ``simulate`` of a generated instance (as :mod:`launch_scripts.bench.scaling` makes it) records
every :func:`meetpoint.box_push` call the robots make (world, movers, goal, joint speed); the
calls are then answered again, in a fresh process per run, by this code and, with ``--baseline
DIR``, by the code in another checkout (e.g. ``git worktree add ../before main``), alternating
``--repeat`` times.  Each run imports numba first, so every answer comes from the compiled search
(``--numpy``: never import it, so the numpy search answers).  The table gives CPU seconds (median
of the runs), the median per call, and whether every plan (all fields but the wall-clock stat)
is the same to the bit as this code's first run.  Nothing here asserts; the machine may be
shared, so compare the columns of one run only.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import pickle
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence
from typing import Any

from launch_scripts.bench.tables import markdown_table, print_table


def record(size_text: str, seed: int, path: str) -> int:
    """Simulate the instance with ``box_push`` wrapped; pickle its calls to ``path``."""
    import agents.routes as routes
    from launch_scripts.bench.market import make_scenario
    from launch_scripts.bench.scaling import parse_size
    from launch_scripts.drive.sim import simulate

    calls: list[tuple[Any, ...]] = []
    namespace = vars(routes)  # the name the robots' geometry calls the solver by
    solve = namespace["box_push"]

    def recorded(*args: Any) -> Any:
        calls.append(args)
        return solve(*args)

    namespace["box_push"] = recorded
    try:
        simulate(make_scenario(parse_size(size_text), seed))
    finally:
        namespace["box_push"] = solve
    with open(path, "wb") as out:
        pickle.dump(calls, out)
    return len(calls)


def replay(path: str, numpy_only: bool) -> dict[str, Any]:
    """Answer the recorded calls: CPU s in all, the median per call, a digest of every plan."""
    if not numpy_only:
        import numba  # noqa: F401  (loaded first: the compiled search from the first call)
    from meetpoint import box_push

    with open(path, "rb") as src:
        calls = pickle.load(src)
    digest = hashlib.sha256()
    times: list[float] = []
    for args in calls:
        start = time.process_time()
        try:
            plan: Any = box_push(*args)
            answer = repr((plan.solo_finish_time, plan.team_finish_time, plan.meet, plan.box_route))
            answer += repr(sorted((k, v) for k, v in plan.stats.items() if k != "seconds"))
        except Exception as exc:  # the same refusal is part of the same answer
            answer = f"{type(exc).__name__}: {exc}"
        times.append(time.process_time() - start)
        digest.update(answer.encode())
    return {"cpu": sum(times), "median": statistics.median(times), "digest": digest.hexdigest()}


def run_child(code_dir: str | None, path: str, numpy_only: bool) -> dict[str, Any]:
    """:func:`replay` in a fresh process, on the code in ``code_dir`` (``None``: this code)."""
    from launch_scripts.bench.checkouts import run_child as run_file

    argv = ["push_solver", "--child", path, "numpy" if numpy_only else "compiled"]
    return run_file(__file__, argv, code_dir)


def main(argv: Sequence[str] | None = None) -> int:
    args_in = list(sys.argv[1:] if argv is None else argv)
    if args_in[:1] == ["--child"]:
        print(json.dumps(replay(args_in[1], args_in[2] == "numpy")))
        return 0
    parser = argparse.ArgumentParser(
        prog="python -m launch_scripts.bench.push_solver", description=__doc__.split("\n\n")[0]
    )
    from launch_scripts.bench.checkouts import add_arguments, check_arguments

    add_arguments(parser, "10x40-mixed")
    parser.add_argument("--numpy", action="store_true", help="do not load numba: the numpy search")
    args = parser.parse_args(args_in)
    check_arguments(parser, args)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "calls.pickle")
        count = record(args.size, args.seed, path)
        runs: dict[str, list[dict[str, Any]]] = {"baseline": [], "this": []}
        for _ in range(args.repeat):
            if args.baseline is not None:
                runs["baseline"].append(run_child(args.baseline, path, args.numpy))
            runs["this"].append(run_child(None, path, args.numpy))
    reference = runs["this"][0]["digest"]
    rows = [
        [
            name,
            f"{statistics.median(r['cpu'] for r in found):.2f}",
            f"{1e3 * statistics.median(r['median'] for r in found):.2f}",
            "yes" if all(r["digest"] == reference for r in found) else "NO",
        ]
        for name, found in runs.items()
        if found
    ]
    headers = ["code", "CPU s", "ms / call (median)", "same plans"]
    search = "numpy" if args.numpy else "compiled"
    title = f"{count} box_push calls of simulate {args.size} seed {args.seed}, {search} search"
    title += f" (median of {args.repeat})"
    print_table(headers, rows, title, left=(0,), title_justify="left")
    if args.markdown:
        print(markdown_table(headers, rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
