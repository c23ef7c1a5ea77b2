"""``meetmarket run --log-dir`` where no logs can go: one line naming the flag and the folder,
before any process starts, exit 2 as for any bad flag (before: a traceback once the hub's log
was opened; then exit 1, a run failure).  ``meetmarket conformance --work-dir`` the same (before:
a traceback once the first rule's folder was made)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from launch_scripts.cli import main


@pytest.mark.parametrize(
    ("where", "message"),
    [
        (lambda tmp: tmp / "a-file", "is a file, not a folder"),
        (lambda tmp: tmp / "a-file" / "logs", "cannot write logs there"),
    ],
    ids=["a file", "under a file"],
)
def test_a_log_dir_that_cannot_hold_logs_is_refused_in_one_line(
    tmp_path: Path, capsys: Any, where: Any, message: str
) -> None:
    (tmp_path / "a-file").write_text("not a folder")
    log_dir = where(tmp_path)
    code = main(["run", "small", "--insecure", "--no-progress", "--quiet", "--log-dir", str(log_dir)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    err = [line for line in err if "warning: running without credentials" not in line]
    assert len(err) == 1 and err[0].startswith(f"meetmarket run: error: --log-dir {str(log_dir)!r}"), err
    assert message in err[0], err
    assert (tmp_path / "a-file").read_text() == "not a folder"


@pytest.mark.parametrize("under", [False, True], ids=["a file", "under a file"])
def test_a_conformance_work_dir_that_cannot_hold_logs_is_refused_in_one_line(
    tmp_path: Path, capsys: Any, under: bool
) -> None:
    (tmp_path / "a-file").write_text("not a folder")
    work_dir = tmp_path / "a-file" / "logs" if under else tmp_path / "a-file"
    argv = ["conformance", "--agent", "true {id}", "--insecure", "--rules", "valid-route"]
    code = main([*argv, "--work-dir", str(work_dir)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith(f"meetmarket conformance: error: --work-dir {str(work_dir)!r}")
    assert (tmp_path / "a-file").read_text() == "not a folder"
