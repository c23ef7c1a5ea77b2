"""encode/decode: every kind round-trips; every kind of bad frame is refused with a reason."""

from __future__ import annotations

import json
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from protocol.codec import (
    MAX_FRAME_BYTES,
    MESSAGE_KINDS,
    LocalProtocolError,
    ProtocolError,
    RemoteProtocolError,
    UnsupportedVersionError,
    brackets_outside_strings,
    decode,
    encode,
)
from protocol.messages import PROTOCOL_VERSION, Message, RobotState, TaskProgress
from tests.support.strategies import EXAMPLES, messages


def frame(example: str = "robot_state", /, **changes: object) -> bytes:
    """The example frame of kind ``example`` with fields replaced (``None``: field removed)."""
    obj = json.loads(encode(EXAMPLES[example]))
    for key, value in changes.items():
        if value is None:
            obj.pop(key, None)
        else:
            obj[key] = value
    return json.dumps(obj, allow_nan=True).encode()


def refusal(data: bytes) -> RemoteProtocolError:
    with pytest.raises(RemoteProtocolError) as info:
        decode(data)
    err = info.value
    # never a raw json / pydantic error, not even as the visible cause
    assert not isinstance(err, ValidationError | json.JSONDecodeError)
    assert err.__cause__ is None
    assert err.__context__ is None or err.__suppress_context__
    assert str(err) and err.reason
    return err


# --------------------------------------------------------------------------- round trips


@settings(max_examples=150, deadline=None)
@given(messages())
def test_every_message_round_trips(msg: Message) -> None:
    data = encode(msg)
    assert decode(data) == msg
    assert encode(decode(data)) == data  # deterministic: same message, same bytes


@pytest.mark.parametrize("kind", MESSAGE_KINDS)
def test_each_kind_round_trips(kind: str) -> None:
    assert decode(encode(EXAMPLES[kind])) == EXAMPLES[kind]


def test_frames_are_compact_json() -> None:
    data = encode(EXAMPLES["bids"])
    assert b" " not in data and b"\n" not in data
    assert data.startswith(b'{"v":14,"swarm":"s1","sender":"r1","msg_id":"m7","kind":"bids"')


def test_decode_accepts_bytearray_and_memoryview() -> None:
    data = encode(EXAMPLES["award"])
    assert decode(bytearray(data)) == decode(memoryview(data)) == EXAMPLES["award"]


def test_integers_are_accepted_for_float_fields() -> None:
    msg = decode(frame(speed=2, ready_at=0))
    assert isinstance(msg, RobotState) and msg.speed == 2.0


# --------------------------------------------------------------------------- rejections


def test_error_family() -> None:
    assert issubclass(RemoteProtocolError, ProtocolError)
    assert issubclass(LocalProtocolError, ProtocolError)
    assert issubclass(UnsupportedVersionError, RemoteProtocolError)
    assert issubclass(ProtocolError, ValueError)


@pytest.mark.parametrize("data", [b"{", b"not json", b'{"v":1,}', b"{'v': 1}"])
def test_bad_json(data: bytes) -> None:
    err = refusal(data)
    assert err.reason == "bad_json" and "not JSON" in str(err)


def test_bytes_that_are_not_utf8() -> None:
    assert refusal(b'{"v":1,"kind":"\xff"}').reason == "bad_json"


@pytest.mark.parametrize("data", [b"", b"   \n"])
def test_empty_frame(data: bytes) -> None:
    assert refusal(data).reason == "empty_frame"


@pytest.mark.parametrize(("data", "shown"), [(b"[1, 2]", "array"), (b'"bid"', "string"), (b"3", "number")])
def test_not_an_object(data: bytes, shown: str) -> None:
    err = refusal(data)
    assert err.reason == "not_an_object" and shown in str(err)


def test_missing_kind() -> None:
    err = refusal(frame(kind=None))
    assert err.reason == "missing_kind" and "'kind'" in str(err)


@pytest.mark.parametrize("kind", ["hello", "Bid", 3])
def test_unknown_kind(kind: object) -> None:
    err = refusal(frame(kind=kind))
    assert err.reason == "unknown_kind" and repr(kind) in str(err)


def test_unknown_kind_lists_the_known_ones() -> None:
    assert "call_for_bids" in str(refusal(frame(kind="hello")))


@pytest.mark.parametrize("version", [0, 1, 2, 3, 4, 5, 9, 99])
def test_unknown_version_is_refused_politely(version: int) -> None:
    with pytest.raises(UnsupportedVersionError) as info:
        decode(frame(v=version))
    assert info.value.version == version and info.value.reason == "unsupported_version"
    assert f"v={version}" in str(info.value) and f"speaks v={PROTOCOL_VERSION}" in str(info.value)


def test_version_is_checked_before_the_fields() -> None:
    # a newer peer's message with fields we do not know: refused by version, not by field
    data = json.dumps(
        {"v": PROTOCOL_VERSION + 1, "kind": "bids", "future_field": [1, 2], "price": "soon"}
    ).encode()
    with pytest.raises(UnsupportedVersionError):
        decode(data)


def test_version_is_checked_before_the_kind() -> None:
    with pytest.raises(UnsupportedVersionError):
        decode(b'{"v":%d,"kind":"a_kind_from_the_future"}' % (PROTOCOL_VERSION + 1))


def test_missing_version() -> None:
    assert refusal(frame(v=None)).reason == "missing_version"


@pytest.mark.parametrize("version", [True, "1", 1.0, [1]])
def test_version_must_be_an_integer(version: object) -> None:
    assert refusal(frame(v=version)).reason == "bad_version"


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("speed", "fast", "robot_state.speed: Input should be a valid number (got 'fast')"),
        ("available", 1, "robot_state.available: Input should be a valid boolean (got 1)"),
        ("position", [1.0], "robot_state.position.1: Field required"),
        ("robot", "r 1", "robot_state.robot: String should match pattern"),
        ("robot", "", "robot_state.robot: String should have at least 1 character"),
        ("ready_at", -1.0, "robot_state.ready_at: Input should be greater than or equal to 0"),
    ],
)
def test_wrong_field_is_named_with_its_value(field: str, value: object, expected: str) -> None:
    err = refusal(frame(**{field: value}))
    assert err.reason == "invalid_message"
    assert str(err).startswith("invalid robot_state message: ")
    assert expected in str(err)


def test_negative_speed() -> None:
    err = refusal(frame(speed=-0.5))
    assert "robot_state.speed: Input should be greater than 0 (got -0.5)" in str(err)


def test_zero_speed() -> None:
    assert "robot_state.speed" in str(refusal(frame(speed=0.0)))


def test_negative_price() -> None:
    bids = json.loads(encode(EXAMPLES["bids"]))["bids"]
    bids[1]["price"] = -1.0
    err = refusal(frame("bids", bids=bids))
    assert "bids.bids.1.price: Input should be greater than or equal to 0 (got -1.0)" in str(err)


def test_nested_field_is_located() -> None:
    bids = json.loads(encode(EXAMPLES["bids"]))["bids"]
    bids[0]["plan"]["robots"] = [f"r{i}" for i in range(1, 10)]  # the largest team any kind takes is 8
    err = refusal(frame("bids", bids=bids))
    assert "bids.bids.0.plan.robots: Tuple should have at most 8 items" in str(err)


def test_a_bid_of_a_frame_missing_its_plan_is_located() -> None:
    bids = json.loads(encode(EXAMPLES["bids"]))["bids"]
    del bids[1]["plan"]
    err = refusal(frame("bids", bids=bids))
    assert err.reason == "invalid_message" and "bids.bids.1.plan: Field required" in str(err)


def test_task_inside_a_call_for_bids_is_located() -> None:
    tasks = json.loads(encode(EXAMPLES["call_for_bids"]))["tasks"]
    tasks[1]["joint_speed"] = -1
    err = refusal(frame("call_for_bids", tasks=tasks))
    assert "call_for_bids.tasks.1.push.joint_speed: Input should be greater than or equal to 0" in str(err)


def test_missing_field() -> None:
    err = refusal(frame(speed=None))
    assert "robot_state.speed: Field required" in str(err)


def test_unknown_field() -> None:
    err = refusal(frame(colour="red"))
    assert "robot_state.colour: Extra inputs are not permitted (got 'red')" in str(err)


def test_many_errors_are_summarised() -> None:
    err = refusal(b'{"v":14,"kind":"award"}')
    assert str(err).endswith("; and 4 more")  # 7 missing fields: 3 shown


@pytest.mark.parametrize(
    "literal", ["NaN", "Infinity", "-Infinity", "1e999", "-1e400", "2E+400", "1" + "0" * 400 + ".5"]
)
def test_non_finite_numbers(literal: str) -> None:
    data = frame(speed=1.0).replace(b'"speed": 1.0', b'"speed": ' + literal.encode())
    assert literal.encode() in data
    err = refusal(data)
    assert err.reason == "non_finite_number" and literal[:30] in str(err)


def test_a_large_finite_number_is_a_number() -> None:
    assert decode(frame(speed=1e300)) == EXAMPLES["robot_state"].model_copy(update={"speed": 1e300})
    assert decode(frame(ready_at=12345678901234567890.0)).ready_at == 12345678901234567890.0


_ORACLE_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)


@settings(max_examples=400)
@given(st.lists(st.sampled_from([b'"', b"\\", b"[", b"]", b"{", b"}", b"a", b":", b","]), max_size=40))
def test_brackets_outside_strings_are_those_the_string_pattern_leaves(pieces: list[bytes]) -> None:
    # the oracle: blank every string literal with the JSON string pattern, keep the brackets
    text = b"".join(pieces)
    expected = bytes(b for b in _ORACLE_STRING.sub(b"", text) if b in b"[]{}")
    assert brackets_outside_strings(text) == expected


def test_duplicate_keys() -> None:
    data = frame().replace(b'"v": 14', b'"v": 14, "v": 14')
    err = refusal(data)
    assert err.reason == "duplicate_key" and "'v'" in str(err)


def test_oversize_frame() -> None:
    padding = "x" * MAX_FRAME_BYTES
    err = refusal(frame("task_progress", reason=padding))
    assert err.reason == "oversize_frame" and str(MAX_FRAME_BYTES) in str(err)


def test_too_long_reason_inside_the_limit() -> None:
    err = refusal(frame("award_ack", reason="x" * 501))
    assert "award_ack.reason: String should have at most 500 characters" in str(err)


def test_absurd_integer() -> None:
    data = b'{"v":1,"kind":"call_for_bids","round":' + b"9" * 5000 + b"}"
    assert refusal(data).reason == "bad_json"


def test_deep_nesting() -> None:
    assert refusal(b"[" * 100_000 + b"]" * 100_000).reason == "too_deep"


@pytest.mark.parametrize(
    "frame",
    [
        b'{"v":1,"kind":"bid","x":' + b"[" * 33 + b"]" * 33 + b"}",
        b'{"v":1,"kind":"bid","x":' + b"[[]," * 40 + b"[]" + b"]" * 40 + b"}",
        b'{"v":1,"kind":"bid","x":' + b'{"a":' * 40 + b"0" + b"}" * 40 + b"}",
    ],
)
def test_nesting_beyond_the_limit_is_refused_before_parsing(frame: bytes) -> None:
    assert refusal(frame).reason == "too_deep"


def test_brackets_inside_strings_do_not_count_as_nesting() -> None:
    reason = EXAMPLES["award_ack"].model_copy(update={"reason": "[" * 400 + '\\"{' * 10})
    assert decode(encode(reason)) == reason


def test_nesting_at_the_limit_reaches_the_model() -> None:
    frame = b'{"v":%d,"kind":"bids","x":' % PROTOCOL_VERSION + b"[" * 31 + b"]" * 31 + b"}"
    assert refusal(frame).reason == "invalid_message"


def test_decode_of_a_str_is_our_bug() -> None:
    with pytest.raises(LocalProtocolError) as info:
        decode(encode(EXAMPLES["bids"]).decode())  # type: ignore[arg-type]
    assert info.value.reason == "not_bytes"


# --------------------------------------------------------------------------- encode refusals


def test_encode_refuses_what_is_not_a_message() -> None:
    with pytest.raises(LocalProtocolError) as info:
        encode({"kind": "bid"})  # type: ignore[arg-type]
    assert info.value.reason == "not_a_message" and "dict" in str(info.value)


def test_encode_refuses_an_unknown_version_as_our_bug() -> None:
    msg = EXAMPLES["robot_state"].model_copy(update={"v": 1})
    with pytest.raises(LocalProtocolError) as info:
        encode(msg)
    assert info.value.reason == "unsupported_version"


def test_encode_refuses_an_oversize_frame() -> None:
    route = tuple((float(i), 1.0, 2.0) for i in range(MAX_FRAME_BYTES // 10))
    msg = TaskProgress(
        swarm="s", sender="r1", msg_id="m", auction_id="a1", task_id="t", status="done", time=1.0, route=route
    )
    with pytest.raises(LocalProtocolError) as info:
        encode(msg)
    assert info.value.reason == "oversize_frame"


def test_unknown_task_kind_inside_a_call_for_bids() -> None:
    tasks = json.loads(encode(EXAMPLES["call_for_bids"]))["tasks"]
    tasks[0]["kind"] = "fly"
    err = refusal(frame("call_for_bids", tasks=tasks))
    assert "call_for_bids.tasks.0: Input tag 'fly' found using 'kind'" in str(err)
    assert "'visit', 'push', 'rendezvous'" in str(err)
