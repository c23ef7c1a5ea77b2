"""The ``push`` task: a box goes to a goal, pushed by one robot or by two together."""

from __future__ import annotations

from typing import ClassVar, Literal

from protocol.fields import Identifier, NonNegative, Point, Positive
from protocol.tasks.kind import (
    Place,
    StrictNonNegative,
    StrictPoint,
    StrictPositive,
    TaskEntry,
    TaskKind,
    WireTask,
)


class PushTask(WireTask):
    """A box at ``box`` must reach ``goal``.

    One robot pushes at ``solo_speed`` (0: the box needs two robots), two together at
    ``joint_speed`` (m/s).
    """

    ROLES: ClassVar[tuple[str, ...]] = ("solo-push", "pusher", "helper")
    MAX_TEAM_SIZE: ClassVar[int] = 2
    HAS_BOX_ROUTE: ClassVar[bool] = True

    kind: Literal["push"] = "push"
    id: Identifier
    box: Point
    goal: Point
    solo_speed: NonNegative
    joint_speed: Positive
    release_at: NonNegative = 0.0

    def team_sizes(self) -> frozenset[int]:
        """One or two robots; two only when ``solo_speed`` is 0."""
        return frozenset({1, 2}) if self.solo_speed > 0 else frozenset({2})


class PushSpec(TaskEntry):
    """A box at ``box`` must reach ``goal``; one robot pushes at ``solo_speed`` (0: needs two),
    two together at ``joint_speed`` (m/s)."""

    kind: Literal["push"]
    box: StrictPoint
    goal: StrictPoint
    solo_speed: StrictNonNegative
    joint_speed: StrictPositive

    def to_task(self) -> PushTask:
        return PushTask(
            id=self.id,
            box=self.box,
            goal=self.goal,
            solo_speed=self.solo_speed,
            joint_speed=self.joint_speed,
            release_at=self.release_at,
        )

    def places(self) -> tuple[Place, ...]:
        return (Place("box", "box", self.box), Place("goal", "goal", self.goal, reached_by="box"))


KIND = TaskKind("push", PushTask, PushSpec)
