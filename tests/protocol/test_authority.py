"""The receiving side's authority (protocol.authority.Gate): every rule, one refusal each."""

from __future__ import annotations

import typing
from typing import Any

import pytest
from hypothesis import given, settings

from protocol import authority, keys
from protocol.actions import BROADCAST, Send
from protocol.authority import (
    ANYONE_KINDS,
    AUCTIONEER_KINDS,
    ROBOT_KINDS,
    Gate,
    Limits,
    ParsedEnvelope,
    Refusal,
    message_id,
)
from protocol.codec import encode, parse_envelope
from protocol.messages import (
    AUCTIONEER_ID,
    PROTOCOL_VERSION,
    Award,
    Bid,
    Bids,
    CallForBids,
    CancelTask,
    Holding,
    Message,
    PlanSummary,
    Receipt,
    Release,
    ReleaseAck,
    RobotState,
    SyncReport,
    TaskProgress,
    TeamInvite,
    TradeCall,
    TradeQuote,
    VisitTask,
)
from tests.support.strategies import messages

SWARM = "s1"
ROSTER = ("r1", "r2")
_seq = iter(range(1, 10**9))


def env(sender: str, msg_id: str | None = None) -> dict[str, Any]:
    return {"swarm": SWARM, "sender": sender, "msg_id": msg_id or message_id(0, next(_seq))}


def state(sender: str, robot: str | None = None, **kw: Any) -> RobotState:
    return RobotState(
        **env(sender, **kw), robot=robot or sender, position=(1.0, 1.0), speed=1.0, ready_at=0.0
    )


def bid(sender: str, auction: str = "a1", count: int = 1, **kw: Any) -> Bids:
    """``sender``'s last ``Bids`` frame in ``auction``: ``count`` bids for ``v0``, ``v1``..."""
    plan = PlanSummary(robots=(sender,), start_time=1.0, finish_time=2.0)
    bids = tuple(Bid(task_id=f"v{i}", price=2.0, plan=plan) for i in range(count))
    return Bids(**env(sender, **kw), auction_id=auction, bids=bids, total=count)


def cancel(sender: str = AUCTIONEER_ID) -> CancelTask:
    return CancelTask(**env(sender), task_id="v1")


def cfb(sender: str = AUCTIONEER_ID, tasks: int = 1) -> CallForBids:
    tasks_ = tuple(VisitTask(id=f"v{i}", location=(1.0, 1.0)) for i in range(tasks))
    return CallForBids(**env(sender), auction_id="a1", round=1, tasks=tasks_, deadline=1.0)


def key_of(message: Message, to: str, sender: str | None = None) -> str:
    return keys.key_for_send(SWARM, Send(to=to, message=message), sender=sender)


def verdict(gate: Gate, key: str, message: Message | bytes, now: float = 0.0) -> Message | Refusal | None:
    data = message if isinstance(message, bytes) else encode(message)
    return gate.admit(key, data, now)


def reason(result: Message | Refusal | None) -> str:
    assert isinstance(result, Refusal), f"admitted: {result!r}"
    return result.reason


@pytest.fixture
def auctioneer() -> Gate:
    return Gate(SWARM, AUCTIONEER_ID, roster=ROSTER)


@pytest.fixture
def r2() -> Gate:
    return Gate(SWARM, "r2", roster=ROSTER)


def test_honest_frames_are_admitted_on_their_keys(auctioneer: Gate, r2: Gate) -> None:
    for message in (
        state("r1"),
        bid("r1"),
        TaskProgress(**env("r1"), task_id="v1", status="started", time=1.0, auction_id="a1"),
    ):
        assert verdict(auctioneer, key_of(message, AUCTIONEER_ID), message) == message
    invite = TeamInvite(**env("r1"), auction_id="a1", tasks=("b1",), partner="r2", speed=1.0)
    award = Award(
        **env(AUCTIONEER_ID), auction_id="a1", task_id="v1", plan=bid("r2").bids[0].plan, ack_deadline=3.0
    )
    for message, to in (
        (cfb(), BROADCAST),
        (award, "r2"),
        (cancel(), "r2"),
        (invite, "r2"),
        (state("r1"), BROADCAST),
    ):
        assert verdict(r2, key_of(message, to), message) == message
    assert auctioneer.refusals == r2.refusals == {}


def test_our_own_frames_coming_back_are_neither_admitted_nor_refused(r2: Gate) -> None:
    assert verdict(r2, keys.robot_broadcast_key(SWARM, "r2"), state("r2")) is None
    assert r2.refusals == {}


@pytest.mark.parametrize(
    ("key", "expected"),
    [
        ("meetmarket/s1/auctioneer/inbox", "foreign_key"),  # the old shared inbox: no sender
        ("meetmarket/s2/auctioneer/inbox/r1", "foreign_key"),
        ("meetmarket/s1/robot/r1/inbox/r2", "not_for_me"),
        ("meetmarket/s1/auctioneer/inbox/evil", "not_in_roster"),
    ],
)
def test_the_key_alone_can_refuse(auctioneer: Gate, key: str, expected: str) -> None:
    assert reason(verdict(auctioneer, key, state("evil"))) == expected


def test_the_clock_is_not_a_message_key(r2: Gate) -> None:
    assert reason(verdict(r2, keys.clock_key(SWARM), cfb())) == "wrong_channel"


def test_a_newcomer_is_admitted_only_when_joining_is_open() -> None:
    closed = Gate(SWARM, AUCTIONEER_ID, roster=ROSTER)
    opened = Gate(SWARM, AUCTIONEER_ID, roster=ROSTER, open_joining=True)
    key = keys.auctioneer_inbox_key(SWARM, "r9")
    assert reason(verdict(closed, key, state("r9"))) == "not_in_roster"
    assert isinstance(verdict(opened, key, state("r9")), RobotState)


def test_a_frame_whose_sender_disagrees_with_its_key_is_refused(auctioneer: Gate, r2: Gate) -> None:
    # r1's chunk, r2's (or the auctioneer's) name: the attacks "a done in a holder's name" and
    # "a robot speaking as the auctioneer"
    done = TaskProgress(**env("r2"), task_id="v1", status="done", time=1.0, auction_id="a1")
    assert reason(verdict(auctioneer, keys.auctioneer_inbox_key(SWARM, "r1"), done)) == "sender_mismatch"
    assert reason(verdict(r2, keys.robot_inbox_key(SWARM, "r2", "r1"), cancel())) == "sender_mismatch"
    assert reason(verdict(r2, keys.broadcast_key(SWARM), state("r1"))) == "sender_mismatch"


def test_only_the_auctioneer_announces_awards_and_cancels(auctioneer: Gate, r2: Gate) -> None:
    assert reason(verdict(r2, keys.robot_inbox_key(SWARM, "r2", "r1"), cancel("r1"))) == "auctioneer_only"
    assert reason(verdict(r2, keys.robot_inbox_key(SWARM, "r2", "r1"), cfb("r1"))) == "auctioneer_only"
    key = keys.robot_inbox_key(SWARM, "r2", AUCTIONEER_ID)
    assert reason(verdict(r2, key, state(AUCTIONEER_ID, robot="r1"))) == "robots_only"


def trade_call(sender: str = AUCTIONEER_ID) -> TradeCall:
    task = VisitTask(id="v1", location=(1.0, 1.0))
    return TradeCall(**env(sender), trade_id="t1", tasks=(task,), holders=("r1",), deadline=1.0)


def release(sender: str = AUCTIONEER_ID) -> Release:
    return Release(**env(sender), trade_id="t1", task_id="v1", buyer="r1")


def robot_market_messages(sender: str) -> list[Message]:
    """The market's robot-only kinds: ``trade_quote``, ``release_ack``, and a ``bids`` frame
    with no bids (``bids_done`` before v5)."""
    return [
        Bids(**env(sender), auction_id="a1", total=2),
        TradeQuote(**env(sender), trade_id="t1", value=3.0),
        ReleaseAck(**env(sender), trade_id="t1", task_id="v1", accepted=True),
    ]


def test_every_message_kind_has_one_side() -> None:
    union = typing.get_args(Message)[0]  # Annotated[Union[...], Field(discriminator=...)]
    kinds = {variant.model_fields["kind"].default for variant in typing.get_args(union)}
    assert len(kinds) == 16
    assert kinds == AUCTIONEER_KINDS | ROBOT_KINDS | ANYONE_KINDS
    assert not AUCTIONEER_KINDS & ROBOT_KINDS and not ANYONE_KINDS & (AUCTIONEER_KINDS | ROBOT_KINDS)


def test_the_market_kinds_are_admitted_from_their_side(auctioneer: Gate, r2: Gate) -> None:
    for message in robot_market_messages("r1"):
        assert verdict(auctioneer, key_of(message, AUCTIONEER_ID), message) == message
    for message, to in ((trade_call(), BROADCAST), (release(), "r2")):
        assert verdict(r2, key_of(message, to), message) == message
    assert auctioneer.refusals == r2.refusals == {}


def test_only_the_auctioneer_calls_for_trades_and_releases(r2: Gate) -> None:
    key = keys.robot_inbox_key(SWARM, "r2", "r1")
    assert reason(verdict(r2, key, trade_call("r1"))) == "auctioneer_only"
    assert reason(verdict(r2, key, release("r1"))) == "auctioneer_only"


def test_the_auctioneer_sends_no_robot_market_message(r2: Gate) -> None:
    key = keys.robot_inbox_key(SWARM, "r2", AUCTIONEER_ID)
    assert [reason(verdict(r2, key, m)) for m in robot_market_messages(AUCTIONEER_ID)] == ["robots_only"] * 3


def test_a_robot_market_message_in_another_robots_name_is_refused(auctioneer: Gate) -> None:
    # On r1's chunk of the inbox, each in r2's name: quotes and acks speak for their sender only.
    key = keys.auctioneer_inbox_key(SWARM, "r1")
    assert [reason(verdict(auctioneer, key, m)) for m in robot_market_messages("r2")] == [
        "sender_mismatch"
    ] * 3


def test_bids_travel_on_their_own_bid_key_and_nothing_else_does(auctioneer: Gate) -> None:
    assert reason(verdict(auctioneer, keys.auctioneer_inbox_key(SWARM, "r1"), bid("r1"))) == "wrong_channel"
    assert reason(verdict(auctioneer, keys.bid_key(SWARM, "a1", "r1"), state("r1"))) == "wrong_channel"
    assert reason(verdict(auctioneer, keys.bid_key(SWARM, "a2", "r1"), bid("r1", "a1"))) == "wrong_channel"


def test_a_robot_states_only_its_own_state(auctioneer: Gate) -> None:
    key = keys.auctioneer_inbox_key(SWARM, "r1")
    assert reason(verdict(auctioneer, key, state("r1", robot="r2"))) == "speaks_for_other"


def test_a_bids_frame_in_another_robots_name_is_refused(auctioneer: Gate) -> None:
    assert reason(verdict(auctioneer, keys.bid_key(SWARM, "a1", "r1"), bid("r2"))) == "sender_mismatch"


def test_a_bids_frame_over_the_bid_bound_is_refused_before_validation() -> None:
    gate = Gate(SWARM, AUCTIONEER_ID, roster=ROSTER, limits=Limits(max_tasks_per_call=2, max_bids_per_task=3))
    key = keys.bid_key(SWARM, "a1", "r1")
    assert isinstance(verdict(gate, key, bid("r1", count=6)), Bids)
    refused = verdict(gate, key, bid("r1", count=7))
    assert reason(refused) == "too_many_bids"
    assert isinstance(refused, Refusal) and "7 bids in one frame (at most 6)" in refused.detail


def test_a_v4_bid_frame_is_refused_by_its_version(auctioneer: Gate) -> None:
    v4 = (
        b'{"v":4,"swarm":"%s","sender":"r1","msg_id":"m900","kind":"bid","auction_id":"a1",'
        b'"task_id":"v1","price":2.0,"plan":{"robots":["r1"],"start_time":1.0,"finish_time":2.0}}'
    ) % SWARM.encode()
    refused = verdict(auctioneer, keys.bid_key(SWARM, "a1", "r1"), v4)
    assert reason(refused) == "unsupported_version"
    assert (
        isinstance(refused, Refusal) and "v=4" in refused.detail and f"v={PROTOCOL_VERSION}" in refused.detail
    )


def test_calls_for_bids_over_the_task_bound_are_refused() -> None:
    gate = Gate(SWARM, "r2", roster=ROSTER, limits=Limits(max_tasks_per_call=10))
    assert isinstance(verdict(gate, keys.broadcast_key(SWARM), cfb(tasks=10)), CallForBids)
    assert reason(verdict(gate, keys.broadcast_key(SWARM), cfb(tasks=11))) == "too_many_tasks"


def test_sync_reports_over_the_task_bound_are_refused() -> None:
    gate = Gate(SWARM, AUCTIONEER_ID, roster=ROSTER, limits=Limits(max_tasks_per_call=10))

    def report(held: int) -> SyncReport:
        holdings = tuple(Holding(task_id=f"v{i}", auction_id="a1", status="committed") for i in range(held))
        return SyncReport(**env("r1"), resync_term=1, held=holdings)

    at_bound = report(10)
    assert verdict(gate, key_of(at_bound, AUCTIONEER_ID), at_bound) == at_bound
    over = report(11)
    refused = verdict(gate, key_of(over, AUCTIONEER_ID), over)
    assert reason(refused) == "too_many_tasks"
    assert isinstance(refused, Refusal) and "11 tasks in one sync report (at most 10)" in refused.detail


def test_undecodable_frames_are_refused_with_the_codecs_reason(auctioneer: Gate) -> None:
    key = keys.auctioneer_inbox_key(SWARM, "r1")
    assert reason(verdict(auctioneer, key, b"\x00junk")) == "bad_json"
    assert reason(verdict(auctioneer, key, b"[" * 5000 + b"]" * 5000)) == "too_deep"
    assert reason(verdict(auctioneer, key, b"")) == "empty_frame"


def test_a_second_copy_of_a_frame_is_a_duplicate_naming_its_id(auctioneer: Gate) -> None:
    message = state("r1")
    key = key_of(message, AUCTIONEER_ID)
    assert verdict(auctioneer, key, message) == message
    again = verdict(auctioneer, key, message)
    assert isinstance(again, Refusal)
    assert (again.reason, again.msg_id, again.kind) == ("duplicate", message.msg_id, "robot_state")
    assert auctioneer.refusals == {"duplicate": 1}


def test_a_reused_message_id_with_other_content_is_replayed(auctioneer: Gate) -> None:
    message = state("r1")
    key = key_of(message, AUCTIONEER_ID)
    assert verdict(auctioneer, key, message) == message
    forged = message.model_copy(update={"position": (9.0, 9.0)})
    assert reason(verdict(auctioneer, key, forged)) == "replayed"


def receipt(sender: str, msg_id: str | None = None) -> Receipt:
    return Receipt(swarm=SWARM, sender=sender, msg_id=msg_id or f"r{next(_seq)}", msg_ids=("m1",))


def test_receipts_go_both_ways_on_inbox_keys_with_their_own_ids(auctioneer: Gate, r2: Gate) -> None:
    to_auctioneer = receipt("r1")
    assert verdict(auctioneer, keys.auctioneer_inbox_key(SWARM, "r1"), to_auctioneer) == to_auctioneer
    from_auctioneer = receipt(AUCTIONEER_ID)
    assert verdict(r2, keys.robot_inbox_key(SWARM, "r2", AUCTIONEER_ID), from_auctioneer) == from_auctioneer
    from_peer = receipt("r1")
    assert verdict(r2, keys.robot_inbox_key(SWARM, "r2", "r1"), from_peer) == from_peer
    # the same sequence number in the message space is another frame, not a duplicate
    assert isinstance(
        verdict(r2, keys.robot_inbox_key(SWARM, "r2", "r1"), state("r1", msg_id="m1")), RobotState
    )
    assert isinstance(verdict(r2, keys.robot_inbox_key(SWARM, "r2", "r1"), receipt("r1", "r1")), Receipt)


def test_a_receipt_is_refused_off_inbox_keys_or_with_a_message_id(auctioneer: Gate, r2: Gate) -> None:
    assert reason(verdict(r2, keys.broadcast_key(SWARM), receipt(AUCTIONEER_ID))) == "wrong_channel"
    assert reason(verdict(r2, keys.robot_broadcast_key(SWARM, "r1"), receipt("r1"))) == "wrong_channel"
    assert reason(verdict(auctioneer, keys.bid_key(SWARM, "a1", "r1"), receipt("r1"))) == "wrong_channel"
    assert (
        reason(verdict(auctioneer, keys.auctioneer_inbox_key(SWARM, "r1"), receipt("r1", "m5")))
        == "bad_msg_id"
    )
    assert reason(verdict(auctioneer, keys.auctioneer_inbox_key(SWARM, "r1"), state("r1", msg_id="r6"))) == (
        "bad_msg_id"
    )


def test_message_ids_must_follow_the_format(auctioneer: Gate) -> None:
    message = state("r1", msg_id="r1-7")
    assert reason(verdict(auctioneer, key_of(message, AUCTIONEER_ID), message)) == "bad_msg_id"


def test_an_older_incarnation_is_stale_a_newer_one_replaces_it(auctioneer: Gate) -> None:
    key = keys.auctioneer_inbox_key(SWARM, "r1")
    assert isinstance(verdict(auctioneer, key, state("r1", msg_id=message_id(2000, 1))), RobotState)
    assert reason(verdict(auctioneer, key, state("r1", msg_id=message_id(1000, 9)))) == "stale"
    # the sender restarted: its sequence numbers start again
    assert isinstance(verdict(auctioneer, key, state("r1", msg_id=message_id(3000, 1))), RobotState)
    assert reason(verdict(auctioneer, key, state("r1", msg_id=message_id(2000, 2)))) == "stale"


def test_ids_far_behind_the_window_are_stale() -> None:
    gate = Gate(SWARM, AUCTIONEER_ID, roster=ROSTER, limits=Limits(replay_window=4))
    key = keys.auctioneer_inbox_key(SWARM, "r1")
    for seq in (1, 2, 10, 8):  # out of order within the window is fine
        assert isinstance(verdict(gate, key, state("r1", msg_id=message_id(0, seq))), RobotState)
    assert reason(verdict(gate, key, state("r1", msg_id=message_id(0, 5)))) == "stale"


def test_after_the_clock_frames_from_before_this_run_or_from_the_future_are_stale() -> None:
    gate = Gate(SWARM, AUCTIONEER_ID, roster=ROSTER, limits=Limits(clock_skew=2.0))
    gate.require_fresh(epoch=1000.0)
    key = keys.auctioneer_inbox_key(SWARM, "r1")
    now = 1010.0
    assert reason(verdict(gate, key, state("r1", msg_id=message_id(997_000, 1)), now)) == "stale"
    assert reason(verdict(gate, key, state("r1", msg_id=message_id(1_013_000, 1)), now)) == "stale"
    assert isinstance(verdict(gate, key, state("r1", msg_id=message_id(1_009_000, 1)), now), RobotState)
    assert reason(verdict(gate, key, state("r1", msg_id="m5"), now)) == "stale"  # no incarnation


def test_a_sender_over_its_rate_is_refused_before_decoding_and_recovers() -> None:
    gate = Gate(SWARM, AUCTIONEER_ID, roster=ROSTER, limits=Limits(rate=10.0, burst=5.0))
    key = keys.auctioneer_inbox_key(SWARM, "r1")
    results = [verdict(gate, key, b"not even json", now=0.0) for _ in range(8)]
    assert [reason(r) for r in results] == ["bad_json"] * 5 + ["rate_limited"] * 3
    # r2 has its own bucket; r1's refills at 10 frames/s
    assert isinstance(verdict(gate, keys.auctioneer_inbox_key(SWARM, "r2"), state("r2"), now=0.0), RobotState)
    assert isinstance(verdict(gate, key, state("r1"), now=0.1), RobotState)
    assert gate.refusals == {"bad_json": 5, "rate_limited": 3}


def test_an_observer_hears_everyone_and_one_message_on_two_keys() -> None:
    gate = Gate(SWARM, "watch", roster=ROSTER, observer=True)
    reply_to_auctioneer = state("r1")
    assert isinstance(verdict(gate, keys.auctioneer_inbox_key(SWARM, "r1"), reply_to_auctioneer), RobotState)
    assert isinstance(verdict(gate, keys.robot_broadcast_key(SWARM, "r1"), reply_to_auctioneer), RobotState)
    assert reason(verdict(gate, keys.robot_broadcast_key(SWARM, "r1"), reply_to_auctioneer)) == "duplicate"


def _from_life(term: int, incarnation: int, seq: int) -> CancelTask:
    return CancelTask(
        swarm=SWARM, sender=AUCTIONEER_ID, msg_id=message_id(incarnation, seq), term=term, task_id="v1"
    )


def _admit(gate: Gate, message: CancelTask) -> Message | Refusal | None:
    return verdict(gate, key_of(message, "r2"), message)


def test_a_robot_follows_a_restarted_auctioneer_and_refuses_its_earlier_life(r2: Gate) -> None:
    first = _from_life(term=1, incarnation=1000, seq=1)
    assert _admit(r2, first) == first
    resumed = _from_life(term=2, incarnation=1000, seq=7)  # the same ids, one term more
    assert _admit(r2, resumed) == resumed
    assert reason(_admit(r2, _from_life(term=1, incarnation=1000, seq=8))) == "fenced"
    assert r2.leader == (2, 1000)


def test_at_one_term_the_incumbent_wins_over_a_rival_that_started_later(r2: Gate) -> None:
    incumbent = _from_life(term=1, incarnation=1000, seq=1)
    rival = _from_life(term=1, incarnation=2000, seq=1)
    assert _admit(r2, incumbent) == incumbent
    assert reason(_admit(r2, rival)) == "fenced"
    assert _admit(r2, _from_life(term=1, incarnation=1000, seq=2)) is not None
    late = Gate(SWARM, "r2", roster=ROSTER)  # heard the rival first: turns to the incumbent
    assert _admit(late, _from_life(term=1, incarnation=2000, seq=2)) is not None
    assert not isinstance(_admit(late, _from_life(term=1, incarnation=1000, seq=3)), Refusal)
    assert reason(_admit(late, _from_life(term=1, incarnation=2000, seq=3))) == "fenced"
    assert late.leader == r2.leader == (1, 1000)


def test_robots_frames_are_not_fenced(auctioneer: Gate) -> None:
    message = state("r1")
    assert verdict(auctioneer, key_of(message, AUCTIONEER_ID), message) == message
    assert auctioneer.leader is None


@settings(max_examples=300)
@given(messages())
def test_the_fields_checked_before_validation_are_the_validated_messages(message: Message) -> None:
    """The gate checks who sent a frame and its kind on the parsed fields only: each of them
    is exactly the validated message's (so checking again after validation refuses nothing)."""
    data = encode(message)
    parsed = ParsedEnvelope(parse_envelope(data))
    assert (parsed.sender, parsed.swarm, parsed.kind) == (message.sender, message.swarm, message.kind)
    assert parsed.auction_id == getattr(message, "auction_id", None)
    assert parsed.robot == getattr(message, "robot", None)
    for name in ("tasks", "held", "bids"):
        assert len(getattr(parsed, name)) == len(getattr(message, name, ()))


# ---------------------------------------------------------------- fast paths refuse as the plain one


def test_a_key_once_admitted_still_refuses_a_frame_whose_sender_disagrees(auctioneer: Gate) -> None:
    key = keys.auctioneer_inbox_key(SWARM, "r1")
    honest = state("r1")
    assert verdict(auctioneer, key, honest) == honest
    for _ in range(2):  # the key's route is remembered now: the frame's fields are still read
        refused = verdict(auctioneer, key, state("r2"))
        assert reason(refused) == "sender_mismatch"
        assert isinstance(refused, Refusal) and refused.sender == "r1"


def test_a_refused_key_is_refused_every_time(auctioneer: Gate) -> None:
    for key, expected in (
        ("meetmarket/s1/auctioneer/inbox", "foreign_key"),
        ("meetmarket/s2/auctioneer/inbox/r1", "foreign_key"),
        ("meetmarket/s1/robot/r1/inbox/r2", "not_for_me"),
        ("meetmarket/s1/auctioneer/inbox/evil", "not_in_roster"),
    ):
        for _ in range(3):
            assert reason(verdict(auctioneer, key, state("r1"))) == expected, key
    assert auctioneer.refusals == {"foreign_key": 6, "not_for_me": 3, "not_in_roster": 3}


def test_routes_stay_right_when_the_remembered_keys_overflow(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(authority, "ROUTES_KEPT", 2)
    gate = Gate(SWARM, "r99", roster=(), open_joining=True)
    senders = [f"r{i}" for i in range(12)]
    for round_ in range(2):
        for sender in senders:
            key = keys.robot_broadcast_key(SWARM, sender)
            honest = state(sender)
            assert verdict(gate, key, honest) == honest, (round_, sender)
            assert reason(verdict(gate, key, state("r98"))) == "sender_mismatch"
            elsewhere = keys.robot_inbox_key(SWARM, "r98", sender)
            assert reason(verdict(gate, elsewhere, state(sender))) == "not_for_me"
    assert gate.admitted == 2 * len(senders)


@pytest.mark.parametrize(
    ("message", "to", "sender", "expected"),
    [
        (state("r2"), AUCTIONEER_ID, "r1", "sender_mismatch"),
        (state("r1").model_copy(update={"swarm": "s2"}), AUCTIONEER_ID, "r1", "wrong_swarm"),
        (state("r1", robot="r2"), AUCTIONEER_ID, "r1", "speaks_for_other"),
        (cfb(), "r1", "r2", "sender_mismatch"),
        (cfb(), BROADCAST, "r1", "sender_mismatch"),
        (cfb(tasks=3), BROADCAST, AUCTIONEER_ID, "too_many_tasks"),
        (bid("r1", count=2 * 32 + 1), AUCTIONEER_ID, "r1", "too_many_bids"),
        (bid("r2"), AUCTIONEER_ID, "r1", "sender_mismatch"),
        (bid("r1"), "r2", "r1", "wrong_channel"),
        (cancel("r1"), "r2", "r1", "auctioneer_only"),
    ],
)
def test_a_forged_frame_handed_with_its_message_is_refused_as_decoded(
    message: Message, to: str, sender: str, expected: str
) -> None:
    """The simulator's bus hands the gate the message a frame was encoded from: a frame that
    lies about its sender, swarm, kind or size is refused for the same reason as decoded."""
    me = AUCTIONEER_ID if to == AUCTIONEER_ID else "r2" if to in (BROADCAST, "r2") else to
    limits = Limits(max_tasks_per_call=2, max_bids_per_task=32)
    key = key_of(message, to, sender=sender)
    decoding, handed = (Gate(SWARM, me, roster=ROSTER, limits=limits) for _ in range(2))
    assert reason(decoding.admit(key, encode(message), 0.0)) == expected
    assert reason(handed.admit(key, encode(message), 0.0, encoded_from=message)) == expected
