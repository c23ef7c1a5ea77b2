"""The push-heavy benchmark: team bids against single-only, one small table in this process."""

from __future__ import annotations

import pytest

from launch_scripts.bench.push_heavy import main
from launch_scripts.bench.team_trades import main as team_trades


def test_every_market_is_a_row_against_single_only(capsys: pytest.CaptureFixture[str]) -> None:
    markets = ["team bids, no recreate", "team bids (default)"]
    assert main(["--seeds", "1", "--robots", "2", "--tasks", "3", "--markets", *markets, "--markdown"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ") and "%" in line]
    assert [r.split("|")[1].strip() for r in rows] == ["single-only", *markets]
    single = [c.strip() for c in rows[0].strip("|").split("|")]
    assert single[1] == "1.000, 1.000" and single[2] == "0.0 %"
    recreated = [c.strip() for c in rows[2].strip("|").split("|")]
    assert float(recreated[1].split(",")[0]) <= float(rows[1].split("|")[2].split(",")[0]) + 1e-3
    assert recreated[5].endswith("x")


def test_the_team_trades_bench_measures_the_compound_moves(capsys: pytest.CaptureFixture[str]) -> None:
    assert team_trades(["--sizes", "3x5:mixed:13", "--seeds", "1", "--first-seed", "103", "--compound"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| 3x5 mixed")]
    cells = [c.strip() for c in rows[-1].strip("|").split("|")]
    assert cells[4] == "1"  # better on the one instance: the compound move of seed 103


def test_the_reference_is_no_worse_than_the_market(capsys: pytest.CaptureFixture[str]) -> None:
    from launch_scripts.bench.push_reference import main as reference

    assert reference(["--seeds", "1", "--robots", "2", "--tasks", "3", "--nodes", "500", "--markdown"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ") and "%" in line]
    cells = [[c.strip() for c in r.strip("|").split("|")] for r in rows]
    assert [c[0].split(" (")[0] for c in cells] == ["single-only", "team bids", "reference"]
    assert float(cells[2][2].split(",")[0]) <= float(cells[1][2].split(",")[0]) + 1e-9
