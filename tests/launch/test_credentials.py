"""``meetmarket keys``, ``--keys``/``--insecure`` and the hub's access control, without a network."""

from __future__ import annotations

import json
import stat
from pathlib import Path
from typing import Any

import pytest
from cryptography import x509

from launch_scripts.cli import main
from launch_scripts.runtime.access_control import access_control
from launch_scripts.runtime.credentials import CredentialsError, read_key_set, write_swarm_keys
from launch_scripts.runtime.zenoh_config import ZenohSettings, build_config
from protocol import keys
from protocol.actions import BROADCAST, Send
from tests.support.strategies import EXAMPLES


def test_keys_writes_one_identity_per_piece_with_secrets_private(tmp_path: Path, capsys: Any) -> None:
    out = tmp_path / "keys"
    assert main(["keys", "small", "--out", str(out), "--hub", "tls/127.0.0.1:17000"]) == 0
    assert "hub, auctioneer, watch, r1, r2" in capsys.readouterr().out
    assert stat.S_IMODE(out.stat().st_mode) == 0o700
    for identity in ("hub", "auctioneer", "watch", "r1", "r2"):
        for secret in (f"{identity}.key", f"{identity}.json5"):
            assert stat.S_IMODE((out / secret).stat().st_mode) == 0o600, secret
        cert = x509.load_pem_x509_certificate((out / f"{identity}.pem").read_bytes())
        assert cert.subject.get_attributes_for_oid(x509.NameOID.COMMON_NAME)[0].value == identity
        build_config(ZenohSettings(config_file=out / f"{identity}.json5"))  # zenoh accepts it
    assert not list(out.glob("ca.key")) and not list(out.glob("*ca*.key"))
    key_set = read_key_set(out)
    assert (key_set.swarm, key_set.hub, key_set.robots) == ("small", "tls/127.0.0.1:17000", ("r1", "r2"))
    robot = json.loads((out / "r1.json5").read_text())
    assert robot["mode"] == "client" and robot["transport"]["link"]["protocols"] == ["tls"]
    assert robot["connect"]["endpoints"] == ["tls/127.0.0.1:17000"]
    hub = json.loads((out / "hub.json5").read_text())
    assert hub["mode"] == "router" and hub["access_control"]["default_permission"] == "deny"
    assert hub["transport"]["link"]["tls"]["enable_mtls"] is True
    # a second run does not silently replace the keys
    assert main(["keys", "small", "--out", str(out)]) == 2
    assert "already holds keys" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--hub", "tcp/127.0.0.1:7447"], "must be tls/HOST:PORT"),
        (["--robots", "0"], "robots"),
        (["--swarm", "a/b"], "swarm id"),
    ],
)
def test_keys_refuses_bad_input_in_one_line(
    tmp_path: Path, capsys: Any, argv: list[str], message: str
) -> None:
    assert main(["keys", "small", "--out", str(tmp_path / "k"), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err


def test_the_ca_key_is_kept_only_outside_the_keys_folder(tmp_path: Path) -> None:
    with pytest.raises(CredentialsError, match="must not be inside"):
        write_swarm_keys(tmp_path / "k", "s", ["r1"], "tls/127.0.0.1:1", ca_key_out=tmp_path / "k" / "ca.key")
    write_swarm_keys(tmp_path / "k", "s", ["r1"], "tls/127.0.0.1:1", ca_key_out=tmp_path / "ca.key")
    assert stat.S_IMODE((tmp_path / "ca.key").stat().st_mode) == 0o600


@pytest.mark.parametrize(
    ("robots", "clash"),
    [
        (["ca", "r2"], "the CA certificate"),  # ca.pem
        (["CA"], "the CA certificate"),
        (["r1", "R1"], "identity 'r1'"),
        (["Hub"], "identity 'hub'"),
    ],
)
def test_a_robot_whose_files_would_overwrite_others_is_refused(
    tmp_path: Path, robots: list[str], clash: str
) -> None:
    with pytest.raises(CredentialsError, match="would overwrite") as info:
        write_swarm_keys(tmp_path / "k", "s", robots, "tls/127.0.0.1:1")
    assert clash in str(info.value)
    assert not (tmp_path / "k").exists()  # refused before anything was written


def test_keys_for_a_scenario_with_a_robot_named_ca_are_refused_in_one_line(
    tmp_path: Path, capsys: Any
) -> None:
    scenario = tmp_path / "ca.toml"
    scenario.write_text(
        'name = "ca"\nseed = 1\n[world]\nbounds = [0, 0, 10, 10]\n'
        '[[robots]]\nid = "ca"\nposition = [1, 1]\nspeed = 1.0\n'
        '[[tasks]]\nid = "v1"\nkind = "visit"\nlocation = [5, 5]\n'
    )
    assert main(["keys", str(scenario), "--out", str(tmp_path / "k")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "robot id 'ca'" in err and "ca.pem" in err, err


def test_reserved_ids_cannot_be_robots(tmp_path: Path) -> None:
    for reserved in ("hub", "watch", "auctioneer"):
        with pytest.raises(CredentialsError, match="reserved"):
            write_swarm_keys(tmp_path / reserved, "s", [reserved], "tls/127.0.0.1:1")


@pytest.mark.parametrize(
    "piece", [["hub"], ["auctioneer", "--scenario", "small"], ["agent", "--id", "r1", "--scenario", "small"]]
)
def test_a_piece_without_credentials_refuses_to_start_in_one_line(capsys: Any, piece: list[str]) -> None:
    assert main(piece) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no credentials: give --keys DIR" in err[0] and "--insecure" in err[0]


def test_keys_flags_that_cannot_work_are_refused(tmp_path: Path, capsys: Any) -> None:
    out = tmp_path / "keys"
    assert main(["keys", "small", "--out", str(out)]) == 0
    agent = ["agent", "--id", "r1", "--scenario", "small", "--keys", str(out)]
    cases = [
        ([*agent, "--connect", "tcp/127.0.0.1:7447"], "with --keys every link is TLS"),
        ([*agent, "--insecure"], "not both"),
        ([*agent, "--swarm", "other"], "holds keys for swarm 'small'"),
        (["agent", "--id", "r1", "--scenario", "small", "--keys", str(tmp_path)], "is not a keys folder"),
    ]
    for argv, message in cases:
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err, (argv, err)


def _allowed(acl: dict[str, Any], identity: str, flow: str, message: str) -> list[str]:
    policy = next(p for p in acl["policies"] if identity in p["subjects"])
    rules = [r for r in acl["rules"] if r["id"] in policy["rules"]]
    return [k for r in rules if flow in r["flows"] and message in r["messages"] for k in r["key_exprs"]]


def _covers(pattern: str, key: str) -> bool:
    p, k = pattern.split("/"), key.split("/")
    if p[-1] == "**":
        return k[: len(p) - 1] == p[:-1] or all(a in ("*", b) for a, b in zip(p[:-1], k, strict=False))
    return len(p) == len(k) and all(a in ("*", b) for a, b in zip(p, k, strict=True))


@pytest.mark.parametrize(
    "kind", ["robot_state", "bids", "team_invite", "team_reply", "award_ack", "task_progress"]
)
@pytest.mark.parametrize("to", ["auctioneer", "r2", BROADCAST])
def test_a_robot_may_put_only_on_keys_that_name_it(kind: str, to: str) -> None:
    acl = access_control("s1", ["r1", "r2"], observers=["watch"])
    message = EXAMPLES[kind]
    own = keys.key_for_send("s1", Send(to=to, message=message), sender="r1")
    theirs = keys.key_for_send("s1", Send(to=to, message=message), sender="r2")
    says = _allowed(acl, "r1", "ingress", "put")
    assert any(_covers(k, own) for k in says), own
    assert not any(_covers(k, theirs) for k in says), theirs
    for auctioneers in (
        keys.broadcast_key("s1"),
        keys.clock_key("s1"),
        keys.robot_inbox_key("s1", "r2", "auctioneer"),
        keys.market_closed_key("s1"),
    ):
        assert not any(_covers(k, auctioneers) for k in says)
    assert _allowed(acl, "watch", "ingress", "put") == []


def test_only_the_auctioneer_closes_the_market_and_every_robot_hears_it() -> None:
    acl = access_control("s1", ["r1", "r2"], observers=["watch"])
    closed, clock = keys.market_closed_key("s1"), keys.clock_key("s1")
    assert any(_covers(k, closed) for k in _allowed(acl, "auctioneer", "ingress", "put"))
    for robot in ("r1", "r2"):
        assert any(_covers(k, closed) for k in _allowed(acl, robot, "egress", "put"))
        assert any(_covers(k, closed) for k in _allowed(acl, robot, "ingress", "declare_subscriber"))
    # the auctioneer hears other auctioneers' clocks (the lower life stands down) and tokens
    assert any(_covers(k, clock) for k in _allowed(acl, "auctioneer", "egress", "put"))
    token = keys.auctioneer_alive_key("s1")
    assert any(_covers(k, token) for k in _allowed(acl, "auctioneer", "ingress", "liveliness_query"))


def test_identities_must_be_unique() -> None:
    with pytest.raises(ValueError, match="appear twice"):
        access_control("s1", ["r1", "r1"])


@pytest.mark.parametrize(
    ("summary", "message"),
    [
        ("[]", "expected an object, got list"),
        ('{"swarm": 5}', "'swarm' must be a string, got 5"),
        ('{"swarm": "s", "robots": []}', "'hub' must be a string, got nothing"),
        ('{"swarm": "s", "hub": "tls/127.0.0.1:1", "robots": [1]}', "'robots' must list robot ids"),
    ],
)
def test_a_broken_swarm_summary_names_its_field_not_a_python_exception(
    tmp_path: Path, summary: str, message: str
) -> None:
    (tmp_path / "swarm.json").write_text(summary)
    with pytest.raises(CredentialsError) as info:
        read_key_set(tmp_path)
    assert message in str(info.value) and "Error" not in str(info.value), info.value


@pytest.mark.parametrize(
    ("broken", "message"),
    [
        ("ca.pem", "is not the swarm's CA certificate in PEM form"),
        ("r1.pem", "is not the certificate of 'r1' in PEM form"),
        ("r1.key", "is not the private key of 'r1' in PEM form"),
    ],
)
def test_a_garbled_certificate_or_key_is_named_before_any_piece_starts(
    tmp_path: Path, capsys: Any, broken: str, message: str
) -> None:
    # before: the piece started and, its TLS config unusable, failed after its 10 s connect
    # timeout with "Unable to connect", naming no file
    key_dir = tmp_path / "keys"
    assert main(["keys", "small", "--out", str(key_dir), "--hub", "tls/127.0.0.1:17094"]) == 0
    (key_dir / broken).write_text("not a PEM file\n")
    with pytest.raises(CredentialsError, match=message):
        read_key_set(key_dir).config_file("r1")
    capsys.readouterr()
    assert main(["run", "small", "--keys", str(key_dir), "--no-progress", "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(key_dir / broken) in err[0] and message in err[0], err
