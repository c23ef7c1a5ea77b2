"""Bytes <-> messages, and the one error family for everything that can go wrong on the wire.

A frame is one message as compact UTF-8 JSON, keys in the order pydantic dumps them (the field
order of the model), so the same message always encodes to the same bytes.  :func:`decode` checks
a frame in the order a polite peer would want to hear about it: size, JSON, object, protocol
version (before anything else, so a newer peer is refused by version, not by a field it added),
``kind``, then the full model.  Every failure is a :class:`ProtocolError` with a short ``reason``
code (stable, for counting) and a message naming the field and the value; a raw ``json`` or
pydantic error never escapes.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterator
from typing import Any, get_args

from pydantic import BaseModel, ValidationError
from pydantic_core import PydanticSerializationError

from protocol.messages import KNOWN_PROTOCOL_VERSIONS, MESSAGE_ADAPTER, PROTOCOL_VERSION, Message

MAX_FRAME_BYTES = 1 << 20
"""Largest frame either side accepts (1 MiB): a call for bids with hundreds of tasks or a task
report with thousands of waypoints fits; a runaway or hostile payload does not."""

MAX_JSON_DEPTH = 32
"""Deepest nesting of arrays and objects a frame may have (ours reach 5): deeper frames are refused
before the JSON parser sees them, so no parser recursion depends on what a peer sends."""

_MAX_ERRORS_SHOWN = 3
_MAX_VALUE_CHARS = 40


def _message_kinds() -> tuple[str, ...]:
    union = get_args(Message)[0]
    kinds: list[str] = []
    for model in get_args(union):
        default = model.model_fields["kind"].default
        assert isinstance(default, str)
        kinds.append(default)
    return tuple(kinds)


MESSAGE_KINDS: tuple[str, ...] = _message_kinds()
"""Every ``kind`` tag of :data:`~protocol.messages.Message`, in union order."""
_MESSAGE_TYPES: tuple[type[BaseModel], ...] = get_args(get_args(Message)[0])
_MESSAGE_TYPE_SET = frozenset(_MESSAGE_TYPES)  # one look-up, not one isinstance per kind


# --------------------------------------------------------------------------- errors


class ProtocolError(ValueError):
    """Something about a frame or a message breaks the protocol.

    ``reason`` is a short snake_case code (``"bad_json"``, ``"unsupported_version"``...) that is
    stable across releases, for counting; ``str(error)`` explains it to a human.
    """

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


class RemoteProtocolError(ProtocolError):
    """The peer sent something we cannot accept (bad bytes, bad fields, unknown version)."""


class LocalProtocolError(ProtocolError):
    """Our own code broke the protocol (a bug here, not in the peer)."""


class UnsupportedVersionError(RemoteProtocolError):
    """The peer speaks a protocol version we do not know; ``version`` is what it sent."""

    def __init__(self, version: int) -> None:
        known = ", ".join(str(v) for v in sorted(KNOWN_PROTOCOL_VERSIONS))
        super().__init__(
            "unsupported_version",
            f"unsupported protocol version v={version}; this peer speaks v={known}",
        )
        self.version = version


# --------------------------------------------------------------------------- encode


def encode(msg: Message) -> bytes:
    """One message as a compact JSON frame (UTF-8 bytes, keys in model field order).

    Raises :class:`LocalProtocolError` when ``msg`` is not a protocol message, carries a protocol
    version we do not speak, cannot be serialised, or exceeds :data:`MAX_FRAME_BYTES`.
    """
    if type(msg) not in _MESSAGE_TYPE_SET and not isinstance(msg, _MESSAGE_TYPES):
        raise LocalProtocolError(
            "not_a_message", f"encode() needs a protocol message, got {type(msg).__name__}"
        )
    if msg.v not in KNOWN_PROTOCOL_VERSIONS:
        raise LocalProtocolError(
            "unsupported_version",
            f"{msg.kind} message carries protocol version v={msg.v}; we speak v={PROTOCOL_VERSION}",
        )
    try:
        data = msg.model_dump_json().encode()
    except PydanticSerializationError as err:
        raise LocalProtocolError("unserialisable", f"cannot serialise {msg.kind}: {err}") from None
    if len(data) > MAX_FRAME_BYTES:
        raise LocalProtocolError(
            "oversize_frame",
            f"{msg.kind} message encodes to {len(data)} bytes, over the {MAX_FRAME_BYTES}-byte frame limit",
        )
    return data


# --------------------------------------------------------------------------- decode


def decode(data: bytes) -> Message:
    """Parse and validate one frame.

    Raises :class:`RemoteProtocolError` (or its subclass :class:`UnsupportedVersionError`) naming
    what was wrong; :class:`LocalProtocolError` if ``data`` is not bytes at all.
    """
    data = _as_bytes(data)
    return validate(parse_envelope(data), data)


def parse_envelope(data: bytes) -> dict[str, Any]:
    """The first, cheap half of :func:`decode`: size, strict JSON, an object, a known version
    and kind.  The fields are not validated yet: a receiver may refuse the frame on its envelope
    (who sent it, what kind) before paying for :func:`validate`."""
    data = _as_bytes(data)
    if len(data) > MAX_FRAME_BYTES:
        raise RemoteProtocolError(
            "oversize_frame",
            f"frame of {len(data)} bytes exceeds the {MAX_FRAME_BYTES}-byte limit",
        )
    if not data.strip():
        raise RemoteProtocolError("empty_frame", "empty frame")
    obj = loads_strict(data)
    if not isinstance(obj, dict):
        raise RemoteProtocolError(
            "not_an_object", f"frame must be a JSON object, got a JSON {_json_type(obj)}"
        )
    _check_version(obj)
    _check_kind(obj)
    return obj


def validate(envelope: dict[str, Any], data: bytes) -> Message:
    """The second half of :func:`decode`: the full model of frame ``data`` whose
    :func:`parse_envelope` is ``envelope``."""
    try:
        # strict: no "3" for a number or 1 for a boolean; JSON arrays still fill tuples
        return MESSAGE_ADAPTER.validate_json(data, strict=True)
    except ValidationError as err:
        raise RemoteProtocolError(
            "invalid_message", f"invalid {envelope['kind']} message: {summarise_validation(err)}"
        ) from None


class SharedDecoding:
    """:func:`parse_envelope` and :func:`validate` of the last few frames, for receivers in one
    process that are handed the very same frame (the simulator delivers a broadcast to every
    robot): each frame is parsed and validated once, not once per receiver.

    Both are pure functions of the bytes, and messages are frozen, so every receiver gets an
    equal (the same) message; a frame that fails is not kept (each receiver gets the error).
    Only the envelope's receiver-independent checks are shared: every receiver still runs its
    own authority checks in its own order.
    """

    def __init__(self, frames: int = 256) -> None:
        self.frames = frames
        self._envelopes: dict[bytes, dict[str, Any]] = {}
        self._messages: dict[bytes, Message] = {}

    def parse_envelope(self, data: bytes) -> dict[str, Any]:
        found = self._envelopes.get(data)
        if found is None:
            found = parse_envelope(data)
            if len(self._envelopes) >= self.frames:
                self._envelopes.clear()
            self._envelopes[data] = found
        return found

    def validate(self, envelope: dict[str, Any], data: bytes) -> Message:
        found = self._messages.get(data)
        if found is None:
            found = validate(envelope, data)
            if len(self._messages) >= self.frames:
                self._messages.clear()
            self._messages[data] = found
        return found


def _as_bytes(data: bytes) -> bytes:
    if isinstance(data, bytearray | memoryview):
        data = bytes(data)
    if not isinstance(data, bytes):
        raise LocalProtocolError("not_bytes", f"decode() needs bytes, got {type(data).__name__}")
    return data


_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)
_NOT_BRACKETS = bytes(b for b in range(256) if b not in b"[]{}")
_NOT_STRUCTURE = bytes(b for b in range(256) if b not in b'"[]{}')


def brackets_outside_strings(data: bytes) -> bytes:
    """The ``[]{}`` of JSON text ``data`` that are not inside a string literal, in order.

    A literal runs from a quote to the next unescaped quote (:data:`_STRING`).  Without any
    backslash and with every literal closed (an even number of quotes), that is each quote with
    the next one: the text is cut at its quotes with bytes methods, 4x faster than the regular
    expression, which does every other text.
    """
    if b"\\" not in data:
        parts = data.translate(None, _NOT_STRUCTURE).split(b'"')
        if len(parts) % 2:
            return b"".join(parts[0::2])
    return _STRING.sub(b"", data).translate(None, _NOT_BRACKETS)


_INNERMOST_PAIR = re.compile(rb"\[\]|\{\}")


def nesting_depth_exceeds(data: bytes, limit: int = MAX_JSON_DEPTH) -> bool:
    """Whether the arrays and objects of JSON text ``data`` nest deeper than ``limit``.

    Linear-time and non-recursive: string literals are blanked, everything but brackets is
    dropped, then innermost pairs are removed ``limit`` times; brackets left over nest deeper (or
    do not balance, which the parser refuses anyway).
    """
    if data.count(b"[") + data.count(b"{") <= limit:
        return False
    brackets = brackets_outside_strings(data)
    if re.search(rb"[\[{]{%d}" % (limit + 1), brackets):
        return True  # the common hostile shape: a long run of openers
    for _ in range(limit):
        if not brackets:
            return False
        # both kinds at once: removing "[]" first, then "{}", also removed an object that the
        # array's removal had just emptied, and mixed nesting passed at up to twice the limit
        brackets = _INNERMOST_PAIR.sub(b"", brackets)
    return bool(brackets)


def loads_strict(data: bytes) -> Any:
    """JSON text -> Python value with the frame rules: finite numbers only, no duplicate keys,
    at most :data:`MAX_JSON_DEPTH` levels; every failure a :class:`RemoteProtocolError`.

    For every payload that comes off the network, messages and the market clock alike.
    """
    if nesting_depth_exceeds(data):
        raise RemoteProtocolError("too_deep", f"JSON nests deeper than {MAX_JSON_DEPTH} levels")
    return _parse_json(data)


class _NonFinite(ValueError):
    pass


class _DuplicateKey(ValueError):
    pass


def _reject_constant(name: str) -> Any:
    raise _NonFinite(name)


def _parse_finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):  # 1e999 parses to inf
        raise _NonFinite(text)
    return value


def _reject_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    obj: dict[str, Any] = {}
    for key, value in pairs:
        if key in obj:
            raise _DuplicateKey(key)
        obj[key] = value
    return obj


_DIGITS_AS_ZERO = bytes.maketrans(b"123456789", b"000000000")
_MANY_DIGITS = b"0" * 300


def _may_overflow(data: bytes) -> bool:
    """Whether a number of ``data`` may parse to infinity: one with an exponent (``1e999``), or
    with more digits than a double's range (10**308) holds; a frame with neither needs no
    float check (bytes methods, not a regular expression: 10x faster on a call for bids)."""
    zeros = data.translate(_DIGITS_AS_ZERO)
    return b"0e" in zeros or b"0E" in zeros or _MANY_DIGITS in zeros


def _parse_json(data: bytes) -> Any:
    try:
        return json.loads(
            data,
            parse_constant=_reject_constant,
            parse_float=_parse_finite_float if _may_overflow(data) else None,
            object_pairs_hook=_reject_duplicates,
        )
    except _NonFinite as err:
        raise RemoteProtocolError(
            "non_finite_number", f"non-finite number {err} (NaN and infinity are not allowed)"
        ) from None
    except _DuplicateKey as err:
        raise RemoteProtocolError("duplicate_key", f"key {str(err)!r} appears twice") from None
    except UnicodeDecodeError as err:
        raise RemoteProtocolError("bad_json", f"frame is not UTF-8 text (byte {err.start})") from None
    except json.JSONDecodeError as err:
        raise RemoteProtocolError(
            "bad_json", f"not JSON: {err.msg} at line {err.lineno} column {err.colno}"
        ) from None
    except (ValueError, RecursionError) as err:  # e.g. an integer of 5000 digits, deep nesting
        raise RemoteProtocolError("bad_json", f"not acceptable JSON: {type(err).__name__}") from None


def _check_version(obj: dict[str, Any]) -> None:
    if "v" not in obj:
        raise RemoteProtocolError("missing_version", "missing protocol version field 'v'")
    version = obj["v"]
    if isinstance(version, bool) or not isinstance(version, int):
        raise RemoteProtocolError(
            "bad_version", f"protocol version 'v' must be an integer, got {_short(version)}"
        )
    if version not in KNOWN_PROTOCOL_VERSIONS:
        raise UnsupportedVersionError(version)


def _check_kind(obj: dict[str, Any]) -> None:
    if "kind" not in obj:
        raise RemoteProtocolError("missing_kind", "missing message field 'kind'")
    kind = obj["kind"]
    if not isinstance(kind, str):
        raise RemoteProtocolError("unknown_kind", f"message 'kind' must be a string, got {_short(kind)}")
    if kind not in MESSAGE_KINDS:
        raise RemoteProtocolError(
            "unknown_kind",
            f"unknown message kind {_short(kind)}; expected one of {', '.join(MESSAGE_KINDS)}",
        )


def summarise_validation(err: ValidationError) -> str:
    """``"bid.price: Input should be greater than or equal to 0 (got -1.0); ..."``.

    The first few pydantic errors as ``location: message (got value)``, then how many more.
    """
    errors = err.errors(include_url=False)
    parts = list(_describe_errors(errors[:_MAX_ERRORS_SHOWN]))
    if len(errors) > _MAX_ERRORS_SHOWN:
        parts.append(f"and {len(errors) - _MAX_ERRORS_SHOWN} more")
    return "; ".join(parts)


def _describe_errors(errors: list[Any]) -> Iterator[str]:
    for error in errors:
        where = ".".join(str(part) for part in error["loc"]) or "message"
        text = f"{where}: {error['msg']}"
        if error["type"] != "missing" and not isinstance(error["input"], dict):
            text += f" (got {_short(error['input'])})"
        yield text


def _short(value: Any) -> str:
    text = repr(value)
    if len(text) > _MAX_VALUE_CHARS:
        text = text[: _MAX_VALUE_CHARS - 3] + "..."
    return text


def _json_type(value: Any) -> str:
    if isinstance(value, list):
        return "array"
    if isinstance(value, str):
        return "string"
    if isinstance(value, bool):
        return "boolean"
    if value is None:
        return "null"
    return "number"
