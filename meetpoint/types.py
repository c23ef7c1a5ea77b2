"""Small frozen value types of the public API.  Units: metres, seconds, metres per second."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from meetpoint.errors import InvalidPointError, InvalidSpeedError, InvalidTimeError
from meetpoint.limits import COORDINATE_MAX, SPEED_MAX, SPEED_MIN, TIME_MAX

Point = tuple[float, float]


def polyline_length(points: Sequence[Sequence[float]]) -> float:
    """Length (m) of the polyline through ``points``; 0 for fewer than two points.

    Summed left to right in plain double arithmetic (``sum()`` compensates since Python 3.12),
    so a vectorised sum in the same order (:mod:`meetpoint.sites`) gives the same bits.
    """
    total = 0.0
    for p, q in itertools.pairwise(points):
        total += math.dist(p, q)
    return total


def as_point(value: Any, name: str) -> Point:
    """``value`` as a finite (x, y) tuple of floats within ``COORDINATE_MAX`` (m), or
    :class:`InvalidPointError` naming ``name``."""
    if isinstance(value, (str, bytes)):
        raise InvalidPointError(f"{name} must be a pair of numbers (x, y), got {value!r}")
    try:
        x, y = (as_number(c) for c in value)
    except (TypeError, ValueError):
        raise InvalidPointError(f"{name} must be a pair of numbers (x, y), got {value!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InvalidPointError(f"{name} must have finite coordinates, got {value!r}")
    if max(abs(x), abs(y)) > COORDINATE_MAX:
        raise InvalidPointError(
            f"{name} {value!r} is out of range: coordinates must be within ±{COORDINATE_MAX:g} m"
        )
    return (x, y)


def as_number(value: Any) -> float:
    if isinstance(value, (str, bytes, bool)):  # float("1") and float(True) would pass silently
        raise TypeError
    return float(value)


def check_speed(value: Any, name: str, *, allow_zero: bool = False) -> float:
    """``value`` as a float speed (m/s) in ``SPEED_MIN .. SPEED_MAX`` (or exactly 0 when
    ``allow_zero``), or :class:`InvalidSpeedError` naming ``name``."""
    try:
        speed = as_number(value)
    except (TypeError, ValueError):
        raise InvalidSpeedError(f"{name} must be a number of m/s, got {value!r}") from None
    ok = speed >= 0.0 if allow_zero else speed > 0.0
    if not (math.isfinite(speed) and ok):
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidSpeedError(f"{name} must be finite and {bound} m/s, got {value!r}")
    if speed != 0.0 and not SPEED_MIN <= speed <= SPEED_MAX:
        raise InvalidSpeedError(
            f"{name} {value!r} is out of range: speeds must be within "
            f"{SPEED_MIN:g} .. {SPEED_MAX:g} m/s" + (" (or 0)" if allow_zero else "")
        )
    return speed


def check_time(value: Any, name: str, *, nonnegative: bool = False) -> float:
    """``value`` as a float time (s) with ``|t| <= TIME_MAX``, or :class:`InvalidTimeError`."""
    try:
        t = as_number(value)
    except (TypeError, ValueError):
        raise InvalidTimeError(f"{name} must be a number of seconds, got {value!r}") from None
    if not math.isfinite(t) or (nonnegative and t < 0):
        need = "finite and >= 0" if nonnegative else "finite"
        raise InvalidTimeError(f"{name} must be {need} seconds, got {value!r}")
    if abs(t) > TIME_MAX:
        raise InvalidTimeError(f"{name} {value!r} is out of range: times must be within ±{TIME_MAX:g} s")
    return t


@dataclass(frozen=True, slots=True)
class Mover:
    """A robot (or a pushed box) at ``position`` (m), moving at ``speed`` (m/s) from ``ready_at`` (s).

    ``speed`` may be 0 only for a box that one robot cannot push (``box_push``).  Ranges (see
    :mod:`meetpoint.limits`): coordinates within ±1e6 m, speed 0 or 1e-9 .. 1e9 m/s, ready_at
    within ±1e12 s; anything else raises a :class:`~meetpoint.GeometryError` naming the field.
    """

    position: Point
    speed: float
    ready_at: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", as_point(self.position, "Mover.position"))
        object.__setattr__(self, "speed", check_speed(self.speed, "Mover.speed", allow_zero=True))
        object.__setattr__(self, "ready_at", check_time(self.ready_at, "Mover.ready_at"))


@dataclass(frozen=True, slots=True)
class Meeting:
    """Where and when two movers meet.

    ``time`` is absolute (s); ``path_a``/``path_b`` are polylines from each start to ``point``;
    ``wait_a``/``wait_b`` are the seconds each spends waiting at ``point`` for the other.
    """

    point: Point
    time: float
    path_a: tuple[Point, ...]
    path_b: tuple[Point, ...]
    wait_a: float
    wait_b: float


@dataclass(frozen=True, slots=True)
class PushPlan:
    """The best way to get a box to its goal, alone or with a helper (times absolute, s).

    ``finish_time = min(solo_finish_time, team_finish_time)``; ``meet`` is the team's meeting
    (``None`` only when no team plan exists); ``box_route`` is the box's polyline to the goal
    under the better plan; ``stats`` holds search counters (``pairs_total``, ``pairs_evaluated``,
    ``pairs_pruned``, ``seconds``).  ``goal_path`` is the team's push from the meeting point to
    the goal (``()`` without a meeting).  ``world_paths``: ``meet.path_a``, ``meet.path_b`` and
    ``goal_path`` are, point for point, the paths :meth:`World.path` gives between the same ends
    (the same visibility tests and tie-breaks), so a caller may keep them as those.
    """

    solo_finish_time: float
    team_finish_time: float
    meet: Meeting | None
    box_route: tuple[Point, ...]
    stats: dict[str, float] = field(default_factory=dict)
    goal_path: tuple[Point, ...] = ()
    world_paths: bool = False

    @property
    def finish_time(self) -> float:
        return min(self.solo_finish_time, self.team_finish_time)

    @property
    def uses_team(self) -> bool:
        """True when pushing with the helper is strictly faster than pushing alone."""
        return self.meet is not None and self.team_finish_time < self.solo_finish_time
