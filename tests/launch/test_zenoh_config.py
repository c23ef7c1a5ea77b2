"""One zenoh configuration for every process: defaults, flags, user files, clear errors."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import zenoh

from launch_scripts.runtime.zenoh_config import (
    ZenohConfigError,
    ZenohSettings,
    add_zenoh_arguments,
    build_config,
    config_from_args,
    settings_from_args,
    settings_to_argv,
)


def value(config: zenoh.Config, key: str) -> Any:
    return json.loads(config.get_json(key))


def parse(argv: list[str], **kwargs: Any) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_zenoh_arguments(parser, **kwargs)
    return parser.parse_args(argv)


def test_defaults_are_loopback_peer_no_multicast_fast_open_short_lease() -> None:
    config = build_config(ZenohSettings())
    assert value(config, "mode") == "peer"
    assert value(config, "listen/endpoints") == ["tcp/127.0.0.1:0"]
    assert value(config, "scouting/multicast/enabled") is False
    assert value(config, "scouting/delay") == 0
    assert value(config, "transport/link/tx/lease") == 1000
    assert value(config, "transport/link/tx/keep_alive") == 4
    assert value(config, "transport/shared_memory/enabled") is False  # no 16 MB segment per robot


def test_a_client_connects_does_not_listen_and_waits_for_its_router() -> None:
    config = build_config(ZenohSettings(mode="client", connect=("tcp/127.0.0.1:7447",)))
    assert value(config, "connect/endpoints") == ["tcp/127.0.0.1:7447"]
    assert value(config, "connect/timeout_ms") == 10_000
    assert value(config, "listen/endpoints") != ["tcp/127.0.0.1:0"]


def test_a_client_without_anything_to_connect_to_is_refused_clearly() -> None:
    with pytest.raises(ZenohConfigError, match="--connect"):
        build_config(ZenohSettings(mode="client"))


def test_flags_build_the_settings_and_round_trip_to_a_child_argv() -> None:
    args = parse(
        [
            "--mode",
            "client",
            "--connect",
            "tcp/127.0.0.1:9",
            "--connect",
            "unixsock-stream//tmp/x.sock",
            "--lease-ms",
            "500",
        ]
    )
    settings = settings_from_args(args)
    assert settings.connect == ("tcp/127.0.0.1:9", "unixsock-stream//tmp/x.sock")
    assert settings.lease_ms == 500
    again = settings_from_args(parse(settings_to_argv(settings)))
    assert again == settings


def test_the_default_connect_endpoint_applies_only_without_flags_or_file() -> None:
    args = parse([], default_connect=["tcp/127.0.0.1:7447"])
    assert settings_from_args(args).connect == ("tcp/127.0.0.1:7447",)
    args = parse(["--connect", "tcp/127.0.0.1:1"], default_connect=["tcp/127.0.0.1:7447"])
    assert settings_from_args(args).connect == ("tcp/127.0.0.1:1",)


def test_a_user_file_is_the_base_and_flags_override_it(tmp_path: Path) -> None:
    path = tmp_path / "z.json5"
    path.write_text(
        "{ mode: 'client', connect: { endpoints: ['tcp/10.0.0.1:7447'] },"
        " transport: { link: { tx: { lease: 3000 } } } }"
    )
    config = config_from_args(parse(["--zenoh-config", str(path)]))
    assert value(config, "mode") == "client"
    assert value(config, "connect/endpoints") == ["tcp/10.0.0.1:7447"]
    assert value(config, "transport/link/tx/lease") == 3000  # the file's choice is kept
    assert value(config, "scouting/multicast/enabled") is False  # left default: ours applies
    config = config_from_args(parse(["--zenoh-config", str(path), "--mode", "peer"]))
    assert value(config, "mode") == "peer"


def test_an_invalid_file_names_the_file_and_the_problem(tmp_path: Path) -> None:
    path = tmp_path / "bad.json5"
    path.write_text("{ mode: 'peer', colour: 'blue' }")
    with pytest.raises(ZenohConfigError) as info:
        build_config(ZenohSettings(config_file=path))
    message = str(info.value)
    assert "bad.json5" in message and "colour" in message
    assert ".rs:" not in message  # no Rust source locations


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("{\n", "expected identifier or string (at line 2, column 1)"),
        (
            '{"mode": "banana"}',
            "unknown variant `banana`, expected one of `router`, `peer`, `client` (at line 1, column 10)",
        ),
    ],
    ids=["syntax", "value"],
)
def test_an_invalid_file_is_one_line_without_zenohs_internals(tmp_path: Path, text: str, reason: str) -> None:
    # before: a syntax error was zenoh's five-line drawing of the line, a bad value its Rust
    # ``Message { msg: ..., location: Some(Location { ... }) }``
    path = tmp_path / "bad.json5"
    path.write_text(text)
    with pytest.raises(ZenohConfigError) as info:
        build_config(ZenohSettings(config_file=path))
    assert str(info.value) == f"zenoh config file {str(path)!r} is invalid: {reason}"


def test_a_directory_or_a_device_is_not_called_missing(tmp_path: Path) -> None:
    with pytest.raises(ZenohConfigError, match="is a directory"):
        build_config(ZenohSettings(config_file=tmp_path))
    with pytest.raises(ZenohConfigError, match="is not a file"):
        build_config(ZenohSettings(config_file=Path("/dev/null")))


def test_a_missing_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(ZenohConfigError, match=r"nope\.json5.*does not exist"):
        build_config(ZenohSettings(config_file=tmp_path / "nope.json5"))


def test_a_bad_endpoint_or_key_names_the_key() -> None:
    with pytest.raises(ZenohConfigError, match="unknown key"):
        build_config(ZenohSettings(extra={"transport/link/tx/leese": 1}))
    with pytest.raises(ZenohConfigError, match="mode"):
        build_config(ZenohSettings(mode="boss"))


def test_the_config_opens_a_working_session() -> None:
    # In a child process: a process that opened a zenoh session must never fork afterwards,
    # and other tests in this worker might.
    code = (
        "import zenoh\n"
        "from launch_scripts.runtime.zenoh_config import ZenohSettings, build_config\n"
        "with zenoh.open(build_config(ZenohSettings())) as s:\n"
        "    print(s.info.zid())\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=Path(__file__).resolve().parents[2],
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip()


def test_a_default_listen_endpoint_applies_to_peers_not_to_clients() -> None:
    peer = settings_from_args(parse([], default_listen=["tcp/127.0.0.1:7447"]))
    assert peer.listen == ("tcp/127.0.0.1:7447",)
    client = settings_from_args(
        parse(["--mode", "client", "--connect", "tcp/127.0.0.1:1"], default_listen=["tcp/127.0.0.1:7447"])
    )
    assert client.listen is None
    explicit = settings_from_args(
        parse(["--listen", "tcp/127.0.0.1:9"], default_listen=["tcp/127.0.0.1:7447"])
    )
    assert explicit.listen == ("tcp/127.0.0.1:9",)


def test_the_lease_must_be_positive() -> None:
    with pytest.raises(ZenohConfigError, match="--lease-ms"):
        settings_from_args(parse(["--lease-ms", "0"]))


def test_connect_alone_makes_a_peer_by_default_process_a_client_of_that_hub() -> None:
    # The multi-host commands: `auctioneer --connect tcp/HUB:P`, `agent --connect tcp/HUB:P`.
    args = parse(["--connect", "tcp/10.0.0.5:7447"], default_listen=["tcp/127.0.0.1:7447"])
    config = config_from_args(args)
    assert value(config, "mode") == "client"
    assert value(config, "connect/endpoints") == ["tcp/10.0.0.5:7447"]
    assert settings_from_args(args).listen is None, "a client listens on nothing"


@pytest.mark.parametrize(
    ("argv", "kwargs", "mode"),
    [
        (["--connect", "tcp/10.0.0.5:7447", "--mode", "peer"], {}, "peer"),  # asked for
        (["--connect", "tcp/10.0.0.5:7447", "--listen", "tcp/0.0.0.0:7448"], {}, "peer"),  # listens
        (["--connect", "tcp/10.0.0.5:7447"], {"default_mode": "router"}, "router"),  # a hub stays one
        ([], {"default_connect": ["tcp/127.0.0.1:7447"]}, "peer"),  # one machine, the defaults
    ],
)
def test_connect_means_client_only_when_nothing_else_is_asked_for(
    argv: list[str], kwargs: dict[str, Any], mode: str
) -> None:
    assert value(config_from_args(parse(argv, **kwargs)), "mode") == mode


def test_a_config_files_mode_wins_over_the_connect_rule(tmp_path: Path) -> None:
    path = tmp_path / "z.json5"
    path.write_text("{ mode: 'peer' }")
    args = parse(["--zenoh-config", str(path), "--connect", "tcp/10.0.0.5:7447"])
    assert value(config_from_args(args), "mode") == "peer"
