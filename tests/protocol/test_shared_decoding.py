"""``SharedDecoding``: gates that share one decoding give every receiver exactly the verdict it
gets decoding alone (admitted message, or refusal with the same reason), frame after frame."""

from __future__ import annotations

from protocol import keys
from protocol.actions import BROADCAST, Send
from protocol.authority import Gate, Refusal, message_id
from protocol.codec import SharedDecoding, encode
from protocol.messages import AUCTIONEER_ID, PROTOCOL_VERSION, CallForBids, Message, RobotState, VisitTask

SWARM = "s1"
ROSTER = ("r1", "r2", "r3")


def _frames() -> list[tuple[str, bytes]]:
    tasks = tuple(VisitTask(id=f"v{i}", location=(1.0 + i, 2.0)) for i in range(3))
    frames: list[tuple[str, bytes]] = []
    for seq in range(1, 5):
        call = CallForBids(
            swarm=SWARM,
            sender=AUCTIONEER_ID,
            msg_id=message_id(0, seq),
            auction_id=f"a{seq}",
            round=seq,
            tasks=tasks,
            deadline=1.0,
        )
        key = keys.key_for_send(SWARM, Send(to=BROADCAST, message=call), sender=AUCTIONEER_ID)
        frames.append((key, encode(call)))
    state = RobotState(
        swarm=SWARM,
        sender="r1",
        msg_id=message_id(0, 1),
        robot="r1",
        position=(1.0, 1.0),
        speed=1.0,
        ready_at=0.0,
    )
    key = keys.key_for_send(SWARM, Send(to=BROADCAST, message=state), sender="r1")
    frames.append((key, encode(state)))
    frames.append((key, encode(state)))  # a replay: refused by every receiver on its own
    frames.append((frames[0][0], frames[0][1]))  # the first call again: replayed
    frames.append(
        (
            frames[1][0],
            b'{"v":%d,"kind":"call_for_bids","swarm":"s1","sender":"auctioneer","msg_id":"m99"}'
            % PROTOCOL_VERSION,
        )
    )  # invalid
    frames.append((frames[1][0], b"not json"))
    return frames


def _verdicts(gates: dict[str, Gate]) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    for key, data in _frames():
        for name, gate in gates.items():
            got: Message | Refusal | None = gate.admit(key, data, 0.0)
            out.append((name, got.reason if isinstance(got, Refusal) else repr(got)))
    return out


def test_shared_decoding_gives_each_receiver_its_own_verdict() -> None:
    alone = {r: Gate(SWARM, r, roster=ROSTER) for r in ROSTER}
    shared = SharedDecoding(frames=2)  # small: frames are also forgotten and decoded again
    together = {r: Gate(SWARM, r, roster=ROSTER, decoding=shared) for r in ROSTER}
    expected = _verdicts(alone)
    assert _verdicts(together) == expected
    reasons = {v for _, v in expected}
    assert {"invalid_message", "bad_json"} <= reasons  # the refusals were exercised
    assert reasons & {"replayed", "duplicate"}  # and a frame heard twice
    assert any(v.startswith("CallForBids") for _, v in expected)
