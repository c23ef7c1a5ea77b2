"""Scenario files at TOML's edges: each refused in one line naming the file (and the field),
through ``meetmarket simulate``, exit 2, no traceback.

Before: a key of 20,000 dotted parts (``[a.a.a...]``, 40 kB) made a table 20,000 deep and the
error message's ``repr`` of it raised ``RecursionError`` (a traceback; 200,000 parts kept the
parser busy for minutes, its time quadratic in the parts); an integer of more than 4,300 digits
was Python's ``ValueError`` from inside the parser (a traceback); integers beyond 64 bits, which
TOML 1.0 says a parser must refuse, were taken (a seed of 10**20); and a UTF-8 byte-order mark
was "Invalid statement (at line 1, column 1)"."""

from __future__ import annotations

from pathlib import Path

import pytest

from launch_scripts.scenario.schema import bundled_scenario_path
from tests.support.cli_errors import assert_one_line, run_cli

SMALL = bundled_scenario_path("small").read_text(encoding="utf-8")


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        (SMALL + "\n[" + "a." * 20_000 + "a]\nx = 1\n", ("dotted key", "at most 8", "20001")),
        (SMALL.replace("seed = 1", "seed = 1\n" + "a." * 20_000 + "a = 1"), ("dotted key", "20001")),
        (SMALL + "\n[market." + "a." * 8 + "a]\nx = 1\n", ("dotted key", "got 10")),
        (SMALL.replace("seed = 1", "seed = " + "9" * 5000), ("integer with thousands of digits",)),
        (SMALL.replace("location = [8, 1]", "location = [" + "9" * 4400 + ", 1]"), ("thousands of digits",)),
        (SMALL.replace("seed = 1", f"seed = {10**20}"), ("seed", "64-bit", str(10**20))),
        (SMALL.replace("seed = 1", "seed = 9223372036854775808"), ("seed", "64-bit")),
        (SMALL.replace("location = [8, 1]", f"location = [8, {-(2**63) - 1}]"), ("tasks[0].location[1]",)),
        ("\ufeff" + SMALL, ("byte-order mark",)),
    ],
    ids=["header-20k", "key-20k", "header-10", "seed-5000-digits", "coordinate-4400-digits",
         "seed-1e20", "seed-2-63", "coordinate-below-int64", "bom"],
)  # fmt: skip
def test_a_file_at_tomls_edges_is_one_line(
    text: str, needles: tuple[str, ...], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "edge.toml"
    path.write_text(text, encoding="utf-8")
    code, err = run_cli(["simulate", str(path)], capsys)
    assert_one_line(code, err, str(path), *needles)


@pytest.mark.parametrize(
    "text",
    [
        SMALL.replace("seed = 1", "seed = 9223372036854775807"),  # the largest 64-bit integer
        SMALL + "\n[market.x]\n",  # two parts: refused for its key, not for its depth
        SMALL.replace("location = [8, 1]", "location = [8.5, 1.25]"),  # floats scan as 2 parts
    ],
    ids=["seed-int64-max", "two-parts", "floats"],
)
def test_the_edges_themselves_are_not_refused_for_them(
    text: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "edge.toml"
    path.write_text(text, encoding="utf-8")
    code, err = run_cli(["simulate", str(path)], capsys)
    assert "dotted key" not in err and "64-bit" not in err and "Traceback" not in err
    assert code in (0, 2), err
    if "[market.x]" in text:
        assert "market.x: unknown key" in err
    else:
        assert code == 0, err
