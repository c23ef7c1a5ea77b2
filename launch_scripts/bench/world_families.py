"""World families the market benchmark's generator never makes: held-out worlds for
``python -m launch_scripts.bench.market --family NAME``.

:func:`launch_scripts.scenario.generate.generate_scenario` draws one kind of world: disjoint
rectangles and triangles 1 m apart, 5.5 m of side per obstacle, robots of 0.9-1.2 m/s spread
uniformly, tasks uniformly in free space.  Every family here changes one of these and keeps
the rest (the same task mix, the same counts, its own seeded stream, so no instance is one the
market was tuned on):

- ``dense`` / ``sparse``: 3.6 m / 9 m of world side per obstacle, 0.7 m / 1 m gaps;
- ``maze``: one serpentine corridor (walls across the world, the opening alternating sides);
- ``corridors``: walls across the world with one or two doorways each, at random heights;
- ``uneven``: robot speeds log-uniform in 0.25-2.5 m/s (a tenfold spread);
- ``together``: every robot starts within 1 m of one point;
- ``clustered``: tasks (visit places, boxes, goals) in three clusters of 1.5 m spread;
- ``corners``: tasks on obstacle corners: 1 cm outside the grown obstacle's corner, on its bisector;
- ``tiny`` / ``huge``: the default world scaled to 5 m / 200 m a side (clearance and all).

Same family, size and seed -> the same scenario on every machine.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from launch_scripts.scenario.generate import CLEARANCE, task_kinds
from launch_scripts.scenario.schema import Scenario, ScenarioError, scenario_from_dict
from launch_scripts.scenario.worldgen import GeneratedWorld, random_free_points, random_world
from meetpoint import World

Point = tuple[float, float]

_GAP = 1.0  # m between obstacles in the default world (as the benchmark's generator)
_CELL = 5.5  # m of world side per obstacle (as the benchmark's generator)
_MIN_PUSH = 2.5  # m: boxes start at least this far from their goals
_WALL = 0.4  # m: thickness of maze and corridor walls
_DOOR = 1.6  # m: a corridor wall's doorway


@dataclass(frozen=True)
class _Family:
    """How a family draws its world and its places; ``scale`` resizes the default world."""

    cell: float = _CELL
    gap: float = _GAP
    walls: str = ""  # "", "maze" or "corridors"
    scale_to: float | None = None  # m: the world's side after scaling
    speeds: tuple[float, float] | None = None  # log-uniform robot speeds (m/s)
    robots_together: bool = False
    task_clusters: int = 0
    corners: bool = False


FAMILIES: dict[str, _Family] = {
    "default": _Family(),
    "dense": _Family(cell=3.6, gap=0.7),
    "sparse": _Family(cell=9.0),
    "maze": _Family(walls="maze"),
    "corridors": _Family(walls="corridors"),
    "uneven": _Family(speeds=(0.25, 2.5)),
    "together": _Family(robots_together=True),
    "clustered": _Family(task_clusters=3),
    "corners": _Family(corners=True),
    "tiny": _Family(scale_to=5.0),
    "huge": _Family(scale_to=200.0),
}
"""Every family :func:`family_scenario` knows (``default`` is a world of the same kind as the
benchmark's generator, on this module's own seeded stream)."""


def family_scenario(
    family: str,
    seed: int,
    robots: int,
    tasks: int,
    *,
    mix: str,
    obstacles: int,
    **market: Any,
) -> Scenario:
    """A seeded scenario of ``family`` with ``robots`` robots and ``tasks`` tasks of ``mix``
    (``"mixed"`` or ``"visit"``) in a world of about ``obstacles`` obstacles (the benchmark
    size's count), validated like a file; ``market`` goes into its ``[market]`` table."""
    spec = FAMILIES[family]
    last: ScenarioError | None = None
    for attempt in range(20):
        data = _scenario_data(spec, family, seed, attempt, robots, tasks, mix, obstacles, market)
        try:
            return scenario_from_dict(data, source=f"<family {family} seed={seed}>")
        except ScenarioError as exc:  # a pocket a wall closed off: draw again
            last = exc
    raise RuntimeError(f"could not generate family {family!r} seed {seed}: {last}")


def _scenario_data(
    spec: _Family,
    family: str,
    seed: int,
    attempt: int,
    n_robots: int,
    n_tasks: int,
    mix: str,
    n_obstacles: int,
    market: dict[str, Any],
) -> dict[str, Any]:
    stream = sum(ord(c) * 31**i for i, c in enumerate(family)) % 2**31
    rng = np.random.default_rng([seed, attempt, n_robots, n_tasks, stream, 7])
    world = _world(spec, rng, n_obstacles)
    scale = 1.0
    if spec.scale_to is not None:
        scale = spec.scale_to / (world.bounds[2] - world.bounds[0])
        world = _scaled(world, scale)
    clearance = CLEARANCE * scale
    free = World(obstacles=[list(o) for o in world.obstacles], bounds=world.bounds, clearance=clearance)
    margin = clearance + 0.25 * scale

    def uniform(count: int) -> list[Point]:
        return random_free_points(world, count, rng, margin=margin)

    robot_points = (
        _near(free, rng, uniform, n_robots, 1.0 * scale) if spec.robots_together else uniform(n_robots)
    )
    if spec.task_clusters:
        centres = uniform(spec.task_clusters)

        def place() -> Point:
            centre = centres[int(rng.integers(len(centres)))]
            return _near(free, rng, uniform, 1, 1.5 * scale, centre=centre)[0]

    elif spec.corners:

        def place() -> Point:
            return _corner(free, world, rng, clearance) or uniform(1)[0]

    else:

        def place() -> Point:
            return uniform(1)[0]

    def speed() -> float:
        if spec.speeds is None:
            return round(float(rng.uniform(0.9, 1.2)), 3)
        low, high = spec.speeds
        return round(math.exp(float(rng.uniform(math.log(low), math.log(high)))), 3)

    robots = [
        {"id": f"r{i + 1}", "position": _rounded(p), "speed": speed()} for i, p in enumerate(robot_points)
    ]
    task_list: list[dict[str, Any]] = []
    for i, kind in enumerate(task_kinds(rng, n_tasks, n_robots, mix)):
        if kind == "visit":
            service = round(float(rng.choice([0.0, 0.5, 1.0, 2.0])), 3)
            task_list.append(
                {"id": f"v{i + 1}", "kind": "visit", "location": _rounded(place()), "service_time": service}
            )
        elif kind == "push":
            box, goal = place(), place()
            for _ in range(50):
                if math.dist(box, goal) >= _MIN_PUSH * scale:
                    break
                box, goal = place(), place()
            heavy = n_robots >= 2 and rng.random() < 1 / 3
            task_list.append(
                {
                    "id": f"b{i + 1}",
                    "kind": "push",
                    "box": _rounded(box),
                    "goal": _rounded(goal),
                    "solo_speed": 0.0 if heavy else round(float(rng.uniform(0.2, 0.35)), 3),
                    "joint_speed": round(float(rng.uniform(0.7, 0.9)), 3),
                }
            )
        else:
            task_list.append({"id": f"m{i + 1}", "kind": "rendezvous"})
    return {
        "name": f"family-{family}-{mix}-s{seed}",
        "seed": seed,
        "world": {
            "bounds": list(world.bounds),
            "clearance": clearance,
            "obstacles": [[list(p) for p in poly] for poly in world.obstacles],
        },
        "robots": robots,
        "tasks": task_list,
        "market": {"objective": "makespan", "clearing": "sequential", "team_bids": True, **market},
    }


def _rounded(p: Point) -> list[float]:
    return [round(p[0], 4), round(p[1], 4)]


def _world(spec: _Family, rng: np.random.Generator, n_obstacles: int) -> GeneratedWorld:
    world_seed = int(rng.integers(0, 2**31 - 1))
    if not spec.walls:
        return random_world(
            max(3, 4 * n_obstacles), seed=world_seed, kinds=("rect", "triangle"), gap=spec.gap, cell=spec.cell
        )
    side = _CELL * math.sqrt(n_obstacles)
    pitch = 3.0  # m between walls: a 2.6 m corridor
    count = max(1, int(side / pitch) - 1)
    walls: list[tuple[Point, ...]] = []
    for k in range(count):
        x = pitch * (k + 1)
        if spec.walls == "maze":  # one opening, alternating ends: one long serpentine path
            gaps = [(side - 2.0, side)] if k % 2 == 0 else [(0.0, 2.0)]
        else:  # doorways at random heights
            doors = sorted(
                float(rng.uniform(1.0, side - 1.0 - _DOOR)) for _ in range(int(rng.integers(1, 3)))
            )
            gaps = [(d, d + _DOOR) for d in doors]
        y = 0.2  # the walls stop 0.2 m short of the bounds: a slit no robot fits through
        for lo, hi in [*gaps, (side - 0.2, side)]:
            if lo - y > 0.3:
                walls.append(((x, y), (x + _WALL, y), (x + _WALL, lo), (x, lo)))
            y = max(y, hi)
    return GeneratedWorld(bounds=(0.0, 0.0, side, side), obstacles=tuple(walls), seed=world_seed, gap=0.2)


def _scaled(world: GeneratedWorld, factor: float) -> GeneratedWorld:
    def sc(p: Point) -> Point:
        return (p[0] * factor, p[1] * factor)

    return GeneratedWorld(
        bounds=(0.0, 0.0, world.bounds[2] * factor, world.bounds[3] * factor),
        obstacles=tuple(tuple(sc(p) for p in o) for o in world.obstacles),
        seed=world.seed,
        gap=world.gap * factor,
    )


def _near(
    free: World,
    rng: np.random.Generator,
    uniform: Callable[[int], list[Point]],
    count: int,
    spread: float,
    *,
    centre: Point | None = None,
) -> list[Point]:
    """``count`` free points within about ``spread`` m of ``centre`` (a random free point if
    ``None``), each reachable from it in a straight line (so no cluster straddles a wall)."""
    centre = centre or uniform(1)[0]
    out: list[Point] = []
    for _ in range(200 * count):
        p = (centre[0] + float(rng.normal(0, spread)), centre[1] + float(rng.normal(0, spread)))
        if free.is_free(p) and free.visible(centre, p):
            out.append(p)
            if len(out) == count:
                return out
    return out + [centre] * (count - len(out))


def _corner(free: World, world: GeneratedWorld, rng: np.random.Generator, clearance: float) -> Point | None:
    """A free point on the bisector of a random obstacle corner, 1 cm outside the corner of the
    obstacle grown by the clearance (meetpoint grows obstacles with mitred corners: a corner of
    interior angle ``a`` moves out by ``clearance / sin(a / 2)``)."""
    if not world.obstacles:
        return None
    for _ in range(20):
        poly = world.obstacles[int(rng.integers(len(world.obstacles)))]
        i = int(rng.integers(len(poly)))
        v, a, b = np.array(poly[i]), np.array(poly[i - 1]), np.array(poly[(i + 1) % len(poly)])
        u, w = (a - v) / np.linalg.norm(a - v), (b - v) / np.linalg.norm(b - v)
        out = -(u + w)
        half = math.acos(max(-1.0, min(1.0, float(u @ w)))) / 2
        if np.linalg.norm(out) < 1e-9 or half < 1e-3:
            continue
        p = v + out / np.linalg.norm(out) * (clearance / math.sin(half) + 0.01)
        point = (float(p[0]), float(p[1]))
        if free.is_free(point):
            return point
    return None
