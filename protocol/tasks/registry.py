"""The registry of task kinds, and the pydantic unions built from it.

The wire's task union (``CallForBids.tasks``) and the scenario file's ``[[tasks]]`` union are
not spelled out anywhere: they are the registered kinds, tagged by ``kind``.  Registering a kind
after the models were built (a plug-in, a test) rebuilds every model that holds such a union,
so a new kind travels on the wire and loads from a scenario file with no other edit.  The frames
of the built-in kinds do not change: a tagged union serializes each task by its own model.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any, cast, get_args

from pydantic import BaseModel, GetCoreSchemaHandler
from pydantic_core import core_schema

from protocol.tasks.kind import TaskEntry, TaskKind, WireTask


class UnknownTaskKind(KeyError):
    """No task kind of that name is registered."""

    def __str__(self) -> str:
        return str(self.args[0])


class TaskKinds:
    """Task kinds by name, in registration order (the order error messages list them in)."""

    def __init__(self) -> None:
        self._kinds: dict[str, TaskKind] = {}
        self._rebuilds: list[Callable[[], None]] = []

    def register(self, kind: TaskKind) -> TaskKind:
        """Add ``kind``; a name may be registered once.  Rebuilds the models that hold a task
        union (see :meth:`on_change`)."""
        if kind.name in self._kinds:
            raise ValueError(f"task kind {kind.name!r} is already registered")
        for model in (kind.wire, kind.entry):
            tag = model.model_fields.get("kind")
            if tag is None or get_args(tag.annotation) != (kind.name,):
                raise ValueError(f"{model.__name__}.kind must be Literal[{kind.name!r}] = {kind.name!r}")
        self._kinds[kind.name] = kind
        for rebuild in self._rebuilds:
            rebuild()
        return kind

    def unregister(self, name: str) -> None:
        """Remove a kind (tests that register a toy kind clean up with this)."""
        del self._kinds[name]
        for rebuild in self._rebuilds:
            rebuild()

    def on_change(self, rebuild: Callable[[], None]) -> None:
        """Call ``rebuild`` whenever the set of kinds changes (models holding a union)."""
        self._rebuilds.append(rebuild)

    def get(self, name: str) -> TaskKind:
        try:
            return self._kinds[name]
        except KeyError:
            known = ", ".join(repr(k) for k in self._kinds)
            raise UnknownTaskKind(f"unknown task kind {name!r} (known: {known})") from None

    def __contains__(self, name: object) -> bool:
        return name in self._kinds

    def __iter__(self) -> Iterator[TaskKind]:
        return iter(tuple(self._kinds.values()))

    def names(self) -> tuple[str, ...]:
        return tuple(self._kinds)

    def max_team_size(self) -> int:
        """The largest team any registered kind declares (bounds ``PlanSummary.robots``)."""
        return max((max(k.wire.MAX_TEAM_SIZE, 1) for k in self._kinds.values()), default=1)

    def wire_union(self) -> _KindUnion:
        """An annotation marker: ``Annotated[WireTask, kinds.wire_union()]``."""
        return _KindUnion(self, "wire")

    def entry_union(self) -> _KindUnion:
        """An annotation marker: ``Annotated[TaskEntry, kinds.entry_union()]``."""
        return _KindUnion(self, "entry")

    def team_bound(self) -> _TeamBound:
        """An annotation marker for a tuple of robot ids at most :meth:`max_team_size` long."""
        return _TeamBound(self)


class _KindUnion:
    """The tagged union (discriminator ``kind``) of the registered kinds' wire or entry models."""

    def __init__(self, kinds: TaskKinds, side: str) -> None:
        self.kinds = kinds
        self.side = side

    def __get_pydantic_core_schema__(
        self, source: Any, handler: GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        choices: dict[str, type[WireTask] | type[TaskEntry]] = {
            k.name: (k.wire if self.side == "wire" else k.entry) for k in self.kinds
        }
        return core_schema.tagged_union_schema(
            {name: handler.generate_schema(model) for name, model in choices.items()},
            discriminator="kind",
        )


class _TeamBound:
    """``max_length`` of a robot-id tuple: the largest team size of the registered kinds."""

    def __init__(self, kinds: TaskKinds) -> None:
        self.kinds = kinds

    def __get_pydantic_core_schema__(
        self, source: Any, handler: GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        schema: dict[str, Any] = dict(handler(source))
        schema["max_length"] = self.kinds.max_team_size()
        return cast(core_schema.CoreSchema, schema)


def rebuild_models(*models: type[BaseModel]) -> Callable[[], None]:
    """A rebuild callback for :meth:`TaskKinds.on_change`: rebuild ``models`` in order."""

    def rebuild() -> None:
        for model in models:
            model.model_rebuild(force=True)

    return rebuild
