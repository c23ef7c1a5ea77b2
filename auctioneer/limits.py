"""What the auctioneer takes as plausible in a robot's numbers: prices, plan times, reported
times and coordinates.  Numbers beyond these are well-formed on the wire but refused."""

from __future__ import annotations

import math
from collections.abc import Iterable

from auctioneer.results import TOLERANCE
from protocol.fields import ENTRY_MAX_COORDINATE
from protocol.messages import TaskProgress, TradeQuote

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


def quote_out_of_range(msg: TradeQuote) -> str | None:
    """What of ``msg`` no honest quote holds, or ``None``: a value, floor or leg time beyond
    :data:`MAX_PLAN_SECONDS` (a bid's limit), or an insert or swap leg that finishes before it
    starts (a bid's ``inconsistent_plan``).  Every entry is checked, the swaps too: a trade
    awards the buyer its insert or swap leg as quoted, so an unchecked one put a plan ending at
    1e300 s into an award."""
    if max(msg.value, msg.floor or 0.0) > MAX_PLAN_SECONDS:
        return f"value {msg.value:g} s / floor {msg.floor} s"
    for label, prices in (("release", msg.release), ("insert", msg.insert), ("swap", msg.swap)):
        for price in prices:
            if max(price.value, price.start_time, price.finish_time) > MAX_PLAN_SECONDS:
                return f"{label} value {price.value:g} s, leg {price.start_time:g}..{price.finish_time:g} s"
            if label != "release" and price.finish_time < price.start_time:
                return f"{label} leg ends at {price.finish_time:g} s, before its start {price.start_time:g} s"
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


REPORT_CLOCK_SLACK = 1.0
"""Market seconds a report's times may lie beyond the auctioneer's clock, or before the award
it reports on, where every process reads one clock (the simulator: no skew at all; this is float
noise with a wide margin).  A live market widens it (:func:`live_report_slack`)."""

REPORT_WALL_SLACK = 60.0
"""Wall seconds of clock disagreement a live report may carry on top of the clock holds: wall
skew between machines (``--free-clock``), a clock frame that arrived late, trips through the hub."""


def live_report_slack(time_scale: float, longest_hold: float) -> float:
    """Market seconds an honest live robot's clock may run ahead of (or behind) the auctioneer's.

    Robots follow the auctioneer's clock frames; the worst honest case is a robot that missed
    a hold (its frame and the call lost in a hub outage) and ran on while the auctioneer's clock
    stood still, for at most ``longest_hold`` wall s (the clock hold's total limit: 12 x 5 s by
    default), plus :data:`REPORT_WALL_SLACK`; market time is wall time x ``time_scale``.
    Reports sent again after an outage or a restart carry their original (past) times."""
    return max(REPORT_CLOCK_SLACK, (longest_hold + REPORT_WALL_SLACK) * time_scale)


def report_in_future(msg: TaskProgress, now: float, slack: float) -> str | None:
    """What of ``msg`` lies beyond ``now + slack`` (s): its time or a route waypoint's, or
    ``None``.  The auctioneer owns the market clock, so nobody honest reports the future; a
    report sent again after an outage or a restart keeps its original, past times."""
    latest = now + slack
    if msg.time > latest:
        return f"time {msg.time:g} s, the market is at {now:g} s"
    for label, route in (("route", msg.route), ("box_route", msg.box_route)):
        for t, _, _ in route:
            if t > latest:
                return f"{label} waypoint at {t:g} s, the market is at {now:g} s"
    return None


def report_before_award(msg: TaskProgress, earliest: float, slack: float) -> str | None:
    """What of holder ``msg``'s ``started`` or ``done`` report lies before ``earliest - slack``,
    or ``None``: ``earliest`` is its award's time (s), and nobody starts or finishes work before
    it was given (a robot commits an award no earlier than it hears of it).  Only the report's
    own time is held to this: a route starts where the robot was when it set off, and a
    ``failed`` report is a withdrawal whatever its time."""
    if msg.status != "failed" and msg.time < earliest - slack:
        return f"time {msg.time:g} s, awarded at {earliest:g} s"
    return None
