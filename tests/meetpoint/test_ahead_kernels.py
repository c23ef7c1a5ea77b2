"""The kernels built ahead of time (``meetpoint._ahead``): keyed by their code, guarded, built once.

That they give the just-in-time kernels' bits is checked where those are checked against numpy
(``test_push_reuse.py``, ``test_push_bounds.py``, ``test_kernels.py``: the ``"ahead"`` kernels of
``tests/support/search_kernels.py``).  Here: a build is never served for other code (each source
it comes from is in its digest), a call with arguments of the wrong type is converted or refused
instead of reading wrong memory, and the background build starts once per build.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from launch_scripts.drive import ahead_build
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
