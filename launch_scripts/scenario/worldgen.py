"""Seeded random polygonal worlds for the benchmarks (and for anyone who needs a test world).

A world is a rectangle ``bounds`` (metres) holding pairwise-disjoint obstacles: rotated
rectangles, triangles and concave star-shaped polygons, each kept a gap away from the others and
from the boundary.  Sizes are chosen so the worlds stay about equally cluttered whatever the
target vertex count: the bounds grow with the square root of the number of obstacles.

The generator avoids the degeneracies that make different visibility-graph libraries disagree
for reasons that have nothing to do with correctness (collinear neighbouring vertices, hairline
spikes, obstacles touching), so a benchmark can demand path lengths equal to 1e-9 relative.

Same ``seed``, same arguments -> the same world, on every machine (``numpy.random.default_rng``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import Point as ShapelyPoint
from shapely.geometry import Polygon

Point = tuple[float, float]
Array = npt.NDArray[np.float64]
Bounds = tuple[float, float, float, float]

KINDS = ("rect", "triangle", "concave")

# Typical obstacle footprint (m) and how much free space a "cell" of the world leaves per obstacle.
_OBSTACLE_RADIUS = 1.0
_CELL = 3.2
# Smallest interior angle (radians) and edge length (m) we accept, to stay clear of degeneracy.
_MIN_ANGLE = math.radians(12.0)
_MIN_EDGE = 0.12


@dataclass(frozen=True)
class GeneratedWorld:
    """A generated world: ``bounds`` (xmin, ymin, xmax, ymax) and obstacle vertex lists (m).

    Obstacles are counter-clockwise, without a repeated closing vertex, pairwise at least
    ``gap`` apart and at least ``gap`` inside the bounds.
    """

    bounds: Bounds
    obstacles: tuple[tuple[Point, ...], ...]
    seed: int
    gap: float

    @property
    def vertex_count(self) -> int:
        return sum(len(o) for o in self.obstacles)

    def as_kwargs(self, clearance: float = 0.0) -> dict[str, object]:
        """Keyword arguments for ``meetpoint.World(**spec.as_kwargs())``."""
        return {
            "obstacles": [list(o) for o in self.obstacles],
            "bounds": self.bounds,
            "clearance": clearance,
        }

    def to_toml(self, clearance: float = 0.0) -> str:
        """The world as a TOML ``[world]`` table (the scenario files' shape)."""
        lines = [
            "[world]",
            "bounds = [{}]".format(", ".join(_fmt(v) for v in self.bounds)),
            f"clearance = {_fmt(clearance)}",
            "obstacles = [",
        ]
        for obstacle in self.obstacles:
            pts = ", ".join(f"[{_fmt(x)}, {_fmt(y)}]" for x, y in obstacle)
            lines.append(f"  [{pts}],")
        lines.append("]")
        return "\n".join(lines) + "\n"


def _fmt(v: float) -> str:
    return repr(float(v))


def _angles_ok(coords: Array) -> bool:
    """Every interior angle in [_MIN_ANGLE, pi - _MIN_ANGLE/4] or reflex by a clear margin."""
    n = len(coords)
    for i in range(n):
        a, b, c = coords[i - 1], coords[i], coords[(i + 1) % n]
        u, v = a - b, c - b
        lu, lv = float(np.hypot(*u)), float(np.hypot(*v))
        if lu < _MIN_EDGE or lv < _MIN_EDGE:
            return False
        cos = float(np.dot(u, v)) / (lu * lv)
        angle = math.acos(max(-1.0, min(1.0, cos)))  # unsigned, in [0, pi]
        # Near 0: a spike; near pi: three almost collinear vertices (reflex or convex alike).
        if angle < _MIN_ANGLE or angle > math.pi - _MIN_ANGLE / 2:
            return False
    return True


def _rectangle(rng: np.random.Generator, centre: Array, size: float) -> Array:
    w = size * rng.uniform(0.5, 1.6)
    h = size * rng.uniform(0.3, 1.2)
    box = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2.0
    return _place(rng, box, centre)


def _triangle(rng: np.random.Generator, centre: Array, size: float) -> Array:
    angles = np.sort(rng.uniform(0.0, 2 * math.pi, 3))
    radii = size * rng.uniform(0.5, 1.0, 3)
    pts = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    return _place(rng, pts, centre, rotate=False)


def _concave(rng: np.random.Generator, centre: Array, size: float, n: int) -> Array:
    """A star-shaped polygon with ``n`` vertices: sorted angles, alternating radii (concave)."""
    jitter = rng.uniform(0.15, 0.85, n)
    angles = (np.arange(n) + jitter) * (2 * math.pi / n)
    radii = size * np.where(np.arange(n) % 2 == 0, rng.uniform(0.75, 1.0, n), rng.uniform(0.3, 0.6, n))
    pts = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    return _place(rng, pts, centre, rotate=False)


def _place(rng: np.random.Generator, pts: Array, centre: Array, rotate: bool = True) -> Array:
    if rotate:
        th = rng.uniform(0.0, math.pi)
        rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
        pts = pts @ rot.T
    return pts + centre


def _vertex_plan(rng: np.random.Generator, target: int, kinds: Sequence[str]) -> list[tuple[str, int]]:
    """Obstacle kinds and vertex counts summing to exactly ``target`` (>= 3).

    To hit the count exactly, the last obstacle or two may be of another kind than ``kinds``.
    """
    plan: list[tuple[str, int]] = []
    left = target
    while left > 0:
        kind = str(rng.choice(list(kinds)))
        n = {"rect": 4, "triangle": 3}.get(kind, int(rng.integers(5, 13)))
        if 0 < left - n < 3 or n > left:
            # Close exactly: the remainder becomes the last obstacle.
            n = left if left <= 12 else left - 3
            kind = {3: "triangle", 4: "rect"}.get(n, "concave")
        plan.append((kind, n))
        left -= n
    return plan


def random_world(
    target_vertices: int,
    seed: int = 0,
    *,
    kinds: Sequence[str] = KINDS,
    gap: float = 0.25,
    cell: float = _CELL,
) -> GeneratedWorld:
    """A random world whose obstacles have exactly ``target_vertices`` corners in total.

    ``kinds`` picks from ``"rect"``, ``"triangle"``, ``"concave"``; ``gap`` (m) is the least
    distance between two obstacles and between an obstacle and the bounds; ``cell`` (m) is the
    side of the square of world per obstacle (smaller = more cluttered).
    """
    if target_vertices < 3:
        raise ValueError(f"target_vertices must be >= 3, got {target_vertices!r}")
    unknown = [k for k in kinds if k not in KINDS]
    if unknown or not kinds:
        raise ValueError(f"kinds must be a non-empty subset of {KINDS}, got {list(kinds)!r}")
    rng = np.random.default_rng(seed)
    plan = _vertex_plan(rng, target_vertices, kinds)
    side = max(4.0 * _OBSTACLE_RADIUS, cell * math.sqrt(len(plan)))
    bounds: Bounds = (0.0, 0.0, side, side)
    inner = Polygon([(gap, gap), (side - gap, gap), (side - gap, side - gap), (gap, side - gap)])

    placed: list[Polygon] = []
    tree_dirty = True
    tree: shapely.STRtree | None = None
    obstacles: list[tuple[Point, ...]] = []
    for kind, n in plan:
        for attempt in range(400):
            # Shrink obstacles a little after repeated failures, so packing always finishes.
            size = _OBSTACLE_RADIUS * rng.uniform(0.6, 1.2) * (0.97 ** (attempt // 20))
            centre = rng.uniform(size, side - size, 2)
            if kind == "rect":
                pts = _rectangle(rng, centre, 1.6 * size)
            elif kind == "triangle":
                pts = _triangle(rng, centre, 1.2 * size)
            else:
                pts = _concave(rng, centre, 1.3 * size, n)
            poly = Polygon(pts)
            if not poly.is_valid or poly.area < 0.05 or not _angles_ok(pts):
                continue
            if not inner.contains(poly):
                continue
            if tree_dirty and placed:
                tree = shapely.STRtree(placed)
                tree_dirty = False
            grown = poly.buffer(gap, join_style="mitre")
            if tree is not None and len(tree.query(grown, predicate="intersects")):
                continue
            if not shapely.is_ccw(poly.exterior):
                pts = pts[::-1]
            placed.append(poly)
            tree_dirty = True
            obstacles.append(tuple((float(x), float(y)) for x, y in pts))
            break
        else:  # pragma: no cover - only with absurd gap/cell settings
            raise RuntimeError(
                f"could not place obstacle {len(obstacles) + 1} of {len(plan)} "
                f"(target_vertices={target_vertices}, seed={seed}); lower gap or raise cell"
            )
    return GeneratedWorld(bounds=bounds, obstacles=tuple(obstacles), seed=seed, gap=gap)


def random_free_points(
    spec: GeneratedWorld, count: int, rng: np.random.Generator, *, margin: float | None = None
) -> list[Point]:
    """``count`` points uniformly in the bounds, each at least ``margin`` (m) from every obstacle
    and from the boundary (default: half the world's gap), so no library sees a point on an edge."""
    margin = spec.gap / 2 if margin is None else margin
    xmin, ymin, xmax, ymax = spec.bounds
    polys = [Polygon(o) for o in spec.obstacles]
    tree = shapely.STRtree(polys) if polys else None
    out: list[Point] = []
    while len(out) < count:
        xs = rng.uniform(xmin + margin, xmax - margin, 4 * count)
        ys = rng.uniform(ymin + margin, ymax - margin, 4 * count)
        for x, y in zip(xs, ys, strict=True):
            p = ShapelyPoint(float(x), float(y))
            if tree is not None and len(tree.query(p, predicate="dwithin", distance=margin)):
                continue
            out.append((float(x), float(y)))
            if len(out) == count:
                break
    return out
