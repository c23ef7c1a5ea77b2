"""Run the box-push search on one of its two implementations, whatever this process has loaded.

The search uses its numpy code until the process has done enough box-push work to load numba,
then its compiled kernels (:mod:`meetpoint._compiled_locus`, or the same kernels built ahead of
time, :mod:`meetpoint._ahead`, where there is a build); which one a test gets would depend on the
tests that ran before it in the same worker and on the build.  Tests that compare them, or check
each against the oracle, pick one here.
"""

from __future__ import annotations

import time
from types import ModuleType

import numpy as np
import numpy.typing as npt
import pytest

KERNELS = ("numpy", "compiled", "ahead")


def built_ahead() -> ModuleType:
    """The kernels built ahead of time for this code (:mod:`meetpoint._ahead`), built now if
    there is no build yet (once per install and kernel change: ~7-15 CPU s)."""
    from launch_scripts.drive.ahead_build import lock_path
    from meetpoint import _ahead

    reason = _ahead.unavailable()
    if reason is not None:  # a numba without numba.pycc: nothing to compare (tests of the JIT run)
        pytest.skip(reason)
    waited = 0
    while _ahead.load() is None and lock_path().exists() and waited < 240:
        time.sleep(0.5)  # a build under way (the suite's warm-up starts one): wait, not build too
        waited += 1
    kernels = _ahead.load()
    if kernels is None:
        _ahead.build()
        kernels = _ahead.load()
    assert kernels is not None, "the build did not load"
    return kernels


def use_search_kernels(monkeypatch: pytest.MonkeyPatch, which: str) -> None:
    """Make :mod:`meetpoint.search` use only its numpy code (``"numpy"``) or only its compiled
    kernels (``"compiled"``: bounds, candidates and their order, the locus minima; ``"ahead"``:
    the same built ahead of time, :func:`built_ahead`)."""
    from meetpoint import search

    if which in ("compiled", "ahead"):
        import meetpoint._compiled_locus as jit

        compiled = jit if which == "compiled" else built_ahead()
        monkeypatch.setattr(search, "_compiled_kernels", lambda: compiled)
        monkeypatch.setattr(search, "_locus_minima_kernel", lambda n: search._compiled_minima)
    elif which == "numpy":
        monkeypatch.setattr(search, "_compiled_kernels", lambda: None)
        monkeypatch.setattr(search, "_locus_minima_kernel", lambda n: search._generic_minima)
    else:
        raise ValueError(f"kernels must be one of {KERNELS}, got {which!r}")


def triple_values(
    found: object, ia: npt.NDArray[np.intp], ib: npt.NDArray[np.intp], flat: npt.NDArray[np.intp], cap: float
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """For flat triple indices ``pair * ng + goal point`` of the batch (ia, ib) of a
    :class:`meetpoint.search.PushSearch`: the candidates' values (T, 2), points (T, 2, 2) and the
    triples' nodes (T, 3, 2: box side, helper side, goal side), with the search's own kernel."""
    from meetpoint import search

    s: search.PushSearch = found  # type: ignore[assignment]
    ng = len(s.G.points)
    pair, tg = np.divmod(np.asarray(flat, dtype=np.intp), ng)
    ta, tb = np.asarray(ia)[pair], np.asarray(ib)[pair]
    values, points = search._triple_candidates(
        s.A.points[ta], s.A.times[ta], s.B.points[tb], s.B.times[tb], s.G.points[tg], s.G.times[tg],
        s.ka, s.kb, s.kj, cap,
    )  # fmt: skip
    nodes = np.stack([s.A.points[ta], s.B.points[tb], s.G.points[tg]], axis=1)
    return values, points, nodes


def candidate_feasible(world: object, point: npt.NDArray[np.float64], nodes: npt.NDArray[np.float64]) -> bool:
    """Whether a candidate meeting point is feasible as the search judges it: free, and its
    segments to its three nodes free (the world's own tests, this candidate alone)."""
    from meetpoint import World

    w: World = world  # type: ignore[assignment]
    m = np.asarray(point, dtype=np.float64).reshape(1, 2)
    if not bool(w._free_mask(m)[0]):
        return False
    return bool(w._segments_free(np.repeat(m, 3, axis=0), np.asarray(nodes, dtype=np.float64)).all())


def candidates_feasible(
    world: object, points: npt.NDArray[np.float64], nodes: npt.NDArray[np.float64]
) -> npt.NDArray[np.bool_]:
    """:func:`candidate_feasible` of each row (points (N, 2), their triples' nodes (N, 3, 2)) in a
    few batched calls instead of two per candidate: the same tests with the same rounding
    tolerance per candidate (the largest coordinate of its own three segments), candidates of
    one tolerance judged together (a segment's answer does not depend on the others')."""
    from meetpoint import World
    from meetpoint.limits import ROUNDING_TOL

    w: World = world  # type: ignore[assignment]
    m = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n = np.asarray(nodes, dtype=np.float64).reshape(-1, 3, 2)
    ok = np.zeros(len(m), dtype=bool)
    if len(m) == 0:
        return ok
    free = np.flatnonzero(w._free_mask(m))
    if len(free) == 0:
        return ok
    far = np.maximum(np.abs(m[free]).max(axis=1), np.abs(n[free]).max(axis=(1, 2)))
    tols = np.maximum(w._tol, ROUNDING_TOL * far)
    for tol in np.unique(tols):  # almost always one value: the world's own tolerance
        rows = free[tols == tol]
        starts = np.repeat(m[rows], 3, axis=0)
        ends = n[rows].reshape(-1, 2)
        ok[rows] = w._segments_free_within(starts, ends, float(tol)).reshape(-1, 3).all(axis=1)
    return ok


def push_search_of(
    world: object, box: object, helper: object, goal: tuple[float, float], joint: float
) -> object:
    """The :class:`meetpoint.search.PushSearch` ``box_push`` builds for this question (movers
    with ``position``, ``speed`` and ``ready_at``; the box moving alone: speed > 0)."""
    from meetpoint import World
    from meetpoint.search import PushSearch, make_side

    w: World = world  # type: ignore[assignment]
    b, h = box, helper
    ra, rb, rg = (w.reach(p) for p in (b.position, h.position, goal))  # type: ignore[attr-defined]
    a_side = make_side(ra.point, b.ready_at, ra.to_node, b.speed, w.nodes)  # type: ignore[attr-defined]
    b_side = make_side(rb.point, h.ready_at, rb.to_node, h.speed, w.nodes)  # type: ignore[attr-defined]
    g_side = make_side(rg.point, 0.0, rg.to_node, 1.0, w.nodes)
    found = PushSearch(w, a_side, b_side, g_side, b.speed, h.speed, joint)  # type: ignore[attr-defined]
    found.set_start_goal_distances(w.distance(b.position, goal), w.distance(h.position, goal))  # type: ignore[attr-defined]
    return found
