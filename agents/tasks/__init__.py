"""The agents' hook of each built-in task kind (one module each), registered here (one line each).

See :mod:`agents.kinds` for what a hook does and ``docs/EXTENDING.md`` for adding a kind.
"""

from __future__ import annotations

from agents import kinds
from agents.tasks.gather import GatherPricing
from agents.tasks.push import PushPricing
from agents.tasks.rendezvous import RendezvousPricing
from agents.tasks.visit import VisitPricing

kinds.register(VisitPricing())
kinds.register(PushPricing())
kinds.register(RendezvousPricing())
kinds.register(GatherPricing())
