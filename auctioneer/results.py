"""The results JSON (docs/CONTRACTS.md "Results JSON"): one model for every producer and reader.

The auctioneer reports a :class:`MarketResults` (:meth:`Auctioneer.results`); a driver adds the
scenario's name and seed, and a live run its ``live`` section, to make a :class:`Results` document
(:func:`results_document`); every reader parses a document with :func:`validate_results`, which
also checks that it agrees with itself (:func:`results_problems`).

Times are market seconds, positions metres; routes are timed waypoints ``(t, x, y)``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from auctioneer.config import Clearing
from auctioneer.lifecycle import TaskState
from protocol.messages import Objective

Finite = Annotated[float, Field(allow_inf_nan=False)]
TimedPoint = tuple[Finite, Finite, Finite]
"""A waypoint ``(t, x, y)``: market seconds, metres, metres."""

TOLERANCE = 1e-6
"""Seconds: how far ``makespan``/``total_time`` may differ from the task times they summarise."""

ReauctionCause = Literal[
    "ack_timeout",
    "refused",
    "reported_failed",
    "robot_lost",
    "swap_broken",
    "released_late",
    "lost_in_restart",
]
"""Why a task went back to auction; ``swap_broken`` and ``released_late`` only in trade rounds
(half a swap fell through; a release acknowledged after the ack timeout); ``lost_in_restart``
after the auctioneer restarted from its ledger (the robot's ``SyncReport`` did not hold a task
awarded to it: the award never reached it, or its refusal was lost)."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class TaskResult(_Model):
    """How one task ended (or stands, if the run stopped first); ``reason`` says why it failed or
    was cancelled."""

    id: str
    kind: str
    status: TaskState
    team: list[str]
    start_time: Finite | None
    finish_time: Finite | None
    meet_point: tuple[Finite, Finite] | None
    reason: str = ""


class RobotResult(_Model):
    """A robot's route: its start, then the routes of its reports in time order; ``lost_at`` (s):
    when its liveliness went away, if it did."""

    id: str
    route: list[TimedPoint]
    lost_at: Finite | None = None


class Reauction(_Model):
    """A task that went back to auction: when, why, and which robots it had."""

    task: str
    time: Finite
    cause: ReauctionCause
    robots: list[str]
    detail: str


class Trade(_Model):
    """A task moved between robots by a trade round: from its holder to its buyer, at ``time``
    (market seconds), in trade round ``trade``; a team task moved by a re-auction names both
    teams, their ids joined by ``+`` (``"r1+r2"``; ids never contain ``+``)."""

    task: str
    from_: str = Field(alias="from")
    to: str
    trade: str
    time: Finite


class MarketResults(_Model):
    """What the auctioneer reports: objective values (``makespan``, the latest finish of a done
    task; ``total_time``, the sum of the done tasks' finish times), tasks, robots, box routes and
    the market's own counters."""

    objective: Objective
    clearing: Clearing
    makespan: Finite
    total_time: Finite
    tasks: list[TaskResult]
    robots: list[RobotResult]
    box_routes: dict[str, list[TimedPoint]] = Field(default_factory=dict)
    rounds: int = Field(default=0, ge=0)
    trade_rounds: int = Field(default=0, ge=0)
    trades: list[Trade] = Field(default_factory=list)
    refusals: dict[str, int] = Field(default_factory=dict)
    reauctions: list[Reauction] = Field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The JSON document (plain dicts and lists, keys in the documented order)."""
        return self.model_dump(mode="json", by_alias=True)


class Results(MarketResults):
    """A results document: the market's results, the scenario's ``name`` and ``seed``, and for a
    live run its ``live`` section (docs/CONTRACTS.md "Drivers")."""

    scenario: str
    seed: int
    live: dict[str, Any] | None = None
    delivery: dict[str, Any] | None = None
    """With fault injection: the faults injected and receipted delivery's counters."""

    def to_json(self) -> dict[str, Any]:
        absent = {name for name in ("live", "delivery") if getattr(self, name) is None}
        return self.model_dump(mode="json", by_alias=True, exclude=absent or None)


class ResultsError(ValueError):
    """A results document does not have the shape of docs/CONTRACTS.md, or contradicts itself."""


def results_document(
    market: MarketResults | Mapping[str, Any],
    *,
    scenario: str,
    seed: int,
    live: Mapping[str, Any] | None = None,
    delivery: Mapping[str, Any] | None = None,
) -> Results:
    """The document a driver writes: ``market`` (the auctioneer's results) with the scenario's
    name and seed, the live section of a live run and, with fault injection, the delivery
    section."""
    fields = market.model_dump(by_alias=True) if isinstance(market, MarketResults) else dict(market)
    extra: dict[str, Any] = {"scenario": scenario, "seed": seed}
    if live is not None:
        extra["live"] = dict(live)
    if delivery is not None:
        extra["delivery"] = dict(delivery)
    return Results.model_validate({**fields, **extra})


def validate_results(results: Mapping[str, Any] | Results) -> Results:
    """``results`` as a :class:`Results`, or :class:`ResultsError` saying what is wrong.

    Beyond the shape: ids are unique, routes run forward in time, and ``makespan``/``total_time``
    agree with the done tasks' finish times.
    """
    try:
        model = results if isinstance(results, Results) else Results.model_validate(results)
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        where = ".".join(str(p) for p in first["loc"]) or "<document>"
        raise ResultsError(f"results: {where}: {first['msg']}") from None
    problems = results_problems(model)
    if problems:
        raise ResultsError("results: " + "; ".join(problems))
    return model


def results_problems(model: MarketResults) -> list[str]:
    """Ways ``model`` contradicts itself (empty when consistent)."""
    problems: list[str] = []
    task_ids = [t.id for t in model.tasks]
    robot_ids = [r.id for r in model.robots]
    for label, ids in (("task", task_ids), ("robot", robot_ids)):
        dupes = sorted({i for i in ids if ids.count(i) > 1})
        if dupes:
            problems.append(f"duplicate {label} ids {dupes}")
    done = [t for t in model.tasks if t.status is TaskState.DONE]
    for t in done:
        if t.finish_time is None:
            problems.append(f"task {t.id!r} is done but has no finish_time")
        elif t.start_time is not None and t.start_time > t.finish_time + TOLERANCE:
            problems.append(f"task {t.id!r} finishes ({t.finish_time}) before it starts")
    finishes = [t.finish_time for t in done if t.finish_time is not None]
    makespan = max(finishes, default=0.0)
    total = math.fsum(finishes)
    if abs(model.makespan - makespan) > TOLERANCE:
        problems.append(f"makespan {model.makespan} != latest done finish time {makespan}")
    if abs(model.total_time - total) > TOLERANCE * max(1, len(finishes)):
        problems.append(f"total_time {model.total_time} != sum of done finish times {total}")
    routes = [(f"robot {r.id!r}", r.route) for r in model.robots]
    routes += [(f"box {k!r}", v) for k, v in model.box_routes.items()]
    for label, route in routes:
        for (t0, _, _), (t1, _, _) in itertools.pairwise(route):
            if t1 < t0 - TOLERANCE:
                problems.append(f"{label} route goes back in time ({t0} -> {t1})")
                break
    return problems
