"""The accepted ranges of a scenario file, and the checks that run before and after parsing.

Everything outside these ranges is refused at load time with one line naming the file, the field
and the value (:class:`launch_scripts.scenario.schema.ScenarioError`).  They keep the numbers
where the geometry is exact and the market's clock resolves microseconds, and keep loading fast
(a scenario of the largest accepted size loads in a few seconds):

==========================================  ==========================================
what                                        accepted
==========================================  ==========================================
file                                        at most 2 MiB, arrays/tables nested at most 8 deep
coordinates (bounds, positions, vertices)   within [-1e6, 1e6] m
world size (bounds width and height)        1e-3 m .. 2e6 m
clearance                                   0 .. 1e5 m (and less than half the world)
speeds (robot, ``joint_speed``,             1e-3 .. 1e3 m/s (``solo_speed`` may also be 0:
``solo_speed``)                             the box needs two robots)
times (``release_at``, ``cancel_at``,       0 .. 1e6 s
``fail_at``, ``service_time``)
robots                                      1 .. 200
tasks                                       0 .. 1000
obstacle vertices                           at most 1000 in all, 500 per polygon (and region)
``[market] bid_window``, ``ack_timeout``    at most 3600 s
``[sim] horizon``                           at most 1e9 s (the default)
==========================================  ==========================================

One more limit ties them together: the auctioneer refuses bids whose price or finish time exceeds
:data:`auctioneer.auctioneer.MAX_PLAN_SECONDS` (1e9 s; beyond it the market's microsecond
tolerances drown in float rounding).  A scenario whose work could take longer than that, done by
its slowest mover one task after another (:func:`plan_horizon`), is refused at load time, so a
valid scenario never ends with every bid refused as ``price_out_of_range``.

The ranges of the task entries' fields (coordinates, speeds, times, polygon sizes) live with the
entries' types in ``protocol/fields.py`` and the window limits with the market's settings
(:class:`auctioneer.config.MarketConfig`); they are repeated here so this module lists them all.
All lie inside the meet-point solver's accepted ranges (``meetpoint/limits.py``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable

from auctioneer.config import MAX_WINDOW as MAX_WINDOW
from protocol import fields

MAX_PLAN_SECONDS = 1e9
"""The auctioneer's limit on a bid's price and finish time (s), ``auctioneer.auctioneer.
MAX_PLAN_SECONDS`` (a test keeps the two equal).  Not imported from there: that module brings in
the MILP clearing (scipy), which a robot process loading its scenario never uses."""

MAX_FILE_BYTES = 2 * 1024 * 1024
"""Largest scenario file (bytes); the largest accepted scenario is a few hundred kB."""

MAX_NESTING = 8
"""Deepest nesting of arrays and inline tables (an obstacle list is 3 deep)."""

MAX_COORDINATE = fields.ENTRY_MAX_COORDINATE
"""Largest absolute coordinate (m)."""

MIN_WORLD_SIDE = 1e-3
"""Smallest width and height of the world's bounds (m)."""

MAX_WORLD_SIDE = 2e6
"""Largest width and height of the world's bounds (m)."""

MAX_CLEARANCE = 1e5
"""Largest robot clearance (m)."""

MIN_SPEED = fields.ENTRY_MIN_SPEED
"""Slowest robot or push speed (m/s) other than a ``solo_speed`` of 0."""

MAX_SPEED = fields.ENTRY_MAX_SPEED
"""Fastest robot or push speed (m/s)."""

MAX_TIME = fields.ENTRY_MAX_TIME
"""Latest ``release_at``, ``cancel_at``, ``fail_at`` and longest ``service_time`` (s)."""

MAX_HORIZON = MAX_PLAN_SECONDS
"""Longest (and default) ``[sim] horizon`` (s): no plan the market accepts ends later."""

MAX_ROBOTS = 200
MAX_TASKS = 1000
MAX_VERTICES = 1000
"""Obstacle vertices in all: every robot process builds the visibility graph, whose cost grows
with the square of this (about 0.5 s at 1000 on an idle core)."""

MAX_POLYGON_VERTICES = fields.ENTRY_MAX_POLYGON_VERTICES
"""Vertices of one obstacle or rendezvous region."""

# Strings and comments hold no structure: drop them before counting brackets.
_NOT_STRUCTURE = re.compile(
    r'"""(?:[^\\]|\\.)*?"""'  # multi-line basic string
    r"|'''.*?'''"  # multi-line literal string
    r'|"(?:[^"\\\n]|\\.)*"'  # basic string
    r"|'[^'\n]*'"  # literal string
    r"|#[^\n]*",  # comment
    re.DOTALL,
)
_BRACKETS = re.compile(r"[\[\]{}]")


def nesting_depth(text: str) -> int:
    """How deep arrays and inline tables nest in the TOML ``text`` (``[[tasks]]`` headers count 2).

    A scan of the raw text, so a file nested thousands deep is refused before the recursive TOML
    parser sees it.  Unbalanced brackets only make the count approximate; the parser reports them.
    """
    depth = deepest = 0
    for bracket in _BRACKETS.findall(_NOT_STRUCTURE.sub("", text)):
        if bracket in "[{":
            depth += 1
            deepest = max(deepest, depth)
        else:
            depth = max(0, depth - 1)
    return deepest


_DOTTED = re.compile(r"(?:\.[ \t]*[A-Za-z0-9_\-]*[ \t]*)+")


def dotted_depth(text: str) -> int:
    """How many parts the longest dotted key of the TOML ``text`` has (``[market.x]``: 2;
    ``a . b . c = 1``: 3); quoted parts count too.  A float (``1.5``) scans as 2, so this bounds
    keys, never numbers.  tomllib takes time quadratic in a key's parts (a 400 kB header of
    200,000 parts ran for minutes), and builds a table as deep as the key is long, which the
    bracket scan (:func:`nesting_depth`) does not see."""
    runs = _DOTTED.findall(_NOT_STRUCTURE.sub('""', text))
    return 1 + max((run.count(".") for run in runs), default=0)


def crossing_length(width: float, height: float, blocked_perimeter: float) -> float:
    """An upper bound (m) on the length of any shortest path in a world of ``width`` x ``height``
    metres whose obstacles (grown by the clearance) have ``blocked_perimeter`` metres of boundary.

    Walk the straight segment and go around every obstacle (or along the bounds) it meets: at most
    the diagonal plus every boundary once.
    """
    return math.hypot(width, height) + blocked_perimeter + 2.0 * (width + height)


def plan_horizon(
    crossing: float, slowest_speed: float, service_times: Iterable[float], latest: float
) -> float:
    """An upper bound (s) on when the scenario's work can end: from ``latest`` (the last release,
    cancellation or failure time), every task one after another by the slowest mover
    (``slowest_speed`` m/s), each at most three crossings (to the task, the box to the meeting,
    the meeting to the goal) plus its service time; doubled for tasks re-done after a failure."""
    work = math.fsum(3.0 * crossing / slowest_speed + s for s in service_times)
    return latest + 2.0 * work


INT64 = (-(2**63), 2**63 - 1)
"""TOML's integers: 64-bit signed (TOML 1.0 says a parser must refuse others; Python's does not)."""


def wide_integer(value: object, where: str = "") -> tuple[str, int] | None:
    """The first integer of a parsed TOML document outside :data:`INT64`, with its field path
    (``tasks[0].location[0]``), or ``None``: a seed of 10**20 was taken as is."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return (where, value) if not INT64[0] <= value <= INT64[1] else None
    items: list[tuple[str, object]] = []
    if isinstance(value, dict):
        items = [(f"{where}.{k}" if where else str(k), v) for k, v in value.items()]
    elif isinstance(value, list):
        items = [(f"{where}[{i}]", v) for i, v in enumerate(value)]
    for path, item in items:
        found = wide_integer(item, path)
        if found is not None:
            return found
    return None


__all__ = [
    "INT64",
    "MAX_CLEARANCE",
    "MAX_COORDINATE",
    "MAX_FILE_BYTES",
    "MAX_HORIZON",
    "MAX_NESTING",
    "MAX_PLAN_SECONDS",
    "MAX_POLYGON_VERTICES",
    "MAX_ROBOTS",
    "MAX_SPEED",
    "MAX_TASKS",
    "MAX_TIME",
    "MAX_VERTICES",
    "MAX_WINDOW",
    "MAX_WORLD_SIDE",
    "MIN_SPEED",
    "MIN_WORLD_SIDE",
    "crossing_length",
    "dotted_depth",
    "nesting_depth",
    "plan_horizon",
    "wide_integer",
]
