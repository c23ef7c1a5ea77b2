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
    kind = "visit"                   # visit | push | rendezvous
    location = [12, 3]
    [market]
    objective = "makespan"           # makespan | total-time
    clearing = "sequential"          # sequential | combinatorial
    team_bids = true
    bid_window = 0.2                 # seconds of wall time per round in live runs

Keys added here (all optional): ``[[tasks]] cancel_at`` (market seconds: the task is withdrawn),
``[[robots]] fail_at`` (market seconds: the robot dies, so its work is re-auctioned),
``[market] ack_timeout`` (seconds to acknowledge an award in live runs), ``[market] open_joining``
(robots outside ``[[robots]]`` may join; default false), and a ``[sim]`` table for
the discrete-event simulator (``bid_window`` and ``ack_timeout`` in market seconds, ``horizon``).

Every problem is reported as one :class:`ScenarioError` whose message names the file, the field
path (``tasks[2].solo_speed``) and the offending value.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError, field_validator

from meetpoint import GeometryError, Mover, World, rendezvous
from protocol.messages import AUCTIONEER_ID, PushTask, RendezvousTask, VisitTask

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
Number = Annotated[float, Strict(), Field(allow_inf_nan=False)]
NonNegative = Annotated[float, Strict(), Field(ge=0.0, allow_inf_nan=False)]
Positive = Annotated[float, Strict(), Field(gt=0.0, allow_inf_nan=False)]
Flag = Annotated[bool, Strict()]
Text = Annotated[str, Strict()]
# Same rule as protocol.messages.Identifier, so every id can go on the wire.
Identifier = Annotated[str, Strict(), Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")]
Point = tuple[Number, Number]
"""A point (x, y) in metres."""
Polygon = Annotated[list[Point], Field(min_length=3)]


class _Spec(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class WorldSpec(_Spec):
    """The workspace: ``bounds`` (xmin, ymin, xmax, ymax), robot radius ``clearance`` (m)."""

    bounds: tuple[Number, Number, Number, Number]
    clearance: NonNegative = 0.0
    obstacles: list[Polygon] = Field(default_factory=list)

    @field_validator("bounds")
    @classmethod
    def _bounds_are_a_box(
        cls, bounds: tuple[float, float, float, float]
    ) -> tuple[float, float, float, float]:
        xmin, ymin, xmax, ymax = bounds
        if not (xmin < xmax and ymin < ymax):
            raise ValueError("must be [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax")
        return bounds


class RobotSpec(_Spec):
    """A robot: starts at ``position`` (m) at time 0, moves at ``speed`` (m/s)."""

    id: Identifier
    position: Point
    speed: Positive
    fail_at: NonNegative | None = None
    """Market time (s) at which the robot dies (simulated failure); ``None``: never."""


class _TaskSpec(_Spec):
    id: Identifier
    release_at: NonNegative = 0.0
    """Market time (s) at which the task enters the market."""
    cancel_at: NonNegative | None = None
    """Market time (s) at which the task is withdrawn; ``None``: never."""


class VisitSpec(_TaskSpec):
    """One robot goes to ``location`` and stays ``service_time`` seconds."""

    kind: Literal["visit"]
    location: Point
    service_time: NonNegative = 0.0

    def to_task(self) -> VisitTask:
        return VisitTask(
            id=self.id,
            location=self.location,
            service_time=self.service_time,
            release_at=self.release_at,
        )


class PushSpec(_TaskSpec):
    """A box at ``box`` must reach ``goal``; one robot pushes at ``solo_speed`` (0: needs two),
    two together at ``joint_speed`` (m/s)."""

    kind: Literal["push"]
    box: Point
    goal: Point
    solo_speed: NonNegative
    joint_speed: Positive

    def to_task(self) -> PushTask:
        return PushTask(
            id=self.id,
            box=self.box,
            goal=self.goal,
            solo_speed=self.solo_speed,
            joint_speed=self.joint_speed,
            release_at=self.release_at,
        )


class RendezvousSpec(_TaskSpec):
    """Two robots must meet, inside ``region`` (a polygon) when given."""

    kind: Literal["rendezvous"]
    region: Polygon | None = None

    def to_task(self) -> RendezvousTask:
        region = None if self.region is None else tuple(self.region)
        return RendezvousTask(id=self.id, region=region, release_at=self.release_at)


TaskSpec = Annotated[VisitSpec | PushSpec | RendezvousSpec, Field(discriminator="kind")]
ProtocolTask = VisitTask | PushTask | RendezvousTask


class MarketSpec(_Spec):
    """How the market runs.  ``bid_window``/``ack_timeout`` are wall seconds in live runs."""

    objective: Literal["makespan", "total-time"] = "makespan"
    clearing: Literal["sequential", "combinatorial"] = "sequential"
    team_bids: Flag = True
    bid_window: Positive = 0.2
    ack_timeout: Positive = 1.0
    open_joining: Flag = False
    """Robots outside ``[[robots]]`` may join the market (refused ``not_in_roster`` otherwise)."""


class SimSpec(_Spec):
    """Simulator settings, in market seconds.

    Messages travel in zero time; ``bid_window`` is how long an auction round stays open (0: the
    round closes once every bid already sent has arrived, so bidding takes no market time);
    ``horizon`` stops a run that never finishes.
    """

    bid_window: NonNegative = 0.0
    ack_timeout: Positive = 1.0
    horizon: Positive = 1.0e6


class _ScenarioFile(_Spec):
    name: Identifier
    seed: Annotated[int, Strict(), Field(ge=0)] = 0
    description: Text = ""
    world: WorldSpec
    robots: list[RobotSpec] = Field(min_length=1)
    tasks: list[TaskSpec] = Field(default_factory=list)
    market: MarketSpec = Field(default_factory=MarketSpec)
    sim: SimSpec = Field(default_factory=SimSpec)


# ----------------------------------------------------------------------------- the scenario


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.  ``source`` is the file it came from (or a label)."""

    name: str
    seed: int
    world_spec: WorldSpec
    robots: tuple[RobotSpec, ...]
    tasks: tuple[VisitSpec | PushSpec | RendezvousSpec, ...]
    market: MarketSpec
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

    def task(self, task_id: str) -> VisitSpec | PushSpec | RendezvousSpec:
        for t in self.tasks:
            if t.id == task_id:
                return t
        raise KeyError(task_id)

    def with_market(self, **changes: Any) -> Scenario:
        """A copy with some ``[market]`` keys replaced (e.g. ``team_bids=False``)."""
        market = MarketSpec.model_validate({**self.market.model_dump(), **changes})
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
    """Read and validate the TOML scenario at ``path``; any problem is a :class:`ScenarioError`."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ScenarioError(path, "", f"cannot read the file: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ScenarioError(path, "", f"not UTF-8 text (byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "", f"invalid TOML: {exc}") from None
    return scenario_from_dict(data, source=str(path))


def scenario_from_dict(data: Mapping[str, Any], source: str = "<scenario>") -> Scenario:
    """Validate an already parsed scenario (the TOML document as a dict)."""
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
    _check_geometry(scenario)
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
        reason, field = "kind must be one of 'visit', 'push', 'rendezvous'", f"{field}.kind"
        value = first.get("ctx", {}).get("tag", value)
    elif kind == "union_tag_not_found":
        reason, value = "missing key 'kind' (visit | push | rendezvous)", _NO_VALUE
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
        if isinstance(task, VisitSpec):
            _check_free(world, scenario, f"tasks[{i}].location", label, task.location)
        elif isinstance(task, PushSpec):
            _check_free(world, scenario, f"tasks[{i}].box", f"{label}: box", task.box)
            _check_free(world, scenario, f"tasks[{i}].goal", f"{label}: goal", task.goal)
        elif task.region is not None:
            problem = _polygon_problem(task.region)
            if problem:
                raise ScenarioError(source, f"tasks[{i}].region", problem, task.region)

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


class _Reachability:
    """Which robots can reach which points (free space may fall apart into pieces)."""

    def __init__(self, world: World, robots: Iterable[RobotSpec]) -> None:
        self.world = world
        self.robots = list(robots)

    def connected(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        try:
            return math.isfinite(self.world.distance(a, b))
        except GeometryError:
            return False

    def robots_reaching(self, point: tuple[float, float]) -> list[RobotSpec]:
        return [r for r in self.robots if self.connected(r.position, point)]

    def pairs(self) -> list[tuple[RobotSpec, RobotSpec]]:
        """Robot pairs that can reach each other (so can meet)."""
        out = []
        for i, a in enumerate(self.robots):
            for b in self.robots[i + 1 :]:
                if self.connected(a.position, b.position):
                    out.append((a, b))
        return out


def _check_reachable(
    scenario: Scenario,
    reach: _Reachability,
    i: int,
    task: VisitSpec | PushSpec | RendezvousSpec,
) -> None:
    source = scenario.source
    label = f"{task.kind} task {task.id!r}"
    pocket = "it lies in an enclosed pocket of free space"
    if isinstance(task, VisitSpec):
        if not reach.robots_reaching(task.location):
            raise ScenarioError(
                source,
                f"tasks[{i}].location",
                f"{label} cannot be reached by any robot: {pocket}",
                list(task.location),
            )
    elif isinstance(task, PushSpec):
        if not reach.connected(task.box, task.goal):
            raise ScenarioError(
                source,
                f"tasks[{i}].goal",
                f"{label}: the goal cannot be reached from the box at {list(task.box)}: {pocket}",
                list(task.goal),
            )
        pushers = reach.robots_reaching(task.box)
        if not pushers:
            raise ScenarioError(
                source,
                f"tasks[{i}].box",
                f"{label}: no robot can reach the box: {pocket}",
                list(task.box),
            )
        if task.solo_speed == 0.0 and len(pushers) < 2:
            have = "only one robot" if pushers else "no robot"
            raise ScenarioError(
                source,
                f"tasks[{i}].solo_speed",
                f"{label} needs two robots (solo_speed 0) but {have} can reach its box",
                task.solo_speed,
            )
    else:
        pairs = reach.pairs()
        if not pairs:
            raise ScenarioError(
                source,
                f"tasks[{i}]",
                f"{label} needs two robots that can reach each other; this scenario has none",
            )
        if task.region is not None:
            a, b = pairs[0]
            try:
                rendezvous(
                    reach.world,
                    Mover(a.position, a.speed),
                    Mover(b.position, b.speed),
                    region=[tuple(p) for p in task.region],
                )
            except GeometryError as exc:
                raise ScenarioError(source, f"tasks[{i}].region", f"{label}: {exc}", task.region) from None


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
    raise TypeError(f"cannot write {value!r} as TOML")


def _toml_table(lines: list[str], header: str, data: Mapping[str, Any]) -> None:
    lines.append("")
    lines.append(header)
    for key, value in data.items():
        if value is not None:
            lines.append(f"{key} = {_toml_value(value)}")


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
    _toml_table(lines, "[market]", scenario.market.model_dump())
    _toml_table(lines, "[sim]", scenario.sim.model_dump())
    return "\n".join(lines) + "\n"
