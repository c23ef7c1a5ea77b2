"""The byte-identity dump: two dumps of the same code compare equal, and a changed, missing or
extra-run file is named (the comparison is what a refactor's reviewer relies on)."""

from __future__ import annotations

from pathlib import Path

import pytest

from launch_scripts.bench import determinism_dump


def test_the_same_code_dumps_the_same_bytes_and_a_changed_file_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    first, second = tmp_path / "first", tmp_path / "second"
    assert determinism_dump.main([str(first), "--only", "small"]) == 0
    assert sorted(p.name for p in first.iterdir()) == ["small.json", "small.log"]
    assert determinism_dump.main([str(second), "--only", "small", "--compare", str(first)]) == 0
    assert "2 of 2 files byte-identical" in capsys.readouterr().out

    log = first / "small.log"
    log.write_bytes(log.read_bytes().replace(b'"t":0.0', b'"t":0.5', 1))
    assert determinism_dump.differences(second, first, ("small",)) == ["small.log"]
    (first / "small.json").unlink()
    assert determinism_dump.differences(second, first, ("small",)) == ["small.json", "small.log"]


def test_every_run_has_a_scenario() -> None:
    # the generated sizes and the bundled names both resolve (a typo in RUNS fails here, not in
    # a contributor's dump halfway through)
    for name in determinism_dump.RUNS:
        scenario = determinism_dump.scenario_of(name)
        assert scenario.robots and scenario.tasks


def test_bad_folders_are_one_line_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    afile = tmp_path / "a-file"
    afile.write_text("")
    with pytest.raises(SystemExit) as exit_info:
        determinism_dump.main([str(afile), "--only", "small"])
    assert exit_info.value.code == 2
    assert "is not a folder" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        determinism_dump.main([str(tmp_path / "out"), "--only", "small", "--compare", str(tmp_path / "none")])
    assert "--compare" in capsys.readouterr().err
