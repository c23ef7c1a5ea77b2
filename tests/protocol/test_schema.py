"""The published JSON Schemas agree with the codec: every frame of a real simulated run validates,
and a frame mutated from a valid one is refused by the schema exactly when the codec refuses it."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from functools import cache
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from jsonschema.exceptions import ValidationError

from launch_scripts.cli import main
from launch_scripts.drive.faults import parse_faults
from launch_scripts.drive.sim import simulate
from launch_scripts.scenario.schema import load_scenario
from protocol.codec import ProtocolError, decode, encode
from protocol.messages import PROTOCOL_VERSION, TeamSlot
from protocol.schema import message_models, message_schemas, schema_id
from protocol.tasks.gather import GatherTask
from protocol.tasks.push import PushTask
from tests.support.strategies import EXAMPLES, messages

BUNDLED = Path(__file__).resolve().parents[2] / "launch_scripts" / "scenario" / "bundled"


def _ecma_pattern(validator: Any, pattern: str, instance: Any, schema: Any) -> Iterator[ValidationError]:
    """``pattern`` as JSON Schema means it (ECMA-262: ``$`` is the end of the string), where
    Python's ``re.search`` would let ``$`` match before a final newline."""
    if not validator.is_type(instance, "string"):
        return
    match = re.search(pattern, instance)
    if match is None or (pattern.endswith("$") and match.end() != len(instance)):
        yield ValidationError(f"{instance!r} does not match {pattern!r}")


@cache
def validators() -> dict[str, jsonschema.protocols.Validator]:
    out = {}
    for kind, schema in message_schemas().items():
        base = jsonschema.validators.validator_for(schema)
        base.check_schema(schema)
        out[kind] = jsonschema.validators.extend(base, {"pattern": _ecma_pattern})(schema)
    return out


def schema_accepts(obj: Any) -> bool:
    """What the published spec says: a JSON object valid against the schema of its ``kind``."""
    if not isinstance(obj, dict) or not isinstance(obj.get("kind"), str):
        return False
    validator = validators().get(obj["kind"])
    return validator is not None and validator.is_valid(obj)


def codec_accepts(obj: Any) -> bool:
    try:
        decode(json.dumps(obj, allow_nan=False).encode())
    except ProtocolError:
        return False
    return True


@cache
def simulated_frames() -> list[dict[str, Any]]:
    """Every frame delivered in the bundled scenarios' simulated runs (and one run with faults
    injected, which has receipts)."""
    frames = []
    runs = [simulate(load_scenario(path)) for path in sorted(BUNDLED.glob("*.toml"))]
    # and one whose auctioneer dies and resumes from its journal (the resync exchange)
    runs.append(simulate(load_scenario(BUNDLED / "small.toml"), auctioneer_crash=(1.0, 2.0)))
    runs.append(simulate(load_scenario(BUNDLED / "small.toml"), parse_faults("drop=0.2,seed=1")))
    for run in runs:
        for line in run.log:
            entry = json.loads(line)
            if entry["type"] == "msg":
                frames.append(entry["msg"])
    return frames


def test_every_kind_has_a_schema_with_the_protocol_version() -> None:
    schemas = message_schemas()
    assert set(schemas) == set(message_models()) == set(EXAMPLES)
    for kind, schema in schemas.items():
        assert schema["x-protocol-version"] == PROTOCOL_VERSION
        assert schema["$id"] == schema_id(kind)
        assert {"v", "kind"} <= set(schema["required"])
        assert schema["properties"]["kind"] == {"title": "Kind", "const": kind}


def test_every_frame_of_simulated_runs_validates() -> None:
    frames = simulated_frames()
    kinds = {frame["kind"] for frame in frames}
    assert kinds == set(message_models()), f"the runs never sent {set(message_models()) - kinds}"
    for frame in frames:
        errors = list(validators()[frame["kind"]].iter_errors(frame))
        assert not errors, (frame, [e.message for e in errors])
        assert codec_accepts(frame)


def test_an_id_with_a_final_newline_is_refused_by_both() -> None:
    frame = {**json.loads(encode(EXAMPLES["award_ack"])), "sender": "r2\n"}
    assert not codec_accepts(frame) and not schema_accepts(frame)


def test_the_examples_validate() -> None:
    for message in EXAMPLES.values():
        assert schema_accepts(json.loads(encode(message)))


# ----------------------------------------------------------------------------- mutations

_WRONG_VALUES = (
    *(None, True, 0, -1, 1.5, 1e300, "", "3", "a/b", "r1\n", "x" * 65, "x" * 501),
    *([], [1.0], {}, {"a": 1}),
)


def _paths(obj: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix] if prefix else []
    if isinstance(obj, dict):
        for key, value in obj.items():
            out += _paths(value, (*prefix, key))
    elif isinstance(obj, list):
        for i, value in enumerate(obj):
            out += _paths(value, (*prefix, i))
    return out


def _replace(obj: Any, path: tuple[Any, ...], value: Any) -> Any:
    if not path:
        return value
    head, rest = path[0], path[1:]
    if isinstance(obj, dict):
        return {**obj, head: _replace(obj[head], rest, value)}
    return [_replace(v, rest, value) if i == head else v for i, v in enumerate(obj)]


def _drop(obj: Any, path: tuple[Any, ...]) -> Any:
    head, rest = path[0], path[1:]
    if not rest:
        if isinstance(obj, dict):
            return {k: v for k, v in obj.items() if k != head}
        return [v for i, v in enumerate(obj) if i != head]
    if isinstance(obj, dict):
        return {**obj, head: _drop(obj[head], rest)}
    return [_drop(v, rest) if i == head else v for i, v in enumerate(obj)]


# Built once: a fresh ``messages()`` per example made Hypothesis build and validate the whole
# strategy tree again for each one (most of this test's time), for the same distribution.
_ANY_MESSAGE = messages()


@st.composite
def mutated_frames(draw: st.DrawFn) -> Any:
    """A valid frame with one thing changed: a value replaced, a field dropped or one added."""
    frame = json.loads(encode(draw(_ANY_MESSAGE)))
    paths = _paths(frame)
    how = draw(st.sampled_from(["replace", "drop", "add", "kind"]))
    if how == "kind":
        return {
            **frame,
            "kind": draw(st.sampled_from([*message_models(), "bogus", "Bids", "bid", "bids_done"])),
        }
    if how == "add":
        return {**frame, draw(st.sampled_from(["extra", "V", "kind2"])): 1}
    path = draw(st.sampled_from(paths))
    if how == "drop":
        return _drop(frame, path)
    return _replace(frame, path, draw(st.sampled_from(_WRONG_VALUES)))


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_frames())
def test_the_schema_refuses_exactly_what_the_codec_refuses(frame: Any) -> None:
    assert schema_accepts(frame) == codec_accepts(frame), frame


def _single_mutations(frame: dict[str, Any]) -> Iterator[Any]:
    """Every frame one mutation away from ``frame``: each value replaced by each wrong value, each
    field or item dropped, the ``kind`` changed to each other kind."""
    for path in _paths(frame):
        for value in _WRONG_VALUES:
            yield _replace(frame, path, value)
        yield _drop(frame, path)
    for kind in message_models():
        yield {**frame, "kind": kind}


# Beside the examples: the task kinds and fields they leave out (a gathering, a push only a team
# of three moves, a partner's slot).
_MORE_FRAMES = {
    "call_for_bids (gather, team push)": EXAMPLES["call_for_bids"].model_copy(
        update={
            "tasks": (
                GatherTask(id="g1", team_size=3, region=((0.0, 0.0), (4.0, 0.0), (4.0, 4.0))),
                PushTask(
                    id="b2",
                    box=(1.0, 1.0),
                    goal=(5.0, 1.0),
                    solo_speed=0.0,
                    joint_speed=0.0,
                    team_speeds=(0.9,),
                ),
            )
        }
    ),
    "team_reply (a slot)": EXAMPLES["team_reply"].model_copy(
        update={
            "answers": tuple(
                answer.model_copy(
                    update={
                        "slots": (
                            TeamSlot(
                                position=(1.0, 2.0), ready_at=1.0, tail=2.0, tail_legs=2, tail_offset=0.5
                            ),
                        )
                    }
                )
                for answer in EXAMPLES["team_reply"].answers  # type: ignore[attr-defined]
            )
        }
    ),
}


@pytest.mark.parametrize("name", [*sorted(EXAMPLES), *_MORE_FRAMES])
def test_every_single_mutation_of_the_example_is_judged_alike(name: str) -> None:
    message = EXAMPLES[name] if name in EXAMPLES else _MORE_FRAMES[name]
    frame = json.loads(encode(message))
    assert codec_accepts(frame)
    disagreements = [m for m in _single_mutations(frame) if schema_accepts(m) != codec_accepts(m)]
    assert not disagreements, disagreements


@pytest.mark.parametrize("value", [1.0, 3e0, -0.0])
def test_an_integer_written_as_a_float_is_the_rule_only_the_codec_states(value: float) -> None:
    """JSON Schema's "integer" matches an integral float; the decoder wants a JSON integer
    (the documented exception to the schemas' agreement with the codec)."""
    frame = {**json.loads(encode(EXAMPLES["bids"])), "total": value}
    assert schema_accepts(frame) and not codec_accepts(frame)


@pytest.mark.parametrize(
    "frame",
    [
        {"kind": "bids"},  # no version
        {"v": 2, "kind": "award_ack"},  # unknown version
        {"v": "1", "kind": "award_ack"},
        [1, 2],
        "bids",
        None,
    ],
)
def test_frames_the_codec_refuses_are_refused_by_the_schema(frame: Any) -> None:
    assert not codec_accepts(frame)
    assert not schema_accepts(frame)


def test_the_command_writes_one_schema_per_kind(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["protocol", "schema", "--out", str(tmp_path / "spec")]) == 0
    written = {p.name: json.loads(p.read_text()) for p in (tmp_path / "spec").iterdir()}
    assert written == {schema_id(kind): schema for kind, schema in message_schemas().items()}
    assert capsys.readouterr().out.count("\n") == len(written)


def test_the_command_names_an_unwritable_directory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["protocol", "schema", "--out", str(blocker / "spec")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and str(blocker / "spec") in err and "Traceback" not in err
