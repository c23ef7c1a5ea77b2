"""Whether the process that started this one is still alive: pieces started by ``meetmarket run``
(``--parent-pid``) leave when it dies instead of outliving it.

Its own module so that the hub, which needs nothing else of the live driver, does not import it
(about 0.07 CPU s of imports in every hub process).
"""

from __future__ import annotations

import os
from collections.abc import Callable


def parent_watch(parent_pid: int | None) -> Callable[[], bool]:
    """``alive()`` that turns false once ``parent_pid`` is no longer our parent (it died)."""
    if parent_pid is None:
        return lambda: True
    return lambda: os.getppid() == parent_pid
