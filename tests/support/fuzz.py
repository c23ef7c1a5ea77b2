"""Random and mutated frames on every key of a swarm, for the fuzz tests (seeded, deterministic).

:func:`hostile_frames` yields ``(key, data, forged)``: ``forged`` frames are, by construction, not
their key's owner speaking -- a recorded frame replayed, moved to another identity's key, or
rewritten to claim another sender or swarm -- and must never be admitted.  The others (random
bytes, byte-level mutations of recorded frames, structural damage) may be admitted only if they
are well-formed messages of the key's own identity with a new message id.
"""

from __future__ import annotations

import json
import random
from collections.abc import Iterator, Sequence
from typing import Any

from protocol import keys
from protocol.messages import AUCTIONEER_ID


def every_key(swarm: str, robots: Sequence[str], auctions: Sequence[str] = ("a1", "a2")) -> list[str]:
    """Every message key of ``swarm`` for ``robots``, an outsider and the auctioneer, plus the
    clock, a liveliness key and keys that are not the swarm's."""
    ids = [*robots, "evil"]
    out = [keys.broadcast_key(swarm), keys.clock_key(swarm), keys.robot_alive_key(swarm, ids[0])]
    out += [keys.auctioneer_inbox_key(swarm, r) for r in [*ids, AUCTIONEER_ID]]
    out += [keys.bid_key(swarm, a, r) for a in auctions for r in ids]
    out += [keys.robot_inbox_key(swarm, to, by) for to in ids for by in [*ids, AUCTIONEER_ID] if to != by]
    out += [keys.robot_broadcast_key(swarm, r) for r in [*ids, AUCTIONEER_ID]]
    out += [f"{keys.swarm_prefix(swarm)}/auctioneer/inbox", "meetmarket/other/broadcast", "x/y"]
    return out


def _mutate_bytes(rng: random.Random, data: bytes) -> bytes:
    buf = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(5)
        at = rng.randrange(len(buf) + 1)
        if op == 0 and buf:  # flip a byte
            buf[min(at, len(buf) - 1)] = rng.randrange(256)
        elif op == 1:  # insert junk
            buf[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
        elif op == 2:  # cut
            del buf[at : at + rng.randint(1, 16)]
        elif op == 3:  # truncate
            del buf[at:]
        else:  # repeat a slice
            buf[at:at] = buf[max(0, at - 20) : at]
    return bytes(buf)


_NASTY: list[Any] = [
    None, True, -1, 0, 1e308, -1e308, 10**30, "", "x" * 600, [], {}, [[[[]]]],
    "NaN", "auctioneer", "*", "a/b",
]  # fmt: skip


def _damage(rng: random.Random, obj: dict[str, Any]) -> dict[str, Any]:
    """Structural damage that keeps the envelope (so only validation can refuse it)."""
    obj = json.loads(json.dumps(obj))
    field = rng.choice([k for k in obj if k not in ("sender", "swarm", "msg_id")] or ["kind"])
    choice = rng.randrange(4)
    if choice == 0:
        obj[field] = rng.choice(_NASTY)
    elif choice == 1:
        obj.pop(field, None)
    elif choice == 2:
        obj["unexpected"] = rng.choice(_NASTY)
    else:
        nested: Any = 0
        for _ in range(rng.randint(20, 60)):
            nested = [nested]
        obj[field] = nested
    return obj


def hostile_frames(
    rng: random.Random, recorded: Sequence[tuple[str, bytes]], targets: Sequence[str], n: int, swarm: str
) -> Iterator[tuple[str, bytes, bool]]:
    """``n`` frames on ``targets`` (keys) built from ``recorded`` honest ``(key, frame)`` pairs."""
    for _ in range(n):
        kind = rng.randrange(7)
        key, frame = rng.choice(recorded)
        if kind == 0:  # random bytes on a random key
            size = rng.choice([0, 1, 2, 10, 100, 1000, 5000])
            yield rng.choice(targets), bytes(rng.randrange(256) for _ in range(size)), False
        elif kind == 1:  # byte-level mutation, on its key
            yield key, _mutate_bytes(rng, frame), False
        elif kind == 2:  # structural damage, on its key, with a new message id
            obj = _damage(rng, json.loads(frame))
            obj["msg_id"] = f"m{rng.randrange(10**6, 10**7)}"
            yield key, json.dumps(obj).encode(), False
        elif kind == 3:  # a replay, unchanged, on the key it travelled on
            yield key, frame, True
        elif kind == 4:  # the same frame on another identity's key
            other = rng.choice([t for t in targets if t != key])
            yield other, frame, keys_sender(swarm, other) != keys_sender(swarm, key)
        else:  # rewritten to speak for someone else (or another swarm), with a fresh id
            obj = json.loads(frame)
            if kind == 5:
                obj["sender"] = rng.choice(
                    [s for s in ("r1", "r2", "evil", AUCTIONEER_ID) if s != obj["sender"]]
                )
            else:
                obj["swarm"] = "another-swarm"
            obj["msg_id"] = f"m{rng.randrange(10**7, 10**8)}"
            yield key, json.dumps(obj, separators=(",", ":")).encode(), True


def keys_sender(swarm: str, key: str) -> str | None:
    """The sender a key names, ``None`` if it is not a message key."""
    try:
        return keys.route_of(swarm, key).sender
    except ValueError:
        return None
