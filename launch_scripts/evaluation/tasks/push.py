"""The offline searches' view of a ``push``: the box's bound and the work of moving it."""

from __future__ import annotations

import math

from agents.routes import Geometry
from launch_scripts.evaluation.tasks.hook import OfflineHook, Point, Start
from meetpoint import GeometryError
from protocol.tasks import WireTask
from protocol.tasks.push import PushTask

_EPS = 1e-9


class PushOffline(OfflineHook):
    kind = "push"

    def work(self, geo: Geometry, task: WireTask) -> tuple[float, Point | None, Point | None]:
        """Moving the box ``carry`` metres costs at least ``carry * min_k(k / speed_k)``
        robot-seconds (``k`` robots at once at the speed of that team size)."""
        assert isinstance(task, PushTask)
        try:
            carry = geo.distance(task.box, task.goal)
        except GeometryError:
            carry = 0.0
        per_metre = min(k / task.speed_for(k) for k in task.team_sizes())
        return carry * per_metre, task.box, task.goal

    def pair_lower_bound(self, geo: Geometry, task: WireTask, a: Start, b: Start) -> float:
        """The box cannot leave before its pusher reaches it, nor move faster than ``max(solo,
        joint)``; the helper cannot reach the goal faster than ``max(its speed, joint)``
        (triangle inequality).  Both push orders; the smaller bound."""
        assert isinstance(task, PushTask)
        if 2 not in task.team_sizes():
            return math.inf  # two robots cannot move this box
        carry = geo.distance(task.box, task.goal)
        bounds = []
        for pusher, helper in ((a, b), (b, a)):
            at_box = pusher.time + geo.distance(pusher.position, task.box) / pusher.speed
            to_box = geo.distance(helper.position, task.box)
            helper_done = helper.time + geo.distance(helper.position, task.goal) / max(
                helper.speed, task.joint_speed
            )
            bounds.append(
                max(
                    _push_bound(
                        at_box, helper.time, to_box, helper.speed, carry, task.solo_speed, task.joint_speed
                    ),
                    helper_done,
                )
            )
        return min(bounds)

    def fastest_object_speed(self, task: WireTask) -> float:
        assert isinstance(task, PushTask)
        return max(task.speed_for(k) for k in task.team_sizes())

    def greedy_target(self, task: WireTask) -> Point | None:
        assert isinstance(task, PushTask)
        return task.box


def _push_bound(
    at_box: float,
    helper_start: float,
    helper_to_box: float,
    helper_speed: float,
    carry: float,
    solo: float,
    joint: float,
) -> float:
    """Lower bound (s) on a pair push's finish.

    If the box travels ``x`` metres alone before the meeting: the box is there no earlier than
    ``at_box + x / solo``, the helper no earlier than ``helper_start + (helper_to_box - x) /
    helper_speed`` (triangle inequality), and ``carry - x`` metres remain at ``joint`` m/s.  The
    bound is the minimum over ``x`` in [0, carry] of that piecewise-linear function, reached at an
    end or where the two arrival lines cross.
    """

    def finish(x: float) -> float:
        box = at_box + (x / solo if x > 0.0 else 0.0)
        helper = helper_start + max(0.0, helper_to_box - x) / helper_speed
        return max(box, helper) + (carry - x) / joint

    if solo <= 0.0:
        return finish(0.0)
    candidates = [0.0, carry]
    cross = (helper_start + helper_to_box / helper_speed - at_box) / (1.0 / solo + 1.0 / helper_speed)
    if 0.0 < cross < carry:
        candidates.append(cross)
    return min(finish(x) for x in candidates) - _EPS
