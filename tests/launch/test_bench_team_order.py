"""The team-order benchmark: size parsing, and one small table measured in this process."""

from __future__ import annotations

import pytest

from launch_scripts.bench.team_order import _size, main


def test_sizes_parse_with_their_mix_and_obstacles() -> None:
    assert _size("6x20:mixed:13") == (6, 20, "mixed", 13)
    assert _size("4x8:push") == (4, 8, "push", 3)
    assert _size("3x4") == (3, 4, "mixed", 3)
    for bad in ("6x", "x20", "6x20:visit", "6-20"):
        with pytest.raises(ValueError, match="--sizes"):
            _size(bad)


def test_one_coalition_instance_gives_a_row_with_every_variant(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--sizes", "3x3:coalition", "--seeds", "1", "--first-seed", "2", "--per-seed"]) == 0
    out = capsys.readouterr().out
    assert "3x3 coalition seed 2: default" in out and "meetings_last off" in out
    row = next(line for line in out.splitlines() if line.startswith("| 3x3 coalition |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1:3] == ["1", "1"] and all(c != "-" for c in cells[3:5])
