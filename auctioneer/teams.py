"""The teams a task may have in this market, and the reason a task fails when the swarm cannot
field any of them: what the auctioneer checks bids' team sizes against and what it gives up
on once too few robots are alive (or team bids are off)."""

from __future__ import annotations

from protocol.tasks import WireTask


def team_sizes(task: WireTask, team_bids: bool) -> frozenset[int]:
    """How many robots may do ``task``: its kind says (``protocol/tasks``: a visit one, a
    rendezvous two, a push one or two, two only when ``solo_speed`` is 0); teams only with
    ``team_bids``."""
    sizes = task.team_sizes()
    return sizes if team_bids else frozenset(n for n in sizes if n == 1)


_NUMBERS = {2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight"}
"""Team sizes in words, for reasons read by people."""


def impossible_reason(task: WireTask, team_bids: bool, alive: int) -> str | None:
    """Why no team of the ``alive`` robots may do ``task`` (the reason it fails), or ``None``."""
    sizes = team_sizes(task, team_bids)
    if not sizes:
        need = min(task.team_sizes())
        return f"needs {_NUMBERS.get(need, need)} robots, but team bids are disabled"
    if min(sizes) > alive:
        need = min(sizes)
        return f"needs {need} robot{'s' if need > 1 else ''}, {alive} alive in the swarm"
    return None
