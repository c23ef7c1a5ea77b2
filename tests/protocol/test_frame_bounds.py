"""The gate's bounds at their edges: a frame of exactly the size limit is parsed and one byte more
is not; JSON nested exactly as deep as allowed is parsed and one level more is not; a sender's
burst is admitted to its last frame and the next is refused for the rate."""

from __future__ import annotations

from protocol import keys
from protocol.authority import DEFAULT_LIMITS, Gate, Refusal
from protocol.codec import MAX_FRAME_BYTES, MAX_JSON_DEPTH, encode
from protocol.messages import TaskProgress

SWARM = "s1"
KEY = keys.auctioneer_inbox_key(SWARM, "r1")


def gate() -> Gate:
    return Gate(SWARM, "auctioneer", roster=["r1", "r2"])


def report(n: int = 1) -> bytes:
    message = TaskProgress(
        swarm=SWARM, sender="r1", msg_id=f"m{n}", task_id="v1", status="done", time=1.0, auction_id="a1"
    )
    return encode(message)


def reason(verdict: object) -> str:
    return verdict.reason if isinstance(verdict, Refusal) else "admitted"


def padded_to(size: int) -> bytes:
    """The report with JSON whitespace before its closing brace, ``size`` bytes in all."""
    data = report()
    return data[:-1] + b" " * (size - len(data)) + b"}"


def nested(depth: int) -> bytes:
    """The report with an unknown field holding arrays nested ``depth`` deep: with the frame's own
    object, ``depth + 1`` levels."""
    return report()[:-1] + b', "x": ' + b"[" * depth + b"]" * depth + b"}"


def test_a_frame_of_exactly_the_size_limit_is_parsed_one_byte_more_is_not() -> None:
    assert reason(gate().admit(KEY, padded_to(MAX_FRAME_BYTES), 0.0)) == "admitted"
    assert reason(gate().admit(KEY, padded_to(MAX_FRAME_BYTES + 1), 0.0)) == "oversize_frame"


def test_json_as_deep_as_allowed_reaches_validation_one_level_more_does_not() -> None:
    # the unknown field then fails validation: the depth check let the frame through to it
    assert reason(gate().admit(KEY, nested(MAX_JSON_DEPTH - 1), 0.0)) == "invalid_message"
    assert reason(gate().admit(KEY, nested(MAX_JSON_DEPTH), 0.0)) == "too_deep"


def alternating(depth: int) -> bytes:
    """``depth`` levels of arrays and objects in turn, each with an empty array inside (so no long
    run of opening brackets gives the depth away): with the frame's own object and that empty
    array, ``depth + 2`` levels."""
    text = ""
    for level in range(depth):
        text += "[[], " if level % 2 == 0 else '{"e": [], "n": '
    text += "0"
    for level in reversed(range(depth)):
        text += "]" if level % 2 == 0 else "}"
    return report()[:-1] + b', "x": ' + text.encode() + b"}"


def test_depth_is_counted_one_level_a_pass_whatever_the_brackets() -> None:
    # closing the innermost array exposed an empty object, which went in the same pass: mixed
    # nesting up to twice the limit got through
    assert reason(gate().admit(KEY, alternating(MAX_JSON_DEPTH - 2), 0.0)) == "invalid_message"
    assert reason(gate().admit(KEY, alternating(MAX_JSON_DEPTH - 1), 0.0)) == "too_deep"
    assert reason(gate().admit(KEY, alternating(2 * MAX_JSON_DEPTH - 3), 0.0)) == "too_deep"


def test_a_burst_is_admitted_to_its_last_frame_and_the_next_is_rate_limited() -> None:
    g = gate()
    burst = int(DEFAULT_LIMITS.burst)
    verdicts = [reason(g.admit(KEY, report(n), 0.0)) for n in range(1, burst + 2)]
    assert verdicts[:burst] == ["admitted"] * burst
    assert verdicts[burst] == "rate_limited"
    # a second later the bucket holds `rate` frames again
    later = [
        reason(g.admit(KEY, report(n), 1.0))
        for n in range(burst + 2, burst + 2 + int(DEFAULT_LIMITS.rate) + 1)
    ]
    assert later.count("admitted") == int(DEFAULT_LIMITS.rate) and later[-1] == "rate_limited"


def test_a_byte_order_mark_or_invalid_utf8_is_refused() -> None:
    assert reason(gate().admit(KEY, b"\xef\xbb\xbf" + report(), 0.0)) == "invalid_message"
    assert reason(gate().admit(KEY, report().replace(b'"v1"', b'"v\xff"'), 0.0)) == "bad_json"


def test_the_bounds_are_the_ones_the_security_model_states() -> None:
    # The edge tests above follow the constants; docs/SECURITY.md states the numbers to other
    # implementations (1 MiB frames, 32 levels, 256 tasks per call, 32 bids per robot per task),
    # so a bound changed without them fails here.
    assert (MAX_FRAME_BYTES, MAX_JSON_DEPTH) == (1024 * 1024, 32)
    assert (DEFAULT_LIMITS.max_tasks_per_call, DEFAULT_LIMITS.max_bids_per_task) == (256, 32)
