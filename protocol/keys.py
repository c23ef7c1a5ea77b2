"""Every zenoh key expression of a swarm, one function each (no key string is written twice).

Layout under ``meetmarket/<swarm>/``; every key a message travels on names its sender (the last
chunk, or the fixed owner of the key), so a receiver can tell who sent a frame from the key alone
(:func:`route_of`) and the hub's access control can let each identity put only on its own keys::

    auctioneer/inbox/<robot>          robot -> auctioneer (state, team replies, acks, progress)
    auction/<auction_id>/bid/<robot>  robot -> auctioneer, bids (one key per bidder: never consolidated)
    robot/<to>/inbox/<from>           auctioneer or partner <from> -> robot <to>
    robot/<robot>/broadcast           robot -> every robot (its shared state)
    broadcast                         auctioneer -> every robot (calls for bids)
    clock                             auctioneer -> everyone: the market clock (epoch, time scale)
    closed                            auctioneer -> everyone: the market is over (robots leave)
    robot/<robot>/alive               the robot's liveliness token
    auctioneer/alive                  the auctioneer's liveliness token (robots wait for it while it
                                      is gone, and leave when the market is closed)

Ids are checked before they become part of a key: a ``/`` would add a chunk and ``*``, ``$``,
``?``, ``#`` are wildcard or reserved characters in zenoh key expressions.  Valid ids are exactly
the wire's ``Identifier`` (letters, digits, ``_``, ``.``, ``-``; at most 64 characters).
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from typing import Literal

from protocol.actions import BROADCAST, Send
from protocol.codec import LocalProtocolError, RemoteProtocolError
from protocol.messages import AUCTIONEER_ID, Bids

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


def swarm_pattern(swarm: str) -> str:
    """``meetmarket/<swarm>/**``: every key of one swarm (what an observer of the swarm watches)."""
    return f"{swarm_prefix(swarm)}/**"


def auctioneer_inbox_key(swarm: str, robot: str) -> str:
    """``meetmarket/<swarm>/auctioneer/inbox/<robot>``: what ``robot`` sends the auctioneer, bids aside."""
    return f"{swarm_prefix(swarm)}/auctioneer/inbox/{check_id('robot', robot)}"


def auctioneer_inbox_pattern(swarm: str) -> str:
    """``meetmarket/<swarm>/auctioneer/inbox/*``: every robot's messages to the auctioneer."""
    return f"{swarm_prefix(swarm)}/auctioneer/inbox/*"


def bid_key(swarm: str, auction_id: str, robot: str) -> str:
    """``meetmarket/<swarm>/auction/<auction_id>/bid/<robot>``: ``robot``'s bids in one auction."""
    return f"{swarm_prefix(swarm)}/auction/{check_id('auction', auction_id)}/bid/{check_id('robot', robot)}"


def bid_pattern(swarm: str) -> str:
    """``meetmarket/<swarm>/auction/*/bid/*``: every bid of every auction of the swarm."""
    return f"{swarm_prefix(swarm)}/auction/*/bid/*"


def robot_inbox_key(swarm: str, robot: str, sender: str) -> str:
    """``meetmarket/<swarm>/robot/<robot>/inbox/<sender>``: what ``sender`` (the auctioneer or a
    partner) sends one robot."""
    return f"{swarm_prefix(swarm)}/robot/{check_id('robot', robot)}/inbox/{check_id('sender', sender)}"


def robot_inbox_pattern(swarm: str, robot: str) -> str:
    """``meetmarket/<swarm>/robot/<robot>/inbox/*``: everything sent to one robot."""
    return f"{swarm_prefix(swarm)}/robot/{check_id('robot', robot)}/inbox/*"


def robot_broadcast_key(swarm: str, robot: str) -> str:
    """``meetmarket/<swarm>/robot/<robot>/broadcast``: ``robot`` to every other robot."""
    return f"{swarm_prefix(swarm)}/robot/{check_id('robot', robot)}/broadcast"


def robot_broadcast_pattern(swarm: str) -> str:
    """``meetmarket/<swarm>/robot/*/broadcast``: every robot's broadcasts."""
    return f"{swarm_prefix(swarm)}/robot/*/broadcast"


def robot_alive_key(swarm: str, robot: str) -> str:
    """``meetmarket/<swarm>/robot/<robot>/alive``: the robot's liveliness token."""
    return f"{swarm_prefix(swarm)}/robot/{check_id('robot', robot)}/alive"


def alive_pattern(swarm: str) -> str:
    """``meetmarket/<swarm>/robot/*/alive``: every robot's liveliness token (watch this)."""
    return f"{swarm_prefix(swarm)}/robot/*/alive"


def broadcast_key(swarm: str) -> str:
    """``meetmarket/<swarm>/broadcast``: auctioneer to every robot."""
    return f"{swarm_prefix(swarm)}/broadcast"


def clock_key(swarm: str) -> str:
    """``meetmarket/<swarm>/clock``: the market clock (epoch, time scale) as JSON."""
    return f"{swarm_prefix(swarm)}/clock"


def market_closed_key(swarm: str) -> str:
    """``meetmarket/<swarm>/closed``: the auctioneer's last word, its clock again (JSON): the
    market of that clock is over, robots may leave (its token going away alone may be a crash)."""
    return f"{swarm_prefix(swarm)}/closed"


def auctioneer_alive_key(swarm: str) -> str:
    """``meetmarket/<swarm>/auctioneer/alive``: the auctioneer's liveliness token."""
    return f"{swarm_prefix(swarm)}/auctioneer/alive"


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


def key_for_send(swarm: str, send: Send, sender: str | None = None) -> str:
    """The key a :class:`~protocol.actions.Send` by ``sender`` is put on.

    ``sender`` is the identity the driver speaks as (default: the message's ``sender`` field);
    the key names it, whatever the message says, so a receiver compares the two.  A ``bids``
    frame goes on its sender's bid key of its auction; anything else for the auctioneer on the
    sender's chunk of its inbox; ``BROADCAST`` on the auctioneer's broadcast key, or a robot's own broadcast
    key; anything for a robot on that robot's inbox, in the sender's chunk.
    """
    who = send.message.sender if sender is None else sender
    auction = send.message.auction_id if send.to == AUCTIONEER_ID and isinstance(send.message, Bids) else None
    return _send_key(swarm, send.to, who, auction)


@functools.lru_cache(maxsize=4096)
def _send_key(swarm: str, to: str, who: str, bid_auction: str | None) -> str:
    """:func:`key_for_send`'s key, from what it depends on (``bid_auction``: a ``bids`` frame's
    auction); a driver sends on a few keys many times, each built and its ids checked once (an
    invalid id raises, and nothing is kept)."""
    if to == BROADCAST:
        return broadcast_key(swarm) if who == AUCTIONEER_ID else robot_broadcast_key(swarm, who)
    if to == AUCTIONEER_ID:
        if bid_auction is not None:
            return bid_key(swarm, bid_auction, who)
        return auctioneer_inbox_key(swarm, who)
    return robot_inbox_key(swarm, to, who)


def auctioneer_subscriptions(swarm: str) -> tuple[str, ...]:
    """Key expressions the auctioneer subscribes to (liveliness: :func:`alive_pattern`)."""
    return (auctioneer_inbox_pattern(swarm), bid_pattern(swarm))


def robot_subscriptions(swarm: str, robot: str) -> tuple[str, ...]:
    """Key expressions robot ``robot`` subscribes to: its inbox, the auctioneer's and the other
    robots' broadcasts (its own comes back too; the driver drops it)."""
    return (robot_inbox_pattern(swarm, robot), broadcast_key(swarm), robot_broadcast_pattern(swarm))


# --------------------------------------------------------------------------- who sent a frame

Channel = Literal["bid", "auctioneer_inbox", "robot_inbox", "robot_broadcast", "broadcast", "clock"]


@dataclass(frozen=True, slots=True)
class Route:
    """What a key says about a frame on it: its channel, who put it, for whom.

    ``recipient`` is a robot id, :data:`~protocol.messages.AUCTIONEER_ID` or
    :data:`~protocol.actions.BROADCAST`; ``auction_id`` is set on bid keys.
    """

    channel: Channel
    sender: str
    recipient: str
    auction_id: str | None = None


def route_of(swarm: str, key: str) -> Route:
    """The :class:`Route` of a message key of ``swarm``.

    Raises :class:`RemoteProtocolError` (reason ``foreign_key``) for a key that is not one of the
    swarm's message keys (it came off the network).
    """
    key = str(key)
    head = swarm_prefix(swarm) + "/"
    chunks = key[len(head) :].split("/") if key.startswith(head) else []
    route: Route | None = None
    match chunks:
        case ["broadcast"]:
            route = Route("broadcast", AUCTIONEER_ID, BROADCAST)
        case ["clock"] | ["closed"]:
            route = Route("clock", AUCTIONEER_ID, BROADCAST)
        case ["auctioneer", "inbox", robot] if _ID.fullmatch(robot):
            route = Route("auctioneer_inbox", robot, AUCTIONEER_ID)
        case ["auction", auction, "bid", robot] if _ID.fullmatch(auction) and _ID.fullmatch(robot):
            route = Route("bid", robot, AUCTIONEER_ID, auction)
        case ["robot", to, "inbox", sender] if _ID.fullmatch(to) and _ID.fullmatch(sender):
            route = Route("robot_inbox", sender, to)
        case ["robot", robot, "broadcast"] if _ID.fullmatch(robot):
            route = Route("robot_broadcast", robot, BROADCAST)
    if route is None:
        raise RemoteProtocolError("foreign_key", f"{key[:120]!r} is not a message key of swarm {swarm!r}")
    return route
