"""Two codes' ``simulate`` in lockstep: runs alternate between the two processes, the first of a
pair alternating, and the table compares the pairs.

The two processes are stood in for (each a fresh interpreter with imports and a warm-up
otherwise): what is tested is which runs are made, in which order, and the row made of them."""

from __future__ import annotations

import pathlib
from typing import Any

import pytest

from launch_scripts.bench import lockstep

REPO = pathlib.Path(__file__).resolve().parents[2]


def test_runs_alternate_and_the_row_compares_the_pairs(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    made: list[str | None] = []
    seconds = {None: iter([1.0, 1.2, 0.9]), str(REPO): iter([2.0, 2.0, 3.0])}

    class Code:
        def __init__(self, code_dir: str | None, size: str, seed: int) -> None:
            assert (size, seed) == ("4x6-visit", 3)
            self.code_dir, self.cpu = code_dir, []

        def run(self) -> None:
            made.append(self.code_dir)
            self.cpu.append(next(seconds[self.code_dir]))

        def close(self) -> None:
            pass

    monkeypatch.setattr(lockstep, "_Code", Code)
    argv = ["--baseline", str(REPO), "--sizes", "4x6-visit", "--seeds", "3", "--runs", "3", "--markdown"]
    assert lockstep.main(argv) == 0
    base = str(REPO)
    assert made == [base, None, None, base, base, None]
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("| 4x6-visit seed 3"))
    cells: list[Any] = row.strip("| ").split(" | ")
    # medians (least) of each code, then the median of 1.0/2.0, 1.2/2.0, 0.9/3.0
    assert cells[1:5] == ["2.000 (2.000)", "1.000 (0.900)", "0.500", "3"]


def test_a_baseline_that_is_no_checkout_is_one_clear_line(
    tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit):
        lockstep.main(["--baseline", str(tmp_path)])
    assert "is not a checkout of this repository" in capsys.readouterr().err
