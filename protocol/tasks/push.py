"""The ``push`` task: a box goes to a goal, pushed by one robot or by two together."""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

from pydantic import Field, Strict, field_validator

from protocol.fields import ENTRY_MAX_SPEED, ENTRY_MIN_SPEED, Identifier, NonNegative, Point, Positive
from protocol.tasks.kind import Place, StrictPoint, StrictSpeed, TaskEntry, TaskKind, WireTask


class PushTask(WireTask):
    """A box at ``box`` must reach ``goal``.

    One robot pushes at ``solo_speed`` (0: the box needs two robots), two together at
    ``joint_speed`` (m/s); no robot moves faster than its own speed, so the speeds used are
    ``min(solo_speed, robot)`` and ``min(joint_speed, robot 1, robot 2)``.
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
    two together at ``joint_speed`` (m/s), each capped by the pushing robots' own speeds."""

    kind: Literal["push"]
    box: StrictPoint
    goal: StrictPoint
    solo_speed: Annotated[float, Strict(), Field(ge=0.0, le=ENTRY_MAX_SPEED, allow_inf_nan=False)]
    joint_speed: StrictSpeed

    @field_validator("solo_speed")
    @classmethod
    def _zero_or_a_speed(cls, value: float) -> float:
        if 0.0 < value < ENTRY_MIN_SPEED:
            raise ValueError(f"must be 0 (needs two robots) or at least {ENTRY_MIN_SPEED:g} m/s")
        return value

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
