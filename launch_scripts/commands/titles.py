"""Process titles, so ``ps`` tells the pieces of a swarm apart.

Robots forked from one robot host would otherwise all show the host's command line.  Titles are
``meetmarket agent r5 (swarm depot)``, ``meetmarket auctioneer (swarm depot)``,
``meetmarket robot-host (swarm depot)`` and ``meetmarket hub``; they replace the command line in
``ps``, ``top`` and ``/proc/<pid>/cmdline`` (the ``setproctitle`` package).
"""

from __future__ import annotations


def process_title(role: str, robot: str | None = None, swarm: str | None = None) -> str:
    """The title of a ``role`` process (``agent``, ``auctioneer``, ``robot-host``, ``hub``)."""
    parts = ["meetmarket", role]
    if robot is not None:
        parts.append(robot)
    if swarm is not None:
        parts.append(f"(swarm {swarm})")
    return " ".join(parts)


def set_process_title(role: str, robot: str | None = None, swarm: str | None = None) -> str:
    """Set this process's title (see :func:`process_title`) and return it."""
    import setproctitle

    title = process_title(role, robot, swarm)
    setproctitle.setproctitle(title)
    return title
