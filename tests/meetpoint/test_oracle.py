"""The oracle checked against itself and against hand-derived values (no meetpoint import).

If these fail, the geometry property tests that lean on the oracle mean nothing.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.support.oracle import (
    OMover,
    Oracle,
    brute_minimum,
    circle_intersections,
    circles_meet,
    push_values,
    random_world,
    rect,
    rendezvous_closed_form,
    rendezvous_values,
    solo_time,
)


def test_distance_around_a_square_is_the_hand_computed_detour() -> None:
    oracle = Oracle([rect(1, 1, 2, 2)], (0, 0, 3, 3))
    # (0, 1.5) -> corner (1, 1) -> corner (2, 1) -> (3, 1.5)
    assert oracle.distance((0, 1.5), (3, 1.5)) == pytest.approx(1 + 2 * math.hypot(1, 0.5))
    # (0, 0) -> (2, 1) grazes the square only at that corner, then on to (3, 3)
    assert oracle.distance((0, 0), (3, 3)) == pytest.approx(2 * math.sqrt(5))


def test_visibility_allows_touching_and_forbids_crossing() -> None:
    oracle = Oracle([rect(1, 1, 2, 2)], (0, 0, 3, 3))
    touching_corner = ((0, 2), (2, 0))  # x + y = 2 touches the square only at (1, 1)
    along_edge = ((0, 1), (3, 1))
    through = ((0, 1.5), (3, 1.5))
    corner_to_corner_inside = ((1, 1), (2, 2))
    a, b = zip(touching_corner, along_edge, through, corner_to_corner_inside, strict=True)
    assert oracle.visible_pairs(list(a), list(b)).tolist() == [True, True, False, False]
    assert oracle.is_free([(1.5, 1), (1, 1), (1.5, 1.5), (3.5, 1)]).tolist() == [
        True,
        True,
        False,
        False,
    ]


def test_clearance_inflates_with_mitred_corners() -> None:
    oracle = Oracle([rect(4, 4, 6, 6)], (0, 0, 10, 10), clearance=0.5)
    # mitred: the inflated square is [3.5, 6.5]^2 with sharp corners; the bounds shrink too
    assert sorted(map(tuple, oracle.vertices.tolist()))[:5] == [
        (0.5, 0.5),
        (0.5, 9.5),
        (3.5, 3.5),
        (3.5, 6.5),
        (6.5, 3.5),
    ]
    assert oracle.distance((2, 5), (8, 5)) == pytest.approx(2 * math.hypot(1.5, 1.5) + 3)


@pytest.mark.parametrize("seed", range(6))
def test_geodesic_is_a_symmetric_metric_at_least_euclidean(seed: int) -> None:
    oracle = random_world(seed, size="medium").oracle()
    pts = oracle.random_free_points(np.random.default_rng(seed), 6)
    dist = oracle.geodesic(pts, pts)
    euclid = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
    finite = np.isfinite(dist)
    assert np.allclose(dist[finite], dist.T[finite], rtol=1e-12)
    assert np.all(dist[finite] >= euclid[finite] - 1e-12)
    vis = oracle.visible_matrix(pts, pts)
    assert np.allclose(dist[vis], euclid[vis], rtol=1e-12)
    # triangle inequality through every third point
    for k in range(len(pts)):
        through = dist[:, [k]] + dist[[k], :]
        assert np.all(dist[finite] <= through[finite] + 1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_lazy_distance_field_equals_testing_every_segment(seed: int) -> None:
    oracle = random_world(seed, size="medium").oracle()
    rng = np.random.default_rng(seed)
    field = oracle.field(oracle.random_free_points(rng, 3))
    targets = np.vstack([oracle.grid(15), oracle.vertices, rng.uniform(0, 10, (50, 2))])
    lazy, full = field.at(targets), field.at_full(targets)
    assert np.array_equal(np.isfinite(lazy), np.isfinite(full))
    assert np.allclose(lazy[np.isfinite(lazy)], full[np.isfinite(full)], rtol=1e-13, atol=0)


@pytest.mark.parametrize("seed", range(4))
def test_grid_never_beats_the_rendezvous_closed_form(seed: int) -> None:
    """Two oracle routes to the same answer: ERRATA's closed form and the polished grid."""
    oracle = random_world(seed, size="small").oracle()
    rng = np.random.default_rng(100 + seed)
    p, q = oracle.random_free_points(rng, 2)
    a = OMover(tuple(p), 1.3, 0.5)
    b = OMover(tuple(q), 0.7, 1.0)
    exact = rendezvous_closed_form(oracle.distance(a.position, b.position), a, b)
    opt = brute_minimum(oracle, lambda m: rendezvous_values(oracle, a, b, m), 25, [p, q])
    assert opt.grid_min >= exact - 1e-9
    assert opt.value == pytest.approx(exact, rel=1e-6)


def test_fig4_box_push_brute_force_matches_errata() -> None:
    oracle = Oracle([], (-3, -3, 3, 3))
    box, helper, goal = OMover((0, 0), 2, 0), OMover((1, 0), 1, 0.2), (0.6, 1.2)
    opt = brute_minimum(oracle, lambda m: push_values(oracle, box, helper, goal, 3, m), 61, [goal])
    assert opt.value == pytest.approx(0.7821, abs=5e-5)
    assert opt.point == pytest.approx((0.829, 0.139), abs=5e-4)
    assert solo_time(oracle, box, goal) == pytest.approx(0.6708, abs=5e-5)


def test_circle_brute_force_matches_errata_window_formula() -> None:
    rng = np.random.default_rng(7)
    n = 20000
    d = rng.uniform(0.1, 5, n)
    k1, k2 = rng.uniform(0.2, 3, (2, n))
    dt = rng.uniform(-4, 4, n)
    t = rng.uniform(-1, 10, n)
    t_l = (d + k2 * dt) / (k1 + k2)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_u = np.where(k1 > k2, (d - k2 * dt) / (k1 - k2), (d + k2 * dt) / (k2 - k1))
        t_l2 = np.where(k1 > k2, -(d + k2 * dt) / (k1 - k2), (k2 * dt - d) / (k2 - k1))
    lo = np.maximum.reduce([np.zeros(n), dt, t_l, t_l2])
    inside = (lo <= t) & (t <= t_u)
    brute = circles_meet(d, k1, k2, dt, t)
    near_end = (np.abs(t - lo) < 1e-9) | (np.abs(t - t_u) < 1e-9)
    assert np.array_equal(inside[~near_end], brute[~near_end])
    y = math.sqrt(1.36**2 - 1.3096**2)
    got = np.array(sorted(circle_intersections((0, 0), (1, 0), 1.36, 0.48)))
    assert np.allclose(got, [(1.3096, -y), (1.3096, y)], rtol=1e-12)
