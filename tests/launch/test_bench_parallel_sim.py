"""Serial against parallel ``simulate``, with a baseline checkout measured in the same run.

The runs are stood in for (each a fresh process with imports and a warm-up otherwise): what is
tested is which runs are made, in which order on which code, and the table made of them."""

from __future__ import annotations

import pathlib
from typing import Any

import pytest

from launch_scripts.bench import parallel_sim

REPO = pathlib.Path(__file__).resolve().parents[2]


def _runs(made: list[tuple[int, str | None]]) -> Any:
    def run(size_text: str, seed: int, workers: int, code_dir: str | None = None) -> dict[str, Any]:
        made.append((workers, code_dir))
        wall = (2.0 if code_dir else 1.0) * (0.5 if workers > 1 else 1.0)  # the baseline twice as slow
        digest = "changed" if code_dir and workers > 1 else "same"
        return {"wall": wall, "cpu": wall, "child_cpu": 0.0, "rounds": 3, "waited": 0.0, "digest": digest}

    return run


def test_a_baseline_checkout_is_measured_beside_this_code(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    made: list[tuple[int, str | None]] = []
    monkeypatch.setattr(parallel_sim, "run_child", _runs(made))
    assert (
        parallel_sim.main(["--sizes", "4x6-visit", "--baseline", str(REPO), "--repeat", "2", "--markdown"])
        == 0
    )
    # each repeat: serial on both codes, the baseline first, then the workers on both
    assert made == [(1, str(REPO)), (1, None), (2, str(REPO)), (2, None)] * 2
    out = capsys.readouterr().out
    assert "| size | code | workers | wall s |" in out and "| same | vs baseline |" in out
    rows = [line.strip("| ").split(" | ") for line in out.splitlines() if line.startswith("| 4x6-visit |")]
    assert [(code, workers, wall, same, speedup) for _, code, workers, wall, *_, same, speedup in rows] == [
        ("baseline", "1", "2.00", "yes", "1.00"),
        ("baseline", "2", "1.00", "NO", "1.00"),  # its log differs from its serial run's
        ("this", "1", "1.00", "yes", "2.00"),
        ("this", "2", "0.50", "yes", "2.00"),
    ]


def test_a_baseline_that_is_no_checkout_is_one_clear_line(
    tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit):
        parallel_sim.main(["--sizes", "4x6-visit", "--baseline", str(tmp_path)])
    assert "is not a checkout of this repository" in capsys.readouterr().err
