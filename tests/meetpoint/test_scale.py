"""Scale sweep: the same world at 1e-6 m .. 1e6 m gives the same answers, scaled, and exact.

Each base world (10 m across) is scaled by s so that its scale (largest coordinate) runs from
1e-6 m to 1e6 m, the ends of the accepted range.  Lengths, positions, clearance and speeds scale by
s; times do not.  At every scale, World's distances must equal the independent oracle's on the
scaled world and the base answer times s (1e-9 relative, no absolute slack: an absolute tolerance
would hide a micrometre world's errors), paths must stay in free space (checked with shapely by
the oracle, and by measuring the length inside obstacles), and rendezvous and box-push times must
not change.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
import shapely
from hypothesis import example, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString

from meetpoint import Mover, World, box_push, meet_points, meet_window, rendezvous
from meetpoint.types import polyline_length
from tests.support.oracle import (
    OMover,
    Oracle,
    WorldSpec,
    circle_intersections,
    random_world,
    rect,
    rendezvous_closed_form,
)

REL = 1e-9
FACTORS = [1e-7, 1e-5, 1e-3, 1.0, 1e2, 1e5]  # base scale 10 m -> 1e-6 m .. 1e6 m
BASE = {
    "two-rects": WorldSpec("two-rects", [rect(2, 2, 6, 5), rect(4, 3, 8, 7)]),
    "rects": random_world(0, "rects", "small"),
    "triangles": random_world(1, "triangles", "small"),
    "walls": random_world(2, "walls", "small"),
    "corridor": random_world(3, "corridor", "small"),
    "concave": random_world(4, "concave", "small"),
    "mixed-clearance": random_world(5, "mixed", "small", clearance=0.15),
}


def _close(x: float, y: float, rel: float = REL) -> bool:
    return abs(x - y) <= rel * max(abs(x), abs(y))


def _scaled_spec(name: str, s: float) -> WorldSpec:
    base = BASE[name]
    return WorldSpec(
        base.kind,
        [[(x * s, y * s) for x, y in o] for o in base.obstacles],
        (base.bounds[0] * s, base.bounds[1] * s, base.bounds[2] * s, base.bounds[3] * s),
        base.clearance * s,
    )


@cache
def _world(name: str, s: float) -> World:
    return World(**_scaled_spec(name, s).kwargs())


@cache
def _oracle(name: str, s: float) -> Oracle:
    return _scaled_spec(name, s).oracle()


@cache
def _pairs(name: str) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Connected pairs of free base-scale points, a margin away from every obstacle."""
    oracle = _oracle(name, 1.0)
    pts = oracle.random_free_points(np.random.default_rng(len(name)), 24, margin=0.05)
    pairs = []
    for a, b in zip(pts[0::2], pts[1::2], strict=True):
        pa, pb = (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))
        if oracle.connected(pa, pb):
            pairs.append((pa, pb))
    return pairs[:5]


def _scale_point(p: tuple[float, float], s: float) -> tuple[float, float]:
    return (p[0] * s, p[1] * s)


@cache
def _core(oracle: Oracle) -> shapely.Geometry:
    """The (inflated) obstacles shrunk by 1e-9 of the scale: running along an edge is allowed."""
    return oracle.blocked.buffer(-1e-9 * oracle.scale, join_style="mitre")


def _inside_length(path: list[tuple[float, float]], oracle: Oracle) -> float:
    """Length of ``path`` inside the obstacles (deeper than 1e-9 of the scale), by shapely alone."""
    if oracle.blocked.is_empty:
        return 0.0
    return float(shapely.intersection(LineString(path), _core(oracle)).length)


@pytest.mark.parametrize("name", list(BASE))
def test_distances_and_paths_scale_exactly(name: str) -> None:
    base_world = _world(name, 1.0)
    pairs = _pairs(name)
    assert pairs
    base = [base_world.distance(a, b) for a, b in pairs]
    for s in FACTORS:
        world, oracle = _world(name, s), _oracle(name, s)
        assert world.scale == pytest.approx(10 * s, rel=1e-12)
        for (a, b), d0 in zip(pairs, base, strict=True):
            sa, sb = _scale_point(a, s), _scale_point(b, s)
            d = world.distance(sa, sb)
            truth = oracle.distance(sa, sb)
            assert _close(d, truth), (name, s, a, b, d, truth)
            assert _close(d, d0 * s), (name, s, a, b, d / s, d0)
            path = world.path(sa, sb)
            assert path[0] == sa and path[-1] == sb
            assert _close(polyline_length(path), d), (name, s, polyline_length(path), d)
            assert oracle.polyline_is_free(path, tolerant=True), (name, s, path)
            assert _inside_length(path, oracle) == 0.0, (name, s, path)


@pytest.mark.parametrize("name", ["two-rects", "walls", "concave", "mixed-clearance"])
def test_rendezvous_scales_exactly(name: str) -> None:
    (a, b), *_ = _pairs(name)
    base = rendezvous(_world(name, 1.0), Mover(a, 0.7, 0.5), Mover(b, 1.3, 2.0))
    for s in FACTORS:
        ma, mb = Mover(_scale_point(a, s), 0.7 * s, 0.5), Mover(_scale_point(b, s), 1.3 * s, 2.0)
        meet = rendezvous(_world(name, s), ma, mb)
        oracle = _oracle(name, s)
        length = oracle.distance(ma.position, mb.position)
        truth = rendezvous_closed_form(
            length, OMover(ma.position, ma.speed, 0.5), OMover(mb.position, mb.speed, 2.0)
        )
        assert _close(meet.time, truth), (name, s, meet.time, truth)
        assert _close(meet.time, base.time), (name, s, meet.time, base.time)
        assert math.dist(meet.point, _scale_point(base.point, s)) <= 1e-9 * 10 * s
        for path in (meet.path_a, meet.path_b):
            assert oracle.polyline_is_free(list(path), tolerant=True), (name, s, path)
            assert _inside_length(list(path), oracle) == 0.0


def test_rendezvous_inside_a_region_scales_exactly() -> None:
    name = "two-rects"
    region = [(6.5, 0.5), (9.5, 0.5), (9.5, 2.5), (6.5, 2.5)]  # away from the free-plane meeting
    a, b = (1.0, 1.0), (9.0, 9.0)
    base = rendezvous(_world(name, 1.0), Mover(a, 1.0), Mover(b, 0.5, 1.0), region=region)
    for s in FACTORS:
        scaled = [_scale_point(p, s) for p in region]
        meet = rendezvous(
            _world(name, s),
            Mover(_scale_point(a, s), s),
            Mover(_scale_point(b, s), 0.5 * s, 1.0),
            region=scaled,
        )
        assert _close(meet.time, base.time), (s, meet.time, base.time)
        # a minimum on a region edge is found by comparing values, so its position is fixed only
        # to sqrt(eps) of the scale (its time to eps): compare positions to 1e-7 of the scale
        assert math.dist(meet.point, _scale_point(base.point, s)) <= 1e-7 * 10 * s
        assert shapely.Polygon(scaled).buffer(1e-9 * 10 * s).covers(shapely.Point(meet.point))


@pytest.mark.parametrize("name", ["two-rects", "concave", "mixed-clearance"])
def test_box_push_scales_exactly(name: str) -> None:
    (box, goal), (helper, _) = _pairs(name)[:2]
    base = box_push(_world(name, 1.0), Mover(box, 0.4, 1.0), Mover(helper, 1.5), goal, 1.2)
    for s in (FACTORS[0], FACTORS[2], FACTORS[-1]):
        plan = box_push(
            _world(name, s),
            Mover(_scale_point(box, s), 0.4 * s, 1.0),
            Mover(_scale_point(helper, s), 1.5 * s),
            _scale_point(goal, s),
            1.2 * s,
        )
        assert _close(plan.solo_finish_time, base.solo_finish_time), (name, s)
        assert _close(plan.team_finish_time, base.team_finish_time), (name, s, plan.team_finish_time)
        oracle = _oracle(name, s)
        assert oracle.polyline_is_free(list(plan.box_route), tolerant=True), (name, s)
        assert _inside_length(list(plan.box_route), oracle) == 0.0


@cache
def _hyp_world(name: str, exponent: int) -> tuple[World, Oracle, float]:
    s = 10.0**exponent
    return World(**_scaled_spec(name, s).kwargs()), _scaled_spec(name, s).oracle(), s


@settings(max_examples=25, deadline=None)
@given(
    name=st.sampled_from(["two-rects", "walls", "corridor"]),
    exponent=st.integers(-7, 5),
    fractions=st.lists(st.floats(0.02, 0.98), min_size=4, max_size=4),
)
def test_random_points_at_random_scales_match_the_oracle(
    name: str, exponent: int, fractions: list[float]
) -> None:
    world, oracle, s = _hyp_world(name, exponent)
    a = (fractions[0] * 10 * s, fractions[1] * 10 * s)
    b = (fractions[2] * 10 * s, fractions[3] * 10 * s)
    if not (oracle.is_free([a])[0] and oracle.is_free([b])[0]) or not oracle.connected(a, b):
        return  # a blocked or cut-off point: covered by the refusal tests
    d = world.distance(a, b)
    assert _close(d, oracle.distance(a, b)), (name, s, a, b)
    path = world.path(a, b)
    assert oracle.polyline_is_free(path, tolerant=True)
    assert _inside_length(path, oracle) == 0.0


@settings(max_examples=60, deadline=None)
@given(
    d=st.floats(0.05, 5.0),
    k1=st.floats(0.2, 3.0),
    k2=st.floats(0.2, 3.0),
    dt=st.floats(-3.0, 3.0),
    f=st.floats(0.1, 0.9),
    angle=st.floats(0.0, 2 * math.pi),
    exponent=st.integers(-6, 5),
)
@example(d=1.0, k1=1.0, k2=1.0, dt=1.0, f=0.5, angle=0.0, exponent=0)  # circles that touch
def test_theorem_2_scales_exactly_and_matches_circle_intersections(
    d: float, k1: float, k2: float, dt: float, f: float, angle: float, exponent: int
) -> None:
    """Lengths and speeds times s leave the window unchanged and scale the meet points."""
    s = 10.0**exponent
    base = meet_window(d, k1, k2, dt)
    window = meet_window(d * s, k1 * s, k2 * s, dt)
    assert (base is None) == (window is None)
    if base is None or window is None:
        return
    assert _close(window[0], base[0]) and (window[1] == base[1] == math.inf or _close(window[1], base[1]))
    hi = base[1] if math.isfinite(base[1]) else base[0] + 2.0
    t = base[0] + f * (hi - base[0])  # inside the window: away from the tangent ends
    p1 = (0.3 * s, -0.2 * s)
    p2 = (p1[0] + d * s * math.cos(angle), p1[1] + d * s * math.sin(angle))
    got = meet_points(p1, p2, k1 * s, k2 * s, dt, t)
    r1, r2 = k1 * s * max(t, 0.0), k2 * s * max(t - dt, 0.0)
    truth = circle_intersections(p1, p2, r1, r2)
    # equal speeds with k * dt = d: the circles touch at every t (the locus is a ray), one point
    touching = math.isclose(abs(r1 - r2), d * s, rel_tol=1e-9)
    assert len(got) == len(truth) == (1 if touching else 2), (got, truth)
    for g in got:  # 1e-7 of the radius: the circle construction loses sqrt(eps) near tangency
        assert min(math.dist(g, q) for q in truth) <= 1e-7 * max(d, k1 * t) * s, (g, truth)
