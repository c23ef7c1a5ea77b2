"""The accepted input ranges of :mod:`meetpoint`, and the relative tolerance they make exact.

Every length tolerance is relative to the world's *scale*: the largest coordinate magnitude (m)
of its bounds and obstacles.  A world scaled by any factor that keeps it inside these ranges gives
the same answers scaled by that factor (to ~1e-9 relative).  Input outside them is refused with a
:class:`~meetpoint.errors.GeometryError` naming the argument and its value, because double
precision can no longer promise an exact answer there (squares of 1e154 overflow; a 1e-6 m detail
next to a 1e6 m coordinate is lost in rounding).

==========================  =========================================================
coordinates                 ``|x|, |y| <= 1e6`` m (bounds, obstacle vertices, points, regions)
world scale                 ``>= 1e-6`` m for a world with bounds or obstacles
obstacle edges, clearance   ``>= 1e-9 x scale`` (a clearance may also be 0)
speeds                      ``1e-9 .. 1e9`` m/s (a box that cannot move alone: 0)
times                       ``|t| <= 1e12`` s (ready times, delays, query times)
distances (meet_window)     ``0 .. 1e9`` m
==========================  =========================================================

Lengths below ``1e-10 x scale`` count as touching: a point that close to free space is free, a
segment passing that close to a corner touches it.
"""

from __future__ import annotations

COORDINATE_MAX = 1e6
"""Largest accepted coordinate magnitude (m)."""
SCALE_MIN = 1e-6
"""Smallest accepted world scale (m): the largest coordinate magnitude of bounds and obstacles."""
DETAIL_MIN = 1e-9
"""Shortest accepted obstacle edge and smallest non-zero clearance, relative to the scale."""
TOUCH_TOL = 1e-10
"""Lengths below this fraction of the scale count as touching (collinear, on an edge)."""
ROUNDING_TOL = 1e-12
"""Floor on the touching tolerance relative to the coordinates of the segment being tested (a
far-away query point in the unbounded plane carries larger rounding than the world's scale)."""
SPEED_MIN = 1e-9
"""Slowest accepted non-zero speed (m/s)."""
SPEED_MAX = 1e9
"""Fastest accepted speed (m/s)."""
TIME_MAX = 1e12
"""Largest accepted time magnitude (s)."""
DISTANCE_MAX = 1e9
"""Largest accepted distance argument of :func:`meetpoint.meet_window` (m)."""
