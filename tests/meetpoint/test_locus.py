"""Theorem 2 and Corollary 1 (``meet_window``, ``meet_points``) against a circle brute force.

The brute force (``tests/support/oracle.py``) asks directly whether R1's reach circle (centre p1, radius
k1 t, t >= 0) and R2's (centre p2, radius k2 (t - dt), t >= dt) intersect, as docs/ERRATA.md states the
condition: |r1 - r2| <= d <= r1 + r2.  Near the window's ends that question is ill-conditioned,
so each random case is sandwiched: meeting with margin => inside the window => meeting within
tolerance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from meetpoint import meet_points, meet_window
from tests.support.oracle import circles_meet

N_CASES = 12_000


def _violation(d: np.ndarray, k1: np.ndarray, k2: np.ndarray, dt: np.ndarray, t: np.ndarray) -> np.ndarray:
    """How far (metres or seconds) time t is from a valid meeting; <= 0 means the circles meet."""
    r1, r2 = k1 * t, k2 * (t - dt)
    return np.maximum.reduce([d - r1 - r2, np.abs(r1 - r2) - d, -t, dt - t])


def _random_cases(seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    n = N_CASES
    d = 10 ** rng.uniform(-2, 1, n)
    k1 = 10 ** rng.uniform(-1, 1, n)
    k2 = np.where(rng.random(n) < 0.15, k1, 10 ** rng.uniform(-1, 1, n))
    dt = rng.uniform(-5, 5, n)
    huge = rng.random(n) < 0.05
    dt[huge] = rng.choice([-1, 1], huge.sum()) * 10 ** rng.uniform(3, 6, huge.sum())
    return {"d": d, "k1": k1, "k2": k2, "dt": dt, "rng": rng}  # type: ignore[dict-item]


def _windows(c: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lo = np.full(N_CASES, np.nan)
    hi = np.full(N_CASES, np.nan)
    for i in range(N_CASES):
        w = meet_window(float(c["d"][i]), float(c["k1"][i]), float(c["k2"][i]), float(c["dt"][i]))
        if w is not None:
            lo[i], hi[i] = w
    return lo, hi, ~np.isnan(lo)


def _times(c: dict[str, np.ndarray], lo: np.ndarray, hi: np.ndarray, has: np.ndarray) -> np.ndarray:
    """Random t: mostly near the window (when there is one), else over the plausible range."""
    rng: np.random.Generator = c["rng"]  # type: ignore[assignment]
    d, k1, k2, dt = c["d"], c["k1"], c["k2"], c["dt"]
    horizon = 2 + np.abs(dt) * (1 + k2 / np.minimum(k1, k2)) + 2 * d / np.minimum(k1, k2)
    broad = rng.uniform(-2, 1, N_CASES) * horizon
    width = np.where(np.isfinite(hi), hi - lo, 1 + np.abs(lo))
    near = lo + rng.uniform(-0.25, 1.25, N_CASES) * np.where(width > 0, width, 1e-3 * (1 + np.abs(lo)))
    return np.where(has & (rng.random(N_CASES) < 0.7), near, broad)


def test_meet_window_agrees_with_circle_intersection_brute_force() -> None:
    c = _random_cases(2024)
    d, k1, k2, dt = c["d"], c["k1"], c["k2"], c["dt"]
    lo, hi, has = _windows(c)
    t = _times(c, lo, hi, has)
    scale = 1 + d + k1 * np.abs(t) + k2 * np.abs(t - dt)
    eps = 1e-9 * scale
    surely_meet = circles_meet(d, k1, k2, dt, t, tol=-eps)
    maybe_meet = circles_meet(d, k1, k2, dt, t, tol=eps)
    claimed = has & (lo <= t) & (t <= hi)
    assert not np.any(surely_meet & ~claimed), np.nonzero(surely_meet & ~claimed)[0][:5]
    assert not np.any(claimed & ~maybe_meet), np.nonzero(claimed & ~maybe_meet)[0][:5]
    # the sample really exercises both sides
    assert surely_meet.sum() > 2000 and (~maybe_meet).sum() > 2000 and has.sum() > 3000
    assert np.all(np.isposinf(hi[has]) == (k1[has] == k2[has]))


def test_meet_window_ends_are_tight() -> None:
    """The circles meet at both ends, and not just outside them."""
    c = _random_cases(77)
    d, k1, k2, dt = c["d"], c["k1"], c["k2"], c["dt"]
    lo, hi, has = _windows(c)
    d, k1, k2, dt, lo, hi = d[has], k1[has], k2[has], dt[has], lo[has], hi[has]
    assert np.all(lo <= hi) and np.all(lo >= np.maximum(0, dt))
    slope = np.minimum.reduce([np.ones_like(d), k1 + k2, np.where(k1 == k2, 1, np.abs(k1 - k2))])
    for end, sign in ((lo, -1.0), (hi, 1.0)):
        fin = np.isfinite(end)
        e = end[fin]
        args = (d[fin], k1[fin], k2[fin], dt[fin])
        scale = 1 + d[fin] + (k1[fin] + k2[fin]) * (np.abs(e) + np.abs(dt[fin]))
        assert np.all(_violation(*args, e) <= 1e-9 * scale)
        step = 1e-6 * (1 + np.abs(e)) / slope[fin]
        assert np.all(_violation(*args, e + sign * step) > 0)


def _on_circles(
    pts: list[tuple[float, float]], p1: np.ndarray, p2: np.ndarray, r1: float, r2: float, tol: float
) -> bool:
    return all(abs(math.dist(m, p1) - r1) <= tol and abs(math.dist(m, p2) - r2) <= tol for m in pts)


def test_meet_points_agree_with_circle_intersection_brute_force() -> None:
    c = _random_cases(5)
    rng: np.random.Generator = c["rng"]  # type: ignore[assignment]
    d, k1, k2, dt = c["d"], c["k1"], c["k2"], c["dt"]
    lo, hi, has = _windows(c)
    t = _times(c, lo, hi, has)
    p1 = rng.uniform(-5, 5, (N_CASES, 2))
    theta = rng.uniform(-np.pi, np.pi, N_CASES)
    p2 = p1 + d[:, None] * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    scale = 1 + d + k1 * np.abs(t) + k2 * np.abs(t - dt)
    surely = circles_meet(d, k1, k2, dt, t, tol=-1e-9 * scale)
    maybe = circles_meet(d, k1, k2, dt, t, tol=1e-9 * scale)
    counts = {0: 0, 2: 0}
    for i in range(N_CASES):
        pts = meet_points(tuple(p1[i]), tuple(p2[i]), float(k1[i]), float(k2[i]), float(dt[i]), float(t[i]))
        r1, r2 = k1[i] * t[i], k2[i] * (t[i] - dt[i])
        # the intersection of two big circles far apart in size is ill-conditioned by (r1+r2)/d
        tol = 1e-10 * (1 + r1 + r2 + abs(p1[i]).max()) * (1 + (abs(r1) + abs(r2)) / d[i])
        if surely[i]:
            assert len(pts) == 2, (i, pts)
            assert _on_circles(pts, p1[i], p2[i], r1, r2, tol), (i, pts)
            # mirror images across the line p1 p2
            mid = np.mean(pts, axis=0)
            u = (p2[i] - p1[i]) / d[i]
            off = mid - p1[i]
            assert abs(off[0] * u[1] - off[1] * u[0]) <= tol
            # documented order: the upper (left of p1 -> p2) point first, then the lower one
            sides = [u[0] * (m[1] - p1[i][1]) - u[1] * (m[0] - p1[i][0]) for m in pts]
            assert sides[0] >= -tol and sides[1] <= tol, (i, pts)
            counts[2] += 1
        elif not maybe[i]:
            assert pts == [], (i, pts)
            counts[0] += 1
        else:
            assert len(pts) <= 2 and _on_circles(pts, p1[i], p2[i], max(r1, 0), max(r2, 0), 1e3 * tol)
    assert counts[0] > 2000 and counts[2] > 2000


# ---------------------------------------------------------------------- pinned cases (ERRATA)
def test_fig2_window_is_0_4_to_0_8_not_the_printed_0_6() -> None:
    assert meet_window(1.0, 2.0, 1.0, 0.2) == pytest.approx((0.4, 0.8), abs=1e-12)


def test_fig2_two_candidate_points_at_t_0_68() -> None:
    r1, r2 = 2 * 0.68, 1 * (0.68 - 0.2)
    x = (1 + r1**2 - r2**2) / 2  # ERRATA's corrected x(t)
    y = math.sqrt(r1**2 - x**2)
    assert x == pytest.approx(1.3096) and y == pytest.approx(0.3668076335)
    got = meet_points((0.0, 0.0), (1.0, 0.0), 2.0, 1.0, 0.2, 0.68)
    assert len(got) == 2
    assert np.allclose(got, [(x, y), (x, -y)], rtol=1e-12, atol=1e-12)  # upper side first


def test_fig2_rotated_and_translated_by_corollary_1() -> None:
    angle = 2.1
    p1 = np.array([3.0, -1.0])
    u = np.array([math.cos(angle), math.sin(angle)])
    v = np.array([-u[1], u[0]])
    x, y = 1.3096, 0.3668076335083557
    expected = sorted(map(tuple, [p1 + x * u + y * v, p1 + x * u - y * v]))
    got = sorted(meet_points(tuple(p1), tuple(p1 + u), 2.0, 1.0, 0.2, 0.68))
    assert np.allclose(got, expected, atol=1e-12)


@pytest.mark.parametrize(("t", "point"), [(0.4, (0.8, 0.0)), (0.8, (1.6, 0.0))])
def test_fig2_window_ends_touch_on_the_line_of_centres(t: float, point: tuple[float, float]) -> None:
    got = meet_points((0.0, 0.0), (1.0, 0.0), 2.0, 1.0, 0.2, t)
    assert 1 <= len(got) <= 2
    assert np.allclose(got, [point] * len(got), atol=1e-6)


@pytest.mark.parametrize("t", [0.0, 0.1, 0.39, 0.81, 5.0, -1.0])
def test_fig2_no_points_outside_the_window(t: float) -> None:
    assert meet_points((0.0, 0.0), (1.0, 0.0), 2.0, 1.0, 0.2, t) == []


def test_dt_zero_locus_is_the_apollonius_circle() -> None:
    k1, k2 = 2.0, 1.0
    p1, p2 = np.array([0.5, -0.25]), np.array([2.5, 1.75])
    d = float(np.linalg.norm(p2 - p1))
    lam = k1 / k2
    centre = (p1 - lam**2 * p2) / (1 - lam**2)
    radius = lam * d / abs(1 - lam**2)
    window = meet_window(d, k1, k2, 0.0)
    assert window == pytest.approx((d / 3, d), rel=1e-12)
    seen = 0
    for t in np.linspace(window[0], window[1], 41)[1:-1]:
        for m in meet_points(tuple(p1), tuple(p2), k1, k2, 0.0, float(t)):
            assert math.dist(m, p1) / math.dist(m, p2) == pytest.approx(k1 / k2, rel=1e-9)
            assert math.dist(m, centre) == pytest.approx(radius, rel=1e-9)
            seen += 1
    assert seen == 2 * 39


def test_spurious_meet_before_r2_exists_is_rejected() -> None:
    # d=2, k1=k2=1, dt=3: squaring (t - dt) would give a false meet at t=0.5
    assert meet_window(2.0, 1.0, 1.0, 3.0) is None
    for t in (0.5, 1.0, 2.9, 3.0, 3.5, 10.0):
        assert meet_points((0.0, 0.0), (2.0, 0.0), 1.0, 1.0, 3.0, t) == []


def test_equal_speeds_have_an_unbounded_window() -> None:
    assert meet_window(2.0, 1.0, 1.0, 1.0) == (pytest.approx(1.5), math.inf)
    assert meet_window(2.0, 1.0, 1.0, -1.0) == (pytest.approx(0.5), math.inf)
    assert meet_window(2.0, 1.5, 1.5, 0.0) == (pytest.approx(2 / 3), math.inf)
    # the circles grow in step, so R2 must not start more than d / k behind or ahead
    assert meet_window(1.0, 1.0, 1.0, 2.0) is None
    assert meet_window(1.0, 1.0, 1.0, -2.0) is None
    pts = meet_points((0.0, 0.0), (2.0, 0.0), 1.0, 1.0, 1.0, 100.0)
    assert np.allclose(
        sorted(pts), [(50.75, -math.sqrt(100**2 - 50.75**2)), (50.75, math.sqrt(100**2 - 50.75**2))]
    )


@pytest.mark.parametrize(
    ("k1", "k2", "dt", "expected"),
    [
        (2.0, 1.0, 1e6, None),  # R2 starts far too late and is slower: R1 is long gone
        (2.0, 1.0, -1e6, (1e6 - 1, 1e6 + 1)),  # R1 catches up with R2's head start
        (1.0, 2.0, 1e6, (2e6 - 1, 2e6 + 1)),  # late but faster R2 catches up
        (1.0, 2.0, -1e6, None),  # R2's circle engulfs R1's forever
    ],
)
def test_huge_dt_of_either_sign(
    k1: float, k2: float, dt: float, expected: tuple[float, float] | None
) -> None:
    got = meet_window(1.0, k1, k2, dt)
    if expected is None:
        assert got is None
    else:
        assert got == pytest.approx(expected, rel=1e-12)
        t = (got[0] + got[1]) / 2
        pts = meet_points((0.0, 0.0), (1.0, 0.0), k1, k2, dt, t)
        assert len(pts) == 2
        for m in pts:
            assert math.hypot(*m) == pytest.approx(k1 * t, rel=1e-9)


def test_coincident_starts_meet_at_once() -> None:
    assert meet_window(0.0, 2.0, 1.0, 0.0) == pytest.approx((0.0, 0.0), abs=1e-12)
    got = meet_points((1.0, 1.0), (1.0, 1.0), 2.0, 1.0, 0.0, 0.0)
    assert 1 <= len(got) <= 2 and np.allclose(got, [(1.0, 1.0)] * len(got))
