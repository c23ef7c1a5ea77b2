"""zenoh samples turned into plain callbacks, so code outside ``runtime/`` never sees a zenoh type.

A subscriber callback becomes ``on_message(key, payload)``; a liveliness-subscriber callback
becomes ``on_token(key, up)`` (``up`` is True when the token appeared, False when it went away).
Both run on zenoh's threads: the callbacks given here must only enqueue.

:func:`in_link_order` keeps the order a link delivered frames in across subscribers: zenoh-python
runs each plain callback on a Python thread of its own, so two frames a sender put in turn on two
keys (a ``cancel`` to a robot's inbox, then a ``call_for_bids`` on the broadcast key) could be
enqueued the other way round, and the robot would price the call on the schedule it had before
the cancel, unlike the simulator, which delivers them as sent.
"""

from __future__ import annotations

from collections.abc import Callable

import zenoh


def message_callback(on_message: Callable[[str, bytes], None]) -> Callable[[zenoh.Sample], None]:
    """A zenoh sample handler calling ``on_message(key, payload bytes)``."""

    def handler(sample: zenoh.Sample) -> None:
        on_message(str(sample.key_expr), sample.payload.to_bytes())

    return handler


def in_link_order(callback: Callable[[zenoh.Sample], None]) -> Callable[[zenoh.Sample], None]:
    """``callback`` as a handler run on the zenoh thread that received the sample, so that the
    samples of every subscriber given one reach it in the order the link carried them (one
    sender's frames in the order it put them, whatever their keys).  The callback must be quick:
    that thread serves the link."""
    try:
        return zenoh.handlers.Callback(callback, indirect=False)
    except TypeError:  # a zenoh-python without the option: each callback keeps its own thread
        return callback


def token_callback(on_token: Callable[[str, bool], None]) -> Callable[[zenoh.Sample], None]:
    """A liveliness sample handler calling ``on_token(key, up)``."""

    def handler(sample: zenoh.Sample) -> None:
        on_token(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

    return handler
