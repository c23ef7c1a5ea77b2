"""docs/PROTOCOL.md stays true: its generated tables are current, and it names every key function,
every message kind and every refusal reason the code can emit."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import pytest

from launch_scripts.cli import main
from launch_scripts.commands.protocol_spec import (
    SpecError,
    check_document,
    key_expressions,
    reasons_in_source,
    refusal_reasons,
    update_document,
)
from protocol import keys
from protocol.schema import message_models

DOC = Path(__file__).resolve().parents[2] / "docs" / "PROTOCOL.md"


def test_the_generated_tables_are_up_to_date() -> None:
    assert check_document(DOC), "run `meetmarket protocol doc docs/PROTOCOL.md`"
    assert main(["protocol", "doc", "--check", str(DOC)]) == 0


def test_every_refusal_reason_the_code_can_emit_is_documented() -> None:
    text = DOC.read_text()
    missing = [r.code for r in refusal_reasons() if f"`{r.code}`" not in text]
    assert not missing, f"docs/PROTOCOL.md does not list {missing}"


def test_the_reason_reader_finds_reasons_of_every_shape() -> None:
    codes = {r.code for r in refusal_reasons() if not r.local}
    # a literal, both arms of a conditional, a lookup table with its default, a helper's returns,
    # a super().__init__ of an error class, the codec's and the auctioneer's
    assert {"duplicate_bid", "late_bid", "late_team_reply", "not_allowed", "closed_auction"} <= codes
    assert {"task_not_open", "progress_not_holder", "unsupported_version", "bad_json"} <= codes
    assert {"malformed_frame", "oversize_frame", "empty_frame", "duplicate_key"} <= codes


def test_a_reason_the_reader_cannot_follow_is_an_error_naming_the_line() -> None:
    source = "def f(x):\n    reason = compute(x)\n    raise Refuse(reason, 'detail')\n"
    with pytest.raises(SpecError, match=r"m\.py:3: cannot tell which reason 'reason' is"):
        reasons_in_source("m", source, "m.py")
    constant = "REASON = 'from_a_constant'\ndef f():\n    raise Refuse(REASON, 'detail')\n"
    assert [r.code for r in reasons_in_source("m", constant)] == ["from_a_constant"]


def test_every_key_function_and_message_kind_is_in_the_doc() -> None:
    text = DOC.read_text()
    functions = {row[0].split("(")[0] for row in key_expressions()}
    public = {n for n, f in inspect.getmembers(keys, inspect.isfunction) if f.__module__ == keys.__name__}
    assert functions <= public and "bid_key" in functions and "robot_from_alive_key" not in functions
    for name in functions:
        assert f"`{name}(" in text
    for kind in message_models():
        assert f"| `{kind}` |" in text
    assert "`meetmarket/<swarm>/auction/<auction_id>/bid/<robot>`" in text


def test_a_stale_table_is_found_and_rewritten(tmp_path: Path) -> None:
    stale = tmp_path / "P.md"
    stale.write_text(DOC.read_text().replace("| `bid_key(", "| `old_bid_key(", 1))
    assert not check_document(stale)
    assert main(["protocol", "doc", "--check", str(stale)]) == 1
    assert main(["protocol", "doc", str(stale)]) == 0
    assert stale.read_text() == DOC.read_text()


def test_a_document_without_a_block_is_refused() -> None:
    with pytest.raises(SpecError, match="no generated block for"):
        update_document("no blocks here\n")


def _properties(schema: dict[str, object]) -> set[str]:
    """Every property name of a JSON Schema and of its definitions, nested ones included."""
    found: set[str] = set()
    stack: list[object] = [schema]
    while stack:
        node = stack.pop()
        if isinstance(node, dict):
            properties = node.get("properties")
            if isinstance(properties, dict):
                found |= set(properties)
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)
    return found


def test_every_field_of_every_frame_is_named_in_the_doc() -> None:
    """Every field on the wire, of a frame or of anything inside one (a task, a plan, a bid, a
    slot), is named in code somewhere in the document (`field`, `Model.field`, `"field"`)."""
    text = DOC.read_text()
    fields = set().union(*(_properties(model.model_json_schema()) for model in message_models().values()))
    assert {"msg_id", "wanted", "tail_offset", "service_time"} <= fields  # frames, nested, tasks
    missing = sorted(f for f in fields if not re.search(rf"[`.\"]{f}\b", text))
    assert not missing, f"docs/PROTOCOL.md names no field {missing}"
