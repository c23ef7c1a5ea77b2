"""The exact bytes of one message of each kind: a diff here is a wire-visible change.

If you change a message on purpose, bump or keep ``PROTOCOL_VERSION`` deliberately, update the
frame here, and tell every peer (robots, auctioneer, simulator) in the same commit.
"""

from __future__ import annotations

import pydantic
import pytest

from protocol.codec import MESSAGE_KINDS, decode, encode
from protocol.messages import (
    AUCTIONEER_ID,
    Bids,
    CallForBids,
    PairAsk,
    PairFloor,
    Placed,
    PlanSummary,
    PushTask,
    VisitTask,
    Wanted,
)
from tests.support.strategies import EXAMPLES

PINNED: dict[str, bytes] = {
    "robot_state": (
        b'{"v":14,"swarm":"s1","sender":"r1","msg_id":"m7","kind":"robot_state","robot":"r1",'
        b'"position":[1.0,2.0],"speed":0.5,"ready_at":0.0,"available":true}'
    ),
    "call_for_bids": (
        b'{"v":14,"swarm":"s1","sender":"auctioneer","msg_id":"m7","term":1,"kind":"call_for_bids",'
        b'"auction_id":"a1","round":1,"tasks":[{"kind":"visit","id":"v1","location":[12.0,3.0],'
        b'"service_time":1.0,"release_at":0.0},{"kind":"push","id":"b1","box":[10.0,12.0],'
        b'"goal":[25.0,15.0],"solo_speed":0.0,"joint_speed":0.8,"release_at":0.0},'
        b'{"kind":"rendezvous","id":"m1","region":[[14.0,2.0],[18.0,2.0],[18.0,6.0]],'
        b'"release_at":5.0}],"deadline":0.2,"objective":"makespan","team_bids":true,'
        b'"robots":["r1","r2"],"repricing":["r2"],"after_awards":["r2"],"held_by":[],"floors":8,"deepen":["r2"],'
        b'"held_jointly":false,"placed":[],"since":null,"dropped":[],"pair_floors":false,"price_pairs":[],"wanted":[]}'
    ),
    "bids": (
        b'{"v":14,"swarm":"s1","sender":"r1","msg_id":"m7","kind":"bids","auction_id":"a1","bids":['
        b'{"task_id":"b1","price":9.25,"plan":{"robots":["r1","r2"],"start_time":1.5,'
        b'"finish_time":9.25,"meet_point":[4.0,2.5],"meet_time":3.0},"values":[9.25,9.25]},'
        b'{"task_id":"v1","price":4.5,"plan":{"robots":["r1"],"start_time":0.2,"finish_time":4.5,'
        b'"meet_point":null,"meet_time":null},"values":[]}],"more":false,"total":3,"floor":6.5,'
        b'"pair_floors":[]}'
    ),
    "team_invite": (
        b'{"v":14,"swarm":"s1","sender":"r1","msg_id":"m7","kind":"team_invite","auction_id":"a1",'
        b'"tasks":["b1","m2"],"partner":"r2","speed":1.0}'
    ),
    "team_reply": (
        b'{"v":14,"swarm":"s1","sender":"r2","msg_id":"m7","kind":"team_reply","auction_id":"a1",'
        b'"inviter":"r1","speed":1.0,"answers":[{"task_id":"b1","consent":true,"position":[3.0,4.0],'
        b'"ready_at":2.0,"slots":[],"value":2.0},{"task_id":"m2","consent":false,'
        b'"position":[3.0,4.0],"ready_at":2.0,"slots":[],"value":null}]}'
    ),
    "award": (
        b'{"v":14,"swarm":"s1","sender":"auctioneer","msg_id":"m7","term":1,"kind":"award",'
        b'"auction_id":"a1","task_id":"b1","plan":{"robots":["r1","r2"],"start_time":1.5,'
        b'"finish_time":9.25,"meet_point":[4.0,2.5],"meet_time":3.0},"ack_deadline":1.2,'
        b'"bid_auction":"a0","reprice_in":"a2"}'
    ),
    "award_ack": (
        b'{"v":14,"swarm":"s1","sender":"r2","msg_id":"m7","kind":"award_ack","auction_id":"a1",'
        b'"task_id":"b1","accepted":true,"reason":""}'
    ),
    "task_progress": (
        b'{"v":14,"swarm":"s1","sender":"r1","msg_id":"m7","kind":"task_progress","task_id":"b1",'
        b'"status":"done","time":9.25,"reason":"","route":[[1.5,1.0,2.0],[3.0,4.0,2.5]],'
        b'"box_route":[[3.0,10.0,12.0],[9.25,25.0,15.0]],"meet_point":[4.0,2.5],"auction_id":"a1",'
        b'"resent":false}'
    ),
    "cancel": (
        b'{"v":14,"swarm":"s1","sender":"auctioneer","msg_id":"m7","term":1,"kind":"cancel",'
        b'"task_id":"b1","reason":"cancelled"}'
    ),
    "trade_call": (
        b'{"v":14,"swarm":"s1","sender":"auctioneer","msg_id":"m7","term":1,"kind":"trade_call",'
        b'"trade_id":"t1","tasks":[{"kind":"visit","id":"v1","location":[12.0,3.0],'
        b'"service_time":1.0,"release_at":0.0}],"holders":["r1"],"deadline":0.2,'
        b'"objective":"makespan","repricing":[],"improve_routes":true,"swaps":false,"insert_cap":30.0}'
    ),
    "trade_quote": (
        b'{"v":14,"swarm":"s1","sender":"r2","msg_id":"m7","kind":"trade_quote","trade_id":"t1",'
        b'"value":20.5,"release":[],"insert":[{"task_id":"v1","value":31.0,"start_time":20.5,'
        b'"finish_time":31.0}],"swap":[{"give":"v2","take":"v1","value":25.0,"start_time":20.5,'
        b'"finish_time":25.0}],"floor":32.5}'
    ),
    "release": (
        b'{"v":14,"swarm":"s1","sender":"auctioneer","msg_id":"m7","term":1,"kind":"release",'
        b'"trade_id":"t1","task_id":"v1","buyer":"r2"}'
    ),
    "release_ack": (
        b'{"v":14,"swarm":"s1","sender":"r1","msg_id":"m7","kind":"release_ack","trade_id":"t1",'
        b'"task_id":"v1","accepted":true,"reason":""}'
    ),
    "resync": (b'{"v":14,"swarm":"s1","sender":"auctioneer","msg_id":"m7","term":2,"kind":"resync"}'),
    "sync_report": (
        b'{"v":14,"swarm":"s1","sender":"r1","msg_id":"m7","kind":"sync_report","resync_term":2,'
        b'"held":[{"task_id":"v1","auction_id":"a3","status":"started"},{"task_id":"b1",'
        b'"auction_id":"t1","status":"done"}]}'
    ),
    "receipt": (b'{"v":14,"swarm":"s1","sender":"r1","msg_id":"r3","kind":"receipt","msg_ids":["m7","m9"]}'),
}


def test_every_message_kind_has_a_pinned_frame() -> None:
    assert set(PINNED) == set(MESSAGE_KINDS) == set(EXAMPLES)


@pytest.mark.parametrize("kind", MESSAGE_KINDS)
def test_encoding_matches_the_pinned_frame(kind: str) -> None:
    assert encode(EXAMPLES[kind]) == PINNED[kind]


@pytest.mark.parametrize("kind", MESSAGE_KINDS)
def test_pinned_frame_decodes_to_the_example(kind: str) -> None:
    assert decode(PINNED[kind]) == EXAMPLES[kind]


CHANGES_CALL = CallForBids(
    swarm="s1",
    sender=AUCTIONEER_ID,
    msg_id="m9",
    auction_id="a2",
    round=2,
    tasks=(VisitTask(id="v3", location=(4.0, 5.0)),),
    since="a1",
    dropped=("v1", "b1"),
    deadline=0.4,
    robots=("r1", "r2"),
    repricing=("r1",),
)
CHANGES_FRAME = (
    b'{"v":14,"swarm":"s1","sender":"auctioneer","msg_id":"m9","term":1,"kind":"call_for_bids",'
    b'"auction_id":"a2","round":2,"tasks":[{"kind":"visit","id":"v3","location":[4.0,5.0],'
    b'"service_time":0.0,"release_at":0.0}],"deadline":0.4,"objective":"makespan","team_bids":true,'
    b'"robots":["r1","r2"],"repricing":["r1"],"after_awards":[],"held_by":[],"floors":0,"deepen":[],'
    b'"held_jointly":false,"placed":[],"since":"a1","dropped":["v1","b1"],"pair_floors":false,'
    b'"price_pairs":[],"wanted":[]}'
)


def test_a_call_of_changes_only_is_pinned() -> None:
    """Protocol 11: a call that names the earlier call it changes (``since``)."""
    assert encode(CHANGES_CALL) == CHANGES_FRAME
    assert decode(CHANGES_FRAME) == CHANGES_CALL


REPLAY_STEP = CallForBids(
    swarm="s1",
    sender=AUCTIONEER_ID,
    msg_id="m11",
    auction_id="p4",
    round=4,
    tasks=(
        PushTask(id="b1", box=(1.0, 2.0), goal=(5.0, 2.0), solo_speed=0.2, joint_speed=0.8),
        VisitTask(id="v3", location=(4.0, 5.0)),
    ),
    deadline=0.4,
    robots=("r1", "r2", "r3"),
    repricing=("r1", "r3"),
    held_by=(("r1", "r2"), ("r3",)),
    held_jointly=True,
    placed=(
        Placed(
            task_id="v3", plan=PlanSummary(robots=("r3",), start_time=0.4, finish_time=6.0), bid_auction="p1"
        ),
    ),
    wanted=(Wanted(task_id="b1", team=("r1", "r3")),),
)
REPLAY_FRAME = (
    b'{"v":14,"swarm":"s1","sender":"auctioneer","msg_id":"m11","term":1,"kind":"call_for_bids",'
    b'"auction_id":"p4","round":4,"tasks":[{"kind":"push","id":"b1","box":[1.0,2.0],"goal":[5.0,2.0],'
    b'"solo_speed":0.2,"joint_speed":0.8,"release_at":0.0},{"kind":"visit","id":"v3","location":[4.0,5.0],'
    b'"service_time":0.0,"release_at":0.0}],"deadline":0.4,"objective":"makespan","team_bids":true,'
    b'"robots":["r1","r2","r3"],"repricing":["r1","r3"],"after_awards":[],"held_by":[["r1","r2"],["r3"]],'
    b'"floors":0,"deepen":[],"held_jointly":true,"placed":[{"task_id":"v3","plan":{"robots":["r3"],'
    b'"start_time":0.4,"finish_time":6.0,"meet_point":null,"meet_time":null},"bid_auction":"p1"}],'
    b'"since":null,"dropped":[],"pair_floors":false,"price_pairs":[],"wanted":[{"task_id":"b1","team":["r1","r3"]}]}'
)


def test_a_recreate_step_that_names_its_bids_is_pinned() -> None:
    """Protocol 12: a recreate step asks a team for the one bid a replay needs (``wanted``)."""
    assert encode(REPLAY_STEP) == REPLAY_FRAME
    assert decode(REPLAY_FRAME) == REPLAY_STEP


def test_a_recreate_step_after_the_first_is_answered_without_a_quote() -> None:
    """Protocol 14 (``CallForBids.quoted``): a re-auction is quoted, and so is a recreation's
    first step; a later one, one with ``placed`` or one with ``wanted`` (a replay's first step
    names its bids and places nothing yet), is not.  Neither is a call that re-auctions nothing."""
    step = REPLAY_STEP.model_dump()
    assert not REPLAY_STEP.quoted  # placed and wanted
    assert not CallForBids.model_validate({**step, "placed": ()}).quoted  # wanted only
    assert not CallForBids.model_validate({**step, "wanted": ()}).quoted  # placed only
    assert CallForBids.model_validate({**step, "placed": (), "wanted": ()}).quoted  # the first step
    team_trade = {**step, "placed": (), "wanted": (), "held_jointly": False, "held_by": (("r1", "r2"),)}
    assert CallForBids.model_validate({**team_trade, "tasks": step["tasks"][:1]}).quoted
    assert not CHANGES_CALL.quoted  # no re-auction: a round's call


def test_only_a_recreate_step_names_its_bids() -> None:
    with pytest.raises(pydantic.ValidationError, match="wanted"):
        CallForBids.model_validate({**REPLAY_STEP.model_dump(), "held_jointly": False})
    with pytest.raises(pydantic.ValidationError):
        Wanted(task_id="b1", team=("r1", "r2", "r3"))


PAIR_FLOOR_CALL = CallForBids(
    swarm="s1",
    sender=AUCTIONEER_ID,
    msg_id="m9",
    auction_id="a3",
    round=3,
    since="a2",
    deadline=0.4,
    robots=("r1", "r2", "r3"),
    repricing=("r1",),
    pair_floors=True,
    price_pairs=(PairAsk(task_id="b1", robots=("r1", "r3")),),
)
PAIR_FLOOR_CALL_FRAME = (
    b'{"v":14,"swarm":"s1","sender":"auctioneer","msg_id":"m9","term":1,"kind":"call_for_bids",'
    b'"auction_id":"a3","round":3,"tasks":[],"deadline":0.4,"objective":"makespan","team_bids":true,'
    b'"robots":["r1","r2","r3"],"repricing":["r1"],"after_awards":[],"held_by":[],"floors":0,'
    b'"deepen":[],"held_jointly":false,"placed":[],"since":"a2","dropped":[],"pair_floors":true,'
    b'"price_pairs":[{"task_id":"b1","robots":["r1","r3"]}],"wanted":[]}'
)
PAIR_FLOOR_BIDS = Bids(
    swarm="s1",
    sender="r1",
    msg_id="m8",
    auction_id="a2",
    more=True,
    pair_floors=(PairFloor(task_id="b1", partner="r3", floor=12.5, start_time=2.0),),
)
PAIR_FLOOR_BIDS_FRAME = (
    b'{"v":14,"swarm":"s1","sender":"r1","msg_id":"m8","kind":"bids","auction_id":"a2","bids":[],'
    b'"more":true,"total":0,"floor":null,"pair_floors":[{"task_id":"b1","partner":"r3",'
    b'"floor":12.5,"start_time":2.0}]}'
)


@pytest.mark.parametrize(
    ("message", "frame"), [(PAIR_FLOOR_CALL, PAIR_FLOOR_CALL_FRAME), (PAIR_FLOOR_BIDS, PAIR_FLOOR_BIDS_FRAME)]
)
def test_pair_floor_frames_are_pinned(message: CallForBids | Bids, frame: bytes) -> None:
    """Protocol 12: a call that allows pair floors and asks for a pair, and a frame of them."""
    assert encode(message) == frame
    assert decode(frame) == message
