"""One zenoh configuration for every meetmarket process, and the command-line flags that shape it.

Every process (hub, auctioneer, robot) builds its ``zenoh.Config`` here, so they all agree on the
things that matter for the market (each measured with zenoh 1.x):

- multicast scouting is off (it may not work in sandboxes; endpoints are explicit), and
  ``scouting/delay`` is 0 ms (the default 500 ms would delay every open);
- ``transport/link/tx/lease`` is 1000 ms with 4 keep-alives per lease, on *every* process: a hung
  robot's liveliness token disappears about one second after it stops answering;
- peers and routers listen on loopback only, unless told otherwise;
- zenoh's shared-memory transport is off: with it on, every message above 3 KB (a call for bids
  to 50 robots) goes through the sender's 16 MB shared segment, which every receiver then maps,
  16 MB more RSS per robot process, for messages the socket carries in microseconds;
- a client waits ``connect_timeout`` seconds for its router instead of failing at once, and once
  open retries a lost router every 100 ms, doubling up to 1 s (:data:`CONNECT_RETRY`; zenoh's
  default starts at 1 s and backs off to 4 s): a restarted hub has its clients back within about
  a second.  The retry never gives up once the session is open (``connect/exit_on_failure``
  applies to the first connection only; measured with zenoh 1.10 after a 14 s outage);
- ``--connect`` without ``--mode`` or ``--listen`` makes a peer-by-default process (auctioneer,
  robot) a *client* of that endpoint: every message goes through the hub, so pieces on different
  hosts never need each other's addresses (a peer would pass its own, often loopback, addresses
  around, and other hosts cannot reach them).

A user's own JSON5 file (``--zenoh-config FILE``, loaded with ``zenoh.Config.from_file``) is the
base: our defaults fill in only the keys the file leaves at zenoh's built-in default, and explicit
flags (``--mode``, ``--connect``, ``--listen``) override the file.  Any bad value raises
:class:`ZenohConfigError` naming the file and/or key, never a raw ``zenoh.ZError``.
"""

from __future__ import annotations

import argparse
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import zenoh

    # a type only: importing :mod:`protocol` (its pydantic messages) would cost every process that
    # only opens a session, like the raw peer, a third of its start-up
    from protocol.json_types import JsonObject

# zenoh itself is imported inside the functions that need it: the robot host
# (launch_scripts.commands.robot_host) parses these flags but must not import zenoh before it forks.


MODES = ("peer", "client", "router")
DEFAULT_LEASE_MS = 1000
"""Link lease (ms): how long a silent peer stays alive.  ~1 s so a hung robot is noticed quickly."""
DEFAULT_KEEP_ALIVE = 4
"""Keep-alive messages sent per lease period."""
LOOPBACK_LISTEN = "tcp/127.0.0.1:0"
"""Default listen endpoint for peers and routers: loopback, any free port."""
DEFAULT_CONNECT_TIMEOUT = 10.0
"""Seconds a client waits for its router at open."""
CONNECT_RETRY = {"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}
"""How a client retries a lost router (``connect/retry``): 100 ms, doubling up to 1 s."""


class ZenohConfigError(ValueError):
    """A zenoh configuration could not be built; the message names the file and/or key."""


@dataclass(frozen=True, slots=True, kw_only=True)
class ZenohSettings:
    """What a process asks of zenoh; :func:`build_config` turns it into a ``zenoh.Config``.

    ``listen``/``connect`` are zenoh endpoints (``tcp/127.0.0.1:7447``,
    ``unixsock-stream//run/meetmarket/hub.sock``).  ``listen=None`` means the default: loopback on a free port
    for peers and routers, nothing for clients.  ``mode=None`` keeps the file's mode (or
    ``default_mode``).
    """

    mode: str | None = None
    default_mode: str = "peer"
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] | None = None
    config_file: Path | None = None
    multicast_scouting: bool = False
    lease_ms: int = DEFAULT_LEASE_MS
    connect_timeout: float = DEFAULT_CONNECT_TIMEOUT
    extra: JsonObject = field(default_factory=dict)
    """More ``key: value`` pairs inserted last (values are JSON-able Python objects)."""


_RUST_LOCATION = re.compile(r"\s*at /\S+\.rs:\d+\.?")
_JSON5_MESSAGE = re.compile(r'Json5Err\(Message \{ msg: "(.*?)", location: .*\}\)', re.DOTALL)
_SERDE_MESSAGE = re.compile(
    r'(?:JSON error: )?Message \{ msg: "(.*?)", location: '
    r"(?:Some\(Location \{ line: (\d+), column: (\d+) \}\)|None) \}",
    re.DOTALL,
)
_SYNTAX_AT = re.compile(r"-->\s*(\d+):(\d+)")
_SYNTAX_WHAT = re.compile(r"^\s*=\s*(.+)$", re.MULTILINE)


def _serde_message(match: re.Match[str]) -> str:
    where = f" (at line {match.group(2)}, column {match.group(3)})" if match.group(2) else ""
    return match.group(1) + where


def _zenoh_reason(error: BaseException) -> str:
    """The readable part of a ``ZError``, on one line: zenoh appends the Rust source location
    (also inside a nested error, e.g. ``--connect bogus``), wraps a config value's error in
    ``Json5Err`` and a config file's in ``Message { msg, location }``, and reports a file's
    syntax error as a drawing of the line over several lines."""
    text = _RUST_LOCATION.sub("", str(error)).strip()
    text = _JSON5_MESSAGE.sub(lambda m: m.group(1), text)
    text = _SERDE_MESSAGE.sub(_serde_message, text)
    at, what = _SYNTAX_AT.search(text), _SYNTAX_WHAT.search(text)
    if at is not None and what is not None:
        text = f"{what.group(1).strip()} (at line {at.group(1)}, column {at.group(2)})"
    return " ".join(text.split())


def _insert(config: zenoh.Config, key: str, value: Any, origin: str) -> None:
    import zenoh

    try:
        config.insert_json5(key, json.dumps(value))
    except zenoh.ZError as error:
        raise ZenohConfigError(
            f"zenoh config key {key!r} = {value!r} ({origin}) was refused: {_zenoh_reason(error)}"
        ) from None


def _get(config: zenoh.Config, key: str) -> Any:
    import zenoh

    try:
        return json.loads(config.get_json(key))
    except (zenoh.ZError, ValueError):
        return None


def load_config_file(path: Path) -> zenoh.Config:
    """A user's JSON5 zenoh config file, or :class:`ZenohConfigError` naming the file."""
    import zenoh

    if not path.is_file():
        what = "is a directory" if path.is_dir() else "is not a file" if path.exists() else "does not exist"
        raise ZenohConfigError(f"zenoh config file {str(path)!r} {what}")
    try:
        return zenoh.Config.from_file(str(path))
    except zenoh.ZError as error:
        raise ZenohConfigError(
            f"zenoh config file {str(path)!r} is invalid: {_zenoh_reason(error)}"
        ) from None


def build_config(settings: ZenohSettings) -> zenoh.Config:
    """The ``zenoh.Config`` for ``settings`` (see the module docstring for the precedence)."""
    import zenoh

    if settings.config_file is not None:
        config = load_config_file(settings.config_file)
        origin = f"after loading {str(settings.config_file)!r}"
    else:
        config = zenoh.Config()
        origin = "meetmarket default"
    builtin = zenoh.Config()

    def default(key: str, value: Any) -> None:
        # Fill in our default only where the file left zenoh's own default in place.
        if settings.config_file is None or _get(config, key) == _get(builtin, key):
            _insert(config, key, value, origin)

    if settings.mode is not None:
        if settings.mode not in MODES:
            raise ZenohConfigError(f"zenoh mode {settings.mode!r} is not one of {', '.join(MODES)}")
        _insert(config, "mode", settings.mode, "--mode")
    else:
        default("mode", settings.default_mode)
    mode = _get(config, "mode") or settings.default_mode

    default("scouting/multicast/enabled", settings.multicast_scouting)
    default("scouting/delay", 0)
    default("transport/link/tx/lease", settings.lease_ms)
    default("transport/link/tx/keep_alive", DEFAULT_KEEP_ALIVE)
    default("transport/shared_memory/enabled", False)

    if settings.connect:
        _insert(config, "connect/endpoints", list(settings.connect), "--connect")
    if settings.listen is not None:
        _insert(config, "listen/endpoints", list(settings.listen), "--listen")
    elif mode != "client":
        default("listen/endpoints", [LOOPBACK_LISTEN])
    if mode == "client":
        default("connect/timeout_ms", int(settings.connect_timeout * 1000))
        default("connect/retry", dict(CONNECT_RETRY))
        if not _get(config, "connect/endpoints") and not _get(config, "scouting/multicast/enabled"):
            raise ZenohConfigError(
                "zenoh client mode needs a router to connect to: give --connect ENDPOINT "
                "(or connect/endpoints in --zenoh-config, or enable multicast scouting)"
            )
    for key, value in settings.extra.items():
        _insert(config, key, value, "meetmarket setting")
    return config


def lease_seconds(config: zenoh.Config) -> float:
    """The link lease ``config`` announces (s): how long a silent link stays open."""
    lease = _get(config, "transport/link/tx/lease")
    return (
        float(lease) / 1000.0 if isinstance(lease, int | float) and lease > 0 else DEFAULT_LEASE_MS / 1000.0
    )


def open_session(config: zenoh.Config) -> zenoh.Session:
    """``zenoh.open`` with a clear error (e.g. the router is not there, the port is taken)."""
    import zenoh

    try:
        return zenoh.open(config)
    except zenoh.ZError as error:
        connect = _get(config, "connect/endpoints")
        listen = _get(config, "listen/endpoints")
        raise ZenohConfigError(
            f"could not open a zenoh session (mode {_get(config, 'mode')!r}, connect {connect}, "
            f"listen {listen}): {_zenoh_reason(error)}"
        ) from None


# --------------------------------------------------------------------------- command-line flags


def add_zenoh_arguments(
    parser: argparse.ArgumentParser,
    *,
    default_mode: str = "peer",
    default_connect: Sequence[str] = (),
    default_listen: Sequence[str] = (),
) -> None:
    """Add the shared ``--mode/--connect/--listen/--zenoh-config/--multicast-scouting`` flags.

    ``default_connect``/``default_listen`` apply when neither the flag nor ``--zenoh-config`` is
    given (``default_listen`` only outside client mode).
    """
    listen_default = ", ".join(default_listen) or f"{LOOPBACK_LISTEN} for peers and routers"
    group = parser.add_argument_group("zenoh")
    group.add_argument(
        "--mode",
        choices=MODES,
        default=None,
        help=f"zenoh session mode (default: {default_mode}, or the --zenoh-config file's)",
    )
    group.add_argument(
        "--connect",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="zenoh endpoint to connect to, e.g. tcp/10.0.0.5:7447 (repeatable)"
        + (f"; default {', '.join(default_connect)}" if default_connect else ""),
    )
    group.add_argument(
        "--listen",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help=f"zenoh endpoint to listen on (repeatable; default {listen_default})",
    )
    group.add_argument(
        "--zenoh-config",
        type=Path,
        default=None,
        metavar="FILE",
        help="a standard zenoh JSON5 config file; flags given here override it",
    )
    group.add_argument(
        "--multicast-scouting",
        action="store_true",
        help="enable zenoh multicast scouting (off by default: endpoints are explicit)",
    )
    group.add_argument(
        "--lease-ms",
        type=int,
        default=DEFAULT_LEASE_MS,
        metavar="MS",
        help=f"zenoh link lease in ms: a hung process is declared gone after it (default {DEFAULT_LEASE_MS})",
    )
    parser.set_defaults(
        _zenoh_default_mode=default_mode,
        _zenoh_default_connect=tuple(default_connect),
        _zenoh_default_listen=tuple(default_listen),
    )


def settings_from_args(args: argparse.Namespace) -> ZenohSettings:
    """The :class:`ZenohSettings` described by flags added with :func:`add_zenoh_arguments`."""
    connect = tuple(args.connect) if args.connect else ()
    if not connect and args.zenoh_config is None:
        connect = tuple(getattr(args, "_zenoh_default_connect", ()))
    listen = tuple(args.listen) if args.listen else None
    default_mode = getattr(args, "_zenoh_default_mode", "peer")
    if args.connect and args.mode is None and listen is None and default_mode == "peer":
        default_mode = "client"  # module docstring: --connect alone means "through that hub"
    mode = args.mode or default_mode
    if listen is None and args.zenoh_config is None and mode != "client":
        listen = tuple(getattr(args, "_zenoh_default_listen", ())) or None
    from launch_scripts.runtime.flag_ranges import lease_problem

    problem = lease_problem("--lease-ms", args.lease_ms)
    if problem is not None:
        raise ZenohConfigError(problem)
    return ZenohSettings(
        mode=args.mode,
        default_mode=default_mode,
        connect=connect,
        listen=listen,
        config_file=args.zenoh_config,
        multicast_scouting=bool(args.multicast_scouting),
        lease_ms=int(args.lease_ms),
    )


def config_from_args(args: argparse.Namespace) -> zenoh.Config:
    """The ``zenoh.Config`` described by the shared flags (see :func:`add_zenoh_arguments`)."""
    return build_config(settings_from_args(args))


def settings_to_argv(settings: ZenohSettings) -> list[str]:
    """Command-line flags that rebuild ``settings`` in a child process (``extra`` not included)."""
    argv: list[str] = []
    if settings.mode is not None:
        argv += ["--mode", settings.mode]
    for endpoint in settings.connect:
        argv += ["--connect", endpoint]
    for endpoint in settings.listen or ():
        argv += ["--listen", endpoint]
    if settings.config_file is not None:
        argv += ["--zenoh-config", str(settings.config_file)]
    if settings.multicast_scouting:
        argv.append("--multicast-scouting")
    argv += ["--lease-ms", str(settings.lease_ms)]
    return argv
