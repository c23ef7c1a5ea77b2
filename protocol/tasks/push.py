"""The ``push`` task: a box goes to a goal, pushed by one robot, two, or a larger team.

The box's speed depends on how many robots push it: ``solo_speed`` for one, ``joint_speed`` for
two, ``team_speeds[k - 3]`` for a team of ``k >= 3``; a speed of 0 means that team cannot move
it.  A scenario file gives either ``solo_speed`` and ``joint_speed`` or one ``speeds`` table,
e.g. ``speeds = {1 = 0.0, 2 = 0.0, 3 = 0.9}`` (a box only three robots can move).
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

from pydantic import (
    ConfigDict,
    Field,
    SerializerFunctionWrapHandler,
    Strict,
    field_validator,
    model_serializer,
    model_validator,
)

from protocol.fields import ENTRY_MAX_SPEED, ENTRY_MIN_SPEED, Identifier, NonNegative, Point
from protocol.tasks.kind import Place, StrictPoint, StrictSpeed, TaskEntry, TaskKind, WireTask

_EntrySpeed = Annotated[float, Strict(), Field(ge=0.0, le=ENTRY_MAX_SPEED, allow_inf_nan=False)]
"""A scenario's push speed (m/s): 0 (that team cannot move the box) or a speed in range."""

MAX_PUSH_TEAM = 8
"""The largest team a push may name (its ``speeds`` table has at most this many sizes)."""


class PushTask(WireTask):
    """A box at ``box`` must reach ``goal``.

    One robot pushes at ``solo_speed``, two together at ``joint_speed``, ``k >= 3`` at
    ``team_speeds[k - 3]`` (m/s; 0: a team of that size cannot move it).  ``team_speeds`` is left
    out of the frame when empty, so a one-or-two-robot push travels as it always did.  No robot
    moves faster than its own speed, so a team pushes at ``min(its size's speed, every member)``.
    """

    ROLES: ClassVar[tuple[str, ...]] = ("solo-push", "pusher", "helper", "team-push")
    MAX_TEAM_SIZE: ClassVar[int] = MAX_PUSH_TEAM
    HAS_BOX_ROUTE: ClassVar[bool] = True

    kind: Literal["push"] = "push"
    id: Identifier
    box: Point
    goal: Point
    solo_speed: NonNegative
    joint_speed: NonNegative
    team_speeds: tuple[NonNegative, ...] = Field(default=(), max_length=MAX_PUSH_TEAM - 2)
    release_at: NonNegative = 0.0

    # _some_team_moves_it, for a JSON Schema validator: some speed is positive.
    model_config = ConfigDict(
        json_schema_extra={
            "anyOf": [
                {"properties": {"solo_speed": {"exclusiveMinimum": 0}}},
                {"properties": {"joint_speed": {"exclusiveMinimum": 0}}},
                {
                    "properties": {"team_speeds": {"contains": {"exclusiveMinimum": 0}}},
                    "required": ["team_speeds"],
                },
            ]
        }
    )

    @model_validator(mode="after")
    def _some_team_moves_it(self) -> PushTask:
        if max(self.solo_speed, self.joint_speed, *self.team_speeds) <= 0.0:
            raise ValueError("no team size moves the box: every push speed is 0")
        return self

    @model_serializer(mode="wrap")
    def _without_empty_team_speeds(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        data: dict[str, Any] = handler(self)
        if not self.team_speeds:
            data.pop("team_speeds", None)
        return data

    def speed_for(self, size: int) -> float:
        """The box's speed (m/s) pushed by ``size`` robots (0: they cannot move it)."""
        if size == 1:
            return self.solo_speed
        if size == 2:
            return self.joint_speed
        if 3 <= size < len(self.team_speeds) + 3:
            return self.team_speeds[size - 3]
        return 0.0

    def team_sizes(self) -> frozenset[int]:
        """Every team size whose speed is positive (a pair also when one robot cannot move it
        but two can)."""
        return frozenset(k for k in range(1, len(self.team_speeds) + 3) if self.speed_for(k) > 0.0)


class PushSpec(TaskEntry):
    """A box at ``box`` must reach ``goal``: either ``solo_speed`` (0: needs a team) and
    ``joint_speed`` (two robots), or ``speeds``, a table from team size (``"1"`` .. ``"8"``) to
    the box's speed (m/s); sizes left out cannot move it.  Each speed is capped by the pushing
    robots' own speeds."""

    kind: Literal["push"]
    box: StrictPoint
    goal: StrictPoint
    solo_speed: _EntrySpeed | None = None
    joint_speed: StrictSpeed | None = None
    speeds: dict[str, _EntrySpeed] | None = None

    @field_validator("solo_speed")
    @classmethod
    def _zero_or_a_speed(cls, value: float | None) -> float | None:
        if value is not None and 0.0 < value < ENTRY_MIN_SPEED:
            raise ValueError(f"must be 0 (needs a team) or at least {ENTRY_MIN_SPEED:g} m/s")
        return value

    @field_validator("speeds")
    @classmethod
    def _zero_or_speeds(cls, value: dict[str, float] | None) -> dict[str, float] | None:
        for size, speed in (value or {}).items():
            if 0.0 < speed < ENTRY_MIN_SPEED:
                raise ValueError(f"team size {size}: must be 0 or at least {ENTRY_MIN_SPEED:g} m/s")
        return value

    @model_validator(mode="after")
    def _one_way_of_giving_speeds(self) -> PushSpec:
        if self.speeds is None:
            if self.solo_speed is None or self.joint_speed is None:
                raise ValueError("give solo_speed and joint_speed, or a speeds table")
            if self.joint_speed <= 0.0:
                raise ValueError(f"joint_speed must be > 0 m/s, got {self.joint_speed}")
            return self
        if self.solo_speed is not None or self.joint_speed is not None:
            raise ValueError("give either a speeds table or solo_speed/joint_speed, not both")
        for key in self.speeds:
            if not (key.isdigit() and 1 <= int(key) <= MAX_PUSH_TEAM):
                raise ValueError(f"speeds: team size {key!r} must be an integer 1..{MAX_PUSH_TEAM}")
        if max(self.speeds.values(), default=0.0) <= 0.0:
            raise ValueError("speeds: no team size moves the box (every speed is 0)")
        return self

    def speed_table(self) -> dict[int, float]:
        """Team size -> the box's speed (m/s), sizes 1 .. the largest given."""
        if self.speeds is None:
            assert self.solo_speed is not None and self.joint_speed is not None  # validated
            return {1: self.solo_speed, 2: self.joint_speed}
        given = {int(k): v for k, v in self.speeds.items()}
        return {k: given.get(k, 0.0) for k in range(1, max(max(given), 2) + 1)}

    def to_task(self) -> PushTask:
        table = self.speed_table()
        largest = max(table)
        while largest > 2 and table[largest] <= 0.0:
            largest -= 1  # trailing sizes that cannot move it say nothing
        return PushTask(
            id=self.id,
            box=self.box,
            goal=self.goal,
            solo_speed=table[1],
            joint_speed=table[2],
            team_speeds=tuple(table[k] for k in range(3, largest + 1)),
            release_at=self.release_at,
        )

    def places(self) -> tuple[Place, ...]:
        return (Place("box", "box", self.box), Place("goal", "goal", self.goal, reached_by="box"))


KIND = TaskKind("push", PushTask, PushSpec)
