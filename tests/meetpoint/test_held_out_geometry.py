"""``World`` against the brute-force oracle on world kinds the seeded generators never draw:
obstacles touching at one corner, collinear and repeated vertices, slivers and needles far
thinner than their length, an obstacle nested inside another, clockwise rings, a star-shaped
concave one, with and without clearance (sharp corners whose mitre the clearance bevels
included).  Queries are random free points, the corners of the bounds and, the hard ones, every
vertex of the free region's boundary: with clearance those are the grown obstacles' corners, so
a robot starting exactly on a grown corner is among them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from meetpoint import UnreachableError, World
from tests.support.oracle import WorldSpec, check_polyline, rect, rel_close

STAR = [(5, 2), (5.5, 4.5), (8, 5), (5.5, 5.5), (5, 8), (4.5, 5.5), (2, 5), (4.5, 4.5)]
SHAPES: dict[str, list[list[tuple[float, float]]]] = {
    "corner touch": [rect(2, 2, 5, 5), rect(5, 5, 8, 8)],
    "collinear vertices": [[(3, 3), (4, 3), (5, 3), (6, 3), (6, 6), (3, 6)]],
    "repeated vertices": [[(3, 3), (6, 3), (6, 3), (6, 6), (3, 6), (3, 6)]],
    "sliver": [[(1, 5), (9, 5.0001), (9, 5.0002)]],
    "needle": [[(5, 1), (5.001, 9), (5.002, 1)]],
    "nested": [rect(2, 2, 8, 8), rect(4, 4, 6, 6)],
    "clockwise": [[(3, 3), (3, 6), (6, 6), (6, 3)]],
    "star": [STAR],
    "T junction": [rect(2, 4, 8, 5), rect(4.5, 5, 5.5, 8)],
    "collinear edges": [rect(2, 2, 4, 4), rect(4, 2, 6, 3)],
}
WORLDS = [WorldSpec(name, shape) for name, shape in SHAPES.items()] + [
    WorldSpec(name, shape, clearance=c)
    for name, shape, c in [
        ("corner touch", SHAPES["corner touch"], 0.1),
        ("near corner touch", [rect(2, 2, 5, 5), rect(5.3, 5.3, 8, 8)], 0.1),
        ("spike", [[(5, 1), (5.3, 9), (5.6, 1)]], 0.2),
        ("needle", [[(1, 5), (9, 5.2), (1, 5.4)]], 0.1),
        ("sliver", SHAPES["sliver"], 0.1),
        ("repeated vertices", SHAPES["repeated vertices"], 0.2),
        ("collinear vertices", SHAPES["collinear vertices"], 0.2),
        ("nested", SHAPES["nested"], 0.2),
        ("star", SHAPES["star"], 0.1),
    ]
]


@pytest.mark.parametrize("spec", WORLDS, ids=[f"{w.kind}-c{w.clearance:g}" for w in WORLDS])
def test_distances_and_paths_match_the_oracle_from_every_boundary_vertex(spec: WorldSpec) -> None:
    oracle = spec.oracle()
    world = World(**spec.kwargs())
    rng = np.random.default_rng(len(spec.kind))
    points = np.vstack(
        [
            oracle.random_free_points(rng, 5, 1e-3 if spec.clearance else 0.0),
            oracle.vertices,
            [(0.5, 0.5), (9.5, 9.5), (0.5, 9.5), (9.5, 0.5)],
        ]
    )
    points = points[oracle.is_free(points, tolerant=True)]
    assert len(points) >= 10
    exact = oracle.geodesic(points, points, tolerant=True)
    for i in range(len(points)):
        a = (float(points[i][0]), float(points[i][1]))
        assert world.is_free(a), a
        for j in range(i + 1, len(points)):
            b = (float(points[j][0]), float(points[j][1]))
            if not math.isfinite(exact[i, j]):
                with pytest.raises(UnreachableError):
                    world.distance(a, b)
                continue
            got = world.distance(a, b)
            assert rel_close(got, exact[i, j], 1e-7, 1e-7), (a, b, got, exact[i, j])
            path = world.path(a, b)
            assert not check_polyline(oracle, path, a, b, exact[i, j], tolerant=True), (a, b, path)
