"""Exact time-optimal meet points for two robots among polygonal obstacles.

Implements "Meet Point Planning for Multirobot Coordination" (Thm 1, Thm 2, Cor. 1, Sec. III box
pushing, Sec. IV node-pair search) with the corrections of ``docs/ERRATA.md``: waiting is
allowed, and the locus is only used where both robots exist.  Units: metres, seconds, m/s.
"""

from meetpoint._kernels import load_compiled_kernel
from meetpoint.boxpush import box_push
from meetpoint.errors import (
    GeometryError,
    InvalidObstacleError,
    InvalidPointError,
    InvalidRegionError,
    InvalidSpeedError,
    InvalidTimeError,
    InvalidWorldError,
    PointBlockedError,
    UnreachableError,
)
from meetpoint.gather import Gathering, gather
from meetpoint.locus import meet_points, meet_window
from meetpoint.rendezvous import rendezvous
from meetpoint.search import load_compiled_search
from meetpoint.teampush import TeamPushPlan, team_push
from meetpoint.types import Meeting, Mover, PushPlan
from meetpoint.world import World

__all__ = [
    "Gathering",
    "GeometryError",
    "InvalidObstacleError",
    "InvalidPointError",
    "InvalidRegionError",
    "InvalidSpeedError",
    "InvalidTimeError",
    "InvalidWorldError",
    "Meeting",
    "Mover",
    "PointBlockedError",
    "PushPlan",
    "TeamPushPlan",
    "UnreachableError",
    "World",
    "box_push",
    "gather",
    "load_compiled_kernel",
    "load_compiled_search",
    "meet_points",
    "meet_window",
    "rendezvous",
    "team_push",
]
