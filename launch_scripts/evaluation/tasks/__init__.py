"""The offline searches' hook of each built-in task kind (one module each), registered here.

See :mod:`launch_scripts.evaluation.tasks.hook` and ``docs/EXTENDING.md``.
"""

from __future__ import annotations

from launch_scripts.evaluation.tasks import gather, hook, push, rendezvous, visit

hook.register(visit.VisitOffline())
hook.register(push.PushOffline())
hook.register(rendezvous.RendezvousOffline())
hook.register(gather.GatherOffline())
