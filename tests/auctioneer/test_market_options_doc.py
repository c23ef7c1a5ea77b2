"""docs/CONTRACTS.md's table of market options ("Market options at a glance") against the
model it describes (:class:`auctioneer.config.MarketConfig`): every option in it once, none
that the model lacks, each with the model's default."""

from __future__ import annotations

import json
import re
from pathlib import Path

from auctioneer.config import MarketConfig

CONTRACTS = Path(__file__).resolve().parents[2] / "docs" / "CONTRACTS.md"
HEADING = "### Market options at a glance"
ROW = re.compile(r"^\| `([a-z_]+)` \| (unset|`[^`]+`) \|")


def _rows() -> list[tuple[str, str]]:
    """(option, default as written) of each row of the table, in order."""
    text = CONTRACTS.read_text(encoding="utf-8")
    assert HEADING in text, f"docs/CONTRACTS.md has no section {HEADING!r}"
    section = text.split(HEADING, 1)[1].split("\n#", 1)[0]
    rows = [m.groups() for line in section.splitlines() if (m := ROW.match(line))]
    assert rows, "the table has no rows"
    return [(name, default) for name, default in rows]


def _written(default: str) -> object:
    """A default as the table writes it: ``unset`` (``None``), or a TOML-like literal in backquotes."""
    return None if default == "unset" else json.loads(default.strip("`"))


def test_every_market_option_is_in_the_table_once_with_its_default() -> None:
    rows = _rows()
    names = [name for name, _ in rows]
    assert len(names) == len(set(names)), "an option has two rows"
    fields = MarketConfig.model_fields
    assert set(names) == set(fields), (
        f"undocumented: {sorted(set(fields) - set(names))}, not options: {sorted(set(names) - set(fields))}"
    )
    for name, default in rows:
        expected = fields[name].default
        written = _written(default)
        assert written == expected and type(written) is type(expected), (name, default, expected)
