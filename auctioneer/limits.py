"""What the auctioneer takes as plausible in a robot's numbers: prices, plan times, reported
times and coordinates.  Numbers beyond these are well-formed on the wire but refused."""

from __future__ import annotations

import math
from collections.abc import Iterable

from auctioneer.results import TOLERANCE
from protocol.fields import ENTRY_MAX_COORDINATE
from protocol.messages import TaskProgress

MAX_PLAN_SECONDS = 1e9
"""Prices and plan times beyond this (about 31 years) are refused: nobody means them, and
they would only upset the MILP's numerics."""


MAX_REPORT_COORDINATE = 2 * ENTRY_MAX_COORDINATE
"""Metres: a reported waypoint or meeting point farther out than this lies outside every world a
scenario may have (coordinates within +-1e6 m), with a factor 2 for float noise at its edge."""


def report_out_of_range(msg: TaskProgress) -> str | None:
    """What of ``msg`` no honest report holds, or ``None``: a time beyond
    :data:`MAX_PLAN_SECONDS`, a coordinate beyond :data:`MAX_REPORT_COORDINATE`.  Finite but huge
    numbers are well-formed on the wire, and two finish times near the largest double add up to
    infinity in ``total_time``, which no results document may hold."""
    if msg.time > MAX_PLAN_SECONDS:
        return f"time {msg.time:g} s"
    for label, route in (("route", msg.route), ("box_route", msg.box_route)):
        for t, x, y in route:
            if t > MAX_PLAN_SECONDS or max(abs(x), abs(y)) > MAX_REPORT_COORDINATE:
                return f"{label} waypoint ({t:g}, {x:g}, {y:g})"
    if msg.meet_point is not None and max(map(abs, msg.meet_point)) > MAX_REPORT_COORDINATE:
        return f"meet_point {msg.meet_point}"
    return None


def first_step_back(route: Iterable[tuple[float, float, float]]) -> tuple[float, float] | None:
    """The first two consecutive times (s) of timed waypoints ``route`` that go back in time by
    more than the results' tolerance, or ``None`` when they run forward."""
    last = -math.inf
    for t, _, _ in route:
        if t < last - TOLERANCE:
            return (last, t)
        last = t
    return None
