r"""The auctioneer's durable ledger: its journal (:mod:`auctioneer.journal`) in one SQLite file.

``meetmarket auctioneer --state FILE`` keeps here every event the market handled, in order, and
what a restart needs besides: the swarm, a digest of the scenario, the market clock (epoch, time
scale), the message-id prefix of the first life and the fencing term of the latest.  A restarted
auctioneer with the same file replays the events and resumes the same run: the same clock, the
same ids continuing, one term more.

Why it survives ``kill -9``: the file is in WAL mode, and a record is *durable* when its
transaction has committed, which the driver does before any message the event caused is sent
(write-ahead; :class:`~protocol.actions.Persist`); records that caused no message ride along with
the next commit.  A commit appends the transaction's pages to the ``-wal`` file with ``write()``
before it returns, and a killed process loses nothing the kernel already has: with WAL,
``synchronous=NORMAL`` (the default, :data:`SYNC_MODES`) survives ``kill -9`` of the auctioneer.
What it does not survive is the *machine* failing (power cut, kernel crash) before the kernel
wrote its page cache out: the last commits may then be lost, never the file's consistency.
``synchronous=FULL`` (``--state-sync full``) also ``fsync``\ s every commit and survives that,
at a price measured here of about 5 ms per commit (against 0.04 ms), paid before every award and
call for bids, out of bid windows of 100 ms.  A transaction torn by a crash has no valid WAL
checksum and SQLite drops it on the next open: the ledger is always a prefix of what happened,
never a mix.

One auctioneer at a time: the ledger takes an exclusive ``flock`` on ``FILE.lock`` for as long as
it is open (the kernel drops it when the process dies, ``kill -9`` included); a second opener
gets :class:`LedgerBusy`.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import sqlite3
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

SCHEMA_VERSION = 1
SYNC_MODES = ("normal", "full")
"""SQLite ``synchronous`` settings a ledger may use: ``normal`` survives the process dying
(``kill -9``), ``full`` also the machine (see the module docstring)."""


class LedgerError(RuntimeError):
    """The ledger file cannot be used (names the file and what is wrong with it)."""


class LedgerBusy(LedgerError):
    """Another live process has the ledger open."""


@dataclass(frozen=True, slots=True)
class LedgerLife:
    """What the ledger says about the run it holds (``None``/0 before the first start)."""

    epoch: float | None
    """The market clock's epoch (Unix s), fixed by the first life."""
    time_scale: float | None
    msg_prefix: str | None
    """The first life's message-id prefix, kept by every later life."""
    term: int
    """The latest life's fencing term (0: no life yet)."""
    records: int
    clock_epoch: float | None = None
    """The epoch of the clock last announced (a held clock moves it on), if it was recorded."""
    held_at: float | None = None
    """The market time (s) that clock stood at, ``None`` if it ran."""


def scenario_digest(text: str) -> str:
    """A short digest of a scenario's TOML: a ledger is only for the scenario that wrote it."""
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class Ledger:
    """The ledger at ``path`` for swarm ``swarm`` and scenario digest ``digest``.

    Opening it creates the file if needed and takes the lock; :class:`LedgerBusy` if another
    process holds it, :class:`LedgerError` if the file belongs to another swarm or scenario or
    is not a ledger.  Use it as a context manager, or call :meth:`close`.
    """

    def __init__(self, path: Path | str, *, swarm: str, digest: str, sync: str = "normal") -> None:
        if sync not in SYNC_MODES:
            raise LedgerError(f"ledger sync mode must be one of {', '.join(SYNC_MODES)}, got {sync!r}")
        self.path = Path(path)
        self.sync = sync
        self._pending = 0
        self._clock: tuple[float, float | None] | None = None
        self._lock = self._take_lock()
        try:
            self._db = self._connect()
            self._check_owner(swarm, digest)
        except BaseException:
            self._release_lock()
            raise

    # ---- opening

    def _take_lock(self) -> IO[str]:
        lock_path = self.path.with_name(self.path.name + ".lock")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            handle = open(lock_path, "a+", encoding="utf-8")  # noqa: SIM115 (held while open)
        except OSError as error:
            raise LedgerError(f"{self.path}: cannot open its lock file: {error.strerror}") from None
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            handle.close()
            raise LedgerBusy(
                f"{self.path} is in use by another auctioneer (pid {holder}): one auctioneer per ledger"
            ) from None
        handle.seek(0)
        handle.truncate()
        handle.write(str(os.getpid()))
        handle.flush()
        return handle

    def _release_lock(self) -> None:
        with contextlib.suppress(OSError):
            fcntl.flock(self._lock, fcntl.LOCK_UN)
        self._lock.close()

    def _connect(self) -> sqlite3.Connection:
        try:
            db = sqlite3.connect(self.path, isolation_level=None, check_same_thread=False)
            mode = db.execute("PRAGMA journal_mode=WAL").fetchone()[0]
            if mode != "wal":
                raise LedgerError(f"{self.path}: SQLite refused WAL mode here (got {mode!r})")
            db.execute(f"PRAGMA synchronous={self.sync.upper()}")
            db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
            db.execute("CREATE TABLE IF NOT EXISTS events (seq INTEGER PRIMARY KEY, record TEXT NOT NULL)")
        except sqlite3.DatabaseError as error:
            raise LedgerError(f"{self.path}: not a meetmarket ledger ({error})") from None
        return db

    def _check_owner(self, swarm: str, digest: str) -> None:
        meta = self._meta()
        if not meta:
            with self._transaction():
                self._set_meta(schema=SCHEMA_VERSION, swarm=swarm, scenario=digest, term=0)
            return
        if meta.get("schema") != SCHEMA_VERSION:
            raise LedgerError(f"{self.path}: ledger schema {meta.get('schema')!r}, this is {SCHEMA_VERSION}")
        if meta.get("swarm") != swarm:
            raise LedgerError(f"{self.path} holds a market of swarm {meta.get('swarm')!r}, not {swarm!r}")
        if meta.get("scenario") != digest:
            raise LedgerError(
                f"{self.path} was written for another scenario (digest {meta.get('scenario')}, this "
                f"one is {digest}): give each scenario its own --state file"
            )

    # ---- reading

    def _meta(self) -> dict[str, object]:
        return {k: json.loads(v) for k, v in self._db.execute("SELECT key, value FROM meta")}

    def life(self) -> LedgerLife:
        """The run this ledger holds, as of its last commit."""
        meta = self._meta()
        (count,) = self._db.execute("SELECT COUNT(*) FROM events").fetchone()
        epoch, scale, prefix, term = (meta.get(k) for k in ("epoch", "time_scale", "msg_prefix", "term"))
        clock_epoch, held_at = meta.get("clock_epoch"), meta.get("held_at")
        return LedgerLife(
            epoch=float(epoch) if isinstance(epoch, int | float) else None,
            time_scale=float(scale) if isinstance(scale, int | float) else None,
            msg_prefix=prefix if isinstance(prefix, str) else None,
            term=term if isinstance(term, int) else 0,
            records=int(count),
            clock_epoch=float(clock_epoch) if isinstance(clock_epoch, int | float) else None,
            held_at=float(held_at) if isinstance(held_at, int | float) else None,
        )

    def records(self) -> list[str]:
        """Every committed record, in order."""
        return [record for (record,) in self._db.execute("SELECT record FROM events ORDER BY seq")]

    # ---- writing

    @contextlib.contextmanager
    def _transaction(self) -> Iterator[None]:
        self.commit()
        self._db.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")

    def _set_meta(self, **values: object) -> None:
        self._db.executemany(
            "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)",
            [(k, json.dumps(v)) for k, v in values.items()],
        )

    def begin_run(self, *, epoch: float, time_scale: float, msg_prefix: str) -> int:
        """Record the first life's clock and message-id prefix; returns its term (1)."""
        if self.life().epoch is not None:
            raise LedgerError(f"{self.path}: this ledger's run has begun already")
        with self._transaction():
            self._set_meta(epoch=epoch, time_scale=time_scale, msg_prefix=msg_prefix, term=1)
        return 1

    def next_life(self) -> int:
        """Start one more life of a begun run; returns its term (the last one plus one)."""
        term = self.life().term + 1
        with self._transaction():
            self._set_meta(term=term)
        return term

    def set_clock(self, epoch: float, held_at: float | None) -> None:
        """Record the market clock as announced (epoch, and the market time it stands at, or
        ``None``): a held clock moves its epoch on, and a restart must go on from there.  Only a
        change is written (it commits the records waiting before it)."""
        if self._clock == (epoch, held_at):
            return
        self._clock = (epoch, held_at)
        with self._transaction():
            self._set_meta(clock_epoch=epoch, held_at=held_at)

    def append(self, record: str, *, durable: bool) -> None:
        """Add ``record`` after the others; with ``durable``, commit it and every record before."""
        if not self._pending:
            self._db.execute("BEGIN IMMEDIATE")
        self._db.execute("INSERT INTO events (record) VALUES (?)", (record,))
        self._pending += 1
        if durable:
            self.commit()

    def commit(self) -> None:
        """Make every appended record durable."""
        if self._pending:
            self._db.execute("COMMIT")
            self._pending = 0

    def close(self) -> None:
        self.commit()
        self._db.close()
        self._release_lock()

    def __enter__(self) -> Ledger:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
