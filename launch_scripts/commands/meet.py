"""``meetmarket meet``: compute one rendezvous or one box push and print it.

Rendezvous (the earliest meeting of two robots, waiting allowed; optionally inside a region)::

    meetmarket meet --a 0,0 --ka 2 --b 1,0 --kb 1 --sb 0.2
    meetmarket meet --world world.toml --a 1,1 --ka 1 --b 20,15 --kb 0.5 \\
        --region "14,2 18,2 18,6 14,6"

Box push (the box at ``--box`` pushed alone at ``--k-solo``, 0 if one robot cannot move it; a
helper joins, together they push at ``--k-joint``)::

    meetmarket meet --box 0,0 --k-solo 2 --helper 1,0 --k-helper 1 --helper-ready 0.2 \\
        --goal 0.6,1.2 --k-joint 3 --plot push.png

Gathering (the earliest time N robots can all be at one point, waiting allowed; each robot is
``X,Y,K`` or ``X,Y,K,READY``, semicolons between robots; ``--region`` works here too)::

    meetmarket meet --movers "0,0,1;5,0,2;2,4,1"

Without ``--world`` the robots are in a free plane.  A world file is TOML with the scenario
files' ``[world]`` table (``bounds``, ``clearance``, ``obstacles``; a whole scenario file works
too, its other tables are ignored, e.g. ``--world launch_scripts/scenario/bundled/warehouse.toml``).
Points are ``X,Y`` in metres (negative ones too: ``--a -1.5,2``), speeds m/s, times s.  Bad
input prints one line naming the flag, file or field and the value, and exits 2.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

Point = tuple[float, float]

PROG = "meetmarket meet"


class InputError(Exception):
    """Bad user input: the message names the flag / file / field and the value."""


# --- parsing the flags ------------------------------------------------------------------------

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def _finite(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected {what} (finite), got {text!r}")
    return value


def _in_range(value: float, kind: str, *, allow_zero: bool = False) -> float:
    """``value`` if meetpoint accepts it as a ``kind`` ("speed", "time"), else the range it is
    outside, for argparse to print after the flag (``Mover`` would name its own field instead)."""
    from meetpoint import GeometryError
    from meetpoint.types import check_speed, check_time

    try:
        if kind == "speed":
            return check_speed(value, kind, allow_zero=allow_zero)
        return check_time(value, kind)
    except GeometryError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def point_arg(text: str) -> Point:
    """``"X,Y"`` -> (x, y) metres."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected X,Y (two numbers), got {text!r}")
    return (_finite(parts[0], "X,Y numbers"), _finite(parts[1], "X,Y numbers"))


def speed_arg(text: str) -> float:
    value = _finite(text, "a speed in m/s")
    if value <= 0:
        raise argparse.ArgumentTypeError(f"speed must be > 0 m/s, got {text!r}")
    return _in_range(value, "speed")


def solo_speed_arg(text: str) -> float:
    value = _finite(text, "a speed in m/s")
    if value < 0:
        raise argparse.ArgumentTypeError(
            f"speed must be >= 0 m/s (0: one robot cannot move the box), got {text!r}"
        )
    return _in_range(value, "speed", allow_zero=True)


def time_arg(text: str) -> float:
    return _in_range(_finite(text, "a time in seconds"), "time")


def region_arg(text: str) -> list[Point]:
    """``"X,Y X,Y X,Y ..."`` (spaces or semicolons between corners) -> polygon corners."""
    corners = [c for c in re.split(r"[;\s]+", text.strip()) if c]
    if len(corners) < 3:
        raise argparse.ArgumentTypeError(f"expected at least 3 corners 'X,Y X,Y X,Y', got {text!r}")
    out = []
    for c in corners:
        try:
            out.append(point_arg(c))
        except argparse.ArgumentTypeError:
            raise argparse.ArgumentTypeError(f"corner {c!r} is not X,Y (two numbers) in {text!r}") from None
    return out


def movers_arg(text: str) -> list[tuple[float, float, float, float]]:
    """``"X,Y,K[,READY];X,Y,K[,READY];..."`` -> (x, y, speed, ready_at) per robot (m, m/s, s)."""
    robots = [r for r in (part.strip() for part in text.split(";")) if r]
    if len(robots) < 2:
        raise argparse.ArgumentTypeError(f"expected at least 2 robots 'X,Y,K;X,Y,K', got {text!r}")
    from protocol.tasks.gather import MAX_GATHER_TEAM

    if len(robots) > MAX_GATHER_TEAM:
        # The exact search grows steeply with the movers (32 in the warehouse: 18 CPU s; 2,000 in
        # a free plane ran for ever); a gather task's team has at most this many.
        raise argparse.ArgumentTypeError(
            f"at most {MAX_GATHER_TEAM} robots gather (a gather task's largest team), got {len(robots)}"
        )
    out = []
    for i, robot in enumerate(robots):
        parts = [p.strip() for p in robot.split(",")]
        if len(parts) not in (3, 4):
            raise argparse.ArgumentTypeError(f"robot {i + 1} {robot!r} is not X,Y,K or X,Y,K,READY")
        x, y = _finite(parts[0], "X,Y,K numbers"), _finite(parts[1], "X,Y,K numbers")
        try:
            k = speed_arg(parts[2])
            ready = time_arg(parts[3]) if len(parts) == 4 else 0.0
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentTypeError(f"robot {i + 1} {robot!r}: {exc}") from None
        out.append((x, y, k, ready))
    return out


def configure(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Compute the earliest rendezvous of two robots (--a/--b) or the best box push "
        "(--box/--helper/--goal) in a free plane or a TOML world, and print it."
    )
    parser.epilog = "Points are X,Y in metres (negative ones too: --a -1.5,2); speeds m/s; times s."
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    # Let "-1.5,2" be a value, not an unknown option.
    parser._negative_number_matcher = re.compile(rf"^-{_NUMBER[len('[-+]?') :]}(?:,\s*{_NUMBER})?$")

    where = parser.add_argument_group("world")
    where.add_argument(
        "--world",
        metavar="FILE",
        type=Path,
        help="TOML file with a [world] table (bounds, clearance, obstacles); default: a free plane",
    )
    where.add_argument("--plot", metavar="FILE", type=Path, help="also draw the result as a PNG")
    where.add_argument("--json", action="store_true", help="print the result as JSON")

    meet = parser.add_argument_group("rendezvous")
    meet.add_argument("--a", type=point_arg, metavar="X,Y", help="robot A's position (m)")
    meet.add_argument("--ka", type=speed_arg, metavar="K", help="robot A's speed (m/s)")
    meet.add_argument(
        "--sa",
        type=time_arg,
        default=0.0,
        metavar="S",
        help="when robot A is ready to move (s, default 0)",
    )
    meet.add_argument("--b", type=point_arg, metavar="X,Y", help="robot B's position (m)")
    meet.add_argument("--kb", type=speed_arg, metavar="K", help="robot B's speed (m/s)")
    meet.add_argument(
        "--sb",
        type=time_arg,
        default=0.0,
        metavar="S",
        help="when robot B is ready to move (s, default 0)",
    )
    meet.add_argument(
        "--region", type=region_arg, metavar="'X,Y X,Y X,Y ...'", help="meet inside this polygon"
    )

    group = parser.add_argument_group("gathering")
    group.add_argument(
        "--movers",
        type=movers_arg,
        metavar="'X,Y,K[,READY];...'",
        help="N robots to gather (position m, speed m/s, ready time s); --region confines the point",
    )

    push = parser.add_argument_group("box push")
    push.add_argument("--box", type=point_arg, metavar="X,Y", help="the box's position (m)")
    push.add_argument(
        "--k-solo",
        type=solo_speed_arg,
        metavar="K",
        help="speed of the box pushed by one robot (m/s; 0 = needs two)",
    )
    push.add_argument(
        "--box-ready",
        type=time_arg,
        default=0.0,
        metavar="S",
        help="when the first robot is at the box (s, default 0)",
    )
    push.add_argument("--helper", type=point_arg, metavar="X,Y", help="the helper's position (m)")
    push.add_argument("--k-helper", type=speed_arg, metavar="K", help="the helper's speed (m/s)")
    push.add_argument(
        "--helper-ready",
        type=time_arg,
        default=0.0,
        metavar="S",
        help="when the helper is ready to move (s, default 0)",
    )
    push.add_argument("--goal", type=point_arg, metavar="X,Y", help="where the box must go (m)")
    push.add_argument("--k-joint", type=speed_arg, metavar="K", help="speed of the box pushed by both (m/s)")
    push.add_argument(
        "--search",
        choices=("bounded", "exhaustive"),
        default=None,
        help="node-pair search (default: the library's default)",
    )


RENDEZVOUS_FLAGS = ("a", "ka", "b", "kb")
PUSH_FLAGS = ("box", "k_solo", "helper", "k_helper", "goal", "k_joint")


def _flag(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def _mode(args: argparse.Namespace) -> str:
    meet = [d for d in RENDEZVOUS_FLAGS if getattr(args, d) is not None]
    push = [d for d in PUSH_FLAGS if getattr(args, d) is not None]
    push_extras = args.search is not None or args.box_ready != 0.0 or args.helper_ready != 0.0
    if args.movers is not None:
        if meet or push or push_extras or args.sa or args.sb:
            others = [_flag(d) for d in meet + push] or ["box-push or --sa/--sb flags"]
            raise InputError(
                f"give either --movers (gathering) or two-robot flags, not both (got {', '.join(others)})"
            )
        return "gather"
    if (meet or args.region is not None) and (push or push_extras):
        raise InputError(
            f"give either rendezvous flags or box-push flags, not both "
            f"(got {', '.join(_flag(d) for d in meet + push)})"
        )
    if push or push_extras:
        missing = [_flag(d) for d in PUSH_FLAGS if getattr(args, d) is None]
        if missing:
            raise InputError(f"box push needs {', '.join(missing)}")
        return "push"
    if meet or args.region is not None or args.sa or args.sb:
        missing = [_flag(d) for d in RENDEZVOUS_FLAGS if getattr(args, d) is None]
        if missing:
            raise InputError(f"rendezvous needs {', '.join(missing)}")
        return "meet"
    raise InputError(
        "nothing to compute: give --a/--ka/--b/--kb (rendezvous), --movers (gathering) or "
        "--box/--k-solo/--helper/--k-helper/--goal/--k-joint (box push)"
    )


# --- the world --------------------------------------------------------------------------------


@dataclass(frozen=True)
class WorldInput:
    """What the world was made from (kept for printing and plotting)."""

    source: str
    bounds: tuple[float, float, float, float] | None  # None: the unbounded plane
    clearance: float
    obstacles: list[list[Point]]


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{where}: expected a number, got {value!r}")
    if not math.isfinite(float(value)):
        raise InputError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def load_world_file(path: Path) -> WorldInput:
    """Read and check the ``[world]`` table of a TOML file (errors name file, field, value)."""
    from launch_scripts.scenario.schema import ScenarioError, read_toml_file

    if not path.exists():
        raise InputError(f"--world {path}: no such file")
    if path.is_dir():
        raise InputError(f"--world {path}: is a directory, not a TOML file")
    try:  # the scenario files' reader and limits: a binary file was a UnicodeDecodeError traceback
        data = read_toml_file(path)
    except ScenarioError as exc:
        raise InputError(f"--world {exc}") from None
    table: Any = data.get("world", data)
    prefix = "world." if "world" in data else ""
    if not isinstance(table, dict):
        raise InputError(f"{path}: world: expected a table, got {table!r}")
    known = {"bounds", "clearance", "obstacles"}
    if "world" in data:
        unknown = sorted(set(table) - known)
        if unknown:
            raise InputError(
                f"{path}: {prefix}{unknown[0]}: unknown field (expected one of {', '.join(sorted(known))})"
            )
    if "bounds" not in table:
        raise InputError(f"{path}: {prefix}bounds: missing (expected [xmin, ymin, xmax, ymax])")
    raw_bounds = table["bounds"]
    if not isinstance(raw_bounds, list) or len(raw_bounds) != 4:
        raise InputError(f"{path}: {prefix}bounds: expected [xmin, ymin, xmax, ymax], got {raw_bounds!r}")
    b = [_number(v, f"{path}: {prefix}bounds[{i}]") for i, v in enumerate(raw_bounds)]
    if not (b[0] < b[2] and b[1] < b[3]):
        raise InputError(f"{path}: {prefix}bounds: need xmin < xmax and ymin < ymax, got {raw_bounds!r}")
    clearance = _number(table.get("clearance", 0.0), f"{path}: {prefix}clearance")
    if clearance < 0:
        raise InputError(f"{path}: {prefix}clearance: must be >= 0 m, got {clearance!r}")
    raw_obstacles = table.get("obstacles", [])
    if not isinstance(raw_obstacles, list):
        raise InputError(f"{path}: {prefix}obstacles: expected a list of polygons, got {raw_obstacles!r}")
    obstacles = []
    for i, poly in enumerate(raw_obstacles):
        where = f"{path}: {prefix}obstacles[{i}]"
        if not isinstance(poly, list) or len(poly) < 3:
            raise InputError(f"{where}: expected a polygon of >= 3 [x, y] corners, got {poly!r}")
        corners = []
        for j, corner in enumerate(poly):
            if not isinstance(corner, list) or len(corner) != 2:
                raise InputError(f"{where}[{j}]: expected [x, y], got {corner!r}")
            corners.append((_number(corner[0], f"{where}[{j}][0]"), _number(corner[1], f"{where}[{j}][1]")))
        obstacles.append(corners)
    from launch_scripts.scenario.limits import MAX_VERTICES

    vertices = sum(len(o) for o in obstacles)
    if vertices > MAX_VERTICES:
        raise InputError(
            f"{path}: {prefix}obstacles: too many obstacle vertices: at most {MAX_VERTICES} in all "
            f"are accepted (got {vertices})"
        )
    return WorldInput(str(path), (b[0], b[1], b[2], b[3]), clearance, obstacles)


FREE_PLANE = WorldInput("free plane", None, 0.0, [])


def build_world(spec: WorldInput) -> Any:
    from meetpoint import GeometryError, World

    try:
        return World(obstacles=spec.obstacles, bounds=spec.bounds, clearance=spec.clearance)
    except GeometryError as exc:
        raise InputError(f"{spec.source}: world: {exc}") from None


def check_free(world: Any, spec: WorldInput, flag: str, p: Point) -> None:
    from meetpoint import GeometryError

    try:
        free = world.is_free(p)
    except GeometryError as exc:  # a coordinate beyond meetpoint's range
        raise InputError(f"{flag} {p[0]:g},{p[1]:g}: {exc}") from None
    if free:
        return
    if spec.bounds is not None and not (
        spec.bounds[0] <= p[0] <= spec.bounds[2] and spec.bounds[1] <= p[1] <= spec.bounds[3]
    ):
        why = f"outside the bounds {list(spec.bounds)} of {spec.source}"
    else:
        why = (
            "inside an obstacle"
            + (f" (inflated by clearance {spec.clearance:g} m)" if spec.clearance else "")
            + f" of {spec.source}"
        )
    raise InputError(f"{flag} {p[0]:g},{p[1]:g}: point is {why}")


# --- computing and printing -------------------------------------------------------------------


def _fmt_pt(p: Sequence[float]) -> str:
    return f"({p[0]:.4f}, {p[1]:.4f})"


def _fmt_path(path: Sequence[Sequence[float]]) -> str:
    return " -> ".join(_fmt_pt(p) for p in path)


def _length(path: Sequence[Sequence[float]]) -> float:
    pts = [tuple(p) for p in path]
    return float(sum(math.dist(p, q) for p, q in itertools.pairwise(pts)))


def _where(spec: WorldInput) -> str:
    if spec is FREE_PLANE:
        return "free plane"
    return f"world {spec.source} ({len(spec.obstacles)} obstacles, clearance {spec.clearance:g} m)"


def compute_rendezvous(args: argparse.Namespace, world: Any, spec: WorldInput) -> dict[str, Any]:
    from meetpoint import Mover, rendezvous

    a, b = Mover(args.a, args.ka, args.sa), Mover(args.b, args.kb, args.sb)
    m = rendezvous(world, a, b, region=args.region)
    return {
        "kind": "rendezvous",
        "world": _where(spec),
        "point": list(m.point),
        "time": m.time,
        "a": {
            "start": list(args.a),
            "speed": args.ka,
            "ready_at": args.sa,
            "path": [list(p) for p in m.path_a],
            "length": _length(m.path_a),
            "arrives": m.time - m.wait_a,
            "wait": m.wait_a,
        },
        "b": {
            "start": list(args.b),
            "speed": args.kb,
            "ready_at": args.sb,
            "path": [list(p) for p in m.path_b],
            "length": _length(m.path_b),
            "arrives": m.time - m.wait_b,
            "wait": m.wait_b,
        },
        "region": [list(p) for p in args.region] if args.region else None,
    }


def compute_gather(args: argparse.Namespace, world: Any, spec: WorldInput) -> dict[str, Any]:
    from meetpoint import Mover, gather

    movers = [Mover((x, y), k, ready) for x, y, k, ready in args.movers]
    g = gather(world, movers, region=args.region)
    robots = []
    for (x, y, k, ready), path, wait in zip(args.movers, g.paths, g.waits, strict=True):
        robots.append(
            {
                "start": [x, y],
                "speed": k,
                "ready_at": ready,
                "path": [list(p) for p in path],
                "length": _length(path),
                "arrives": g.time - wait,
                "wait": wait,
            }
        )
    return {
        "kind": "gather",
        "world": _where(spec),
        "point": list(g.point),
        "time": g.time,
        "robots": robots,
        "region": [list(p) for p in args.region] if args.region else None,
        "stats": dict(g.stats),
    }


def compute_push(args: argparse.Namespace, world: Any, spec: WorldInput) -> dict[str, Any]:
    from meetpoint import Mover, box_push

    box = Mover(args.box, args.k_solo, args.box_ready)
    helper = Mover(args.helper, args.k_helper, args.helper_ready)
    kwargs = {"search": args.search} if args.search else {}
    plan = box_push(world, box, helper, args.goal, args.k_joint, **kwargs)
    meet = None
    if plan.meet is not None:
        m = plan.meet
        meet = {
            "point": list(m.point),
            "time": m.time,
            "box_path": [list(p) for p in m.path_a],
            "box_wait": m.wait_a,
            "helper_path": [list(p) for p in m.path_b],
            "helper_wait": m.wait_b,
        }
    return {
        "kind": "box_push",
        "world": _where(spec),
        "box": {"start": list(args.box), "solo_speed": args.k_solo, "ready_at": args.box_ready},
        "helper": {
            "start": list(args.helper),
            "speed": args.k_helper,
            "ready_at": args.helper_ready,
        },
        "goal": list(args.goal),
        "joint_speed": args.k_joint,
        "solo_finish_time": plan.solo_finish_time,
        "team_finish_time": plan.team_finish_time,
        "finish_time": plan.finish_time,
        "better": "team" if plan.uses_team else ("solo" if math.isfinite(plan.finish_time) else "none"),
        "meet": meet,
        "box_route": [list(p) for p in plan.box_route],
        "stats": dict(plan.stats),
    }


def _jsonable(value: Any) -> Any:
    """Strict JSON: an impossible finish time (math.inf) becomes null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value


def _fmt_time(t: float) -> str:
    return f"{t:.4f} s" if math.isfinite(t) else "impossible"


def format_result(r: dict[str, Any]) -> str:
    lines = []
    if r["kind"] == "rendezvous":
        lines.append(
            f"rendezvous in a {r['world']}" if r["world"] == "free plane" else f"rendezvous in {r['world']}"
        )
        if r["region"]:
            lines.append(f"  region        {' '.join(_fmt_pt(p) for p in r['region'])}")
        lines.append(f"  meet point    {_fmt_pt(r['point'])} m")
        lines.append(f"  meet time     {r['time']:.4f} s")
        for name in ("a", "b"):
            s = r[name]
            lines.append(
                f"  robot {name.upper()}       from {_fmt_pt(s['start'])} at {s['ready_at']:g} s, "
                f"{s['speed']:g} m/s: {s['length']:.4f} m, arrives {s['arrives']:.4f} s, "
                f"waits {s['wait']:.4f} s"
            )
            lines.append(f"    path        {_fmt_path(s['path'])}")
        return "\n".join(lines)

    if r["kind"] == "gather":
        where = f"a {r['world']}" if r["world"] == "free plane" else r["world"]
        lines.append(f"gathering of {len(r['robots'])} robots in {where}")
        if r["region"]:
            lines.append(f"  region        {' '.join(_fmt_pt(p) for p in r['region'])}")
        lines.append(f"  point         {_fmt_pt(r['point'])} m")
        lines.append(f"  time          {r['time']:.4f} s")
        for i, s in enumerate(r["robots"], start=1):
            lines.append(
                f"  robot {i:<7} from {_fmt_pt(s['start'])} at {s['ready_at']:g} s, {s['speed']:g} m/s: "
                f"{s['length']:.4f} m, arrives {s['arrives']:.4f} s, waits {s['wait']:.4f} s"
            )
            lines.append(f"    path        {_fmt_path(s['path'])}")
        return "\n".join(lines)

    lines.append(f"box push in a {r['world']}" if r["world"] == "free plane" else f"box push in {r['world']}")
    solo_note = "" if r["box"]["solo_speed"] > 0 else " (k_solo = 0: one robot cannot move it)"
    lines.append(f"  solo finish   {_fmt_time(r['solo_finish_time'])}{solo_note}")
    lines.append(f"  team finish   {_fmt_time(r['team_finish_time'])}")
    better = {
        "team": "team (with the helper)",
        "solo": "solo (push alone)",
        "none": "neither: the goal cannot be reached",
    }[r["better"]]
    lines.append(f"  better        {better}, finish {_fmt_time(r['finish_time'])}")
    m = r["meet"]
    if m is not None:
        lines.append(
            f"  team meet     {_fmt_pt(m['point'])} at {m['time']:.4f} s; box waits "
            f"{m['box_wait']:.4f} s, helper waits {m['helper_wait']:.4f} s"
        )
        lines.append(f"    box path    {_fmt_path(m['box_path'])}")
        lines.append(f"    helper path {_fmt_path(m['helper_path'])}")
    lines.append(f"  box route     {_fmt_path(r['box_route'])}")
    st = r["stats"]
    if st:
        parts = [f"{k} {v:g}" if isinstance(v, int | float) else f"{k} {v}" for k, v in st.items()]
        lines.append(f"  search        {', '.join(parts)}")
    return "\n".join(lines)


def plot_result(r: dict[str, Any], spec: WorldInput, path: Path) -> None:
    from launch_scripts.plots import drawing

    fig, ax = drawing.new_axes(8.0, 6.4)
    if spec.bounds is not None:
        drawing.draw_bounds(ax, spec.bounds)
    drawing.draw_obstacles(ax, spec.obstacles, spec.clearance)
    if r["kind"] in ("rendezvous", "gather"):
        if r["region"]:
            from matplotlib.patches import Polygon as PolygonPatch

            ax.add_patch(
                PolygonPatch(
                    r["region"],
                    closed=True,
                    facecolor="#c7e9c0",
                    edgecolor=drawing.MEET,
                    ls="--",
                    zorder=1,
                    label="region",
                )
            )
        if r["kind"] == "gather":
            who = [(str(i), s) for i, s in enumerate(r["robots"], start=1)]
        else:
            who = [(name.upper(), r[name]) for name in ("a", "b")]
        colours = [drawing.ROBOT_A, drawing.ROBOT_B, drawing.GOAL, "#8c564b", "#e377c2", "#7f7f7f"]
        for n, (name, s) in enumerate(who):
            colour = colours[n % len(colours)]
            drawing.draw_path(
                ax,
                s["path"],
                color=colour,
                lw=2.2,
                zorder=4,
                label=f"{name}: {s['length']:.3f} m, waits {s['wait']:.3f} s",
            )
            ax.scatter(
                *s["start"],
                s=90,
                color=colour,
                edgecolor="black",
                zorder=6,
                label=f"{name} start, {s['speed']:g} m/s from {s['ready_at']:g} s",
            )
        ax.scatter(
            *r["point"],
            s=130,
            color=drawing.MEET,
            edgecolor="black",
            zorder=7,
            label=f"meet {_fmt_pt(r['point'])} at {r['time']:.3f} s",
        )
        title = "rendezvous" if r["kind"] == "rendezvous" else f"gathering of {len(who)}"
    else:
        m = r["meet"]
        if m is not None:
            drawing.draw_path(
                ax, m["box_path"], color=drawing.ROBOT_A, lw=2.2, zorder=4, label="box to team meet"
            )
            drawing.draw_path(
                ax,
                m["helper_path"],
                color=drawing.ROBOT_B,
                lw=2.2,
                zorder=4,
                label="helper to team meet",
            )
            ax.scatter(
                *m["point"],
                s=70,
                color=drawing.MEET,
                edgecolor="black",
                zorder=9,
                label=f"team meet at {m['time']:.3f} s",
            )
        drawing.draw_path(
            ax,
            r["box_route"],
            color=drawing.GOAL,
            lw=2.0,
            ls="--",
            zorder=5,
            label=f"box route ({r['better']}), finish {_fmt_time(r['finish_time'])}",
        )
        ax.scatter(
            *r["box"]["start"],
            s=120,
            marker="s",
            color=drawing.ROBOT_A,
            edgecolor="black",
            zorder=8,
            label=f"box, alone {r['box']['solo_speed']:g} m/s",
        )
        ax.scatter(
            *r["helper"]["start"],
            s=90,
            color=drawing.ROBOT_B,
            edgecolor="black",
            zorder=8,
            label=f"helper, {r['helper']['speed']:g} m/s",
        )
        ax.scatter(
            *r["goal"], s=170, marker="*", color=drawing.GOAL, edgecolor="black", zorder=8, label="goal"
        )
        title = (
            f"box push: solo {_fmt_time(r['solo_finish_time'])}, "
            f"team {_fmt_time(r['team_finish_time'])} (joint {r['joint_speed']:g} m/s)"
        )
    drawing.finish_axes(ax, f"{title}\n{r['world']}", legend="below")
    drawing.save(fig, path, 130)


def run(args: argparse.Namespace) -> int:
    from launch_scripts.commands.outputs import output_problem
    from meetpoint import GeometryError, InvalidRegionError

    try:
        mode = _mode(args)
        if args.plot is not None:
            parent = args.plot.resolve().parent
            if not parent.is_dir():
                raise InputError(f"--plot {args.plot}: directory {parent} does not exist")
            if args.plot.is_dir():
                raise InputError(f"--plot {args.plot}: is a directory, expected a PNG file name")
            problem = output_problem("--plot", args.plot, image=True)
            if problem is not None:
                raise InputError(problem)
        if mode == "meet":
            points = {"--a": args.a, "--b": args.b}
        elif mode == "gather":
            points = {f"--movers (robot {i})": (x, y) for i, (x, y, _, _) in enumerate(args.movers, start=1)}
        else:
            points = {"--box": args.box, "--helper": args.helper, "--goal": args.goal}
        spec = load_world_file(args.world) if args.world is not None else FREE_PLANE
        world = build_world(spec)
        for flag, p in points.items():
            check_free(world, spec, flag, p)
        try:
            compute = {"meet": compute_rendezvous, "gather": compute_gather, "push": compute_push}[mode]
            result = compute(args, world, spec)
        except InvalidRegionError as exc:
            raise InputError(f"--region: {exc}") from None
        except GeometryError as exc:
            raise InputError(str(exc)) from None
        if args.json:
            print(json.dumps(_jsonable(result), indent=2))
        else:
            print(format_result(result))
        if args.plot is not None:
            try:
                plot_result(result, spec, args.plot)
            except OSError as exc:
                raise InputError(f"--plot {args.plot}: cannot write it ({exc.strerror})") from None
            print(f"plot written to {args.plot}", file=sys.stderr)
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    return 0
