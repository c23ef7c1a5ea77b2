"""``box_push`` (search="exhaustive") against the brute-force oracle, plus ERRATA's Fig. 4.

Objective (ERRATA): team = min over free m of max(T_box(m), T_helper(m)) + D(m, goal)/k_joint,
solo = T_box(goal); k_solo = 0 means the box only moves with the helper (it waits at its start).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import Phase, assume, given, settings
from hypothesis import strategies as st

from meetpoint import Mover, World, box_push, rendezvous
from tests.support.oracle import (
    OMover,
    Oracle,
    WorldSpec,
    check_push_plan,
    random_push,
    random_world,
    rect,
)

SIZES = ("small", "medium", "small")
WORLDS = [random_world(400 + s, size=SIZES[s % 3]) for s in range(12)] + [
    random_world(500 + s, clearance=0.2) for s in range(3)
]


def _ids(worlds: list[WorldSpec]) -> list[str]:
    return [f"{i}-{w.kind}-c{w.clearance:g}" for i, w in enumerate(worlds)]


def _mover(m: OMover) -> Mover:
    return Mover(position=m.position, speed=m.speed, ready_at=m.ready_at)


def assert_plan(
    oracle: Oracle,
    world: World,
    box: OMover,
    helper: OMover,
    goal: tuple[float, float],
    joint: float,
    search: str,
    grid_n: int = 30,
):  # type: ignore[no-untyped-def]
    plan = box_push(world, _mover(box), _mover(helper), goal, joint, search=search)
    problems, brute = check_push_plan(oracle, plan, box, helper, goal, joint, grid_n)
    assert not problems, (box, helper, goal, joint, search, problems)
    return plan, brute


@pytest.mark.parametrize("spec", WORLDS, ids=_ids(WORLDS))
def test_exhaustive_push_is_optimal_and_consistent(spec: WorldSpec) -> None:
    oracle = spec.oracle()
    world = World(**spec.kwargs())
    rng = np.random.default_rng(len(spec.obstacles) * 13 + 5)
    margin = 1e-3 if spec.clearance else 0.0
    for _ in range(2):
        assert_plan(oracle, world, *random_push(oracle, rng, margin), "exhaustive")


# ---------------------------------------------------------------------- pinned cases
PLANE = World(obstacles=[], bounds=None)
PLANE_ORACLE = Oracle([], (-50, -50, 150, 150))


def test_fig4_team_is_slower_than_pushing_alone() -> None:
    """ERRATA: team best ~0.7821 s met near (0.829, 0.139) at ~0.420 s; solo |goal|/2 ~ 0.6708 s."""
    box, helper, goal = OMover((0, 0), 2.0, 0.0), OMover((1, 0), 1.0, 0.2), (0.6, 1.2)
    for search in ("exhaustive", "bounded"):
        plan = box_push(PLANE, _mover(box), _mover(helper), goal, 3.0, search=search)
        assert plan.team_finish_time == pytest.approx(0.7821, abs=5e-5)
        assert plan.meet is not None
        assert plan.meet.point == pytest.approx((0.829, 0.139), abs=5e-4)
        assert plan.meet.time == pytest.approx(0.420, abs=5e-4)
        assert plan.solo_finish_time == pytest.approx(math.hypot(0.6, 1.2) / 2, rel=1e-12)
        assert plan.solo_finish_time == pytest.approx(0.6708, abs=5e-5)
        assert plan.finish_time == plan.solo_finish_time and not plan.uses_team
        assert np.allclose(plan.box_route, [(0, 0), goal])
    oracle = Oracle([], (-3, -3, 3, 3))
    assert_plan(oracle, PLANE, box, helper, goal, 3.0, "exhaustive", grid_n=41)


def test_k_solo_zero_box_waits_at_its_start_for_the_helper() -> None:
    box, helper, goal = OMover((0, 0), 0.0, 1.0), OMover((3, 4), 1.0, 0.0), (10.0, 0.0)
    plan, _ = assert_plan(PLANE_ORACLE, PLANE, box, helper, goal, 2.0, "exhaustive")
    assert plan.solo_finish_time == math.inf
    assert plan.team_finish_time == pytest.approx(5.0 + 10.0 / 2.0, rel=1e-12)
    assert plan.meet.point == pytest.approx((0.0, 0.0), abs=1e-12)
    assert plan.meet.wait_a == pytest.approx(4.0, rel=1e-12)
    assert plan.uses_team and plan.finish_time == plan.team_finish_time


def test_helper_far_away_means_pushing_alone() -> None:
    box, helper, goal = OMover((0, 0), 1.0), OMover((100, 100), 1.0), (5.0, 0.0)
    plan, _ = assert_plan(PLANE_ORACLE, PLANE, box, helper, goal, 2.0, "exhaustive")
    assert plan.finish_time == pytest.approx(5.0, rel=1e-12) and not plan.uses_team
    assert np.allclose(plan.box_route, [(0, 0), (5, 0)])


def test_slow_helper_near_the_goal_joins_on_the_way() -> None:
    # box pushes alone at 1 m/s towards (10, 0); the helper (0.5 m/s) waits near the goal
    box, helper, goal = OMover((0, 0), 1.0), OMover((8, 1), 0.5), (10.0, 0.0)
    plan, _ = assert_plan(PLANE_ORACLE, PLANE, box, helper, goal, 3.0, "exhaustive")
    assert plan.uses_team and plan.team_finish_time < plan.solo_finish_time == 10.0


def test_coincident_box_and_helper_push_together_from_the_start() -> None:
    box, helper, goal = OMover((1, 1), 1.0), OMover((1, 1), 1.0), (5.0, 1.0)
    plan, _ = assert_plan(PLANE_ORACLE, PLANE, box, helper, goal, 2.0, "exhaustive")
    assert plan.team_finish_time == pytest.approx(2.0, rel=1e-12)
    assert plan.meet.point == pytest.approx((1.0, 1.0), abs=1e-12) and plan.meet.time == 0.0


@pytest.mark.parametrize(("ready", "team"), [(1e6, None), (-1e6, 2.0)])
def test_huge_helper_ready_time_of_either_sign(ready: float, team: float | None) -> None:
    box, helper, goal = OMover((0, 0), 1.0), OMover((3, 0), 1.0, ready), (4.0, 0.0)
    plan, _ = assert_plan(PLANE_ORACLE, PLANE, box, helper, goal, 2.0, "exhaustive")
    if team is None:  # the helper shows up after a million seconds: push alone
        assert plan.team_finish_time >= 1e6 and plan.finish_time == pytest.approx(4.0)
    else:  # the helper has been everywhere for ages: push together from the start
        assert plan.team_finish_time == pytest.approx(team, rel=1e-12)
        assert plan.meet.point == pytest.approx((0.0, 0.0), abs=1e-9)


def test_goal_behind_a_wall_goes_around_it() -> None:
    spec = WorldSpec("wall", [rect(4.5, 1, 5.5, 9)])
    oracle, world = spec.oracle(), World(**spec.kwargs())
    box, helper, goal = OMover((3, 5), 1.0), OMover((2, 8), 1.5, 0.5), (7.0, 5.0)
    plan, _ = assert_plan(oracle, world, box, helper, goal, 2.5, "exhaustive", grid_n=41)
    assert plan.uses_team
    assert len(plan.box_route) >= 4  # pushed round a corner of the wall


@pytest.mark.parametrize("k_solo", [0.0, 0.5])
def test_box_already_at_the_goal_is_done_when_ready(k_solo: float) -> None:
    """T_box(goal) = ready_at when the box stands on the goal, even if it cannot move alone."""
    box, helper, goal = OMover((1, 1), k_solo, 2.0), OMover((5, 5), 1.0), (1.0, 1.0)
    plan, _ = assert_plan(PLANE_ORACLE, PLANE, box, helper, goal, 2.0, "exhaustive")
    assert plan.solo_finish_time == 2.0 and plan.finish_time == 2.0


@pytest.mark.parametrize("seed", range(4))
def test_answers_do_not_depend_on_units_or_origin(seed: int) -> None:
    """Scaling the world (mm, km) or moving its origin scales/keeps every answer (1e-8 rel):
    catches absolute epsilons hidden in the solver."""
    spec = random_world(3000 + seed, size=("small", "medium")[seed % 2], clearance=0.15 * (seed % 2))
    oracle = spec.oracle()
    box, helper, goal, joint = random_push(oracle, np.random.default_rng(seed), 1e-3)

    def answers(scale: float, offset: float) -> tuple[float, ...]:
        def pt(p: tuple[float, float]) -> tuple[float, float]:
            return (p[0] * scale + offset, p[1] * scale + offset)

        world = World(
            obstacles=[[pt(v) for v in poly] for poly in spec.obstacles],
            bounds=(offset, offset, 10 * scale + offset, 10 * scale + offset),
            clearance=spec.clearance * scale,
        )
        b = Mover(pt(box.position), box.speed * scale, box.ready_at)
        h = Mover(pt(helper.position), helper.speed * scale, helper.ready_at)
        walker = Mover(pt(box.position), max(box.speed, 0.5) * scale, box.ready_at)
        return (
            world.distance(pt(box.position), pt(goal)) / scale,
            rendezvous(world, walker, h).time,
            box_push(world, b, h, pt(goal), joint * scale, search="exhaustive").finish_time,
            box_push(world, b, h, pt(goal), joint * scale, search="bounded").team_finish_time,
        )

    base = answers(1.0, 0.0)
    for scale, offset in ((1e-3, 0.0), (1e3, 0.0), (1.0, 1e3), (1e-2, -5.0)):
        got = answers(scale, offset)
        assert all(math.isclose(g, e, rel_tol=1e-8) for g, e in zip(got, base, strict=True)), (
            scale,
            offset,
            got,
            base,
        )


# ---------------------------------------------------------------------- Hypothesis: free plane
HULL_ORACLE = Oracle([], (-6, -6, 6, 6))  # the best meeting lies in the hull of box, helper, goal
coord = st.one_of(st.integers(-3, 3).map(float), st.floats(-5, 5, allow_nan=False))
speed = st.one_of(st.sampled_from([1.0, 2.0]), st.floats(0.1, 10))
ready = st.one_of(st.just(0.0), st.floats(-20, 20))


@settings(max_examples=25, derandomize=True, deadline=None, phases=[Phase.explicit, Phase.generate])
@given(
    st.tuples(coord, coord),
    st.one_of(st.just(0.0), speed),
    ready,
    st.tuples(coord, coord),
    speed,
    ready,
    st.tuples(coord, coord),
    speed,
    st.sampled_from(["exhaustive", "bounded"]),
)
def test_free_plane_push_against_brute_force(
    p: tuple[float, float],
    k_solo: float,
    s_box: float,
    q: tuple[float, float],
    k_help: float,
    s_help: float,
    goal: tuple[float, float],
    joint: float,
    search: str,
) -> None:
    assume(not (k_solo == 0 and p == goal))  # pinned by test_box_already_at_the_goal_is_done_when_ready
    box, helper = OMover(p, k_solo, s_box), OMover(q, k_help, s_help)
    assert_plan(HULL_ORACLE, PLANE, box, helper, goal, joint, search, grid_n=25)


def _corners_and_edge_points(spec: WorldSpec, oracle: Oracle) -> tuple[np.ndarray, np.ndarray]:
    verts = np.array([v for poly in spec.obstacles for v in poly], dtype=float)
    mids = [
        ((x0 + x1) / 2, (y0 + y1) / 2)
        for poly in spec.obstacles
        for (x0, y0), (x1, y1) in zip(poly, poly[1:] + poly[:1], strict=True)
        if x0 == x1 or y0 == y1  # axis-aligned: the midpoint lies exactly on the edge
    ]
    edges = np.array(mids, dtype=float).reshape(-1, 2)
    return verts[oracle.is_free(verts)], edges[oracle.is_free(edges)]


EDGE_WORLDS = [random_world(5000 + i, kind=("rects", "concave", "corridor")[i % 3]) for i in range(6)]


@pytest.mark.parametrize("spec", EDGE_WORLDS, ids=_ids(EDGE_WORLDS))
def test_push_from_corners_and_edges(spec: WorldSpec) -> None:
    """Box on an obstacle corner, helper on an edge, goal on another corner (touching is free)."""
    oracle, world = spec.oracle(), World(**spec.kwargs())
    verts, edges = _corners_and_edge_points(spec, oracle)
    rng = np.random.default_rng(len(verts))
    done = 0
    for _ in range(10):
        p, g = (tuple(float(c) for c in verts[k]) for k in rng.choice(len(verts), 2, replace=False))
        q = tuple(float(c) for c in edges[rng.integers(len(edges))])
        if not (oracle.connected(p, g) and oracle.connected(p, q)):
            continue
        box = OMover(p, (0.0, 1.0, 0.6)[done % 3], float(rng.uniform(0, 2)))
        helper = OMover(q, float(rng.uniform(0.5, 2)), float(rng.uniform(0, 2)))
        assert_plan(
            oracle, world, box, helper, g, float(rng.uniform(1, 3)), ("exhaustive", "bounded")[done % 2]
        )
        done += 1
        if done == 2:
            break
    assert done == 2
