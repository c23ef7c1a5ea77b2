"""Held-out bad values for the live pieces' flags, ``meetmarket keys`` and ``meetmarket meet``:
each refused in one line naming the flag and the value, exit 2, before anything starts, and a
failed ``meetmarket keys --force`` leaves the key set it would have replaced as it was.

Before, ``run --time-scale 1e-308`` and ``run --lease-ms 1`` started a swarm that never ended
(the flags below add ``--timeout`` only so that such a run ends; so did ``run --hang
auctioneer@T`` without a resume: robots gave up after their patience, the run after its
timeout), ``--timeout -1`` started the
whole swarm to fail after it, NaN waits waited for ever, a failed ``keys --force`` left a new
``ca.pem`` beside the old certificates (no piece could connect again), and ``meet --world`` of a
binary file or 2,000 ``--movers`` was a traceback or a search that never ended.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import pytest

from launch_scripts.cli import main
from launch_scripts.runtime.credentials import read_key_set
from tests.support.cli_errors import assert_one_line, run_cli

HUB = "tls/127.0.0.1:17093"


RUN = ["run", "small", "--insecure", "--no-progress", "--quiet"]
MEETMARKET = Path(sys.executable).parent / "meetmarket"
AGENT_COMMAND = f"{MEETMARKET} agent --keys {{keys}} --id {{id}} --scenario {{scenario}} --stay"
AUCTIONEER = ["auctioneer", "--scenario", "small", "--insecure"]
AGENT = ["agent", "--id", "r1", "--scenario", "small", "--insecure"]


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        ([*RUN, "--time-scale", "1e-308", "--timeout", "5"], ("--time-scale", "1e-308")),
        ([*RUN, "--time-scale", "1e7", "--timeout", "5"], ("--time-scale", "1e+07")),
        ([*RUN, "--lease-ms", "1", "--timeout", "5"], ("--lease-ms", "got 1")),
        ([*RUN, "--lease-ms", str(10**20), "--timeout", "5"], ("--lease-ms", str(10**20))),
        ([*RUN, "--timeout", "-1"], ("--timeout", "-1")),
        ([*RUN, "--timeout", "nan"], ("--timeout", "nan")),
        ([*RUN, "--timeout", "0"], ("--timeout", "got 0")),
        ([*RUN, "--hold-limit", "1e308", "--timeout", "5"], ("--hold-limit", "1e+308")),
        ([*RUN, "--kill", "r9@3", "--timeout", "5"], ("--kill 'r9'", "no such robot")),
        ([*RUN, "--hang", "auctioneer@1", "--timeout", "5"], ("--hang auctioneer@T", "auctioneer@T+W")),
        ([*AUCTIONEER, "--time-scale", "1e-308"], ("--time-scale",)),
        ([*AUCTIONEER, "--wait-robots", "nan"], ("--wait-robots", "nan")),
        ([*AUCTIONEER, "--wait-robots", "-1"], ("--wait-robots", "-1")),
        ([*AGENT, "--clock-timeout", "nan"],
         ("--clock-timeout", "nan")),
        ([*AGENT, "--clock-timeout", "-1"],
         ("--clock-timeout", "-1")),
        ([*AGENT, "--lease-ms", "5"], ("--lease-ms", "got 5")),
        (["conformance", "--agent", AGENT_COMMAND,
          "--time-scale", "1e-9"], ("--time-scale", "1e-09")),
        (["conformance", "--agent", AGENT_COMMAND,
          "--timeout", "nan"], ("--timeout", "nan")),
    ],
)  # fmt: skip
def test_a_live_flag_that_makes_a_run_that_cannot_end_is_one_line(
    args: list[str], needles: tuple[str, ...], capsys: pytest.CaptureFixture[str]
) -> None:
    assert_one_line(*run_cli(args, capsys), *needles)


def test_a_bad_connect_endpoint_says_what_zenoh_expects_without_its_internals(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, err = run_cli([*AGENT, "--connect", "bogus"], capsys)
    assert_one_line(code, err, "--connect", "bogus", "<protocol>/<address>")
    assert "Json5Err" not in err and ".rs:" not in err


def _digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--hub", "tls/\u00fc.example:7447"], ("hub endpoint", "\u00fc.example", "punycode")),
        (["--host", "a b"], ("--host", "'a b'")),
        (["--hub", "tls/127.0.0.1:99999"], ("hub endpoint", "99999", "1 to 65535")),
        (["--hub", "tls/127.0.0.1:0"], ("hub endpoint", "got 0")),
        (["--ca-key", "{tmp}"], ("--ca-key", "is a directory")),
    ],
)
def test_a_failed_keys_force_leaves_the_key_set_it_would_replace_untouched(
    args: list[str], needles: tuple[str, ...], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "keys"
    assert main(["keys", "small", "--out", str(out), "--hub", HUB]) == 0
    before = _digests(out)
    capsys.readouterr()
    argv = [a.replace("{tmp}", str(tmp_path)) for a in args]
    assert_one_line(
        *run_cli(["keys", "small", "--out", str(out), "--hub", HUB, *argv, "--force"], capsys), *needles
    )
    assert _digests(out) == before
    assert read_key_set(out).hub == HUB
    fresh = tmp_path / "fresh"  # and into a new folder: no partial set (a lone ca.pem) is left
    assert_one_line(*run_cli(["keys", "small", "--out", str(fresh), "--hub", HUB, *argv], capsys), *needles)
    assert not fresh.exists() or not [p for p in fresh.iterdir() if not p.name.startswith(".")]


def test_keys_force_replaces_the_whole_set_and_keeps_the_ca_key_outside(tmp_path: Path) -> None:
    out, ca_key = tmp_path / "keys", tmp_path / "ca.key"
    assert main(["keys", "small", "--out", str(out), "--hub", HUB]) == 0
    before = _digests(out)
    ipv6 = "tls/[::1]:17094"
    assert main(["keys", "small", "--out", str(out), "--hub", ipv6, "--host", "hub.local", "--force",
                 "--ca-key", str(ca_key)]) == 0  # fmt: skip
    after = _digests(out)
    assert set(after) == set(before) and all(after[name] != before[name] for name in before)
    assert read_key_set(out).hub == ipv6 and ca_key.is_file()
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []  # no staging folder left


def test_meet_with_a_binary_world_file_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    world = tmp_path / "world.toml"
    world.write_bytes(b"\x97\xff\x00garbage")
    code, err = run_cli(
        ["meet", "--world", str(world), "--a", "0,0", "--ka", "1", "--b", "1,0", "--kb", "1"], capsys
    )
    assert_one_line(code, err, "--world", str(world), "not UTF-8")


def test_meet_with_a_world_of_too_many_vertices_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    square = "[[{x}, 0], [{x}.5, 0], [{x}.5, 0.5], [{x}, 0.5]]"
    obstacles = ", ".join(square.format(x=10 + 2 * i) for i in range(251))  # 1,004 vertices
    world = tmp_path / "world.toml"
    world.write_text(f"[world]\nbounds = [0, -10, 600, 10]\nobstacles = [{obstacles}]\n")
    code, err = run_cli(
        ["meet", "--world", str(world), "--a", "0,5", "--ka", "1", "--b", "1,5", "--kb", "1"], capsys
    )
    assert_one_line(code, err, "world.obstacles", "1004", "at most 1000")


def test_meet_gathers_at_most_a_gather_tasks_team(capsys: pytest.CaptureFixture[str]) -> None:
    many = ";".join(f"{i},0,1" for i in range(2000))
    assert_one_line(*run_cli(["meet", "--movers", many], capsys), "--movers", "at most 8", "got 2000")
    eight = ";".join(f"{i},{i % 3},1" for i in range(8))
    assert run_cli(["meet", "--movers", eight, "--json"], capsys)[0] == 0


@pytest.mark.parametrize("under", [False, True], ids=["a directory", "under a file"])
def test_an_auctioneer_state_file_that_cannot_be_a_ledger_names_the_flag(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], under: bool
) -> None:
    # before: "DIR: not a meetmarket ledger (unable to open database file)" and "FILE/x: cannot
    # open its lock file: File exists", neither naming the flag nor what is wrong with the path
    (tmp_path / "a-file").write_text("not a folder")
    state = tmp_path / "a-file" / "ledger.db" if under else tmp_path
    code, err = run_cli([*AUCTIONEER, "--wait-robots", "1", "--state", str(state)], capsys)
    assert_one_line(code, err, f"--state {state}", "a file, not a folder" if under else "is a directory")
    assert (tmp_path / "a-file").read_text() == "not a folder"
