"""One error family for bad geometric input: every message names the offending input."""

from __future__ import annotations


class GeometryError(ValueError):
    """Base of every error :mod:`meetpoint` raises for bad input."""


class InvalidObstacleError(GeometryError):
    """An obstacle polygon is degenerate, self-intersecting, or has non-finite coordinates."""


class InvalidWorldError(GeometryError):
    """The bounds or the clearance are invalid, or the obstacles leave no free space."""


class InvalidPointError(GeometryError):
    """A point has NaN/inf or out-of-range coordinates, or the wrong shape."""


class PointBlockedError(GeometryError):
    """A point lies inside an (inflated) obstacle or outside the world's bounds."""


class UnreachableError(GeometryError):
    """Two free points lie in different connected pieces of free space."""


class InvalidSpeedError(GeometryError):
    """A speed is non-positive where one is required, negative, not finite, or out of range."""


class InvalidTimeError(GeometryError):
    """A time (a ready time, a delay, a query time) is not a finite number of seconds in range."""


class InvalidRegionError(GeometryError):
    """A meeting region is degenerate, or has no free reachable point."""
