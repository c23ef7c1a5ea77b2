"""What the hosts that fork pieces share (:mod:`launch_scripts.runtime.forking`), the watch on
the process that started a piece (:mod:`launch_scripts.runtime.parent`) and the check of the
folders a piece writes into (:mod:`launch_scripts.runtime.folders`), each on its own.

The forks happen in a fresh interpreter (``python -c``), never in the test process: a child
runs the given function and leaves, and the script prints what its host saw."""

from __future__ import annotations

import json
import subprocess
import sys
import types
from pathlib import Path

import pytest

from launch_scripts.runtime.folders import folder_problem
from launch_scripts.runtime.forking import emit, fork_child
from launch_scripts.runtime.parent import parent_watch

FORKS = """
import os, signal, sys
from launch_scripts.runtime.forking import emit, exit_code, fork_child

def code(status):
    return exit_code(os.waitpid(fork_child("test host", status), 0)[1])

def raises():
    raise ValueError("child failed")

def killed():
    os.kill(os.getpid(), signal.SIGTERM)
    return 0

def talks():
    emit({"from": "child"})
    return 4

print("host", os.getpid(), flush=True)
emit({"returned": code(lambda: 3), "raised": code(raises), "killed": code(killed), "talked": code(talks)})
"""

WATCH = """
import os, sys
from launch_scripts.runtime.parent import parent_watch

go_r, go_w = os.pipe()  # the script to the grandchild: its parent is gone, look again
seen_r, seen_w = os.pipe()  # the grandchild to the middle process: it looked once
said_r, said_w = os.pipe()  # the grandchild to the script: what it saw, twice
middle = os.fork()
if middle == 0:
    me = os.getpid()
    if os.fork() == 0:
        alive = parent_watch(me)
        os.write(said_w, b"1" if alive() else b"0")
        os.write(seen_w, b".")
        os.read(go_r, 1)
        os.write(said_w, b"1" if alive() else b"0")
        os._exit(0)
    os.read(seen_r, 1)
    os._exit(0)  # the grandchild's parent dies while the grandchild lives on
os.waitpid(middle, 0)  # reaped: the grandchild was handed to another parent
os.write(go_w, b".")
print(os.read(said_r, 1).decode() + os.read(said_r, 1).decode())
"""


def _python(script: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=True
    )


def test_a_forked_child_leaves_with_its_code_as_subprocess_gives_it() -> None:
    """The child's return value is its exit code, a child that raised leaves with 1 and its
    traceback, one killed by a signal reads ``-N``; each child leaves without running the host's
    code after the fork (the host's lines appear once), and its JSON lines reach the same stdout."""
    done = _python(FORKS)
    lines = done.stdout.splitlines()
    assert len([line for line in lines if line.startswith("host ")]) == 1
    items = [json.loads(line) for line in lines if line.startswith("{")]
    assert items == [{"from": "child"}, {"returned": 3, "raised": 1, "killed": -15, "talked": 4}]
    assert "ValueError: child failed" in done.stderr


def test_no_fork_once_zenoh_is_imported(monkeypatch: pytest.MonkeyPatch) -> None:
    """A process that imported zenoh may hold a session a fork would hang on: it is refused,
    naming the host, before any fork."""
    monkeypatch.setitem(sys.modules, "zenoh", types.ModuleType("zenoh"))
    ran: list[int] = []

    def child() -> int:
        ran.append(1)
        return 0

    with pytest.raises(RuntimeError, match="the robot host imported zenoh before forking"):
        fork_child("the robot host", child)
    assert ran == []


def test_emit_writes_one_json_line_per_item(capsys: pytest.CaptureFixture[str]) -> None:
    emit({"piece": "hub", "pid": 7})
    emit({"exit": -9})
    assert capsys.readouterr().out == '{"piece": "hub", "pid": 7}\n{"exit": -9}\n'


def test_the_parent_watch_turns_false_once_the_parent_died() -> None:
    """A piece watches the process that started it: alive while it lives, not once it died and
    the piece was handed to another parent; without a parent to watch, always alive."""
    assert _python(WATCH).stdout.strip() == "10"
    assert parent_watch(None)()


def test_a_missing_folder_is_made_and_checked_by_a_write_that_leaves_nothing(tmp_path: Path) -> None:
    target = tmp_path / "runs" / "logs"
    assert folder_problem("--log-dir", target) is None
    assert target.is_dir() and list(target.iterdir()) == []
    assert folder_problem("--log-dir", target) is None  # an existing, empty folder too


def test_a_file_or_a_folder_under_a_file_is_named_in_one_line(tmp_path: Path) -> None:
    (tmp_path / "a-file").write_text("kept")
    problem = folder_problem("--work-dir", tmp_path / "a-file")
    assert problem == f"--work-dir {str(tmp_path / 'a-file')!r} is a file, not a folder"
    under = tmp_path / "a-file" / "logs"
    problem = folder_problem("--log-dir", under, what="logs")
    assert problem is not None and "\n" not in problem
    assert problem.startswith(f"--log-dir {str(under)!r}: cannot write logs there: ")
    assert (tmp_path / "a-file").read_text() == "kept"


def test_a_folder_that_exists_but_takes_no_files_is_found_by_the_write() -> None:
    """Existing is not enough: the check writes.  ``/proc/self`` exists for every process and
    takes no new file, even for root (whom permission bits would not stop)."""
    problem = folder_problem("--log-dir", "/proc/self", what="logs")
    assert problem is not None and problem.startswith("--log-dir '/proc/self': cannot write logs there: ")


REAPED = """
import json, os, sys
from launch_scripts.commands import fork_host

host = fork_host._Host()
host.start({"start": 0, "argv": ["hub", "--help"], "cwd": sys.argv[1], "log": sys.argv[2]})
while host.children:
    host.reap()  # the piece prints its help and exits 0
signalled = []
os.kill = lambda pid, sig: signalled.append(pid)
os.killpg = lambda pid, sig: signalled.append(pid)
host.signal({"signal": 0, "number": 15})
host.signal({"signal": 0, "number": 15, "group": True})
print(json.dumps({"signalled": signalled}))
"""


def test_the_fork_host_never_signals_a_piece_it_reaped(tmp_path: Path) -> None:
    """Once the host reaped a piece, the piece's pid may be another process's: a signal the
    runner asks for then goes nowhere.  The host answers on stdout in JSON lines: its start and
    exit reports, then what this script prints."""
    log = tmp_path / "hub.log"
    done = subprocess.run(
        [sys.executable, "-c", REAPED, str(tmp_path), str(log)],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    items = [json.loads(line) for line in done.stdout.splitlines()]
    assert items[0]["started"] == 0 and items[1] == {"exited": 0, "code": 0}
    assert items[-1] == {"signalled": []}
    assert "usage: meetmarket hub" in log.read_text()
