"""Zenoh key expressions: one function per key, ids validated, sends routed to the right key."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import keys
from protocol.actions import BROADCAST, Send
from protocol.codec import LocalProtocolError, RemoteProtocolError
from protocol.messages import AUCTIONEER_ID, Message
from tests.support.strategies import EXAMPLES, IDS, messages


def test_the_key_layout() -> None:
    assert keys.auctioneer_inbox_key("s1", "r2") == "meetmarket/s1/auctioneer/inbox/r2"
    assert keys.auctioneer_inbox_pattern("s1") == "meetmarket/s1/auctioneer/inbox/*"
    assert keys.bid_key("s1", "a3", "r2") == "meetmarket/s1/auction/a3/bid/r2"
    assert keys.bid_pattern("s1") == "meetmarket/s1/auction/*/bid/*"
    assert keys.robot_inbox_key("s1", "r2", "r1") == "meetmarket/s1/robot/r2/inbox/r1"
    assert keys.robot_inbox_pattern("s1", "r2") == "meetmarket/s1/robot/r2/inbox/*"
    assert keys.robot_broadcast_key("s1", "r2") == "meetmarket/s1/robot/r2/broadcast"
    assert keys.robot_broadcast_pattern("s1") == "meetmarket/s1/robot/*/broadcast"
    assert keys.robot_alive_key("s1", "r2") == "meetmarket/s1/robot/r2/alive"
    assert keys.alive_pattern("s1") == "meetmarket/s1/robot/*/alive"
    assert keys.broadcast_key("s1") == "meetmarket/s1/broadcast"
    assert keys.clock_key("s1") == "meetmarket/s1/clock"
    assert keys.swarm_pattern("s1") == "meetmarket/s1/**"
    assert keys.auctioneer_alive_key("s1") == "meetmarket/s1/auctioneer/alive"


def test_the_auctioneers_token_is_not_mistaken_for_a_robots() -> None:
    """A watcher of ``alive_pattern`` must never see the auctioneer's token as a robot's."""
    token = keys.auctioneer_alive_key("s1")
    assert not _matches(keys.alive_pattern("s1"), token)
    with pytest.raises(RemoteProtocolError):
        keys.robot_from_alive_key("s1", token)


def test_bids_for_the_auctioneer_go_on_the_bidders_bid_key() -> None:
    bid = EXAMPLES["bids"]  # sender r1, auction a1
    assert keys.key_for_send("s1", Send(to=AUCTIONEER_ID, message=bid)) == ("meetmarket/s1/auction/a1/bid/r1")


@pytest.mark.parametrize("kind", ["robot_state", "team_reply", "award_ack", "task_progress"])
def test_other_messages_for_the_auctioneer_go_to_its_inbox(kind: str) -> None:
    send = Send(to=AUCTIONEER_ID, message=EXAMPLES[kind])
    sender = EXAMPLES[kind].sender
    assert keys.key_for_send("s1", send) == f"meetmarket/s1/auctioneer/inbox/{sender}"
    # the driver's identity, not the message's claim, picks the chunk
    assert keys.key_for_send("s1", send, sender="r9") == "meetmarket/s1/auctioneer/inbox/r9"


def test_broadcast_goes_on_the_broadcast_key() -> None:
    send = Send(to=BROADCAST, message=EXAMPLES["call_for_bids"])
    assert keys.key_for_send("s1", send) == "meetmarket/s1/broadcast"


def test_a_robots_broadcast_goes_on_its_own_broadcast_key() -> None:
    send = Send(to=BROADCAST, message=EXAMPLES["robot_state"])
    sender = EXAMPLES["robot_state"].sender
    assert keys.key_for_send("s1", send) == f"meetmarket/s1/robot/{sender}/broadcast"


@pytest.mark.parametrize("kind", ["award", "team_invite", "team_reply", "cancel"])
def test_messages_for_a_robot_go_to_its_inbox(kind: str) -> None:
    send = Send(to="r2", message=EXAMPLES[kind])
    sender = EXAMPLES[kind].sender
    assert keys.key_for_send("s1", send) == f"meetmarket/s1/robot/r2/inbox/{sender}"


def _matches(pattern: str, key: str) -> bool:
    """Single-chunk ``*`` wildcard matching, enough for our patterns."""
    p, k = pattern.split("/"), key.split("/")
    return len(p) == len(k) and all(a in ("*", b) for a, b in zip(p, k, strict=True))


@settings(max_examples=60, deadline=None)
@given(
    swarm=IDS,
    robot=IDS,
    msg=messages(),
    to=st.one_of(st.just(AUCTIONEER_ID), st.just(BROADCAST), IDS),
)
def test_every_send_reaches_a_subscriber(swarm: str, robot: str, msg: Message, to: str) -> None:
    """Whatever a state machine sends lands on a key its recipient subscribes to."""
    key = keys.key_for_send(swarm, Send(to=to, message=msg))
    if to == AUCTIONEER_ID:
        subscriptions = keys.auctioneer_subscriptions(swarm)
    else:
        subscriptions = keys.robot_subscriptions(swarm, robot if to == BROADCAST else to)
    assert any(_matches(pattern, key) for pattern in subscriptions)
    # ...and on no key another robot listens to, unless it is a broadcast
    if to != BROADCAST:
        other = "zz-other" if to != "zz-other" else "zz-other2"
        assert not any(_matches(p, key) for p in keys.robot_subscriptions(swarm, other))


def test_subscriptions() -> None:
    assert keys.auctioneer_subscriptions("s1") == (
        "meetmarket/s1/auctioneer/inbox/*",
        "meetmarket/s1/auction/*/bid/*",
    )
    assert keys.robot_subscriptions("s1", "r2") == (
        "meetmarket/s1/robot/r2/inbox/*",
        "meetmarket/s1/broadcast",
        "meetmarket/s1/robot/*/broadcast",
    )


@settings(max_examples=60, deadline=None)
@given(swarm=IDS, msg=messages(), to=st.one_of(st.just(AUCTIONEER_ID), st.just(BROADCAST), IDS), who=IDS)
def test_route_of_names_the_sender_the_key_was_built_for(swarm: str, msg: Message, to: str, who: str) -> None:
    """Whatever the message claims, the key's route names the identity that sent it."""
    key = keys.key_for_send(swarm, Send(to=to, message=msg), sender=who)
    route = keys.route_of(swarm, key)
    if to == BROADCAST and who == AUCTIONEER_ID:
        assert (route.channel, route.sender) == ("broadcast", AUCTIONEER_ID)
    else:
        assert route.sender == who
    assert route.recipient == to


@pytest.mark.parametrize(
    "key",
    [
        "meetmarket/s1/auctioneer/inbox",
        "meetmarket/s1/robot/r2/inbox",
        "meetmarket/s2/broadcast",
        "meetmarket/s1/robot/r2/alive",
        "meetmarket/s1/auction/a1/bid/r1/x",
        "meetmarket/s1/robot/r 2/broadcast",
        "other/s1/broadcast",
    ],
)
def test_route_of_refuses_keys_that_are_not_message_keys(key: str) -> None:
    with pytest.raises(RemoteProtocolError) as caught:
        keys.route_of("s1", key)
    assert caught.value.reason == "foreign_key"


@settings(max_examples=50, deadline=None)
@given(swarm=IDS, robot=IDS)
def test_robot_from_alive_key_inverts_robot_alive_key(swarm: str, robot: str) -> None:
    key = keys.robot_alive_key(swarm, robot)
    assert _matches(keys.alive_pattern(swarm), key)
    assert keys.robot_from_alive_key(swarm, key) == robot


@pytest.mark.parametrize(
    "key",
    [
        "meetmarket/s2/robot/r1/alive",  # another swarm
        "meetmarket/s1/robot/r1/inbox",
        "meetmarket/s1/robot//alive",
        "meetmarket/s1/robot/a/b/alive",
        "meetmarket/s1/robot/*/alive",
        "other/s1/robot/r1/alive",
    ],
)
def test_robot_from_alive_key_refuses_foreign_keys(key: str) -> None:
    with pytest.raises(RemoteProtocolError) as info:
        keys.robot_from_alive_key("s1", key)
    assert info.value.reason == "foreign_key" and key in str(info.value)


@pytest.mark.parametrize(
    ("value", "why"),
    [
        ("a/b", "contains '/'"),
        ("r*", "contains '*'"),
        ("$x", "contains '$'"),
        ("r?", "contains '?'"),
        ("#1", "contains '#'"),
        ("", "is empty"),
        ("r 1", "may only contain"),
        ("x" * 65, "at most 64"),
    ],
)
def test_invalid_ids_are_refused_by_name(value: str, why: str) -> None:
    for build in (
        lambda: keys.robot_inbox_key("s1", value, "auctioneer"),
        lambda: keys.robot_alive_key("s1", value),
        lambda: keys.bid_key("s1", "a1", value),
    ):
        with pytest.raises(keys.InvalidIdentifierError) as info:
            build()
        assert isinstance(info.value, LocalProtocolError)
        assert f"robot id {value!r}" in str(info.value) and why in str(info.value)
    with pytest.raises(keys.InvalidIdentifierError, match="swarm id"):
        keys.broadcast_key(value)
    with pytest.raises(keys.InvalidIdentifierError, match="auction id"):
        keys.bid_key("s1", value, "r1")


def test_send_to_an_invalid_robot_id_is_refused() -> None:
    with pytest.raises(keys.InvalidIdentifierError):
        keys.key_for_send("s1", Send(to="r/1", message=EXAMPLES["award"]))
