"""Benchmark: bounded vs exhaustive node-pair search for box pushing (paper Sec. IV).

    python -m launch_scripts.bench.search [--vertices 50 100 200 400] [--queries 20] [--seed 0]

For each random world (``launch_scripts.scenario.worldgen``), the same box-push queries — random box,
helper and goal, random speeds, the box sometimes immovable alone (``k_solo = 0``), the helper
sometimes slower than the box or busy for a while — are answered by
``box_push(..., search="bounded")`` and ``box_push(..., search="exhaustive")`` on the same
``World``, in the same run, alternating which goes first.  The table gives the medians over the
queries of the fraction of node pairs the bounded search evaluated and of both wall times, their
ratio, and the largest relative difference of the two finish times, which must be <= 1e-9: the
script exits 1 if any query differs more (or if only one search finds a plan).

Each world runs in a child process with a time budget, so a slow exhaustive search is cut off and
noted instead of hanging the benchmark.  Not a test: nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from launch_scripts.bench.child import stream_child
from launch_scripts.bench.tables import add_markdown_argument, markdown_table, print_table
from launch_scripts.scenario.worldgen import GeneratedWorld, Point, random_free_points, random_world

TOLERANCE = 1e-9


@dataclass(frozen=True)
class PushQuery:
    """One box-push problem: positions (m), speeds (m/s), ready times (s)."""

    box: Point
    k_solo: float
    box_ready: float
    helper: Point
    k_helper: float
    helper_ready: float
    goal: Point
    k_joint: float


def random_queries(spec: GeneratedWorld, count: int, rng: np.random.Generator) -> list[PushQuery]:
    """Mixed queries: every 4th box cannot move alone, every 3rd helper is slower than the box,
    every 5th helper is busy for a while before it can start."""
    pts = random_free_points(spec, 3 * count, rng)
    side = spec.bounds[2] - spec.bounds[0]
    out = []
    for i in range(count):
        k_solo = 0.0 if i % 4 == 0 else float(rng.uniform(0.3, 1.2))
        k_helper = (
            float(rng.uniform(0.15, 0.9)) * max(k_solo, 0.4) if i % 3 == 1 else float(rng.uniform(0.6, 2.0))
        )
        k_joint = float(rng.uniform(0.8, 1.6)) * max(k_solo, k_helper, 0.5)
        helper_ready = float(rng.uniform(0.0, side / 2)) if i % 5 == 2 else 0.0
        out.append(
            PushQuery(
                box=pts[3 * i],
                k_solo=k_solo,
                box_ready=0.0,
                helper=pts[3 * i + 1],
                k_helper=k_helper,
                helper_ready=helper_ready,
                goal=pts[3 * i + 2],
                k_joint=k_joint,
            )
        )
    return out


def solve(world: Any, q: PushQuery, search: str) -> tuple[float, float, Any]:
    """(wall seconds, CPU seconds, PushPlan) of one search."""
    from meetpoint import Mover, box_push

    box = Mover(q.box, q.k_solo, q.box_ready)
    helper = Mover(q.helper, q.k_helper, q.helper_ready)
    t0, c0 = time.perf_counter(), time.process_time()
    plan = box_push(world, box, helper, q.goal, q.k_joint, search=search)  # type: ignore[arg-type]
    return time.perf_counter() - t0, time.process_time() - c0, plan


def _child(spec: GeneratedWorld, queries: list[PushQuery], conn: Any) -> None:
    try:
        from meetpoint import World, load_compiled_kernel

        # Imports and the compiled kernel's load: once-per-process costs, outside the timing (both
        # searches run on the compiled kernel, as in a process that asked for it).
        load_compiled_kernel()
        warm = random_world(200, seed=4321)
        ww = World(**warm.as_kwargs())  # type: ignore[arg-type]
        for q in random_queries(warm, 2, np.random.default_rng(0)):
            solve(ww, q, "bounded")
            solve(ww, q, "exhaustive")

        t0 = time.perf_counter()
        world = World(**spec.as_kwargs())  # type: ignore[arg-type]
        conn.send(("world", time.perf_counter() - t0, len(getattr(world, "nodes", ()))))
        for i, q in enumerate(queries):
            order = ("bounded", "exhaustive") if i % 2 == 0 else ("exhaustive", "bounded")
            res = {s: solve(world, q, s) for s in order}
            (tb, cb, pb), (te, ce, pe) = res["bounded"], res["exhaustive"]
            conn.send(
                (
                    "query",
                    {
                        "bounded_s": tb,
                        "exhaustive_s": te,
                        "bounded_cpu": cb,
                        "exhaustive_cpu": ce,
                        "bounded_finish": pb.finish_time,
                        "exhaustive_finish": pe.finish_time,
                        "bounded_team": pb.team_finish_time,
                        "exhaustive_team": pe.team_finish_time,
                        "stats": dict(pb.stats),
                        "exhaustive_stats": dict(pe.stats),
                    },
                )
            )
        conn.send(("done",))
    except BaseException as exc:  # report, never hang the parent
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


@dataclass
class SizeResult:
    spec: GeneratedWorld
    queries: list[PushQuery]
    build_s: float | None = None
    nodes: int | None = None
    rows: list[dict[str, Any]] = field(default_factory=list)
    note: str = ""


def run_size(spec: GeneratedWorld, queries: list[PushQuery], budget_s: float) -> SizeResult:
    result = SizeResult(spec, queries)

    def on_message(msg: tuple[Any, ...]) -> bool:
        if msg[0] == "world":
            result.build_s, result.nodes = msg[1], msg[2]
        elif msg[0] == "query":
            result.rows.append(msg[1])
        else:
            return False
        return True

    def over_budget() -> str:
        return f"over budget {budget_s:.0f} s after {len(result.rows)}/{len(queries)} queries"

    note = stream_child(_child, (spec, queries), budget_s, on_message, over_budget)
    if note is not None:
        result.note = note
    return result


def relative_difference(a: float, b: float) -> float:
    """|a - b| relative to the larger magnitude; equal infinities (no plan in both) give 0."""
    if math.isinf(a) or math.isinf(b):
        return 0.0 if a == b else math.inf
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


def summarise(s: SizeResult) -> dict[str, Any]:
    rows = s.rows
    if not rows:
        return {"n": 0}
    frac = [r["stats"]["pairs_evaluated"] / max(r["stats"]["pairs_total"], 1) for r in rows]
    # k_solo = 0: the box cannot move alone, so its only node is its start: 1 pair, trivially 100 %
    nontrivial = [f for f, r in zip(frac, rows, strict=True) if r["stats"]["pairs_total"] > 1]
    diffs = [relative_difference(r["bounded_finish"], r["exhaustive_finish"]) for r in rows]
    team_diffs = [relative_difference(r["bounded_team"], r["exhaustive_team"]) for r in rows]
    tb = [r["bounded_s"] for r in rows]
    te = [r["exhaustive_s"] for r in rows]
    return {
        "n": len(rows),
        "pairs_total": statistics.median(r["stats"]["pairs_total"] for r in rows),
        "pairs_evaluated": statistics.median(r["stats"]["pairs_evaluated"] for r in rows),
        "fraction": statistics.median(frac),
        "fraction_max": max(nontrivial, default=math.nan),
        "bounded_s": statistics.median(tb),
        "exhaustive_s": statistics.median(te),
        "speedup_of_medians": statistics.median(te) / max(statistics.median(tb), 1e-12),
        "speedup_median": statistics.median(e / max(b, 1e-12) for b, e in zip(tb, te, strict=True)),
        "speedup_cpu": statistics.median(r["exhaustive_cpu"] for r in rows)
        / max(statistics.median(r["bounded_cpu"] for r in rows), 1e-12),
        "max_diff": max(diffs),
        "max_team_diff": max(team_diffs),
        "mismatches": sum(d > TOLERANCE for d in diffs),
        "k_solo_zero": sum(q.k_solo == 0 for q in s.queries[: len(rows)]),
        "team_wins": sum(
            r["exhaustive_team"] < r["exhaustive_finish"] + 1e-12 and math.isfinite(r["exhaustive_team"])
            for r in rows
        ),
    }


HEADERS = [
    "vertices",
    "nodes",
    "queries",
    "pairs total",
    "pairs evaluated",
    "evaluated / total (median; max of k_solo > 0)",
    "bounded ms",
    "exhaustive ms",
    "speedup (wall; cpu; median of ratios)",
    "max rel. finish diff",
    "note",
]
"""Counts and times are medians over the queries."""


def table_rows(sizes: list[SizeResult]) -> list[list[str]]:
    rows = []
    for s in sizes:
        m = summarise(s)
        if m["n"] == 0:
            rows.append([str(s.spec.vertex_count), str(s.nodes or "—"), "0", *["—"] * 7, s.note])
            continue
        note = s.note
        extra = f"k_solo=0: {m['k_solo_zero']}, team wins: {m['team_wins']}"
        note = f"{note}; {extra}" if note else extra
        if m["mismatches"]:
            note = f"{m['mismatches']} MISMATCHES; {note}"
        rows.append(
            [
                str(s.spec.vertex_count),
                str(s.nodes),
                str(m["n"]),
                f"{m['pairs_total']:.0f}",
                f"{m['pairs_evaluated']:.0f}",
                f"{100 * m['fraction']:.2f} %; {100 * m['fraction_max']:.2f} %",
                f"{1e3 * m['bounded_s']:.2f}",
                f"{1e3 * m['exhaustive_s']:.1f}",
                f"{m['speedup_of_medians']:.1f}x; {m['speedup_cpu']:.1f}x; {m['speedup_median']:.1f}x",
                f"{m['max_diff']:.1e}",
                note,
            ]
        )
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m launch_scripts.bench.search", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "--vertices",
        type=int,
        nargs="+",
        default=[50, 100, 200, 400],
        help="target obstacle vertex counts (default: 50 100 200 400)",
    )
    parser.add_argument("--queries", type=int, default=20, help="queries per world (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="seed for worlds and queries")
    parser.add_argument(
        "--budget",
        type=float,
        default=600.0,
        help="seconds one world may take (both searches, all queries) before it is cut off "
        "and noted in the table (default 600)",
    )
    add_markdown_argument(parser)
    parser.add_argument("--verbose", action="store_true", help="also print every query's numbers")
    args = parser.parse_args(argv)
    if args.queries < 1 or any(v < 3 for v in args.vertices) or args.budget <= 0:
        parser.error("--queries must be >= 1, --vertices >= 3 each, --budget > 0")

    sizes = []
    for v in args.vertices:
        spec = random_world(v, seed=args.seed + v)
        queries = random_queries(spec, args.queries, np.random.default_rng(args.seed + 3 * v))
        print(f"world of ~{v} vertices ...", file=sys.stderr, flush=True)
        sizes.append(run_size(spec, queries, args.budget))
    if args.verbose:
        for s in sizes:
            for q, r in zip(s.queries, s.rows, strict=False):
                st = r["stats"]
                print(
                    f"V={s.spec.vertex_count} k_solo={q.k_solo:.2f} k_helper={q.k_helper:.2f} "
                    f"k_joint={q.k_joint:.2f} helper_ready={q.helper_ready:.1f}: "
                    f"{st['pairs_evaluated']:.0f}/{st['pairs_total']:.0f} pairs, "
                    f"bounded {1e3 * r['bounded_s']:.2f} ms, "
                    f"exhaustive {1e3 * r['exhaustive_s']:.1f} ms, "
                    f"finish {r['bounded_finish']:.6f} / {r['exhaustive_finish']:.6f}"
                )
    rows = table_rows(sizes)
    print_table(
        HEADERS,
        rows,
        f"Box push: bounded vs exhaustive node-pair search "
        f"({args.queries} queries per world, seed {args.seed}, measured in the same run; "
        f"counts and times are medians over the queries)",
        left={len(HEADERS) - 1},
        width=220,
    )
    if args.markdown:
        print(markdown_table(HEADERS, rows))

    worst = max((summarise(s).get("max_diff", 0.0) for s in sizes), default=0.0)
    largest = max(sizes, key=lambda s: s.spec.vertex_count)
    m = summarise(largest)
    if m["n"]:
        print(
            f"at {largest.spec.vertex_count} vertices: {100 * m['fraction']:.2f} % of pairs "
            f"evaluated (goal <= 1 %: {'met' if m['fraction'] <= 0.01 else 'NOT met'}), "
            f"{m['speedup_of_medians']:.1f}x faster than exhaustive (wall; "
            f"{m['speedup_cpu']:.1f}x in CPU time) "
            f"(goal >= 50x: {'met' if m['speedup_of_medians'] >= 50 else 'NOT met'})"
        )
    print(
        f"largest relative finish-time difference bounded vs exhaustive: {worst:.2e} "
        f"({'ok' if worst <= TOLERANCE else 'FAIL'}, limit {TOLERANCE:g})"
    )
    return 0 if worst <= TOLERANCE else 1


if __name__ == "__main__":
    raise SystemExit(main())
