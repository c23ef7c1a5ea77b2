"""Benchmark: meetpoint.World against extremitypathfinder and pyvisgraph on random worlds.

    python -m launch_scripts.bench.geometry [--vertices 100 400 1000] [--queries 30] [--seed 0]

For each world size, every engine builds its visibility graph for the same obstacles and answers
the same shortest-path queries between random free points, in the same run.  Each engine runs in
a fresh child process (same starting state for all, and a slow engine can be stopped at its time
budget instead of hanging the benchmark).  The table gives build time, median query time, the
ratios ``engine / ref`` (ref is the first engine, World by default: how many times faster World
is) and the largest relative path-length difference against ref.  Path lengths of every two
engines must agree to 1e-9 relative: the script exits 1 if any pair differs more.

World's query is ``world.path(a, b)`` (the polyline, like the baselines return), and the length
compared is ``world.distance(a, b)``; the script also checks that the two agree.

``world-numba`` is World with its compiled (numba) segment kernel loaded
(``meetpoint.load_compiled_kernel()``, which a process has to ask for); ``world`` is World as
every process runs it, on the numpy kernel.

A second table gives each engine's *first* build in a fresh process, before anything is
warmed: once with an empty numba cache (``NUMBA_CACHE_DIR`` pointed at a new directory: the first
run after installation) and once with that cache filled, next to the warm build of the main table,
with the ratios cold / warm and cached / warm.

``--profile`` additionally runs World's build and queries on the largest world under cProfile and
prints the hotspots.  Not a test: nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import itertools
import math
import os
import pstats
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from launch_scripts.bench.child import stream_child
from launch_scripts.bench.tables import add_markdown_argument
from launch_scripts.scenario.worldgen import GeneratedWorld, Point, random_free_points, random_world
from meetpoint.types import polyline_length

ENGINES = ("world", "world-numba", "extremitypathfinder", "pyvisgraph")
WARM_VERTICES = 200
TOLERANCE = 1e-9
Query = Callable[[Point, Point], tuple[float, list[Point]]]


# --- engines: build(spec) -> query(a, b) -> (length, path) ------------------------------------


def build_world(spec: GeneratedWorld) -> Query:
    from meetpoint import World

    world = World(**spec.as_kwargs())  # type: ignore[arg-type]
    prepare = getattr(world, "prepare", None)  # World may build its graph lazily; force it here
    if callable(prepare):
        prepare()

    def query(a: Point, b: Point) -> tuple[float, list[Point]]:
        path = world.path(a, b)
        return world.distance(a, b), [tuple(p) for p in path]  # type: ignore[misc]

    def timed_query(a: Point, b: Point) -> list[Point]:
        return world.path(a, b)

    query.timed = timed_query  # type: ignore[attr-defined]
    return query


def build_world_numba(spec: GeneratedWorld) -> Query:
    from meetpoint import load_compiled_kernel

    load_compiled_kernel()  # imports numba and compiles the kernel, or loads it from the cache
    return build_world(spec)


def build_extremitypathfinder(spec: GeneratedWorld) -> Query:
    from extremitypathfinder import PolygonEnvironment

    xmin, ymin, xmax, ymax = spec.bounds
    boundary = [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]  # counter-clockwise
    holes = [list(reversed(o)) for o in spec.obstacles]  # holes clockwise, as it requires
    env = PolygonEnvironment()
    env.store(boundary, holes, validate=False)

    def query(a: Point, b: Point) -> tuple[float, list[Point]]:
        path, length = env.find_shortest_path(a, b)
        if length is None:
            return math.inf, []
        return float(length), [(float(x), float(y)) for x, y in path]

    return query


def build_pyvisgraph(spec: GeneratedWorld) -> Query:
    # pyvisgraph has no outer boundary.  That is harmless here: obstacles lie inside the convex
    # bounds, so every shortest path between points in the bounds stays inside them (its corners
    # are obstacle corners, and the bounds are convex).
    import threading

    import pyvisgraph as vg
    from tqdm import tqdm

    tqdm.set_lock(threading.RLock())  # its default multiprocessing lock leaks semaphores at exit
    graph = vg.VisGraph()
    graph.build([[vg.Point(x, y) for x, y in o] for o in spec.obstacles], status=False)

    def query(a: Point, b: Point) -> tuple[float, list[Point]]:
        path = graph.shortest_path(vg.Point(*a), vg.Point(*b))
        pts = [(float(p.x), float(p.y)) for p in path]
        return polyline_length(pts), pts

    return query


BUILDERS: dict[str, Callable[[GeneratedWorld], Query]] = {
    "world": build_world,
    "world-numba": build_world_numba,
    "extremitypathfinder": build_extremitypathfinder,
    "pyvisgraph": build_pyvisgraph,
}


def engine_version(engine: str) -> str:
    from importlib import metadata

    if engine == "world":
        return "meetmarket " + metadata.version("meetmarket")
    if engine == "world-numba":
        return "world-numba: numba " + metadata.version("numba")
    note = ""
    if engine == "extremitypathfinder":
        try:
            import numba  # noqa: F401
        except ImportError:
            note = ", no numba"
        else:
            note = ", numba"
    return f"{engine} {metadata.version(engine)}{note}"


# --- the child process ----------------------------------------------------------------------


def _child(
    engine: str, spec: GeneratedWorld, pairs: list[tuple[Point, Point]], warm_up: bool, conn: Any
) -> None:
    """Warm up (imports, numba compilation or cache loading: once-per-process costs) unless
    ``warm_up`` is False, then time the build and each query, in wall and CPU seconds; stream the
    results to the parent.  Without the warm-up the first build includes the engine's import and
    whatever numba has to compile or load: what a user's first call in a fresh process costs."""
    try:
        builder = BUILDERS[engine]
        if warm_up:
            warm = random_world(WARM_VERTICES, seed=12345)
            warm_q = builder(warm)
            for a, b in itertools.pairwise(random_free_points(warm, 3, np.random.default_rng(1))):
                warm_q(a, b)

        t0, c0 = time.perf_counter(), time.process_time()
        query = builder(spec)
        conn.send(("build", time.perf_counter() - t0, time.process_time() - c0))
        timed = getattr(query, "timed", query)
        for a, b in pairs:
            t0, c0 = time.perf_counter(), time.process_time()
            timed(a, b)
            elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
            length, path = query(a, b)
            conn.send(("query", elapsed, cpu, length, path))
        conn.send(("done",))
    except BaseException as exc:  # report, never hang the parent
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


@dataclass
class EngineResult:
    engine: str
    build_s: float | None = None
    build_cpu: float | None = None
    query_s: list[float] = field(default_factory=list)
    query_cpu: list[float] = field(default_factory=list)
    lengths: list[float] = field(default_factory=list)
    paths: list[list[Point]] = field(default_factory=list)
    note: str = ""

    @property
    def query_median(self) -> float | None:
        return statistics.median(self.query_s) if self.query_s else None

    @property
    def query_cpu_median(self) -> float | None:
        return statistics.median(self.query_cpu) if self.query_cpu else None


def run_engine(
    engine: str, spec: GeneratedWorld, pairs: list[tuple[Point, Point]], budget_s: float, warm_up: bool = True
) -> EngineResult:
    """Run one engine in a spawned child; stop it once it has used ``budget_s`` seconds."""
    result = EngineResult(engine)

    def on_message(msg: tuple[Any, ...]) -> bool:
        if msg[0] == "build":
            result.build_s, result.build_cpu = msg[1], msg[2]
        elif msg[0] == "query":
            result.query_s.append(msg[1])
            result.query_cpu.append(msg[2])
            result.lengths.append(msg[3])
            result.paths.append(msg[4])
        else:
            return False
        return True

    def over_budget() -> str:
        if result.build_s is None:
            return f"over budget {budget_s:.0f} s: build not finished"
        return f"over budget {budget_s:.0f} s: {len(result.query_s)}/{len(pairs)} queries"

    note = stream_child(_child, (engine, spec, pairs, warm_up), budget_s, on_message, over_budget)
    if note is not None:
        result.note = note
    return result


# --- comparison and table -------------------------------------------------------------------


def max_relative_difference(ref: list[float], other: list[float]) -> float | None:
    """Largest |other - ref| / ref over the queries both answered (None if none)."""
    diffs = [
        abs(o - r) / max(r, 1e-300)
        for r, o in zip(ref, other, strict=False)
        if math.isfinite(r) and math.isfinite(o)
    ]
    mismatched_reachability = any(
        math.isfinite(r) != math.isfinite(o) for r, o in zip(ref, other, strict=False)
    )
    if mismatched_reachability:
        return math.inf
    return max(diffs) if diffs else None


@dataclass
class FirstRun:
    """One engine's first build in a fresh process: with an empty numba cache, then a filled one."""

    cold: EngineResult
    cached: EngineResult


@dataclass
class SizeResult:
    target: int
    spec: GeneratedWorld
    results: dict[str, EngineResult]
    world_self_diff: float | None  # World: distance() vs length of path()
    first: dict[str, FirstRun] = field(default_factory=dict)


def first_runs(
    engine: str, spec: GeneratedWorld, pairs: list[tuple[Point, Point]], budget_s: float
) -> FirstRun:
    """Two fresh children without warm-up sharing a new numba cache directory: the first finds it
    empty (a first run after installation: numba compiles), the second finds it filled."""
    saved = os.environ.get("NUMBA_CACHE_DIR")
    with tempfile.TemporaryDirectory(prefix="bench-numba-") as cache_dir:
        os.environ["NUMBA_CACHE_DIR"] = cache_dir  # inherited by the spawned children
        try:
            cold = run_engine(engine, spec, pairs[:1], budget_s, warm_up=False)
            cached = run_engine(engine, spec, pairs[:1], budget_s, warm_up=False)
        finally:
            if saved is None:
                os.environ.pop("NUMBA_CACHE_DIR", None)
            else:
                os.environ["NUMBA_CACHE_DIR"] = saved
    return FirstRun(cold, cached)


def bench_size(
    target: int, queries: int, seed: int, engines: Sequence[str], budget_s: float, first: bool = True
) -> SizeResult:
    spec = random_world(target, seed=seed + target)
    rng = np.random.default_rng(seed + 7 * target + 1)
    pts = random_free_points(spec, 2 * queries, rng)
    pairs = [(pts[2 * i], pts[2 * i + 1]) for i in range(queries)]
    firsts = {e: first_runs(e, spec, pairs, budget_s) for e in engines} if first else {}
    results = {e: run_engine(e, spec, pairs, budget_s) for e in engines}
    self_diff = None  # World: distance() against the length of the polyline path()
    w = results.get("world")
    if w is not None and w.paths:
        self_diff = max_relative_difference(w.lengths, [polyline_length(p) for p in w.paths])
    return SizeResult(target, spec, results, self_diff, firsts)


def _fmt_s(v: float | None, scale: float = 1.0, digits: int = 3) -> str:
    return "—" if v is None else f"{v * scale:.{digits}f}"


def _fmt_ratio(num: float | None, den: float | None) -> str:
    if num is None or den is None or den <= 0:
        return "—"
    return f"{num / den:.1f}x"


def _fmt_diff(v: float | None) -> str:
    return "—" if v is None else ("unreachable mismatch" if math.isinf(v) else f"{v:.1e}")


def table_rows(sizes: list[SizeResult]) -> list[list[str]]:
    """One row per (world, engine); ratios and differences against the first engine run."""
    rows = []
    for s in sizes:
        ref_name = next(iter(s.results))
        ref = s.results[ref_name]
        for engine, r in s.results.items():
            if engine == ref_name:
                diff = s.world_self_diff if engine == "world" else None
                build_ratio = query_ratio = "1.0x; 1.0x"
            else:
                diff = max_relative_difference(ref.lengths, r.lengths)
                build_ratio = (
                    f"{_fmt_ratio(r.build_s, ref.build_s)}; {_fmt_ratio(r.build_cpu, ref.build_cpu)}"
                )
                query_ratio = (
                    f"{_fmt_ratio(r.query_median, ref.query_median)}; "
                    f"{_fmt_ratio(r.query_cpu_median, ref.query_cpu_median)}"
                )
            rows.append(
                [
                    str(s.spec.vertex_count),
                    str(len(s.spec.obstacles)),
                    engine,
                    f"{_fmt_s(r.build_s)}; {_fmt_s(r.build_cpu)}",
                    f"{_fmt_s(r.query_median, 1e3, 2)}; {_fmt_s(r.query_cpu_median, 1e3, 2)}",
                    build_ratio,
                    query_ratio,
                    _fmt_diff(diff),
                    r.note,
                ]
            )
    return rows


FIRST_HEADERS = [
    "vertices",
    "engine",
    "cold: first build s, empty numba cache (wall; cpu)",
    "first build s, numba cache filled (wall; cpu)",
    "warm build s (wall; cpu)",
    "cold / warm (wall; cpu)",
    "cached / warm (wall; cpu)",
    "cold first query ms",
    "note",
]


def first_rows(sizes: list[SizeResult]) -> list[list[str]]:
    """One row per (world, engine): the first build in a fresh process against the warm build.

    "cold" is the first run after installation (nothing compiled yet); "cached" a later fresh
    process; "warm" the build after the process has already built one world (the main table)."""
    rows = []
    for s in sizes:
        for engine, f in s.first.items():
            warm = s.results[engine]
            notes = "; ".join(n for n in (f.cold.note, f.cached.note) if n)
            rows.append(
                [
                    str(s.spec.vertex_count),
                    engine,
                    f"{_fmt_s(f.cold.build_s)}; {_fmt_s(f.cold.build_cpu)}",
                    f"{_fmt_s(f.cached.build_s)}; {_fmt_s(f.cached.build_cpu)}",
                    f"{_fmt_s(warm.build_s)}; {_fmt_s(warm.build_cpu)}",
                    f"{_fmt_ratio(f.cold.build_s, warm.build_s)}; "
                    f"{_fmt_ratio(f.cold.build_cpu, warm.build_cpu)}",
                    f"{_fmt_ratio(f.cached.build_s, warm.build_s)}; "
                    f"{_fmt_ratio(f.cached.build_cpu, warm.build_cpu)}",
                    _fmt_s(f.cold.query_s[0] if f.cold.query_s else None, 1e3, 2),
                    notes,
                ]
            )
    return rows


HEADERS = [
    "vertices",
    "obstacles",
    "engine",
    "build s (wall; cpu)",
    "query median ms (wall; cpu)",
    "build / ref (wall; cpu)",
    "query / ref (wall; cpu)",
    "max rel. length diff vs ref",
    "note",
]


def print_table(rows: list[list[str]], title: str, headers: Sequence[str] = HEADERS) -> None:
    try:
        from rich.console import Console
        from rich.table import Table
    except ImportError:  # pragma: no cover - rich is a dependency, but keep plain output possible
        print(title)
        widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]
        print("  ".join(h.ljust(w) for h, w in zip(headers, widths, strict=True)))
        for r in rows:
            print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))
        return
    table = Table(title=title)
    for h in headers:
        table.add_column(h, justify="left" if h in ("engine", "note") else "right")
    for r in rows:
        table.add_row(*r)
    Console(width=200).print(table)


def markdown_table(rows: list[list[str]], headers: Sequence[str] = HEADERS) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def profile_world(spec: GeneratedWorld, pairs: list[tuple[Point, Point]], top: int = 25) -> str:
    """cProfile of World's build and its queries on ``spec``; the hotspots as text."""
    warm = random_world(WARM_VERTICES, seed=12345)  # once-per-process costs out of the profile
    build_world(warm)(*random_free_points(warm, 2, np.random.default_rng(1)))
    prof = cProfile.Profile()
    prof.enable()
    query = build_world(spec)
    timed = getattr(query, "timed", query)
    for a, b in pairs:
        timed(a, b)
    prof.disable()
    out = io.StringIO()
    stats = pstats.Stats(prof, stream=out).strip_dirs()
    out.write("== by own time (tottime) ==\n")
    stats.sort_stats("tottime").print_stats(top)
    out.write("== by cumulative time ==\n")
    stats.sort_stats("cumulative").print_stats(top)
    return out.getvalue()


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m launch_scripts.bench.geometry", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "--vertices",
        type=int,
        nargs="+",
        default=[100, 400, 1000],
        help="target obstacle vertex counts (default: 100 400 1000)",
    )
    parser.add_argument("--queries", type=int, default=30, help="queries per world (default 30)")
    parser.add_argument("--seed", type=int, default=0, help="seed for worlds and queries")
    parser.add_argument("--engines", nargs="+", choices=ENGINES, default=list(ENGINES))
    parser.add_argument(
        "--budget",
        type=float,
        default=300.0,
        help="seconds one engine may spend on one world (build + queries) "
        "before it is stopped and noted in the table (default 300)",
    )
    parser.add_argument(
        "--profile",
        nargs="?",
        type=int,
        const=0,
        default=None,
        metavar="VERTICES",
        help="also cProfile World on one of the worlds (default: the largest) and print the hotspots",
    )
    add_markdown_argument(parser)
    parser.add_argument(
        "--no-first-run",
        action="store_true",
        help="skip the first-build-in-a-fresh-process table (cold and cached numba cache)",
    )
    args = parser.parse_args(argv)
    if args.queries < 1 or any(v < 3 for v in args.vertices) or args.budget <= 0:
        parser.error("--queries must be >= 1, --vertices >= 3 each, --budget > 0")

    sizes = []
    for v in args.vertices:
        print(f"world of ~{v} vertices ...", file=sys.stderr, flush=True)
        sizes.append(bench_size(v, args.queries, args.seed, args.engines, args.budget, not args.no_first_run))
    rows = table_rows(sizes)
    versions = ", ".join(engine_version(e) for e in args.engines)
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    print_table(
        rows,
        f"Visibility graph build and shortest-path query ({args.queries} queries, "
        f"seed {args.seed}; ref = {args.engines[0]}; {versions}; load average {load} on "
        f"{os.cpu_count()} CPUs)",
    )
    if args.markdown:
        print(markdown_table(rows))
    if not args.no_first_run:
        first = first_rows(sizes)
        print_table(
            first,
            "First build in a fresh process (incl. what the engine imports on first use): cold = empty "
            "numba cache (first run after installation), cached = numba cache filled; warm = the main "
            "table's build",
            FIRST_HEADERS,
        )
        if args.markdown:
            print(markdown_table(first, FIRST_HEADERS))

    worst = 0.0
    for s in sizes:
        answered = [r for r in s.results.values() if r.lengths]
        for i, r in enumerate(answered):  # every pair of engines, not just against the reference
            for other in answered[i + 1 :]:
                worst = max(worst, max_relative_difference(r.lengths, other.lengths) or 0.0)
        worst = max(worst, s.world_self_diff or 0.0)
    largest = max(sizes, key=lambda s: s.spec.vertex_count)
    ref = largest.results.get("world")
    epf = largest.results.get("extremitypathfinder")
    if ref and epf and ref.build_s and epf.build_s and ref.query_median and epf.query_median:
        b = epf.build_s / ref.build_s
        q = epf.query_median / ref.query_median
        print(
            f"at {largest.spec.vertex_count} vertices World vs extremitypathfinder: build {b:.1f}x "
            f"(goal 15x: {'met' if b >= 15 else 'NOT met'}), query {q:.1f}x "
            f"(goal 10x: {'met' if q >= 10 else 'NOT met'})"
        )
        if ref.build_cpu and epf.build_cpu and ref.query_cpu_median and epf.query_cpu_median:
            print(
                f"(CPU time: build {epf.build_cpu / ref.build_cpu:.1f}x, "
                f"query {epf.query_cpu_median / ref.query_cpu_median:.1f}x)"
            )
    print(
        f"largest relative path-length difference between any two engines: {worst:.2e} "
        f"({'ok' if worst <= TOLERANCE else 'FAIL'}, limit {TOLERANCE:g})"
    )

    if args.profile is not None and "world" in args.engines:
        chosen = next((s for s in sizes if s.target == args.profile), largest)
        rng = np.random.default_rng(args.seed)
        pts = random_free_points(chosen.spec, 2 * args.queries, rng)
        pairs = [(pts[2 * i], pts[2 * i + 1]) for i in range(args.queries)]
        print(f"== cProfile of World on the {chosen.spec.vertex_count}-vertex world ==")
        print(profile_world(chosen.spec, pairs))
    return 0 if worst <= TOLERANCE else 1


if __name__ == "__main__":
    raise SystemExit(main())
