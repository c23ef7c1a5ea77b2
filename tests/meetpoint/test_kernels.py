"""The numpy and compiled segment-visibility kernels agree bit for bit, and match shapely.

Every process runs the numpy kernel (its grid search for crossings on large jobs), and one that
loaded the compiled kernel runs that, so they must give identical answers, touching cases
included.  Segments and edges are drawn on a small lattice (shared endpoints, collinear overlaps,
a vertex on an edge are then common) and scaled to 1e-6 .. 1e6 m.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from meetpoint._compiled import segment_status_compiled
from meetpoint._kernels import (
    BLOCKED,
    DEGENERATE,
    FREE,
    _crossing_found,
    _status_dense,
    _status_numpy,
    _status_searched,
    load_compiled_kernel,
)
from tests.support.search_kernels import built_ahead

lattice = st.tuples(st.integers(0, 6), st.integers(0, 6))


@settings(max_examples=150, deadline=None)
@given(
    segments=st.lists(st.tuples(lattice, lattice), min_size=1, max_size=12),
    edges=st.lists(st.tuples(lattice, lattice), min_size=1, max_size=12),
    exponent=st.integers(-6, 5),
)
def test_numpy_and_compiled_kernels_agree_and_match_shapely(
    segments: list[tuple[tuple[int, int], tuple[int, int]]],
    edges: list[tuple[tuple[int, int], tuple[int, int]]],
    exponent: int,
) -> None:
    s = 10.0**exponent
    base_seg = np.array(segments, dtype=np.float64)  # (S, 2, 2), exact small integers
    base_edg = np.array(edges, dtype=np.float64).reshape(-1, 4)
    seg, edg = base_seg * s, base_edg * s
    starts, ends = np.ascontiguousarray(seg[:, 0]), np.ascontiguousarray(seg[:, 1])
    fast = _status_numpy(starts, ends, edg, 1e-10 * 6 * s)
    compiled = segment_status_compiled(starts, ends, edg, 1e-10 * 6 * s)
    assert np.array_equal(fast, compiled), (fast, compiled)
    ahead = built_ahead().segment_status_compiled(starts, ends, edg, 1e-10 * 6 * s)
    assert ahead.tobytes() == compiled.tobytes(), (ahead, compiled)
    searched = _status_searched(starts, ends, edg, 1e-10 * 6 * s)  # the grid of large jobs
    assert np.array_equal(searched, compiled), (searched, compiled)
    # scaled coordinates are rounded, but far less than the tolerance: same answers as unscaled
    unscaled = _status_numpy(
        np.ascontiguousarray(base_seg[:, 0]), np.ascontiguousarray(base_seg[:, 1]), base_edg, 6e-10
    )
    assert np.array_equal(fast, unscaled), (fast, unscaled)
    # shapely's exact predicates on the integer lattice: a proper crossing (interiors meet in one
    # point, no end on the other) is BLOCKED; otherwise an end of one strictly inside the other
    # (touching, overlapping) is DEGENERATE; anything else (apart, sharing only ends) is FREE
    all_walls = list(shapely.linestrings(base_edg.reshape(-1, 2, 2)))
    walls = [w for w in all_walls if shapely.length(w) > 0]
    for i, line in enumerate(shapely.linestrings(base_seg)):
        if shapely.length(line) == 0:
            continue
        crossing = any(shapely.relate_pattern(line, w, "0F*F*****") for w in walls)
        line_ends = shapely.points(shapely.get_coordinates(line))
        touching = any(  # an end of an edge (a zero-length edge is one point) inside the segment
            shapely.relate_pattern(q, line, "0********")
            for w in all_walls
            for q in shapely.points(shapely.get_coordinates(w))
        ) or any(  # an end of the segment inside an edge
            shapely.relate_pattern(q, w, "0********") for w in walls for q in line_ends
        )
        expected = BLOCKED if crossing else DEGENERATE if touching else FREE
        assert fast[i] == expected, (i, segments[i], fast[i], expected)


def test_the_grid_finds_the_crossings_of_a_crowded_world_and_changes_no_answer() -> None:
    """Corner-to-corner segments among 60 rotated rectangles (a visibility graph's candidates,
    most of them blocked): the grid search finds a crossing for nearly every blocked segment, and
    the numpy kernel answers exactly as the dense and the compiled kernels do."""
    rng = np.random.default_rng(7)
    centres = rng.uniform(0, 100, (60, 2))
    half = rng.uniform(1, 6, (60, 2))
    angle = rng.uniform(0, np.pi, 60)
    unit = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
    rot = np.stack([np.cos(angle), -np.sin(angle), np.sin(angle), np.cos(angle)], 1).reshape(-1, 2, 2)
    corners = centres[:, None, :] + np.einsum("oij,okj->oki", rot, unit[None] * half[:, None, :])
    edges = np.concatenate([corners, np.roll(corners, -1, axis=1)], axis=2).reshape(-1, 4)
    points = corners.reshape(-1, 2)
    i, j = np.triu_indices(len(points), 1)
    starts, ends = np.ascontiguousarray(points[i]), np.ascontiguousarray(points[j])
    tol = 1e-10 * 100
    dense = _status_dense(starts, ends, edges, tol)
    blocked = dense == BLOCKED
    found = _crossing_found(starts, ends, edges, tol)
    assert blocked.mean() > 0.5, "the world is crowded: most corner pairs are blocked"
    assert not (found & ~blocked).any(), "a crossing found is a crossing"
    assert found.sum() >= 0.95 * blocked.sum(), (found.sum(), blocked.sum())
    assert len(starts) * len(edges) > 10**6, "a job large enough for the grid"
    assert np.array_equal(_status_numpy(starts, ends, edges, tol), dense)
    assert np.array_equal(load_compiled_kernel()(starts, ends, edges, tol), dense)


def test_a_small_world_never_loads_numba() -> None:
    """A robot process pricing tasks in a small world stays on the numpy kernel (no numba import:
    ~50 MB less resident memory, no compile on a fresh install)."""
    code = (
        "import sys\n"
        "from meetpoint import World, Mover, rendezvous, box_push\n"
        "w = World([[(2, 2), (6, 2), (6, 5), (2, 5)], [(4, 3), (8, 3), (8, 7), (4, 7)]], (0, 0, 10, 10))\n"
        "for i in range(1500):  # a long run of small queries\n"
        "    rendezvous(w, Mover((1, 1 + i / 1500), 1.0), Mover((9, 9), 1.5))\n"
        "box_push(w, Mover((1, 1), 0.5), Mover((9, 9), 1.0), (9, 1), 1.0)\n"
        "print('numba' in sys.modules)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "False", out
