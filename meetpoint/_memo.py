"""Per-world memos of answers that depend only on a world and a few points.

A market asks about the same task sites and robot positions over and over (only ready times
differ between its questions), and a world never changes after it is built, so a reach, a sight
or a path between two points is worth keeping.  Keys are points with the signs of their zeros:
-0.0 == 0.0, but a point handed back must be the one asked about.
"""

from __future__ import annotations

import math
import weakref
from typing import TypeVar

from meetpoint.types import Point
from meetpoint.world import Reach, World

_T = TypeVar("_T")
Registry = weakref.WeakKeyDictionary[World, dict[tuple[float, ...], _T]]

MAX_POINTS = 4096
"""Forget a world's table of points past this many (a reach: about 4 MB at 100 nodes)."""


def world_table(registry: Registry[_T], world: World) -> dict[tuple[float, ...], _T]:
    """``world``'s table in ``registry`` (made on first use)."""
    table = registry.get(world)
    if table is None:
        table = registry.setdefault(world, {})
    return table


def point_key(p: Point) -> tuple[float, ...]:
    """``p`` as a memo key: its coordinates and the signs of their zeros."""
    return (*p, math.copysign(1.0, p[0]), math.copysign(1.0, p[1]))


_SIGHTS: Registry[Reach] = weakref.WeakKeyDictionary()


def remembered_sight(world: World, p: Point, name: str) -> Reach:
    """``world.sight(p, name)`` of a free point ``p`` (already :meth:`World.require_free`'s
    answer), remembered per world: the same object for the same point."""
    key = point_key(p)
    table = world_table(_SIGHTS, world)
    found = table.get(key)
    if found is None:
        found = world.sight(p, name)
        if len(table) >= MAX_POINTS:
            table.clear()
        table[key] = found
    return found
