"""Theorem 2 and Corollary 1: where two robots can meet at time t, in the free plane.

R1 is at p1 from time 0 and moves at k1; R2 is at p2 from time dt (R1's clock; dt may be
negative) and moves at k2.  At time t their reach circles have radii ``r1 = k1 t`` (t >= 0) and
``r2 = k2 (t - dt)`` (t >= dt); they can meet at time t exactly where the circles intersect.
All formulas follow docs/ERRATA.md, which corrects the paper's Eqn 6 (x(t) divides by 2d, not k^2)
and its emptiness condition, and forbids using r2 before R2 exists (t < dt).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from meetpoint.errors import InvalidPointError
from meetpoint.limits import DISTANCE_MAX
from meetpoint.types import Point, as_number, as_point, check_speed, check_time

_EPS = 1e-12
"""Relative slack of the window tests: rounding of the formulas, relative to the times involved."""


def _check_distance(value: float, name: str) -> float:
    try:
        v = as_number(value)
    except (TypeError, ValueError):
        raise InvalidPointError(f"{name} must be a number of metres, got {value!r}") from None
    if not (math.isfinite(v) and 0.0 <= v <= DISTANCE_MAX):
        raise InvalidPointError(f"{name} must be within 0 .. {DISTANCE_MAX:g} m, got {value!r}")
    return v


def meet_window(d: float, k1: float, k2: float, dt: float) -> tuple[float, float] | None:
    """The meet times ``[t_lo, t_hi]`` (s, R1's clock) of Thm 2, or ``None`` when they never meet.

    ``d`` is the distance between the starts (m), ``k1``/``k2`` the speeds (m/s), ``dt`` R2's start
    delay (s).  ``t_hi`` is ``math.inf`` when the window is unbounded (equal speeds).

    ERRATA form: ``[max(0, dt, t_l, t_l2), t_u]`` with ``t_l = (d + k2 dt)/(k1 + k2)`` (circles first
    touch, the paper's t_l) and

    - k1 > k2: ``t_u = (d - k2 dt)/(k1 - k2)``, ``t_l2 = -(d + k2 dt)/(k1 - k2)``;
    - k2 > k1: ``t_u = (d + k2 dt)/(k2 - k1)``, ``t_l2 = (k2 dt - d)/(k2 - k1)``;
    - k1 = k2 = k: no upper bound; empty unless ``|k dt| <= d``.

    Examples
    --------
    >>> meet_window(1.0, 2.0, 1.0, 0.2)  # the paper's Fig. 2 (ERRATA: [0.4, 0.8], not [0.4, 0.6])
    (0.4, 0.8)
    >>> meet_window(2.0, 1.0, 1.0, 3.0) is None  # R1 could reach R2's start before R2 exists...
    True
    """
    d = _check_distance(d, "d")
    k1 = check_speed(k1, "k1")
    k2 = check_speed(k2, "k2")
    dt = check_time(dt, "dt")
    return _window(d, k1, k2, dt)


def _window(d: float, k1: float, k2: float, dt: float) -> tuple[float, float] | None:
    """:func:`meet_window` on checked input.  Emptiness is judged with a slack relative to the
    times involved, so the answer does not depend on the units (or the scale of the world)."""
    t_l = (d + k2 * dt) / (k1 + k2)
    lo = max(0.0, dt, t_l)
    if k1 > k2:
        hi = (d - k2 * dt) / (k1 - k2)
        lo = max(lo, -(d + k2 * dt) / (k1 - k2))
    elif k2 > k1:
        hi = (d + k2 * dt) / (k2 - k1)
        lo = max(lo, (k2 * dt - d) / (k2 - k1))
    else:
        if abs(k1 * dt) > d + _EPS * (d + abs(k1 * dt)):
            return None
        hi = math.inf
    if lo > hi + _EPS * (abs(lo) + abs(hi) + abs(dt)):
        return None
    return (lo, max(lo, hi))


def meet_points(
    p1: Sequence[float], p2: Sequence[float], k1: float, k2: float, dt: float, t: float
) -> list[Point]:
    """The 0-2 points where R1 (at ``p1`` from 0 s) and R2 (at ``p2`` from ``dt``) can meet at ``t``.

    Thm 2 (ERRATA-corrected) in the frame with R1 at the origin and R2 on the +x axis:
    ``x(t) = (d^2 + r1^2 - r2^2) / (2 d)``, ``y(t) = ±sqrt(r1^2 - x^2)``, then rotated by
    ``theta = atan2(y2 - y1, x2 - x1)`` and translated to ``p1`` (Cor. 1, Eqn 12).
    Returns ``[]`` outside :func:`meet_window`, one point where the circles touch, else two
    (upper, then lower side of the line p1 -> p2).  Coordinates must lie within ±1e6 m, speeds
    within 1e-9 .. 1e9 m/s and times within ±1e12 s (:mod:`meetpoint.limits`).

    When the starts coincide (d = 0) the circles are concentric: they meet only when
    ``r1 = r2``; then every point of that circle is a meet point and the two points on the
    circle along the x axis through ``p1`` are returned as representatives.
    """
    x1, y1 = as_point(p1, "p1")
    x2, y2 = as_point(p2, "p2")
    k1 = check_speed(k1, "k1")
    k2 = check_speed(k2, "k2")
    dt = check_time(dt, "dt")
    t = check_time(t, "t")
    d = math.hypot(x2 - x1, y2 - y1)
    window = _window(d, k1, k2, dt)
    if window is None:
        return []
    slack = _EPS * (abs(t) + abs(dt) + abs(window[0]))
    if t < window[0] - slack or t > window[1] + slack:
        return []
    r1 = k1 * max(t, 0.0)
    r2 = k2 * max(t - dt, 0.0)
    if d <= _EPS * max(r1, r2):
        if r1 == 0.0:
            return [(x1, y1)]
        return [(x1 + r1, y1), (x1 - r1, y1)]
    x = (d * d + r1 * r1 - r2 * r2) / (2.0 * d)
    y2sq = r1 * r1 - x * x
    y = math.sqrt(y2sq) if y2sq > 0 else 0.0
    c, s = (x2 - x1) / d, (y2 - y1) / d
    upper = (x1 + c * x - s * y, y1 + s * x + c * y)
    if y <= _EPS * r1:
        return [upper]
    lower = (x1 + c * x + s * y, y1 + s * x - c * y)
    return [upper, lower]
