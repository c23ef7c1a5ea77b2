"""The team-trades benchmark: one small table measured in this process."""

from __future__ import annotations

import pytest

from launch_scripts.bench.team_trades import main


def test_a_small_size_gives_a_row_with_and_one_without_releases(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--sizes", "3x4:push", "--seeds", "1", "--first-seed", "3", "--released", "--per-seed"]) == 0
    out = capsys.readouterr().out
    per_seed = [line for line in out.splitlines() if line.startswith("3x4 push") and ": off " in line]
    assert len(per_seed) == 2 and all("team trades)" in line for line in per_seed)
    rows = [line for line in out.splitlines() if line.startswith("| 3x4 push")]
    assert len(rows) == 4  # printed as measured, then in the table
    for row in rows[:2]:
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[1] == "1"
        assert int(cells[3]) + int(cells[4]) <= 1  # worse and better: one instance at most
        assert cells[8].endswith("x")
    assert "released over time" in rows[1]
