"""``SiteTable``: every length is bit for bit the length of ``World.path`` (or ``None`` where
``World.path`` raises), whatever order the places are asked in.

Worlds: seeded random ones with and without clearance, hand-made ones with an unreachable room,
touching obstacles and a slot, and the unbounded plane with far points (whose rounding tolerance
differs from the world's own).  Places: random free points, obstacle vertices, points exactly on
edges, graph nodes, blocked points, and the same point twice.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from meetpoint import GeometryError, World
from meetpoint.sites import SiteTable
from meetpoint.types import polyline_length
from meetpoint.world import Reach
from tests.support.oracle import WorldSpec, random_world, rect

WORLDS = [
    *(random_world(seed, size=("small", "medium", "large")[seed % 3]) for seed in range(6)),
    *(random_world(200 + seed, clearance=0.15) for seed in range(3)),
    WorldSpec(
        "enclosed room",
        [rect(3, 3, 7, 3.5), rect(3, 6.5, 7, 7), rect(3, 3, 3.5, 7), rect(6.5, 3, 7, 7)],
    ),
    WorldSpec("touching squares", [rect(2, 2, 4, 4), rect(4, 3, 6, 5)]),
    WorldSpec("slot", [rect(2, 2, 4.85, 8), rect(5.15, 2, 8, 8)], clearance=0.1),
]


def _places(world: World, spec: WorldSpec, seed: int) -> list[tuple[float, float]]:
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = spec.bounds
    points = [(float(x), float(y)) for x, y in rng.uniform((xmin, ymin), (xmax, ymax), size=(8, 2))]
    points += [world.node_point(i) for i in range(0, len(world.nodes), max(1, len(world.nodes) // 4))]
    for poly in spec.obstacles[:3]:
        (x0, y0), (x1, y1) = poly[0], poly[1]
        points += [(float(x0), float(y0)), ((x0 + x1) / 2, (y0 + y1) / 2)]  # a vertex, an edge
    points += [(5.0, 5.0), (5.0, 1.0), (5.0, 9.0)]  # inside the room; either end of the slot
    return list(dict.fromkeys(points))


def _path_length(world: World, a: tuple[float, float], b: tuple[float, float]) -> float | None:
    try:
        return polyline_length(world.path(a, b))
    except GeometryError:
        return None


def _world_path(
    world: World, a: tuple[float, float], b: tuple[float, float]
) -> list[tuple[float, float]] | None:
    try:
        return world.path(a, b)
    except GeometryError:
        return None


@pytest.mark.parametrize("spec", WORLDS, ids=[f"{i}-{w.kind}" for i, w in enumerate(WORLDS)])
def test_lengths_are_the_paths_lengths_bit_for_bit(spec: WorldSpec) -> None:
    world = World(**spec.kwargs())
    places = _places(world, spec, seed=len(spec.obstacles))
    table = SiteTable(world)
    # interleaved: rows are extended as new places come in, one by one and then in bulk
    asked = [(a, b) for i, a in enumerate(places) for b in places[: i + 1]]
    asked += [(a, b) for a in places for b in places]
    expected = {(a, b): _path_length(world, a, b) for a in places for b in places}
    for a, b in asked:
        assert table.length(a, b) == expected[a, b], (a, b)


def test_far_points_on_the_unbounded_plane_keep_their_own_tolerance() -> None:
    world = World(obstacles=[rect(-1, -1, 1, 1), rect(3, -2, 4, 2)], bounds=None)
    places = [(-5.0, 0.0), (10.0, 0.0), (2.0, 5.0), (-2e5, 3.0), (4e5, -7.0), (2.0, 0.0), (0.0, 0.0)]
    table = SiteTable(world)
    for a in places:
        for b in places:
            assert table.length(a, b) == _path_length(world, a, b), (a, b)


def test_a_full_table_forgets_and_answers_the_same_lengths_and_paths() -> None:
    spec = random_world(7, size="medium")
    world = World(**spec.kwargs())
    places = _places(world, spec, seed=7)
    small = SiteTable(world, max_sites=5)
    for a in places:
        for b in reversed(places):
            assert small.length(a, b) == _path_length(world, a, b), (a, b)
            assert small.path(a, b) == _world_path(world, a, b), (a, b)
    assert len(small) <= 5


@pytest.mark.parametrize("spec", WORLDS, ids=[f"{i}-{w.kind}" for i, w in enumerate(WORLDS)])
def test_paths_are_the_worlds_paths_point_for_point(spec: WorldSpec) -> None:
    world = World(**spec.kwargs())
    places = _places(world, spec, seed=len(spec.obstacles) + 1)
    table = SiteTable(world)
    # rows extended in pieces (lengths asked first for some pairs), then paths in both orders
    for i, a in enumerate(places):
        for b in places[: i + 1]:
            table.length(a, b)
    bent = 0
    for a in places:
        for b in reversed(places):
            expected = _world_path(world, a, b)
            assert table.path(a, b) == expected, (a, b)
            bent += expected is not None and len(expected) > 2
    assert bent > 0 or len(spec.obstacles) < 2  # the worlds with obstacles have paths that bend


@pytest.mark.parametrize("hub_misses", [1, 2, 4, 10**9])
def test_lengths_and_paths_do_not_depend_on_which_lengths_share_a_pass(
    hub_misses: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    # every place a hub at once, some later, none: the same bits whatever is batched together
    monkeypatch.setattr("meetpoint.sites.HUB_MISSES", hub_misses)
    spec = random_world(11, size="medium")
    world = World(**spec.kwargs())
    places = _places(world, spec, seed=11)
    table = SiteTable(world)
    for i, a in enumerate(places):
        for b in places[: i + 1]:
            assert table.length(b, a) == _path_length(world, b, a), (b, a)
    for a in places:
        for b in reversed(places):
            assert table.path(a, b) == _world_path(world, a, b), (a, b)


def test_a_one_off_place_costs_the_lengths_asked_for_and_hubs_get_whole_rows() -> None:
    spec = random_world(3, size="medium")
    world = World(**spec.kwargs())
    hubs = [p for p in _places(world, spec, seed=3) if world.is_free(p)][:6]
    table = SiteTable(world)
    for _ in range(2):
        for a in hubs:
            for b in hubs:
                table.length(a, b)
    one_off = next(p for p in _places(world, spec, seed=4) if world.is_free(p) and p not in hubs)
    assert table.length(hubs[0], one_off) == _path_length(world, hubs[0], one_off)
    assert table.length(one_off, hubs[1]) == _path_length(world, one_off, hubs[1])
    computed = table._rows  # per site: the lengths computed from it
    assert len(computed[table._index[one_off]]) == 1
    assert all(set(computed[table._index[a]]) >= {table._index[b] for b in hubs} for a in hubs)


_EXPECT_WORLDS = [random_world(seed, size=("small", "medium")[seed % 2]) for seed in range(20, 24)]
_EXPECT_BUILT = [World(**spec.kwargs()) for spec in _EXPECT_WORLDS]


@settings(max_examples=40)
@given(
    world_index=st.integers(0, len(_EXPECT_WORLDS) - 1),
    seed=st.integers(0, 2**16),
    expected_at=st.lists(st.integers(0, 60), max_size=3),
    cut=st.integers(0, 20),
)
def test_expected_places_give_the_lengths_and_paths_a_plain_table_gives(
    world_index: int, seed: int, expected_at: list[int], cut: int
) -> None:
    # the table a process shares between its robots, told at random moments which places to
    # expect, answers every question with the bits of a plain table of one robot's own (and of
    # World.path): which lengths it computes together never shows
    spec, world = _EXPECT_WORLDS[world_index], _EXPECT_BUILT[world_index]
    places = _places(world, spec, seed=seed)
    rng = np.random.default_rng(seed)
    asked = [(places[i], places[j]) for i, j in rng.integers(0, len(places), size=(60, 2))]
    shared, own = SiteTable(world), SiteTable(world)
    for step, (a, b) in enumerate(asked):
        if step in expected_at:
            shared.expect(places[cut % len(places) :] if step % 2 else places[: cut + 1])
        assert shared.length(a, b) == own.length(a, b) == _path_length(world, a, b), (a, b)
    for a, b in asked[:15]:
        assert shared.path(a, b) == own.path(a, b) == _world_path(world, a, b), (a, b)


def test_expected_places_fill_the_table_in_one_pass_and_new_hubs_in_one_more() -> None:
    spec = random_world(5, size="medium")
    world = World(**spec.kwargs())
    places = [p for p in _places(world, spec, seed=5) if world.is_free(p)]
    first, later = places[:-2], places[-2:]
    table = SiteTable(world)
    passes: list[int] = []
    compute = table._lengths

    def counted(sources: list[int], targets: list[int]) -> tuple[list[float], dict[int, tuple[int, int]]]:
        passes.append(len(sources))
        return compute(sources, targets)

    table._lengths = counted  # type: ignore[method-assign]
    table.expect(first)
    for a in first:
        for b in first:
            assert table.length(a, b) == _path_length(world, a, b), (a, b)
    assert passes == [len(first) ** 2]
    table.expect(later)
    for a in places:
        for b in places:
            assert table.length(a, b) == _path_length(world, a, b), (a, b)
    assert passes == [len(first) ** 2, len(places) ** 2 - len(first) ** 2]


def _sight_or_none(world: World, p: tuple[float, float]) -> Reach | None:
    try:
        return world.sight(p)
    except GeometryError:
        return None


_FAR_PLANE = WorldSpec("far points", [rect(-1, -1, 1, 1), rect(3, -2, 4, 2)], bounds=None)  # type: ignore[arg-type]
_FAR_PLACES = [
    (-5.0, 0.0),
    (10.0, 0.0),
    (2.0, 5.0),
    (-2e5, 3.0),
    (4e5, -7.0),
    (2.0, 0.0),
    (1.0, 0.5),
    (0.0, 0.0),
]


@pytest.mark.parametrize(
    "spec", [*WORLDS, _FAR_PLANE], ids=[f"{i}-{w.kind}" for i, w in enumerate([*WORLDS, _FAR_PLANE])]
)
def test_sights_asked_together_are_each_places_sight_bit_for_bit(spec: WorldSpec) -> None:
    # blocked places, places on an edge, graph nodes and far points (each with its own rounding
    # tolerance) in one batch: each answer is what sight() of that place alone gives
    world = World(**spec.kwargs())
    mine = _places(world, spec, seed=len(spec.obstacles) + 2) if spec.bounds is not None else []
    places = [*mine, *_FAR_PLACES, (5.0, 5.0), (5.0, 5.0)]
    together = world.sights(places)
    assert len(together) == len(places)
    for p, got in zip(places, together, strict=True):
        alone = _sight_or_none(world, p)
        if alone is None or got is None:
            assert got is alone is None, p
            continue
        assert got.point == alone.point and got.on_boundary == alone.on_boundary, p
        assert got.visible.dtype == alone.visible.dtype and got.visible.tolist() == alone.visible.tolist(), p
        assert got.direct.tobytes() == alone.direct.tobytes() and len(got.to_node) == 0, p
    assert any(r is None for r in together) and any(r is not None and r.on_boundary for r in together)


def test_expected_places_are_sighted_in_one_batch_with_the_same_rows() -> None:
    spec = random_world(9, size="medium")
    world = World(**spec.kwargs())
    places = _places(world, spec, seed=9)
    batches: list[int] = []
    sights = world.sights

    def counted(points: list[tuple[float, float]]) -> list[Reach | None]:
        batches.append(len(points))
        return sights(points)

    world.sights = counted  # type: ignore[method-assign]
    batched, plain = SiteTable(world), SiteTable(World(**spec.kwargs()))
    batched.expect(places)
    assert batches == [len(places)]
    for a in places:
        for b in places:
            assert batched.length(a, b) == plain.length(a, b) == _path_length(world, a, b), (a, b)


@pytest.mark.parametrize("spec", [WORLDS[0], WORLDS[6], _FAR_PLANE], ids=["random", "clearance", "far"])
def test_sights_asked_together_judge_each_segment_by_the_test_and_tolerance_of_sight(
    spec: WorldSpec, monkeypatch: pytest.MonkeyPatch
) -> None:
    # answers rarely show a tolerance (only segments within rounding of an edge), so the tests
    # themselves are compared: every segment goes to the exact test, or to the kernel with the
    # tolerance sight() of its place alone takes (from that place's farthest coordinate)
    world = World(**spec.kwargs())
    mine = _places(world, spec, seed=5) if spec.bounds is not None else []
    places = [*mine, *_FAR_PLACES]
    judged: list[tuple[str, float, tuple[float, ...]]] = []
    within, exact = world._segments_free_within, world._segments_free_exact

    def kernel(starts: np.ndarray, ends: np.ndarray, tol: float) -> np.ndarray:
        judged.extend(("kernel", tol, (*s, *e)) for s, e in zip(starts.tolist(), ends.tolist(), strict=True))
        return within(starts, ends, tol)

    def shapely_test(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        judged.extend(("exact", 0.0, (*s, *e)) for s, e in zip(starts.tolist(), ends.tolist(), strict=True))
        return exact(starts, ends)

    monkeypatch.setattr(world, "_segments_free_within", kernel)
    monkeypatch.setattr(world, "_segments_free_exact", shapely_test)
    for p in places:
        _sight_or_none(world, p)
    alone, judged[:] = sorted(judged), []
    world.sights(places)
    assert sorted(judged) == alone
    assert {kind for kind, _, _ in alone} == {"kernel", "exact"} or spec is not _FAR_PLANE
    assert len({tol for kind, tol, _ in alone if kind == "kernel"}) > 1 or spec is not _FAR_PLANE
