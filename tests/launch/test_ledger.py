"""The auctioneer's ledger: a SQLite file in WAL mode that keeps a prefix of the journal through
crashes, belongs to one scenario and one process at a time."""

from __future__ import annotations

import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from launch_scripts.drive.ledger import Ledger, LedgerBusy, LedgerError

SWARM, DIGEST = "s1", "d" * 16


def _open(path: Path, digest: str = DIGEST) -> Ledger:
    return Ledger(path, swarm=SWARM, digest=digest)


def test_a_new_ledger_is_empty_in_wal_mode(tmp_path: Path) -> None:
    with _open(tmp_path / "m.sqlite") as ledger:
        life = ledger.life()
        assert (life.epoch, life.msg_prefix, life.term, life.records) == (None, None, 0, 0)
    db = sqlite3.connect(tmp_path / "m.sqlite")
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_records_and_the_run_survive_a_reopen_and_each_life_has_one_more_term(tmp_path: Path) -> None:
    path = tmp_path / "m.sqlite"
    with _open(path) as ledger:
        assert ledger.begin_run(epoch=1700000000.5, time_scale=10.0, msg_prefix="i1700000000500.m") == 1
        ledger.append('{"at":0.0,"start":true}', durable=True)
        ledger.append('{"at":1.0,"timer":"join"}', durable=False)
    with _open(path) as ledger:  # closing committed the record that was waiting
        life = ledger.life()
        assert (life.epoch, life.time_scale, life.msg_prefix, life.term) == (
            1700000000.5,
            10.0,
            "i1700000000500.m",
            1,
        )
        assert ledger.records() == ['{"at":0.0,"start":true}', '{"at":1.0,"timer":"join"}']
        assert ledger.next_life() == 2
    with _open(path) as ledger:
        assert ledger.life().term == 2
        with pytest.raises(LedgerError, match="begun already"):
            ledger.begin_run(epoch=1.0, time_scale=1.0, msg_prefix="m")


def _crash_copy(ledger: Ledger, into: Path) -> Path:
    """The files a ``kill -9`` would leave now: the database and its WAL, copied while open."""
    into.mkdir()
    for suffix in ("", "-wal"):
        source = ledger.path.with_name(ledger.path.name + suffix)
        if source.exists():
            shutil.copy(source, into / (ledger.path.name + suffix))
    return into / ledger.path.name


def test_a_crash_keeps_the_durable_records_and_loses_only_those_not_yet_committed(tmp_path: Path) -> None:
    ledger = _open(tmp_path / "m.sqlite")
    ledger.begin_run(epoch=1.0, time_scale=1.0, msg_prefix="m")
    for i in range(5):
        ledger.append(f'{{"at":{i}.0,"timer":"t{i}"}}', durable=True)
    ledger.append('{"at":9.0,"timer":"late"}', durable=False)  # a bid, say: nothing was sent yet
    crashed = _crash_copy(ledger, tmp_path / "after")
    ledger.close()
    with _open(crashed) as reopened:
        assert reopened.records() == [f'{{"at":{i}.0,"timer":"t{i}"}}' for i in range(5)]


def test_a_torn_last_write_is_dropped_and_the_rest_replays(tmp_path: Path) -> None:
    ledger = _open(tmp_path / "m.sqlite")
    ledger.begin_run(epoch=1.0, time_scale=1.0, msg_prefix="m")
    for i in range(3):
        ledger.append(f'{{"at":{i}.0,"timer":"t{i}"}}', durable=True)
    whole = _crash_copy(ledger, tmp_path / "whole")
    ledger.append('{"at":7.0,"timer":"torn"}', durable=True)
    crashed = _crash_copy(ledger, tmp_path / "torn")
    ledger.close()
    wal = crashed.with_name(crashed.name + "-wal")
    before = whole.with_name(whole.name + "-wal").stat().st_size
    assert wal.stat().st_size > before
    # the crash hit mid-way through the last commit's frames: half of them reached the file
    with wal.open("r+b") as handle:
        handle.truncate(before + (wal.stat().st_size - before) // 2)
    with _open(crashed) as reopened:
        assert reopened.records() == [f'{{"at":{i}.0,"timer":"t{i}"}}' for i in range(3)]
        assert reopened.life().term == 1


def test_a_ledger_is_for_its_own_swarm_and_scenario(tmp_path: Path) -> None:
    path = tmp_path / "m.sqlite"
    _open(path).close()
    with pytest.raises(LedgerError, match="another scenario"):
        _open(path, digest="e" * 16)
    with pytest.raises(LedgerError, match="swarm 's1', not 's2'"):
        Ledger(path, swarm="s2", digest=DIGEST)


def test_a_file_that_is_no_ledger_is_named_in_one_line(tmp_path: Path) -> None:
    path = tmp_path / "notes.txt"
    path.write_text("these are not the records you are looking for\n" * 100)
    with pytest.raises(LedgerError, match="not a meetmarket ledger") as info:
        _open(path)
    assert "\n" not in str(info.value)


def test_a_second_process_cannot_open_a_ledger_in_use(tmp_path: Path) -> None:
    path = tmp_path / "m.sqlite"
    with _open(path):
        probe = (
            "import sys\n"
            "from launch_scripts.drive.ledger import Ledger, LedgerBusy\n"
            "try:\n"
            f"    Ledger({str(path)!r}, swarm='s1', digest='{DIGEST}')\n"
            "except LedgerBusy as error:\n"
            "    print(error); sys.exit(4)\n"
        )
        done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
        assert done.returncode == 4, done.stderr
        assert "in use by another auctioneer" in done.stdout
    with _open(path):  # and once it is closed (or its process died), it can
        pass


def test_busy_is_a_ledger_error() -> None:
    assert issubclass(LedgerBusy, LedgerError)
