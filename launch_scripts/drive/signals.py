"""Stopping a driver process cleanly on SIGINT (Ctrl-C), SIGTERM or SIGHUP (its terminal closed)."""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType


@contextmanager
def stop_on_signals(stop: Callable[[], None]) -> Iterator[None]:
    """Call ``stop()`` on SIGINT/SIGTERM inside the block, then restore the previous handlers;
    on SIGHUP too, unless it is ignored (``nohup``: the process is meant to outlive its
    terminal).  A closed terminal's SIGHUP killed ``meetmarket run`` at once, before it stopped
    its children and removed the run's fresh keys.

    Only the main thread may set signal handlers: elsewhere the block runs without them.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        stop()

    signals = [signal.SIGINT, signal.SIGTERM]
    if signal.getsignal(signal.SIGHUP) is not signal.SIG_IGN:
        signals.append(signal.SIGHUP)
    previous = {sig: signal.signal(sig, handler) for sig in signals}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
