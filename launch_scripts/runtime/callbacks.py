"""zenoh samples turned into plain callbacks, so code outside ``runtime/`` never sees a zenoh type.

A subscriber callback becomes ``on_message(key, payload)``; a liveliness-subscriber callback
becomes ``on_token(key, up)`` (``up`` is True when the token appeared, False when it went away).
Both run on zenoh's threads: the callbacks given here must only enqueue.
"""

from __future__ import annotations

from collections.abc import Callable

import zenoh


def message_callback(on_message: Callable[[str, bytes], None]) -> Callable[[zenoh.Sample], None]:
    """A zenoh sample handler calling ``on_message(key, payload bytes)``."""

    def handler(sample: zenoh.Sample) -> None:
        on_message(str(sample.key_expr), sample.payload.to_bytes())

    return handler


def token_callback(on_token: Callable[[str, bool], None]) -> Callable[[zenoh.Sample], None]:
    """A liveliness sample handler calling ``on_token(key, up)``."""

    def handler(sample: zenoh.Sample) -> None:
        on_token(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

    return handler
