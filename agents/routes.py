"""Timed routes: polylines with a clock, and a caching view of the world's shortest paths.

A timed route is a tuple of waypoints ``(t, x, y)`` (seconds, metres, metres) with non-decreasing
``t``; between two waypoints the mover goes in a straight line at constant speed.  A wait is two
waypoints at the same place.  Everything a robot reports on the wire is built here, so the rules
"never faster than the mover's speed" and "only along the world's obstacle-free paths" live in one
place.
"""

from __future__ import annotations

import itertools
import math
import weakref
from collections.abc import Iterable, Sequence

from meetpoint import GeometryError, Mover, World, box_push, rendezvous
from meetpoint.sites import SiteTable
from meetpoint.types import polyline_length

Point = tuple[float, float]
TimedPoint = tuple[float, float, float]

TIME_TOLERANCE = 1e-6
"""Seconds by which two computed times may differ and still count as equal (float noise)."""

_SAME_PLACE = 1e-9
"""Metres below which two points are the same place."""


WAIT_NOISE = 1e-12
"""Seconds a wait must last to be one: a route told to wait until a time no later than its own
plus this stays as it is (float noise)."""


def same_place(a: Point, b: Point) -> bool:
    return math.dist(a, b) <= _SAME_PLACE


def clock_steps(here: Point, path: Sequence[Point], speed: float) -> tuple[tuple[float, ...], Point]:
    """The seconds of each step :func:`clock_along` takes along ``path`` from ``here`` at
    ``speed`` (m/s), and where it ends: adding them to a clock in order gives its time, to the
    bit (each is the same ``step / speed``, and the same additions are made in the same order)."""
    if speed <= 0.0:
        raise ValueError(f"speed must be > 0 m/s to move, got {speed!r}")
    steps: list[float] = []
    for point in path:
        step = math.dist(here, point)
        if step <= _SAME_PLACE:
            continue
        steps.append(step / speed)
        here = (float(point[0]), float(point[1]))
    return tuple(steps), here


def clock_along(t: float, here: Point, path: Sequence[Point], speed: float) -> tuple[float, Point]:
    """The time (s) and place after following ``path`` at ``speed`` (m/s) from ``here`` at
    ``t``: :meth:`Route.move_along`'s arithmetic, in its order (one step per segment longer
    than the same place), for a clock that keeps only its end."""
    if speed <= 0.0:
        raise ValueError(f"speed must be > 0 m/s to move, got {speed!r}")
    for point in path:
        step = math.dist(here, point)
        if step <= _SAME_PLACE:
            continue
        t += step / speed
        here = (float(point[0]), float(point[1]))
    return t, here


class Route:
    """A timed route under construction, always extended at its end (a small builder).

    Keeping the builder separate from the frozen tuple it produces means every leg of a robot is
    made by the same three moves: :meth:`wait_until`, :meth:`move_along` and :meth:`result`.
    """

    def __init__(self, t: float, position: Point) -> None:
        self._points: list[TimedPoint] = [(t, position[0], position[1])]

    @property
    def time(self) -> float:
        return self._points[-1][0]

    @property
    def position(self) -> Point:
        _, x, y = self._points[-1]
        return (x, y)

    def wait_until(self, t: float) -> None:
        """Stay where the route ends until ``t`` (s); no-op if ``t`` is not later."""
        if t > self.time + WAIT_NOISE:
            x, y = self.position
            self._points.append((t, x, y))

    def move_along(self, path: Sequence[Point], speed: float) -> None:
        """Follow ``path`` at ``speed`` (m/s), joining its first point to the route's end."""
        if speed <= 0.0:
            raise ValueError(f"speed must be > 0 m/s to move, got {speed!r}")
        for point in path:
            here = self.position
            step = math.dist(here, point)
            if step <= _SAME_PLACE:
                continue
            self._points.append((self.time + step / speed, float(point[0]), float(point[1])))

    def result(self) -> tuple[TimedPoint, ...]:
        return tuple(self._points)


class RouteClock(Route):
    """A :class:`Route` that keeps only its end (time and place): the same arithmetic, in the
    same order, so its :attr:`time` is bit for bit the time the full route would reach.

    For timing a leg whose waypoints nobody reads (pricing re-times every later leg of a
    schedule for each insertion it tries); :meth:`result` is the end alone.
    """

    def __init__(self, t: float, position: Point) -> None:
        self._t = t
        self._at = position

    @property
    def time(self) -> float:
        return self._t

    @property
    def position(self) -> Point:
        return self._at

    def wait_until(self, t: float) -> None:
        if t > self._t + WAIT_NOISE:
            self._t = t

    def move_along(self, path: Sequence[Point], speed: float) -> None:
        self._t, self._at = clock_along(self._t, self._at, path, speed)

    def result(self) -> tuple[TimedPoint, ...]:
        return ((self._t, self._at[0], self._at[1]),)


def position_at(route: Sequence[TimedPoint], t: float) -> Point:
    """Where a mover following ``route`` is at time ``t`` (clamped to the route's ends)."""
    if not route:
        raise ValueError("an empty route has no position")
    if t <= route[0][0]:
        return (route[0][1], route[0][2])
    for (t0, x0, y0), (t1, x1, y1) in itertools.pairwise(route):
        if t <= t1:
            if t1 <= t0:
                return (x1, y1)
            f = (t - t0) / (t1 - t0)
            return (x0 + f * (x1 - x0), y0 + f * (y1 - y0))
    return (route[-1][1], route[-1][2])


def route_until(route: Sequence[TimedPoint], t: float) -> tuple[TimedPoint, ...]:
    """The part of ``route`` up to time ``t``, ending with the interpolated waypoint at ``t``."""
    if not route:
        return ()
    if t <= route[0][0]:
        return (route[0],)
    kept = [p for p in route if p[0] < t]
    if route[-1][0] <= t:
        return tuple(route)
    x, y = position_at(route, t)
    return (*kept, (t, x, y))


def concatenate(routes: Iterable[Sequence[TimedPoint]]) -> tuple[TimedPoint, ...]:
    """Join consecutive routes, dropping the waypoint repeated where one ends, the next begins."""
    out: list[TimedPoint] = []
    for route in routes:
        for p in route:
            if out and abs(out[-1][0] - p[0]) <= 1e-12 and same_place(out[-1][1:], p[1:]):
                continue
            out.append(p)
    return tuple(out)


PathTable = dict[tuple[Point, Point], tuple[tuple[Point, ...], float]]

_WORLD_PATHS: weakref.WeakKeyDictionary[World, PathTable] = weakref.WeakKeyDictionary()
"""Shortest paths per world, shared by every :class:`Geometry` of that world: a path is a pure
function of the world and its two ends, and the robots of one process (the simulator runs them
all) keep asking for the same ones, from task site to task site."""


_WORLD_SITES: weakref.WeakKeyDictionary[World, SiteTable] = weakref.WeakKeyDictionary()
"""Distances between the places the robots of a world ask about (task sites, robots' starts),
one table per world for the same reason: computed a row (one place to every other) at a time."""


def _paths_of(world: World) -> PathTable:
    table = _WORLD_PATHS.get(world)
    if table is None:
        table = {}
        _WORLD_PATHS[world] = table
    return table


def _sites_of(world: World) -> SiteTable:
    table = _WORLD_SITES.get(world)
    if table is None:
        table = SiteTable(world)
        _WORLD_SITES[world] = table
    return table


class Geometry:
    """A robot's view of a :class:`meetpoint.World`: shortest paths and distances, memoised.

    Pricing asks the same few distances many times (every insertion position re-times the tail of
    the schedule), so each ordered pair of points is planned once per world (the tables are shared
    with the other robots of the world in this process): distances come from a
    :class:`meetpoint.sites.SiteTable`, which computes them from one place to every other place
    asked about at once, and paths (only needed for the legs a robot builds) from the graph nodes
    the same table's rows keep.  Distances are the lengths of the returned paths, to the last bit, so
    a leg's timing and its route always agree.
    """

    _MAX_ENTRIES = 200_000
    """Forget every path past this many pairs (robots that stop mid-way add new points)."""

    def __init__(self, world: World) -> None:
        self.world = world
        self._paths = _paths_of(world)
        self._sites = _sites_of(world)
        self._meetings: dict[tuple[object, ...], Point | GeometryError | None] = {}
        self._steps: dict[tuple[Point, Point, float], tuple[tuple[float, ...], Point]] = {}

    def _lookup(self, a: Point, b: Point) -> tuple[tuple[Point, ...], float]:
        key = (a, b)
        cached = self._paths.get(key)
        if cached is None:
            if same_place(a, b):
                path: tuple[Point, ...] = (a, b)
            else:
                path = tuple((float(x), float(y)) for x, y in self._world_path(a, b))
            cached = (path, polyline_length(path))
            if len(self._paths) >= self._MAX_ENTRIES:
                self._paths.clear()
            self._paths[key] = cached
        return cached

    def _world_path(self, a: Point, b: Point) -> list[Point]:
        """``world.path(a, b)``, from the site table's row (the same path, point for point)."""
        found = self._sites.path(a, b)
        if found is None:
            return self.world.path(a, b)  # raises the world's own error
        return found

    def expect(self, places: Sequence[Point]) -> None:
        """Say that ``places`` (task sites, a schedule's origin) will be asked about again and
        again: their distances to one another are then computed together, in a few vectorised
        passes (:meth:`meetpoint.sites.SiteTable.expect`), to the same values."""
        self._sites.expect(places)

    def path(self, a: Point, b: Point) -> tuple[Point, ...]:
        """Shortest obstacle-free polyline ``a`` -> ``b`` (raises ``meetpoint.GeometryError``)."""
        return self._lookup(a, b)[0]

    def steps(self, a: Point, b: Point, speed: float) -> tuple[tuple[float, ...], Point]:
        """:func:`clock_steps` along :meth:`path` from ``a`` to ``b`` at ``speed`` (m/s),
        memoised: pricing re-times the same legs from the same places again and again, and
        only the clock it starts from differs (raises as :meth:`path` does)."""
        key = (a, b, speed)
        found = self._steps.get(key)
        if found is None:
            found = clock_steps(a, self._lookup(a, b)[0], speed)
            if len(self._steps) >= self._MAX_ENTRIES:
                self._steps.clear()
            self._steps[key] = found
        return found

    def path_length(self, a: Point, b: Point) -> float:
        """:meth:`distance`, to the bit, read from the path memo (computing the path if it is
        not there): for places whose paths were handed in (:meth:`push_meeting`'s meeting
        points), which the site table then never needs to learn."""
        return self._lookup(a, b)[1]

    def _adopt(self, path: Sequence[Point]) -> None:
        """Keep ``path`` as the shortest path between its ends (it must be ``world.path``'s,
        point for point).  Ends with a zero coordinate are left to the site table: a path's end
        is the first copy of the place it registered, and -0.0 == 0.0."""
        a, b = path[0], path[-1]
        if (a, b) in self._paths or same_place(a, b) or 0.0 in (*a, *b):
            return
        kept = tuple((float(x), float(y)) for x, y in path)
        if len(self._paths) >= self._MAX_ENTRIES:
            self._paths.clear()
        self._paths[(a, b)] = (kept, polyline_length(kept))

    def distances_to(self, starts: Sequence[Point], b: Point) -> list[float | None]:
        """:meth:`distance` from each of ``starts`` to ``b`` (m), ``None`` where it raises
        ``meetpoint.GeometryError``: the same values, without a call per distance."""
        return self._distances([(a, b) for a in starts])

    def distances_from(self, a: Point, ends: Sequence[Point]) -> list[float | None]:
        """:meth:`distance` from ``a`` to each of ``ends`` (m), as :meth:`distances_to`."""
        return self._distances([(a, b) for b in ends])

    def _distances(self, pairs: list[tuple[Point, Point]]) -> list[float | None]:
        length = self._sites.length
        out: list[float | None] = []
        for a, b in pairs:
            if not math.dist(a, b) <= _SAME_PLACE:  # same_place, inlined
                found = length(a, b)
                if found is not None:
                    out.append(found)
                    continue
            try:
                out.append(self._lookup(a, b)[1])
            except GeometryError:
                out.append(None)
        return out

    def distance(self, a: Point, b: Point) -> float:
        """Geodesic distance (m) from ``a`` to ``b``: the length of :meth:`path`."""
        if not same_place(a, b):
            found = self._sites.length(a, b)
            if found is not None:
                return found
        return self._lookup(a, b)[1]  # the same point twice, or no path: the path says why

    _MAX_MEETINGS = 50_000
    """Forget every meeting point past this many (they are this robot's own questions)."""

    # Meeting points.  The meet-point solver is the costly part of a pair bid (tens of ms for a
    # push), and the same question comes back every round while a task stays open; its answer
    # only depends on the difference of the two ready times (shifting both shifts the plan), so
    # it is memoised on that lag.  Only the point is kept: callers time the meeting themselves.

    def push_meeting(
        self,
        box: Mover,
        helper: Mover,
        goal: Point,
        joint_speed: float,
    ) -> Point | None:
        """Where ``helper`` should join ``box`` (:func:`meetpoint.box_push`; ``None``: no team
        plan).  Raises ``meetpoint.GeometryError`` for unreachable places."""
        lag = round(box.ready_at - helper.ready_at, 9)
        key = ("push", box.position, box.speed, helper.position, helper.speed, lag, goal, joint_speed)
        if key not in self._meetings:
            shift = min(lag, 0.0)
            try:
                plan = box_push(
                    self.world,
                    Mover(box.position, box.speed, lag - shift),
                    Mover(helper.position, helper.speed, -shift),
                    goal,
                    joint_speed,
                )
                found: Point | GeometryError | None = (
                    None if plan.meet is None else _as_point(plan.meet.point)
                )
            except GeometryError as exc:
                found = exc
            else:
                if plan.meet is not None and plan.world_paths:
                    # the legs walk these (box and helper to the meeting, on to the goal):
                    # the solver's own paths, so the meeting point never enters the site table
                    for leg_path in (plan.meet.path_a, plan.meet.path_b, plan.goal_path):
                        self._adopt(leg_path)
            self._remember_meeting(key, found)
        return self._recall_meeting(key)

    def rendezvous_meeting(self, a: Mover, b: Mover, region: Sequence[Point] | None = None) -> Point:
        """Where ``a`` and ``b`` meet earliest (:func:`meetpoint.rendezvous`), inside ``region``
        if given.  Raises ``meetpoint.GeometryError``."""
        lag = round(a.ready_at - b.ready_at, 9)
        zone = tuple(region) if region is not None else None
        key = ("meet", a.position, a.speed, b.position, b.speed, lag, zone)
        if key not in self._meetings:
            shift = min(lag, 0.0)
            try:
                meeting = rendezvous(
                    self.world,
                    Mover(a.position, a.speed, lag - shift),
                    Mover(b.position, b.speed, -shift),
                    region=None if zone is None else list(zone),
                )
                found: Point | GeometryError | None = _as_point(meeting.point)
            except GeometryError as exc:
                found = exc
            self._remember_meeting(key, found)
        point = self._recall_meeting(key)
        assert point is not None
        return point

    def _remember_meeting(self, key: tuple[object, ...], found: Point | GeometryError | None) -> None:
        if len(self._meetings) >= self._MAX_MEETINGS:
            self._meetings.clear()
        self._meetings[key] = found

    def _recall_meeting(self, key: tuple[object, ...]) -> Point | None:
        found = self._meetings[key]
        if isinstance(found, GeometryError):
            raise found
        return found


def _as_point(p: Sequence[float]) -> Point:
    return (float(p[0]), float(p[1]))
