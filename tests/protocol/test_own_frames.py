"""A gate handed the message a frame was encoded from (``Gate.admit(encoded_from=...)``, what the
simulator's bus does with the frames it made) gives exactly the verdict it gives decoding the
bytes: the same refusal reason, or an equal message, frame after frame."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import keys
from protocol.actions import BROADCAST, Send
from protocol.authority import Gate, ParsedEnvelope, Refusal, limits_for
from protocol.codec import decode, encode, parse_envelope
from protocol.messages import AUCTIONEER_ID, Message
from tests.support.strategies import messages

SWARM = "s1"
ROSTER = ("r1", "r2")
PEOPLE = (AUCTIONEER_ID, *ROSTER, "r9")


@settings(max_examples=150)
@given(messages())
def test_a_frame_decodes_to_the_message_it_was_encoded_from(message: Message) -> None:
    """The round trip the shortcut rests on, and the envelope the gate reads off the message is
    the one it parses from the bytes."""
    data = encode(message)
    assert decode(data) == message
    parsed, known = ParsedEnvelope(parse_envelope(data)), ParsedEnvelope.of_message(message)
    for name in ("sender", "swarm", "kind", "auction_id", "robot"):
        assert getattr(known, name) == getattr(parsed, name), name
    for name in ("tasks", "held", "bids"):
        assert len(getattr(known, name)) == len(getattr(parsed, name)), name


def _verdict(got: Message | Refusal | None) -> object:
    return got.reason if isinstance(got, Refusal) else got


@settings(max_examples=60)
@given(
    st.lists(
        st.tuples(
            messages(swarm=[SWARM, "s2"], robots=PEOPLE, auctions=["a1", "a2"]),
            st.sampled_from(PEOPLE),  # who puts it on the bus (the key names them)
            st.sampled_from([BROADCAST, AUCTIONEER_ID, "r1"]),
            st.booleans(),  # sent twice
        ),
        min_size=1,
        max_size=12,
    )
)
def test_a_gate_given_the_message_refuses_and_admits_as_one_that_decodes(
    frames: list[tuple[Message, str, str, bool]],
) -> None:
    for me in ("r1", AUCTIONEER_ID):
        decoding = Gate(SWARM, me, roster=ROSTER, limits=limits_for(3))
        handed = Gate(SWARM, me, roster=ROSTER, limits=limits_for(3))
        for message, sender, to, twice in frames:
            key = keys.key_for_send(SWARM, Send(to=to, message=message), sender=sender)
            data = encode(message)
            for _ in range(2 if twice else 1):
                expected = _verdict(decoding.admit(key, data, 0.0))
                assert _verdict(handed.admit(key, data, 0.0, encoded_from=message)) == expected
        assert handed.refusals == decoding.refusals
        assert handed.admitted == decoding.admitted
        assert handed.leader == decoding.leader
