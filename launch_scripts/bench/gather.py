"""Benchmark: bounded vs exhaustive candidate search for the N-mover gathering (``gather``).

    python -m launch_scripts.bench.gather [--vertices 100 200 400] [--movers 3 5 8] [--queries 3]

For each random world (``launch_scripts.scenario.worldgen``) and team size N, the same queries — N random
starts, speeds 0.5-2 m/s, every other query with random ready times — are answered by
``gather(..., search="bounded")`` and ``gather(..., search="exhaustive")`` on the same ``World``
in the same child process (bounded first for every query, then exhaustive).  The table gives
medians over the queries of the candidate families (total, evaluated by the bounded search, the
fraction), of both wall times and of their ratio, and the largest relative difference of the
two gathering times, which must be <= 1e-9: the script exits 1 if any query differs more.

The exhaustive search scores every candidate of every family, which grows like N^3 nodes^3:
each (world, N) cell has a time budget; a cell whose exhaustive search did not finish notes the
speed-up the interrupted query had already reached (time it ran / bounded time).  Not a test:
nothing here asserts on time.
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
class GatherQuery:
    """N movers: positions (m), speeds (m/s), ready times (s)."""

    positions: tuple[Point, ...]
    speeds: tuple[float, ...]
    ready: tuple[float, ...]


def random_queries(spec: GeneratedWorld, n: int, count: int, rng: np.random.Generator) -> list[GatherQuery]:
    side = spec.bounds[2] - spec.bounds[0]
    out = []
    for q in range(count):
        pts = random_free_points(spec, n, rng)
        speeds = tuple(float(v) for v in rng.uniform(0.5, 2.0, n))
        ready = tuple(float(v) for v in rng.uniform(0, side / 8, n)) if q % 2 else (0.0,) * n
        out.append(GatherQuery(tuple(pts), speeds, ready))
    return out


def solve(world: Any, q: GatherQuery, search: str) -> tuple[float, Any]:
    from meetpoint import Mover
    from meetpoint.gather import gather

    movers = [Mover(p, k, s) for p, k, s in zip(q.positions, q.speeds, q.ready, strict=True)]
    t0 = time.perf_counter()
    g = gather(world, movers, search=search)  # type: ignore[arg-type]
    return time.perf_counter() - t0, g


def _child(spec: GeneratedWorld, queries: list[GatherQuery], conn: Any) -> None:
    try:
        from meetpoint import World

        # imports and first calls: once-per-process costs, outside the timing
        warm = random_world(30, seed=4321)
        ww = World(**warm.as_kwargs())  # type: ignore[arg-type]
        for q in random_queries(warm, 3, 1, np.random.default_rng(0)):
            solve(ww, q, "bounded")
        world = World(**spec.as_kwargs())  # type: ignore[arg-type]
        conn.send(("world", len(world.nodes)))
        for i, q in enumerate(queries):
            seconds, g = solve(world, q, "bounded")
            conn.send(("bounded", i, seconds, g.time, dict(g.stats)))
        for i, q in enumerate(queries):
            seconds, g = solve(world, q, "exhaustive")
            conn.send(("exhaustive", i, seconds, g.time, dict(g.stats)))
        conn.send(("done",))
    except BaseException as exc:  # report, never hang the parent
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


@dataclass
class Cell:
    spec: GeneratedWorld
    movers: int
    queries: list[GatherQuery]
    nodes: int | None = None
    bounded: dict[int, tuple[float, float, dict[str, float]]] = field(default_factory=dict)
    exhaustive: dict[int, tuple[float, float, dict[str, float]]] = field(default_factory=dict)
    note: str = ""
    cut_after: float | None = None  # seconds the interrupted search had run when cut off


def run_cell(spec: GeneratedWorld, n: int, queries: list[GatherQuery], budget_s: float) -> Cell:
    cell = Cell(spec, n, queries)
    started = time.monotonic()
    last = [started]

    def on_message(msg: tuple[Any, ...]) -> bool:
        last[0] = time.monotonic()
        if msg[0] == "world":
            cell.nodes = msg[1]
        elif msg[0] in ("bounded", "exhaustive"):
            getattr(cell, msg[0])[msg[1]] = (msg[2], msg[3], msg[4])
        else:
            return False
        return True

    def over_budget() -> str:
        # the search under way started with the last message; it ran until the budget ran out
        cell.cut_after = started + budget_s - last[0]
        return (
            f"budget {budget_s:.0f} s: exhaustive finished {len(cell.exhaustive)}/{len(queries)}, "
            f"bounded {len(cell.bounded)}/{len(queries)}"
        )

    note = stream_child(_child, (spec, queries), budget_s, on_message, over_budget)
    cell.note = note or ""
    return cell


def relative_difference(a: float, b: float) -> float:
    if math.isinf(a) or math.isinf(b):
        return 0.0 if a == b else math.inf
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


HEADERS = [
    "vertices",
    "nodes",
    "N",
    "queries",
    "candidates total",
    "evaluated (bounded)",
    "evaluated / total (median; max)",
    "points scored",
    "bounded ms",
    "exhaustive ms",
    "speed-up (median of ratios)",
    "max rel. time diff",
    "note",
]
"""Counts and times are medians over the queries each search finished."""


def summarise(c: Cell) -> dict[str, Any]:
    b = c.bounded
    if not b:
        return {"n": 0}
    frac = [st["candidates_evaluated"] / st["candidates_total"] for _, _, st in b.values()]
    both = [i for i in b if i in c.exhaustive]
    diffs = [relative_difference(b[i][1], c.exhaustive[i][1]) for i in both]
    ratios = [c.exhaustive[i][0] / max(b[i][0], 1e-12) for i in both]
    return {
        "n": len(b),
        "total": statistics.median(st["candidates_total"] for _, _, st in b.values()),
        "evaluated": statistics.median(st["candidates_evaluated"] for _, _, st in b.values()),
        "fraction": statistics.median(frac),
        "fraction_max": max(frac),
        "scored": statistics.median(st["points_scored"] for _, _, st in b.values()),
        "bounded_s": statistics.median(s for s, _, _ in b.values()),
        "exhaustive_s": statistics.median(c.exhaustive[i][0] for i in both) if both else math.nan,
        "speedup": statistics.median(ratios) if ratios else math.nan,
        "compared": len(both),
        "max_diff": max(diffs, default=0.0),
        "mismatches": sum(d > TOLERANCE for d in diffs),
    }


def table_rows(cells: list[Cell]) -> list[list[str]]:
    rows = []
    for c in cells:
        m = summarise(c)
        if m["n"] == 0:
            rows.append(
                [str(c.spec.vertex_count), str(c.nodes or "—"), str(c.movers), "0", *["—"] * 8, c.note]
            )
            continue
        note = c.note
        cut = len(c.exhaustive)  # the exhaustive run under way when the budget ran out
        if c.cut_after is not None and len(c.bounded) == len(c.queries) and cut in c.bounded:
            floor = c.cut_after / max(c.bounded[cut][0], 1e-12)
            extra = (
                f"exhaustive query {cut + 1} cut after {c.cut_after:.0f} s, bounded took "
                f"{1e3 * c.bounded[cut][0]:.0f} ms there (speed-up >= {floor:.0f}x)"
            )
            note = f"{note}; {extra}" if note else extra
        if m["mismatches"]:
            note = f"{m['mismatches']} MISMATCHES; {note}"
        rows.append(
            [
                str(c.spec.vertex_count),
                str(c.nodes),
                str(c.movers),
                str(m["n"]),
                f"{m['total']:.3g}",
                f"{m['evaluated']:.0f}",
                f"{100 * m['fraction']:.3f} %; {100 * m['fraction_max']:.3f} %",
                f"{m['scored']:.0f}",
                f"{1e3 * m['bounded_s']:.0f}",
                "—" if m["compared"] == 0 else f"{1e3 * m['exhaustive_s']:.0f} ({m['compared']})",
                "—" if m["compared"] == 0 else f"{m['speedup']:.0f}x",
                "—" if m["compared"] == 0 else f"{m['max_diff']:.1e}",
                note,
            ]
        )
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m launch_scripts.bench.gather", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "--vertices",
        type=int,
        nargs="+",
        default=[100, 200, 400],
        help="target obstacle vertex counts (default: 100 200 400)",
    )
    parser.add_argument(
        "--movers", type=int, nargs="+", default=[3, 5, 8], help="team sizes N (default: 3 5 8)"
    )
    parser.add_argument("--queries", type=int, default=3, help="queries per world and N (default 3)")
    parser.add_argument("--seed", type=int, default=0, help="seed for worlds and queries")
    parser.add_argument(
        "--budget",
        type=float,
        default=300.0,
        help="seconds one (world, N) cell may take, both searches (default 300)",
    )
    add_markdown_argument(parser)
    args = parser.parse_args(argv)
    if args.queries < 1 or any(v < 3 for v in args.vertices) or any(n < 2 for n in args.movers):
        parser.error("--queries must be >= 1, --vertices >= 3 each, --movers >= 2 each")
    if args.budget <= 0:
        parser.error("--budget must be > 0 seconds")

    cells = []
    for v in args.vertices:
        spec = random_world(v, seed=args.seed + v)
        for n in args.movers:
            queries = random_queries(spec, n, args.queries, np.random.default_rng(args.seed + 7 * v + n))
            print(f"world of ~{v} vertices, N = {n} ...", file=sys.stderr, flush=True)
            cells.append(run_cell(spec, n, queries, args.budget))
    rows = table_rows(cells)
    print_table(
        HEADERS,
        rows,
        f"gather: bounded vs exhaustive candidate search ({args.queries} queries per cell, "
        f"seed {args.seed}, same run; medians)",
        left={len(HEADERS) - 1},
        width=240,
    )
    if args.markdown:
        print(markdown_table(HEADERS, rows))
    worst = max((summarise(c).get("max_diff", 0.0) for c in cells), default=0.0)
    largest = [c for c in cells if c.spec.vertex_count == max(x.spec.vertex_count for x in cells)]
    fracs = [summarise(c)["fraction"] for c in largest if summarise(c)["n"]]
    if fracs:
        print(
            f"at {largest[0].spec.vertex_count} vertices: median fraction evaluated per N "
            f"{', '.join(f'{100 * f:.3f} %' for f in fracs)} (goal <= 1 %: "
            f"{'met' if max(fracs) <= 0.01 else 'NOT met'})"
        )
    print(
        f"largest relative difference bounded vs exhaustive: {worst:.2e} "
        f"({'ok' if worst <= TOLERANCE else 'FAIL'}, limit {TOLERANCE:g})"
    )
    return 0 if worst <= TOLERANCE else 1


if __name__ == "__main__":
    raise SystemExit(main())
