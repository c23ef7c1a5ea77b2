"""Task kinds: one module per kind, registered here (one line each).

Each module declares its wire model and its scenario entry (see :mod:`protocol.tasks.kind`);
the agents' pricing (``agents/tasks``) and the offline optimum (``launch_scripts/evaluation/
tasks``) register their own per-kind hooks on their own layers.  ``docs/EXTENDING.md`` says
how to add a kind.
"""

from __future__ import annotations

from protocol.tasks import gather, push, rendezvous, visit
from protocol.tasks.kind import Place, TaskEntry, TaskKind, WireTask
from protocol.tasks.registry import TaskKinds, UnknownTaskKind, rebuild_models

TASK_KINDS = TaskKinds()
"""Every task kind the market trades, by ``kind`` tag."""

TASK_KINDS.register(visit.KIND)
TASK_KINDS.register(push.KIND)
TASK_KINDS.register(rendezvous.KIND)
TASK_KINDS.register(gather.KIND)

__all__ = [
    "TASK_KINDS",
    "Place",
    "TaskEntry",
    "TaskKind",
    "TaskKinds",
    "UnknownTaskKind",
    "WireTask",
    "rebuild_models",
]
