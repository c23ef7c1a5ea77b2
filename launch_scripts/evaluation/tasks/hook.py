"""The offline optimum's side of each task kind: bounds and targets its searches need.

The exhaustive optimum and the greedy baseline (``evaluation/offline.py``) time every task with
the robots' own pricing (``agents/kinds``); what they add per kind is here: a lower bound on a
pair's finish (to prune before the solver runs), the work no plan can avoid (the makespan
bound), the fastest the task moves anything (the bounds need no push faster than a robot), and
where the greedy baseline sends the nearest robot.  A kind with no hook is refused by
:class:`~launch_scripts.evaluation.offline.TaskTimer` with one line naming it.

Units: metres, seconds, metres per second.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from agents.routes import Geometry
from protocol.tasks import WireTask

Point = tuple[float, float]


@dataclass(frozen=True, slots=True)
class Start:
    """A robot of a candidate pair: free at ``position`` (m) from ``time`` (s), ``speed`` m/s."""

    time: float
    position: Point
    speed: float


class OfflineHook:
    """What the offline searches know about one task kind (``kind``: its wire tag)."""

    kind: ClassVar[str] = ""

    def work(self, geo: Geometry, task: WireTask) -> tuple[float, Point | None, Point | None]:
        """Robot-seconds the task itself takes (beyond getting there), where a robot must start
        it and where the work ends (``None``: anywhere)."""
        return 0.0, None, None

    def pair_lower_bound(self, geo: Geometry, task: WireTask, a: Start, b: Start) -> float:
        """A lower bound (s) on the finish of ``a`` and ``b`` doing ``task`` together (``inf``:
        no pair plan).  May raise ``meetpoint.GeometryError``."""
        return math.inf

    def fastest_object_speed(self, task: WireTask) -> float:
        """The fastest (m/s) the task moves something other than a robot (0: nothing)."""
        return 0.0

    def greedy_target(self, task: WireTask) -> Point | None:
        """Where the greedy baseline sends the nearest robot(s); ``None``: pick the pair nearest
        each other."""
        return None


_HOOKS: dict[str, OfflineHook] = {}


def register(hook: OfflineHook) -> OfflineHook:
    """Add the offline hook of one kind (once per kind)."""
    if not hook.kind or hook.kind in _HOOKS:
        raise ValueError(f"offline hook for task kind {hook.kind!r}: empty or already registered")
    _HOOKS[hook.kind] = hook
    return hook


def unregister(kind: str) -> None:
    """Remove a kind's hook (tests that register a toy kind clean up with this)."""
    del _HOOKS[kind]


def hook_for(kind: str) -> OfflineHook | None:
    """The offline hook of ``kind``, ``None`` if it has none."""
    return _HOOKS.get(kind)
