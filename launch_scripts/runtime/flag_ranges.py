"""The accepted ranges of the live pieces' numeric flags, checked before anything starts.

A value outside them made a run that could never end or never work, with no word of why:

- ``--time-scale 1e-308``: the market clock never moved and the run's generous default timeout
  (market span / time scale) overflowed to infinity, so ``meetmarket run`` waited for ever;
  ``--time-scale`` beyond 1e6 makes one wall microsecond more than a market second, below the
  market's own resolution.
- ``--lease-ms 1``: zenoh closed every link between two keep-alives and each robot, seeing its link
  dropped after a pause longer than its lease, gave up its work as hung, over and over (a run that
  never started its market); above an hour a hung process is never noticed, and zenoh silently
  clamps leases beyond 2**64 ms.
- ``--timeout``, ``--wait-robots``, ``--clock-timeout`` of NaN (never true in a comparison: a wait
  for ever), negative (a wait that had already ended: ``run`` started the whole swarm and then
  failed "did not finish within -1 s") or infinite.

Each check returns the one-line reason naming the flag and the value, or ``None``.
"""

from __future__ import annotations

import math

MIN_TIME_SCALE = 1e-3
"""Slowest market clock (market s per wall s): a minute of market time takes 17 wall hours."""

MAX_TIME_SCALE = 1e6
"""Fastest market clock: one wall microsecond is one market second."""

MIN_LEASE_MS = 100
"""Shortest zenoh link lease (ms): keep-alives go out every quarter lease, and a loaded machine's
scheduling pauses of tens of ms must not outlast it."""

MAX_LEASE_MS = 3_600_000
"""Longest zenoh link lease (ms): an hour before a hung process is noticed."""

MAX_WAIT_SECONDS = 1e6
"""Longest wall-clock wait a flag may ask for (s): about 11.6 days."""


def time_scale_problem(flag: str, value: float) -> str | None:
    """Why ``value`` is not a usable ``--time-scale``, or ``None``."""
    if not (MIN_TIME_SCALE <= value <= MAX_TIME_SCALE):
        return (
            f"{flag} must be a positive number from {MIN_TIME_SCALE:g} to {MAX_TIME_SCALE:g} "
            f"(market seconds per wall second), got {value:g}"
        )
    return None


def lease_problem(flag: str, value: int) -> str | None:
    """Why ``value`` is not a usable zenoh lease in ms, or ``None``."""
    if not (MIN_LEASE_MS <= value <= MAX_LEASE_MS):
        return f"{flag} must be a positive number of ms from {MIN_LEASE_MS} to {MAX_LEASE_MS}, got {value}"
    return None


def seconds_problem(flag: str, value: float | None, *, zero: bool = False) -> str | None:
    """Why ``value`` is not a usable wall-clock wait (s; ``None`` is the flag's default), or ``None``.
    ``zero``: 0 is allowed (do not wait)."""
    if value is None:
        return None
    low_ok = value >= 0 if zero else value > 0
    if not (math.isfinite(value) and low_ok and value <= MAX_WAIT_SECONDS):
        least = "0 or a positive number" if zero else "a positive number"
        return f"{flag} must be {least} of seconds (at most {MAX_WAIT_SECONDS:g}), got {value:g}"
    return None
