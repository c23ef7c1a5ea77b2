"""The kernels built ahead of time (``meetpoint._ahead``): keyed by their code, guarded, built once.

That they give the just-in-time kernels' bits is checked where those are checked against numpy
(``test_push_reuse.py``, ``test_push_bounds.py``, ``test_kernels.py``: the ``"ahead"`` kernels of
``tests/support/search_kernels.py``).  Here: a build is never served for other code (each source
it comes from is in its digest), a call with arguments of the wrong type is converted or refused
instead of reading wrong memory, and the background build starts once per build.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from launch_scripts.drive import ahead_build
from launch_scripts.testing.processes import child_env
from meetpoint import _ahead
from tests.support.search_kernels import built_ahead


def _copy_sources(tmp_path: Path) -> Path:
    here = Path(_ahead.__file__).parent
    copy = tmp_path / "meetpoint"
    copy.mkdir()
    for name in _ahead._SOURCES:
        shutil.copy(here / name, copy / name)
    return copy


def test_a_build_is_never_served_for_edited_kernels(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    built = _ahead.module_path()
    built_ahead()
    copy = _copy_sources(tmp_path)
    monkeypatch.setattr(_ahead, "_HERE", copy)
    same = _ahead.module_path(built.parent)
    assert same == built, "the same sources give the same build"
    for name in _ahead._SOURCES:
        before = _ahead.digest()
        with open(copy / name, "a") as source:
            source.write("\n# edited\n")
        assert _ahead.digest() != before, name
        assert _ahead.load(built.parent) is None, f"{name} edited: the old build is not loaded"
    assert _ahead.load(tmp_path / "nowhere") is None


def test_arguments_of_other_types_are_converted_and_wrong_shapes_refused() -> None:
    kernels = built_ahead()
    rng = np.random.default_rng(3)
    values = rng.uniform(0, 10, (40, 2))
    rank = rng.permutation(200)[:40].astype(np.int64)
    expected = kernels.live_candidates_compiled(values, rank, 8.0, 5.0, 17, True)
    wide = np.zeros((40, 4))
    wide[:, ::2] = values  # not contiguous
    for args in [
        (wide[:, ::2], rank, 8.0, 5.0, 17, True),
        (values, rank.astype(np.int32), 8, 5.0, np.int64(17), 1),
        (values.tolist(), rank.tolist(), 8.0, 5.0, 17, True),
    ]:
        got = kernels.live_candidates_compiled(*args)
        assert all(a.tobytes() == b.tobytes() for a, b in zip(got, expected, strict=True))
    with pytest.raises(TypeError, match="2 dimensions"):
        kernels.live_candidates_compiled(values.ravel(), rank, 8.0, 5.0, 17, True)
    with pytest.raises(TypeError, match="6 arguments"):
        kernels.live_candidates_compiled(values, rank, 8.0, 5.0, 17)


def test_the_background_build_starts_once_per_build(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    started: list[list[str]] = []

    def popen(argv: list[str], **_: Any) -> None:
        started.append(argv)

    monkeypatch.setenv(_ahead.DIRECTORY_VARIABLE, str(tmp_path))
    monkeypatch.delenv(ahead_build.SWITCH, raising=False)
    monkeypatch.setattr(subprocess, "Popen", popen)
    assert ahead_build.start_background_build()
    lock = ahead_build.lock_path()
    assert lock.is_file() and lock.parent == tmp_path
    assert not ahead_build.start_background_build(), "a build under way: not another"
    old = lock.stat().st_mtime - ahead_build.STALE_LOCK_S - 1
    os.utime(lock, (old, old))
    assert ahead_build.start_background_build(), "a lock left by a build that died is replaced"
    assert len(started) == 2 and started[0][-1] == str(lock)
    lock.unlink()
    _ahead.module_path().write_bytes(b"")  # a build there (loading it is another matter)
    assert not ahead_build.start_background_build()
    _ahead.module_path().unlink()
    monkeypatch.setenv(ahead_build.SWITCH, "0")
    assert not ahead_build.start_background_build()
    assert len(started) == 2


def test_a_broken_build_is_not_loaded(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(_ahead.DIRECTORY_VARIABLE, str(tmp_path))
    _ahead.module_path().write_bytes(b"not an extension module")
    assert _ahead.load() is None


def test_the_builder_removes_its_lock_once_built_and_keeps_it_when_the_build_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A failed build (no C compiler, say) keeps its lock, so processes do not start one failing
    build each until it is stale."""
    lock = tmp_path / "x.lock"
    built: list[Path | None] = []
    monkeypatch.setattr(_ahead, "build", lambda where=None: built.append(where) or tmp_path)
    monkeypatch.setattr(os, "nice", lambda _: 0)
    lock.write_text("")
    assert ahead_build.main([str(lock)]) == 0
    assert built == [None] and not lock.exists()

    def fail(where: Path | None = None) -> Path:
        raise RuntimeError("no C compiler")

    monkeypatch.setattr(_ahead, "build", fail)
    lock.write_text("")
    with pytest.raises(RuntimeError, match="no C compiler"):
        ahead_build.main([str(lock)])
    assert lock.exists()


def test_a_numba_without_pycc_builds_nothing_and_says_why_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    """numba marks ``numba.pycc`` pending deprecation: a numba without it (simulated: the module
    cannot be imported) must leave every process on the just-in-time kernels, start no build, and
    say why once, not fail."""
    monkeypatch.setenv(_ahead.DIRECTORY_VARIABLE, str(tmp_path))
    monkeypatch.delenv(ahead_build.SWITCH, raising=False)
    monkeypatch.setitem(sys.modules, "numba.pycc", None)  # import numba.pycc: ModuleNotFoundError
    started: list[list[str]] = []
    monkeypatch.setattr(subprocess, "Popen", lambda argv, **_: started.append(argv))
    reason = _ahead.unavailable()
    assert reason is not None and "has no numba.pycc" in reason and "just in time" in reason
    with pytest.raises(_ahead.AheadUnavailable, match=r"has no numba\.pycc"):
        _ahead.build()
    with caplog.at_level(logging.WARNING, logger="meetmarket.kernels"):
        assert not ahead_build.start_background_build()
        assert not ahead_build.start_background_build(), "found once: not looked for again"
    assert [r.getMessage() for r in caplog.records] == [reason]
    assert started == [] and sorted(p.name for p in tmp_path.iterdir()) == [
        ahead_build.unavailable_path().name
    ]
    # the builder itself, should a process have started it before: no traceback, its lock gone
    ahead_build.unavailable_path().unlink()
    monkeypatch.setattr(os, "nice", lambda _: 0)
    lock = tmp_path / "x.lock"
    lock.write_text("")
    assert ahead_build.main([str(lock)]) == 0
    assert not lock.exists() and ahead_build.unavailable_path().read_text().strip() == reason


BLOCK_PYCC = """
import json, os, sys
os.environ[{variable!r}] = {directory!r}
sys.modules["numba.pycc"] = None  # a numba that dropped its ahead-of-time compiler
"""


def test_a_process_without_pycc_runs_the_compiled_search_just_in_time(tmp_path: Path) -> None:
    """In a fresh process whose numba has no ``numba.pycc``: ``python -m meetpoint._ahead`` says
    so in one line (exit 3), and a market that buys the compiled search gets numba's kernels
    (the same plan as the numpy search) with one warning and nothing built or started."""
    prelude = BLOCK_PYCC.format(variable=_ahead.DIRECTORY_VARIABLE, directory=str(tmp_path))
    run = "import runpy; runpy.run_module('meetpoint._ahead', run_name='__main__')"
    done = subprocess.run(
        [sys.executable, "-c", prelude + run], env=child_env(), capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 3, done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert "has no numba.pycc" in line and "Traceback" not in done.stderr
    search = """
from launch_scripts.bench.market import make_scenario
from launch_scripts.bench.scaling import parse_size
from launch_scripts.drive.build import buy_compiled_search
from meetpoint import Mover, World, box_push
from meetpoint.search import compiled_search_loaded

bought = buy_compiled_search(make_scenario(parse_size("6x20-mixed"), 0))
world = World(obstacles=[[(4, 0), (5, 0), (5, 6), (4, 6)]], bounds=(0, 0, 10, 10), clearance=0.2)
plan = box_push(world, Mover((1, 1), 0.3), Mover((8, 8), 1.0), (8, 2), 0.8)
print(json.dumps({"bought": bought, "compiled": compiled_search_loaded(), "finish": plan.finish_time}))
"""
    done = subprocess.run(
        [sys.executable, "-c", prelude + search], env=child_env(), capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    assert seen["bought"] and seen["compiled"], seen
    (warning,) = done.stderr.strip().splitlines()
    assert "has no numba.pycc" in warning, done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        _ahead.module_path(tmp_path).with_suffix(".unavailable").name
    ]
    from meetpoint import Mover, World, box_push

    world = World(obstacles=[[(4, 0), (5, 0), (5, 6), (4, 6)]], bounds=(0, 0, 10, 10), clearance=0.2)
    assert seen["finish"] == box_push(world, Mover((1, 1), 0.3), Mover((8, 8), 1.0), (8, 2), 0.8).finish_time
