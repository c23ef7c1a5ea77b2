"""The cyclic garbage collector held off for one simulation run.

Why: a run builds large, long-lived caches (distance tables, insertion memos, the auctioneer's
book) and allocates many small objects, so the collector's full passes traverse more each time:
at 50 x 500 visit-only 12 full collections cost 1.2-1.6 CPU s of a 13-17 s run, at 10 x 40 mixed
0.3-0.5 s (docs/BENCHMARKS.md, "the serial share").  The run makes little cyclic garbage (under
a thousand objects at either size, freed by the next collection after the run), so nothing is
lost by collecting after it instead.  Reference counting frees everything else as usual.

That holds only while the machines hold no reference cycle: a robot that did (its progress
reports held a bound method of the robot) left all its state, 646,000 objects at 50 x 500, to
the first collection after the run, which took 0.8-0.9 CPU s inside ``simulate``
(tests/agents/test_robot_cycles.py keeps a robot free of cycles).
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def collector_paused() -> Iterator[None]:
    """Automatic garbage collection off inside the block, and back as it was after it (also
    when the block raises).  Nothing else changes: thresholds and counts stay."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()
