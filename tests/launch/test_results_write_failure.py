"""A results file that cannot be written at the end of a run (a full disk, a file size limit):
the file that was there is left whole, the error names the path, and the results go to stdout,
so the run is not lost.  ``meetmarket simulate`` in a real process whose file size limit
(``RLIMIT_FSIZE``) is smaller than its results.

Before: the old file was cut at the limit (half a JSON document), the error said "cannot write
None: File too large", and the results were gone."""

from __future__ import annotations

import json
import resource
import signal
import subprocess
import sys
from pathlib import Path

OLD = '{"old": true}\n'
LIMIT = 2000
"""Bytes: the results of ``small`` are larger."""


def _small_file_limit() -> None:
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails (EFBIG)
    resource.setrlimit(resource.RLIMIT_FSIZE, (LIMIT, LIMIT))


def test_a_results_file_that_cannot_be_written_is_kept_and_the_results_printed(tmp_path: Path) -> None:
    out = tmp_path / "results.json"
    out.write_text(OLD, encoding="utf-8")
    done = subprocess.run(
        [sys.executable, "-m", "launch_scripts.cli", "simulate", "small", "--quiet", "--out", str(out)],
        preexec_fn=_small_file_limit,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert f"cannot write {out}" in line and "the results are on stdout" in line
    assert out.read_text(encoding="utf-8") == OLD
    results = json.loads(done.stdout)
    assert len(done.stdout) > LIMIT and {t["status"] for t in results["tasks"]} == {"done"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]  # no partial file left
