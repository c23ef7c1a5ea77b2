"""Every zenoh key expression of a swarm, one function each (no key string is written twice).

Layout under ``meetmarket/<swarm>/``::

    auctioneer/inbox                  robots -> auctioneer (state, team replies, acks, progress)
    auction/<auction_id>/bid/<robot>  bids, one key per bidder so no reply is ever consolidated
    robot/<robot>/inbox               auctioneer or a partner -> one robot
    robot/<robot>/alive               the robot's liveliness token
    broadcast                         auctioneer -> every robot (calls for bids)

Ids are checked before they become part of a key: a ``/`` would add a chunk and ``*``, ``$``,
``?``, ``#`` are wildcard or reserved characters in zenoh key expressions.  Valid ids are exactly
the wire's ``Identifier`` (letters, digits, ``_``, ``.``, ``-``; at most 64 characters).
"""

from __future__ import annotations

import re

from protocol.actions import BROADCAST, Send
from protocol.codec import LocalProtocolError, RemoteProtocolError
from protocol.messages import AUCTIONEER_ID, Bid

ROOT = "meetmarket"
_ID = re.compile(r"[A-Za-z0-9_.\-]{1,64}")
_RESERVED = "/*$?#"


class InvalidIdentifierError(LocalProtocolError):
    """An id we were about to put into a key expression is not a valid identifier."""

    def __init__(self, what: str, value: str) -> None:
        bad = sorted({c for c in value if c in _RESERVED})
        if not value:
            why = "is empty"
        elif bad:
            why = "contains " + ", ".join(repr(c) for c in bad) + ", reserved in key expressions"
        elif len(value) > 64:
            why = f"is {len(value)} characters long (at most 64)"
        else:
            why = "may only contain letters, digits, '_', '.' and '-'"
        super().__init__("invalid_identifier", f"{what} id {value!r} {why}")


def check_id(what: str, value: str) -> str:
    """``value`` if it is a valid id, else :class:`InvalidIdentifierError` naming ``what``."""
    if not isinstance(value, str) or not _ID.fullmatch(value):
        raise InvalidIdentifierError(what, str(value))
    return value


def swarm_prefix(swarm: str) -> str:
    """``meetmarket/<swarm>``: every key of one swarm starts here."""
    return f"{ROOT}/{check_id('swarm', swarm)}"


def auctioneer_inbox_key(swarm: str) -> str:
    """``meetmarket/<swarm>/auctioneer/inbox``: everything robots send the auctioneer but bids."""
    return f"{swarm_prefix(swarm)}/auctioneer/inbox"


def bid_key(swarm: str, auction_id: str, robot: str) -> str:
    """``meetmarket/<swarm>/auction/<auction_id>/bid/<robot>``: ``robot``'s bids in one auction."""
    return f"{swarm_prefix(swarm)}/auction/{check_id('auction', auction_id)}/bid/{check_id('robot', robot)}"


def bid_pattern(swarm: str) -> str:
    """``meetmarket/<swarm>/auction/*/bid/*``: every bid of every auction of the swarm."""
    return f"{swarm_prefix(swarm)}/auction/*/bid/*"


def robot_inbox_key(swarm: str, robot: str) -> str:
    """``meetmarket/<swarm>/robot/<robot>/inbox``: messages for one robot."""
    return f"{swarm_prefix(swarm)}/robot/{check_id('robot', robot)}/inbox"


def robot_alive_key(swarm: str, robot: str) -> str:
    """``meetmarket/<swarm>/robot/<robot>/alive``: the robot's liveliness token."""
    return f"{swarm_prefix(swarm)}/robot/{check_id('robot', robot)}/alive"


def alive_pattern(swarm: str) -> str:
    """``meetmarket/<swarm>/robot/*/alive``: every robot's liveliness token (watch this)."""
    return f"{swarm_prefix(swarm)}/robot/*/alive"


def broadcast_key(swarm: str) -> str:
    """``meetmarket/<swarm>/broadcast``: auctioneer to every robot."""
    return f"{swarm_prefix(swarm)}/broadcast"


def robot_from_alive_key(swarm: str, key: str) -> str:
    """The robot id in a liveliness key of ``swarm``.

    Raises :class:`RemoteProtocolError` when ``key`` is not such a key (it came off the network).
    """
    head = f"{swarm_prefix(swarm)}/robot/"
    tail = "/alive"
    key = str(key)
    robot = key[len(head) : -len(tail)] if key.startswith(head) and key.endswith(tail) else ""
    if not _ID.fullmatch(robot):
        raise RemoteProtocolError("foreign_key", f"{key!r} is not a liveliness key of swarm {swarm!r}")
    return robot


def key_for_send(swarm: str, send: Send) -> str:
    """The key a :class:`~protocol.actions.Send` is put on.

    A bid goes on its bidder's bid key of its auction; anything else for the auctioneer on its
    inbox; ``BROADCAST`` on the broadcast key; anything for a robot on that robot's inbox.
    """
    if send.to == BROADCAST:
        return broadcast_key(swarm)
    if send.to == AUCTIONEER_ID:
        if isinstance(send.message, Bid):
            return bid_key(swarm, send.message.auction_id, send.message.sender)
        return auctioneer_inbox_key(swarm)
    return robot_inbox_key(swarm, send.to)


def auctioneer_subscriptions(swarm: str) -> tuple[str, ...]:
    """Key expressions the auctioneer subscribes to (liveliness: :func:`alive_pattern`)."""
    return (auctioneer_inbox_key(swarm), bid_pattern(swarm))


def robot_subscriptions(swarm: str, robot: str) -> tuple[str, ...]:
    """Key expressions robot ``robot`` subscribes to: its inbox and the broadcast."""
    return (robot_inbox_key(swarm, robot), broadcast_key(swarm))
