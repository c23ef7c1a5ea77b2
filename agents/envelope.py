"""The envelope of a robot's messages: its swarm, its id, and a fresh message id for each.

Its own object, not a bound method of the robot, so the robot's parts that send messages
(:mod:`agents.progress`) can hold it without a reference back to the robot: a robot then holds
no reference cycle, and all its state (schedule memos, price books, remembered auctions) is freed
as soon as the robot is dropped, instead of waiting for the cyclic garbage collector, whose pass
over hundreds of thousands of memo entries costs a large instance's run close to a second.
"""

from __future__ import annotations

from typing import Any


class Envelopes:
    """The envelope fields of ``sender``'s messages in ``swarm``: each call numbers one more
    message (``msg_id`` is :attr:`prefix` then the count)."""

    __slots__ = ("prefix", "sender", "seq", "swarm")

    def __init__(self, swarm: str, sender: str) -> None:
        self.swarm = swarm
        self.sender = sender
        self.prefix = "m"
        """What goes before the sequence number in the message ids (a live driver sets an
        incarnation here, see :mod:`protocol.authority`)."""
        self.seq = 0
        """Messages numbered so far."""

    def __call__(self) -> dict[str, Any]:
        self.seq += 1
        return {"swarm": self.swarm, "sender": self.sender, "msg_id": f"{self.prefix}{self.seq}"}
