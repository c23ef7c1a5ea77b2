"""Scenario files: TOML -> a validated :class:`Scenario`.

A scenario is a world (bounds, robot clearance, polygonal obstacles), robots, tasks and market
settings.  The shape is stable: keys may be added, never renamed::

    name = "warehouse"
    seed = 7
    [world]
    bounds = [0, 0, 30, 20]          # xmin, ymin, xmax, ymax (metres)
    clearance = 0.3                  # robot radius (metres)
    obstacles = [[[5, 5], [9, 5], [9, 8], [5, 8]]]
    [[robots]]
    id = "r1"
    position = [1, 1]
    speed = 1.0                      # m/s
    [[tasks]]
    id = "v1"
    kind = "visit"                   # visit | push | rendezvous | gather
    location = [12, 3]
    [market]
    objective = "makespan"           # makespan | total-time
    clearing = "sequential"          # sequential | combinatorial | regret
    team_bids = true
    bid_window = 0.2                 # seconds of wall time per round in live runs

Push speeds are what the box allows; robots are the other limit: a robot pushing alone moves the
box at ``min(solo_speed, its speed)``, a pair at ``min(joint_speed, both robots' speeds)`` (a team
moves no faster than its slowest member).  Bids, meeting points and reported routes all use these
capped speeds.

Keys added here (all optional): ``[[tasks]] cancel_at`` (market seconds: the task is withdrawn),
``[[robots]] fail_at`` (market seconds: the robot dies, so its work is re-auctioned),
``[market] ack_timeout`` (seconds to acknowledge an award in live runs), ``[market]
standing_bids / multi_award / trading / improve_routes / trade_threshold`` (the market engine:
see :class:`auctioneer.config.MarketConfig`), ``[market] open_joining``
(robots outside ``[[robots]]`` may join; default false), and a ``[sim]`` table for
the discrete-event simulator (``bid_window`` and ``ack_timeout`` in market seconds, ``horizon``).

Every problem is reported as one :class:`ScenarioError` whose message names the file, the field
path (``tasks[2].solo_speed``) and the offending value.  The accepted ranges (coordinates, sizes,
speeds, times, counts, file size and nesting) are listed in :mod:`launch_scripts.scenario.limits`.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Annotated, Any

import shapely
from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError, field_validator

from auctioneer.config import MarketConfig
from launch_scripts.scenario import limits
from meetpoint import GeometryError, Mover, World, rendezvous
from protocol.messages import AUCTIONEER_ID
from protocol.tasks import TASK_KINDS, TaskEntry, WireTask, rebuild_models
from protocol.tasks.gather import GatherSpec
from protocol.tasks.kind import Polygon as Polygon
from protocol.tasks.push import PushSpec
from protocol.tasks.rendezvous import RendezvousSpec
from protocol.tasks.visit import VisitSpec as VisitSpec

# ----------------------------------------------------------------------------- errors

_NO_VALUE = object()


class ScenarioError(ValueError):
    """A scenario file is unreadable or invalid.

    ``path`` is the file, ``field`` the dotted field path (``tasks[2].solo_speed``, or ``""`` for
    the whole file), ``value`` the offending value (if any) and ``reason`` what is wrong with it.
    """

    def __init__(self, path: str | Path, field: str, reason: str, value: Any = _NO_VALUE) -> None:
        self.path = str(path)
        self.field = field
        self.reason = reason
        self.value = None if value is _NO_VALUE else value
        where = f"{self.path}: {field}" if field else self.path
        got = "" if value is _NO_VALUE else f" (got {_short_repr(value)})"
        super().__init__(f"{where}: {reason}{got}")


def _short_repr(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


# ----------------------------------------------------------------------------- field types

# Strict: TOML has real types, so "1.0" (a string) for a speed is a mistake worth reporting.
# Ranges: launch_scripts/scenario/limits.py (the task entries' own in protocol/fields.py).
Number = Annotated[
    float, Strict(), Field(ge=-limits.MAX_COORDINATE, le=limits.MAX_COORDINATE, allow_inf_nan=False)
]
"""A coordinate (m)."""
Time = Annotated[float, Strict(), Field(ge=0.0, le=limits.MAX_TIME, allow_inf_nan=False)]
"""A market time or a duration (s)."""
Speed = Annotated[float, Strict(), Field(ge=limits.MIN_SPEED, le=limits.MAX_SPEED, allow_inf_nan=False)]
"""A speed (m/s)."""
Window = Annotated[float, Strict(), Field(ge=0.0, le=limits.MAX_WINDOW, allow_inf_nan=False)]
"""A market setting in seconds."""
Text = Annotated[str, Strict()]
# Same rule as protocol.messages.Identifier, so every id can go on the wire.
Identifier = Annotated[str, Strict(), Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")]
Point = tuple[Number, Number]
"""A point (x, y) in metres."""


class _Spec(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class WorldSpec(_Spec):
    """The workspace: ``bounds`` (xmin, ymin, xmax, ymax), robot radius ``clearance`` (m)."""

    bounds: tuple[Number, Number, Number, Number]
    clearance: Annotated[float, Strict(), Field(ge=0.0, le=limits.MAX_CLEARANCE, allow_inf_nan=False)] = 0.0
    obstacles: list[Polygon] = Field(default_factory=list)

    @field_validator("bounds")
    @classmethod
    def _bounds_are_a_box(
        cls, bounds: tuple[float, float, float, float]
    ) -> tuple[float, float, float, float]:
        xmin, ymin, xmax, ymax = bounds
        if not (xmin < xmax and ymin < ymax):
            raise ValueError("must be [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax")
        for side in (xmax - xmin, ymax - ymin):
            if not limits.MIN_WORLD_SIDE <= side <= limits.MAX_WORLD_SIDE:
                raise ValueError(
                    f"the world's width and height must be {limits.MIN_WORLD_SIDE:g} .. "
                    f"{limits.MAX_WORLD_SIDE:g} m, one is {side:g} m"
                )
        return bounds


class RobotSpec(_Spec):
    """A robot: starts at ``position`` (m) at time 0, moves at ``speed`` (m/s)."""

    id: Identifier
    position: Point
    speed: Speed
    fail_at: Time | None = None
    """Market time (s) at which the robot dies (simulated failure); ``None``: never."""


# A task kind's scenario entry lives with its wire model in protocol/tasks/<kind>.py; the
# ``[[tasks]]`` union is the registered kinds.
TaskSpec = Annotated[TaskEntry, TASK_KINDS.entry_union()]
ProtocolTask = WireTask


class SimSpec(_Spec):
    """Simulator settings, in market seconds.

    Messages travel in zero time; ``bid_window`` is how long an auction round stays open (0: the
    round closes once every bid already sent has arrived, so bidding takes no market time) and
    ``ack_timeout`` how long awarded robots have to acknowledge: the simulator's values for the
    ``[market]`` (:class:`~auctioneer.config.MarketConfig`) keys of the same names, which are wall
    seconds of live runs.  ``horizon`` stops a run that never finishes.
    """

    bid_window: Window = 0.0
    ack_timeout: Annotated[Window, Field(gt=0.0)] = 1.0
    horizon: Annotated[float, Strict(), Field(gt=0.0, le=limits.MAX_HORIZON, allow_inf_nan=False)] = (
        limits.MAX_HORIZON
    )
    """Market seconds after which a run is stopped; by default the longest plan the market accepts."""


class _ScenarioFile(_Spec):
    name: Identifier
    seed: Annotated[int, Strict(), Field(ge=0)] = 0
    description: Text = ""
    world: WorldSpec
    robots: list[RobotSpec] = Field(min_length=1, max_length=limits.MAX_ROBOTS)
    tasks: list[TaskSpec] = Field(default_factory=list, max_length=limits.MAX_TASKS)
    market: MarketConfig = Field(default_factory=MarketConfig)
    sim: SimSpec = Field(default_factory=SimSpec)


TASK_KINDS.on_change(rebuild_models(_ScenarioFile))  # a new kind loads from scenario files


# ----------------------------------------------------------------------------- the scenario


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.  ``source`` is the file it came from (or a label)."""

    name: str
    seed: int
    world_spec: WorldSpec
    robots: tuple[RobotSpec, ...]
    tasks: tuple[TaskEntry, ...]
    market: MarketConfig
    sim: SimSpec
    source: str = "<scenario>"
    description: str = ""

    @cached_property
    def world(self) -> World:
        """The :class:`meetpoint.World` (built once, then shared)."""
        return self.build_world()

    def build_world(self) -> World:
        """A new :class:`meetpoint.World` for this scenario's obstacles, bounds and clearance."""
        spec = self.world_spec
        return World(
            obstacles=[[tuple(p) for p in poly] for poly in spec.obstacles],
            bounds=spec.bounds,
            clearance=spec.clearance,
        )

    def protocol_tasks(self) -> tuple[ProtocolTask, ...]:
        """The tasks as wire models (``protocol.messages``), in file order."""
        return tuple(t.to_task() for t in self.tasks)

    @property
    def cancellations(self) -> dict[str, float]:
        """Task id -> market time (s) at which it is cancelled."""
        return {t.id: t.cancel_at for t in self.tasks if t.cancel_at is not None}

    @property
    def robot_ids(self) -> tuple[str, ...]:
        return tuple(r.id for r in self.robots)

    def robot(self, robot_id: str) -> RobotSpec:
        for r in self.robots:
            if r.id == robot_id:
                return r
        raise KeyError(robot_id)

    def task(self, task_id: str) -> TaskEntry:
        for t in self.tasks:
            if t.id == task_id:
                return t
        raise KeyError(task_id)

    def with_market(self, **changes: Any) -> Scenario:
        """A copy with some ``[market]`` keys replaced (e.g. ``team_bids=False``)."""
        market = MarketConfig.model_validate({**self.market.model_dump(exclude_unset=True), **changes})
        return _replace(self, market=market)

    def to_toml(self) -> str:
        """This scenario as TOML text that :func:`load_scenario` reads back unchanged."""
        return _to_toml(self)


def _replace(scenario: Scenario, **changes: Any) -> Scenario:
    new = dataclasses.replace(scenario, **changes)
    if "world" in scenario.__dict__:  # the world does not depend on the market: share it
        new.__dict__["world"] = scenario.__dict__["world"]
    return new


# ----------------------------------------------------------------------------- loading

SCENARIO_DIR = "bundled"
DEFAULT_SCENARIO = "warehouse"


def default_scenario_path() -> Path:
    """The bundled default scenario (``launch_scripts/scenario/bundled/warehouse.toml``)."""
    return bundled_scenario_path(DEFAULT_SCENARIO)


def bundled_scenario_path(name: str) -> Path:
    """The bundled scenario file called ``name`` (without ``.toml``)."""
    return Path(str(resources.files("launch_scripts.scenario").joinpath(SCENARIO_DIR, f"{name}.toml")))


def bundled_scenarios() -> list[str]:
    """Names of the scenarios shipped under ``launch_scripts/scenario/bundled/``, sorted."""
    folder = Path(str(resources.files("launch_scripts.scenario").joinpath(SCENARIO_DIR)))
    return sorted(p.stem for p in folder.glob("*.toml"))


def resolve_scenario_path(name_or_path: str | Path | None) -> Path:
    """A path for a CLI argument: ``None`` -> the default, a bundled name -> its file,
    anything else -> that path (which :func:`load_scenario` then checks)."""
    if name_or_path is None:
        return default_scenario_path()
    path = Path(name_or_path)
    if not path.exists() and path.suffix == "" and str(name_or_path) in bundled_scenarios():
        return bundled_scenario_path(str(name_or_path))
    return path


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate the TOML scenario at ``path``; any problem is a :class:`ScenarioError`.

    Size and nesting are checked before the file is parsed, counts before it is validated, so
    an oversized or pathological file is refused at once (:mod:`launch_scripts.scenario.limits`).
    """
    path = Path(path)
    return scenario_from_dict(read_toml_file(path), source=str(path))


def read_toml_file(path: Path) -> dict[str, Any]:
    """The TOML table of the file at ``path`` within the scenario files' size and nesting limits;
    any problem (unreadable, too large, not UTF-8, too deep, not TOML) is a
    :class:`ScenarioError` naming the file.  Also reads ``meetmarket meet --world`` files."""
    try:
        with path.open("rb") as fh:
            raw = fh.read(limits.MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(path, "", f"cannot read the file: {exc.strerror or exc}") from None
    if len(raw) > limits.MAX_FILE_BYTES:
        size = max(len(raw), _file_size(path))
        raise ScenarioError(
            path, "", f"the file is too large: at most {limits.MAX_FILE_BYTES} bytes are accepted", size
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(path, "", f"not UTF-8 text (byte {exc.start})") from None
    if text.startswith("\ufeff"):  # TOML has no byte-order mark: the parser said "line 1, column 1"
        raise ScenarioError(
            path, "", "starts with a UTF-8 byte-order mark (BOM): save it as UTF-8 without one"
        )
    depth = limits.nesting_depth(text)
    if depth > limits.MAX_NESTING:
        raise ScenarioError(
            path, "", f"arrays or tables nested too deeply: at most {limits.MAX_NESTING} levels", depth
        )
    parts = limits.dotted_depth(text)
    if parts > limits.MAX_NESTING:
        raise ScenarioError(
            path, "", f"a dotted key of too many parts: at most {limits.MAX_NESTING} are accepted", parts
        )
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "", f"invalid TOML: {exc}") from None
    except RecursionError:  # pragma: no cover - the nesting scan refuses such files first
        raise ScenarioError(path, "", "arrays or tables nested too deeply") from None
    except ValueError:  # Python's own limit on the digits of an integer (4300) raised in the parser
        raise ScenarioError(path, "", "invalid TOML: an integer with thousands of digits") from None
    wide = limits.wide_integer(data)
    if wide is not None:
        raise ScenarioError(path, wide[0], "invalid TOML: integers are 64-bit signed", wide[1])
    return data


def _file_size(path: Path) -> int:
    try:
        return path.stat().st_size
    except OSError:
        return 0


def _check_counts(data: Mapping[str, Any], source: str) -> None:
    """Refuse too many robots, tasks or obstacle vertices before validating any of them."""
    for key, most in (("robots", limits.MAX_ROBOTS), ("tasks", limits.MAX_TASKS)):
        items = data.get(key)
        if isinstance(items, list) and len(items) > most:
            raise ScenarioError(source, key, f"too many {key}: at most {most} are accepted", len(items))
    world = data.get("world")
    obstacles = world.get("obstacles") if isinstance(world, Mapping) else None
    if isinstance(obstacles, list):
        count = sum(len(o) for o in obstacles if isinstance(o, list))
        if count > limits.MAX_VERTICES:
            raise ScenarioError(
                source,
                "world.obstacles",
                f"too many obstacle vertices: at most {limits.MAX_VERTICES} in all are accepted",
                count,
            )


def scenario_from_dict(data: Mapping[str, Any], source: str = "<scenario>") -> Scenario:
    """Validate an already parsed scenario (the TOML document as a dict)."""
    if not isinstance(data, Mapping):
        raise ScenarioError(source, "", "a scenario must be a table of keys", type(data).__name__)
    _check_counts(data, source)
    try:
        spec = _ScenarioFile.model_validate(data)
    except ValidationError as exc:
        raise _scenario_error(exc, source, data) from None
    scenario = Scenario(
        name=spec.name,
        seed=spec.seed,
        world_spec=spec.world,
        robots=tuple(spec.robots),
        tasks=tuple(spec.tasks),
        market=spec.market,
        sim=spec.sim,
        source=source,
        description=spec.description,
    )
    _check_ids(scenario)
    _check_market(scenario)
    _check_geometry(scenario)
    _check_horizon(scenario)
    return scenario


# ----------------------------------------------------------------------------- pydantic errors


def _scenario_error(exc: ValidationError, source: str, data: Any) -> ScenarioError:
    """The first validation error as a :class:`ScenarioError` (file, field path, value)."""
    errors = exc.errors(include_url=False)
    first = errors[0]
    field = _field_path(first["loc"], data)
    kind = first["type"]
    value = first.get("input", _NO_VALUE)
    if kind == "extra_forbidden":
        reason = "unknown key"
    elif kind == "missing":
        reason, value = "missing required key", _NO_VALUE
    elif kind == "union_tag_invalid":
        # the registered kinds, read now: a kind registered after import is one of them
        known = ", ".join(repr(name) for name in TASK_KINDS.names())
        reason, field = f"kind must be one of {known}", f"{field}.kind"
        value = first.get("ctx", {}).get("tag", value)
    elif kind == "union_tag_not_found":
        reason, value = f"missing key 'kind' ({' | '.join(TASK_KINDS.names())})", _NO_VALUE
    else:
        reason = first["msg"].removeprefix("Value error, ")
    more = len(errors) - 1
    if more:
        reason += f" [and {more} more problem{'s' if more > 1 else ''}]"
    return ScenarioError(source, field or "<document>", reason, value)


def _field_path(loc: Iterable[int | str], data: Any) -> str:
    """``('tasks', 2, 'push', 'solo_speed')`` -> ``'tasks[2].solo_speed'``.

    Walks the document beside the location so the discriminator tags pydantic inserts for tagged
    unions (``'push'``) are dropped: they are not keys of the file.
    """
    parts: list[str] = []
    node: Any = data
    for key in loc:
        if isinstance(key, int):
            parts.append(f"[{key}]")
            node = node[key] if isinstance(node, list) and 0 <= key < len(node) else None
            continue
        if isinstance(node, Mapping) and key not in node and node.get("kind") == key:
            continue  # a union tag, not a key
        parts.append(f".{key}" if parts else key)
        node = node.get(key) if isinstance(node, Mapping) else None
    return "".join(parts)


# ----------------------------------------------------------------------------- checks


def _check_ids(scenario: Scenario) -> None:
    source = scenario.source
    seen: dict[str, int] = {}
    for i, robot in enumerate(scenario.robots):
        if robot.id == AUCTIONEER_ID:
            raise ScenarioError(source, f"robots[{i}].id", "reserved for the auctioneer", robot.id)
        if robot.id in seen:
            raise ScenarioError(
                source,
                f"robots[{i}].id",
                f"duplicate robot id (also robots[{seen[robot.id]}])",
                robot.id,
            )
        seen[robot.id] = i
    seen = {}
    for i, task in enumerate(scenario.tasks):
        if task.id in seen:
            also = f"duplicate task id (also tasks[{seen[task.id]}])"
            raise ScenarioError(source, f"tasks[{i}].id", also, task.id)
        seen[task.id] = i
        if task.cancel_at is not None and task.cancel_at < task.release_at:
            raise ScenarioError(
                source,
                f"tasks[{i}].cancel_at",
                f"task {task.id!r} is cancelled before it is released at {task.release_at} s",
                task.cancel_at,
            )


def _check_market(scenario: Scenario) -> None:
    # A live round needs time for the bids to arrive (the simulator's is [sim] bid_window).
    if scenario.market.bid_window <= 0.0:
        raise ScenarioError(
            scenario.source,
            "market.bid_window",
            "must be greater than 0 (wall seconds per round in live runs)",
            scenario.market.bid_window,
        )


def _check_geometry(scenario: Scenario) -> None:
    """Obstacles valid; every robot and task point free and reachable (meetpoint's rules)."""
    source = scenario.source
    spec = scenario.world_spec
    for i, poly in enumerate(spec.obstacles):
        problem = _polygon_problem(poly)
        if problem:
            raise ScenarioError(source, f"world.obstacles[{i}]", problem, poly)
    try:
        world = scenario.world
    except GeometryError as exc:
        raise ScenarioError(source, "world", f"invalid world: {exc}") from None

    for i, robot in enumerate(scenario.robots):
        _check_free(world, scenario, f"robots[{i}].position", f"robot {robot.id!r}", robot.position)
    for i, task in enumerate(scenario.tasks):
        label = f"{task.kind} task {task.id!r}"
        for place in task.places():
            what = f"{label}: {place.what}" if place.what else label
            _check_free(world, scenario, f"tasks[{i}].{place.field}", what, place.point)

    reach = _Reachability(world, scenario.robots)
    for i, task in enumerate(scenario.tasks):
        _check_reachable(scenario, reach, i, task)


def _polygon_problem(points: list[tuple[float, float]]) -> str:
    """Why ``points`` is not a usable simple polygon ("" when it is)."""
    from shapely import validation
    from shapely.geometry import Polygon as ShapelyPolygon

    poly = ShapelyPolygon(points)
    if not poly.is_valid:
        return f"not a simple polygon ({validation.explain_validity(poly)})"
    if poly.area <= 0.0:
        return "degenerate polygon (zero area)"
    return ""


def _check_free(world: World, scenario: Scenario, field: str, label: str, point: tuple[float, float]) -> None:
    xmin, ymin, xmax, ymax = scenario.world_spec.bounds
    x, y = point
    if not (xmin <= x <= xmax and ymin <= y <= ymax):
        raise ScenarioError(
            scenario.source,
            field,
            f"{label} is outside the world bounds [{xmin:g}, {ymin:g}, {xmax:g}, {ymax:g}]",
            list(point),
        )
    try:
        free = world.is_free(point)
    except GeometryError as exc:
        raise ScenarioError(scenario.source, field, f"{label}: {exc}", list(point)) from None
    if free:
        return
    clearance = scenario.world_spec.clearance
    edge = min(x - xmin, xmax - x, y - ymin, ymax - y)
    if edge < clearance:
        reason = f"{label} is closer to the world's edge than the clearance {clearance:g} m"
    else:
        # meetpoint says which obstacle (index in world.obstacles) the point is in.
        try:
            world.require_free(point, "point")
            reason = f"{label} is not in free space"
        except GeometryError as exc:
            detail = str(exc).removeprefix("point ")
            reason = f"{label} is not in free space: {detail}"
    raise ScenarioError(scenario.source, field, reason, list(point))


def _check_horizon(scenario: Scenario) -> None:
    """Refuse a scenario whose work could outlast the auctioneer's limit on plan times."""
    spec = scenario.world_spec
    xmin, ymin, xmax, ymax = spec.bounds
    crossing = limits.crossing_length(xmax - xmin, ymax - ymin, float(scenario.world.blocked_region.length))
    speeds = [(r.speed, f"robots[{i}].speed") for i, r in enumerate(scenario.robots)]
    for i, task in enumerate(scenario.tasks):
        if isinstance(task, PushSpec):
            names = {1: "solo_speed", 2: "joint_speed"} if task.speeds is None else {}
            for size, speed in task.speed_table().items():
                if speed > 0.0:
                    speeds.append((speed, f"tasks[{i}].{names.get(size, 'speeds')}"))
    slowest, field = min(speeds)
    times = [0.0]
    times += [r.fail_at for r in scenario.robots if r.fail_at is not None]
    times += [t.release_at for t in scenario.tasks]
    times += [t.cancel_at for t in scenario.tasks if t.cancel_at is not None]
    services = [t.service_time if isinstance(t, VisitSpec) else 0.0 for t in scenario.tasks]
    horizon = limits.plan_horizon(crossing, slowest, services, max(times))
    if horizon > limits.MAX_PLAN_SECONDS:
        raise ScenarioError(
            scenario.source,
            field,
            f"too slow for this world and {len(scenario.tasks)} tasks: the work could take up to "
            f"{horizon:.3g} s (paths up to {crossing:.3g} m), beyond the market's limit of "
            f"{limits.MAX_PLAN_SECONDS:g} s on plan times; use faster robots or pushes, a smaller "
            "world or fewer tasks",
            slowest,
        )


class _Reachability:
    """Which robots can reach which points: free space may fall apart into pieces, and two points
    connect when they lie in the same piece (the parts of ``world.free_region``).  One shapely
    distance per point and piece, so a scenario of the largest accepted size is checked in a
    fraction of a second (a shortest-path query per point would take seconds)."""

    def __init__(self, world: World, robots: Iterable[RobotSpec]) -> None:
        self.world = world
        free = world.free_region
        self.parts: list[Any] = [] if free is None else list(getattr(free, "geoms", [free]))
        self.groups: dict[int | None, list[RobotSpec]] = {}
        for robot in robots:
            self.groups.setdefault(self.piece(robot.position), []).append(robot)

    def piece(self, point: tuple[float, float]) -> int | None:
        """Index of the piece of free space holding ``point`` (the nearest: it is free)."""
        if not self.parts:
            return None  # the unbounded plane is one piece
        distances = shapely.distance(self.parts, shapely.Point(point))
        return int(distances.argmin())

    def connected(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        return self.piece(a) == self.piece(b)

    def robots_reaching(self, point: tuple[float, float]) -> list[RobotSpec]:
        return self.groups.get(self.piece(point), [])

    def pieces_holding(self, count: int) -> list[int | None]:
        """The pieces of free space that at least ``count`` robots start in."""
        return [piece for piece, group in self.groups.items() if len(group) >= count]

    def meets_region(self, piece: int | None, region: Sequence[Sequence[float]]) -> bool:
        """Whether polygon ``region`` has a free point in ``piece`` (closed sets: touching counts)."""
        polygon = shapely.Polygon(region)
        if piece is None:  # no free region computed: the plane less the obstacles
            return not polygon.difference(self.world.blocked_region).is_empty
        return bool(shapely.intersects(self.parts[piece], polygon))

    def first_pair(self) -> tuple[RobotSpec, RobotSpec] | None:
        """Two robots that can reach each other (so can meet), or ``None``."""
        return next(((g[0], g[1]) for g in self.groups.values() if len(g) > 1), None)


_POCKET = "it lies in an enclosed pocket of free space"


def _check_reachable(scenario: Scenario, reach: _Reachability, i: int, task: TaskEntry) -> None:
    """The kind's own reachability check, or: every place a robot must reach is reachable."""
    _KIND_CHECKS.get(task.kind, _check_places)(scenario, reach, i, task)


def _check_places(scenario: Scenario, reach: _Reachability, i: int, task: TaskEntry) -> None:
    label = f"{task.kind} task {task.id!r}"
    for place in task.places():
        if place.reached_by == "robot" and not reach.robots_reaching(place.point):
            what = f"{label}: {place.what}" if place.what else label
            raise ScenarioError(
                scenario.source,
                f"tasks[{i}].{place.field}",
                f"{what} cannot be reached by any robot: {_POCKET}",
                list(place.point),
            )


def _check_push(scenario: Scenario, reach: _Reachability, i: int, task: TaskEntry) -> None:
    assert isinstance(task, PushSpec)
    source = scenario.source
    label = f"{task.kind} task {task.id!r}"
    if not reach.connected(task.box, task.goal):
        raise ScenarioError(
            source,
            f"tasks[{i}].goal",
            f"{label}: the goal cannot be reached from the box at {list(task.box)}: {_POCKET}",
            list(task.goal),
        )
    pushers = reach.robots_reaching(task.box)
    if not pushers:
        raise ScenarioError(
            source,
            f"tasks[{i}].box",
            f"{label}: no robot can reach the box: {_POCKET}",
            list(task.box),
        )
    table = task.speed_table()
    smallest = min(k for k, v in table.items() if v > 0.0)
    if len(pushers) < smallest:
        have = "only one robot" if len(pushers) == 1 else f"only {len(pushers)} robots"
        if task.speeds is None:
            raise ScenarioError(
                source,
                f"tasks[{i}].solo_speed",
                f"{label} needs two robots (solo_speed 0) but {have} can reach its box",
                task.solo_speed,
            )
        raise ScenarioError(
            source,
            f"tasks[{i}].speeds",
            f"{label} needs {smallest} robots to move its box but {have} can reach it",
            task.speeds,
        )


def _check_rendezvous(scenario: Scenario, reach: _Reachability, i: int, task: TaskEntry) -> None:
    assert isinstance(task, RendezvousSpec)
    source = scenario.source
    label = f"{task.kind} task {task.id!r}"
    if task.region is not None:
        problem = _polygon_problem(task.region)
        if problem:
            raise ScenarioError(source, f"tasks[{i}].region", problem, task.region)
    pair = reach.first_pair()
    if pair is None:
        raise ScenarioError(
            source,
            f"tasks[{i}]",
            f"{label} needs two robots that can reach each other; this scenario has none",
        )
    if task.region is not None:
        a, b = pair
        try:
            rendezvous(
                reach.world,
                Mover(a.position, a.speed),
                Mover(b.position, b.speed),
                region=[tuple(p) for p in task.region],
            )
        except GeometryError as exc:
            raise ScenarioError(source, f"tasks[{i}].region", f"{label}: {exc}", task.region) from None


def _check_gather(scenario: Scenario, reach: _Reachability, i: int, task: TaskEntry) -> None:
    assert isinstance(task, GatherSpec)
    label = f"{task.kind} task {task.id!r}"
    if task.region is not None:
        problem = _polygon_problem(task.region)
        if problem:
            raise ScenarioError(scenario.source, f"tasks[{i}].region", problem, task.region)
    if len(scenario.robots) < task.team_size:
        raise ScenarioError(
            scenario.source,
            f"tasks[{i}].team_size",
            f"{label} needs {task.team_size} robots; this scenario has {len(scenario.robots)}",
            task.team_size,
        )
    pieces = reach.pieces_holding(task.team_size)
    if not pieces:
        raise ScenarioError(
            scenario.source,
            f"tasks[{i}].team_size",
            f"{label} needs {task.team_size} robots that can reach each other; no piece of free "
            "space holds that many",
            task.team_size,
        )
    if task.region is not None and not any(reach.meets_region(piece, task.region) for piece in pieces):
        raise ScenarioError(
            scenario.source,
            f"tasks[{i}].region",
            f"{label}: no free point of the region can be reached by {task.team_size} robots together",
            task.region,
        )


_KIND_CHECKS: dict[str, Callable[[Scenario, _Reachability, int, TaskEntry], None]] = {
    "push": _check_push,
    "rendezvous": _check_rendezvous,
    "gather": _check_gather,
}
"""Kinds whose reachability needs more than "a robot reaches each place" (by ``kind`` tag)."""


# ----------------------------------------------------------------------------- TOML output


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):  # an inline table, e.g. a push's speeds (keys are digits)
        return "{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {value!r} as TOML")


def _toml_table(lines: list[str], header: str, data: Mapping[str, Any]) -> None:
    lines.append("")
    lines.append(header)
    for key, value in data.items():
        if value is not None:
            lines.append(f"{key} = {_toml_value(value)}")


_MARKET_KEYS = {"objective", "clearing", "team_bids", "bid_window", "ack_timeout"}
"""The ``[market]`` keys every written scenario spells out (the others only when set)."""


def _to_toml(scenario: Scenario) -> str:
    lines = [f"name = {_toml_value(scenario.name)}", f"seed = {scenario.seed}"]
    if scenario.description:
        lines.append(f"description = {_toml_value(scenario.description)}")
    _toml_table(lines, "[world]", scenario.world_spec.model_dump())
    for robot in scenario.robots:
        _toml_table(lines, "[[robots]]", robot.model_dump())
    for task in scenario.tasks:
        data = task.model_dump()
        data = {"id": data.pop("id"), "kind": data.pop("kind"), **data}
        _toml_table(lines, "[[tasks]]", data)
    market = scenario.market
    _toml_table(lines, "[market]", market.model_dump(include=_MARKET_KEYS | market.model_fields_set))
    _toml_table(lines, "[sim]", scenario.sim.model_dump())
    return "\n".join(lines) + "\n"
