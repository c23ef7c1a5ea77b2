"""The hub's zenoh ``access_control`` section for a roster: each identity speaks only on its own keys.

zenoh's access control runs in the router (the hub) on every transport: *ingress* rules filter
what a client sends the hub, *egress* rules what the hub forwards to a client.  With
``default_permission: deny`` both directions must be allowed for a message to go from one client
to another, so each identity gets ingress rules (what it may say) and egress rules (what it may
hear).  Subjects are matched by the mTLS certificate's common name (see :mod:`credentials`): the
CN is the identity.

Facts that shaped the rules (measured with zenoh 1.10, real processes):

- a rule's key expression must *include* the message's (a subscription on ``auction/*/bid/*``
  needs a rule on that expression or a wider one);
- clients must be told about subscribers (egress ``declare_subscriber``/``declare_queryable``):
  without it ``put`` still arrives but a declared publisher never sends, seeing no subscriber;
- a denied put or token is dropped silently: no error reaches the sender, nothing the hub logs
  below ``trace`` level.  Identities outside the roster match no subject: mute and deaf.

The key expressions come from :mod:`protocol.keys`, so the rules follow the key layout.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Literal

from protocol import keys
from protocol.json_types import JsonObject
from protocol.messages import AUCTIONEER_ID

Flow = Literal["ingress", "egress"]
PUB = ("put", "delete")
WATCH_TOKENS = ("declare_liveliness_subscriber", "liveliness_query")
DECLARATIONS = ("declare_subscriber", "declare_queryable")


def _rule(rule_id: str, flow: Flow, messages: Sequence[str], key_exprs: Sequence[str]) -> JsonObject:
    return {
        "id": rule_id,
        "permission": "allow",
        "flows": [flow],
        "messages": list(messages),
        "key_exprs": list(key_exprs),
    }


def robot_rules(swarm: str, robot: str) -> list[JsonObject]:
    """What robot ``robot`` may send (ingress) and receive (egress)."""
    everything = keys.swarm_pattern(swarm)
    tokens = [keys.alive_pattern(swarm), keys.auctioneer_alive_key(swarm)]
    hears = [
        keys.robot_inbox_pattern(swarm, robot),
        keys.broadcast_key(swarm),
        keys.robot_broadcast_pattern(swarm),
        keys.clock_key(swarm),
        keys.market_closed_key(swarm),
    ]
    own = [
        f"{keys.swarm_prefix(swarm)}/auction/*/bid/{keys.check_id('robot', robot)}",
        keys.auctioneer_inbox_key(swarm, robot),
        f"{keys.swarm_prefix(swarm)}/robot/*/inbox/{robot}",
        keys.robot_broadcast_key(swarm, robot),
    ]
    return [
        _rule(f"{robot}:say", "ingress", PUB, own),
        _rule(f"{robot}:listen", "ingress", ["declare_subscriber"], hears),
        _rule(f"{robot}:ask-clock", "ingress", ["query"], [keys.clock_key(swarm)]),
        _rule(f"{robot}:token", "ingress", ["liveliness_token"], [keys.robot_alive_key(swarm, robot)]),
        _rule(f"{robot}:watch", "ingress", WATCH_TOKENS, tokens),
        _rule(f"{robot}:hear", "egress", PUB, hears),
        _rule(f"{robot}:hear-clock", "egress", ["reply"], [keys.clock_key(swarm)]),
        _rule(f"{robot}:see-tokens", "egress", ["liveliness_token"], tokens),
        _rule(f"{robot}:see-declarations", "egress", DECLARATIONS, [everything]),
    ]


def auctioneer_rules(swarm: str) -> list[JsonObject]:
    """What the auctioneer may send (ingress) and receive (egress).

    Besides the market it hears the clock key (another auctioneer's clock makes the lower life
    stand down), puts the market-closed key (robots leave on it) and looks for another
    auctioneer's token before it starts (one auctioneer per swarm)."""
    a = AUCTIONEER_ID
    hears = [keys.bid_pattern(swarm), keys.auctioneer_inbox_pattern(swarm), keys.clock_key(swarm)]
    says = [
        keys.broadcast_key(swarm),
        keys.clock_key(swarm),
        keys.market_closed_key(swarm),
        f"{keys.swarm_prefix(swarm)}/robot/*/inbox/{a}",
    ]
    tokens = [keys.alive_pattern(swarm), keys.auctioneer_alive_key(swarm)]
    return [
        _rule(f"{a}:say", "ingress", PUB, says),
        _rule(f"{a}:listen", "ingress", ["declare_subscriber"], hears),
        _rule(f"{a}:serve-clock", "ingress", ["declare_queryable", "reply"], [keys.clock_key(swarm)]),
        _rule(f"{a}:token", "ingress", ["liveliness_token"], [keys.auctioneer_alive_key(swarm)]),
        _rule(f"{a}:watch", "ingress", WATCH_TOKENS, tokens),
        _rule(f"{a}:hear", "egress", PUB, hears),
        _rule(f"{a}:clock-queries", "egress", ["query"], [keys.clock_key(swarm)]),
        _rule(f"{a}:see-tokens", "egress", ["liveliness_token"], tokens),
        _rule(f"{a}:see-declarations", "egress", DECLARATIONS, [keys.swarm_pattern(swarm)]),
    ]


def observer_rules(swarm: str, observer: str) -> list[JsonObject]:
    """A read-only identity (the ``meetmarket run`` launcher): hears everything, says nothing."""
    everything = keys.swarm_pattern(swarm)
    return [
        _rule(f"{observer}:listen", "ingress", ["declare_subscriber", "query"], [everything]),
        _rule(f"{observer}:watch", "ingress", WATCH_TOKENS, [everything]),
        _rule(f"{observer}:hear", "egress", [*PUB, "reply", "liveliness_token"], [everything]),
        _rule(f"{observer}:see-declarations", "egress", DECLARATIONS, [everything]),
    ]


def access_control(swarm: str, robots: Iterable[str], observers: Iterable[str] = ()) -> JsonObject:
    """The hub's ``access_control`` config: the auctioneer, ``robots`` and read-only ``observers``
    (deny by default; subjects by certificate common name)."""
    groups: list[tuple[str, list[JsonObject]]] = [(AUCTIONEER_ID, auctioneer_rules(swarm))]
    groups += [(keys.check_id("robot", r), robot_rules(swarm, r)) for r in robots]
    groups += [(keys.check_id("observer", o), observer_rules(swarm, o)) for o in observers]
    ids = [identity for identity, _ in groups]
    duplicates = sorted({i for i in ids if ids.count(i) > 1})
    if duplicates:
        raise ValueError(f"identities must be unique; {', '.join(map(repr, duplicates))} appear twice")
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": [rule for _, rules in groups for rule in rules],
        "subjects": [{"id": identity, "cert_common_names": [identity]} for identity in ids],
        "policies": [
            {"id": f"{identity}-policy", "subjects": [identity], "rules": [r["id"] for r in rules]}
            for identity, rules in groups
        ],
    }
