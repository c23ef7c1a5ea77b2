"""Run one benchmark subject in a spawned child process under a wall-clock budget.

Each subject runs in its own process so that a slow baseline is cut off (and noted in the table)
instead of hanging the benchmark, and so that one library's imports and caches cannot speed up or
slow down another's.  The child sends tuples ``(tag, *values)`` over a pipe; the parent hands each
to ``on_message`` until the child sends a tag the handler does not know, ``("error", text)``, dies,
or runs out of budget.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from collections.abc import Callable
from typing import Any


def stream_child(
    target: Callable[..., None],
    args: tuple[Any, ...],
    budget_s: float,
    on_message: Callable[[tuple[Any, ...]], bool],
    over_budget: Callable[[], str],
) -> str | None:
    """Run ``target(*args, conn)`` in a spawned child; returns a note, or ``None`` if it finished.

    ``on_message`` returns False to stop (the child's "done" message); ``over_budget`` words the
    note when the budget runs out.
    """
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=target, args=(*args, child), daemon=True)
    proc.start()
    child.close()
    deadline = time.monotonic() + budget_s
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or not parent.poll(left):
                return over_budget()
            try:
                msg = parent.recv()
            except EOFError:
                return f"child exited with code {proc.exitcode}"
            if msg[0] == "error":
                return str(msg[1])
            if not on_message(msg):
                return None
    finally:
        if proc.is_alive():
            proc.terminate()
        proc.join(5)
        if proc.is_alive():
            proc.kill()
            proc.join()
        parent.close()
