"""``--keys DIR`` / ``--insecure``: how a piece of a swarm (hub, auctioneer, robot) gets its identity.

With ``--keys DIR`` (made by ``meetmarket keys``) a piece opens its zenoh session with
``DIR/<id>.json5``: mTLS to the hub with its own certificate, the hub applying the swarm's access
control.  Without credentials a piece refuses to start unless ``--insecure`` says so on purpose
(plain links, anyone who reaches the hub may speak; only the application's own checks remain).
:func:`apply_credentials` turns the flags into the ``--zenoh-config`` the rest of the command uses.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from launch_scripts.runtime.credentials import CredentialsError, KeySet, read_key_set

INSECURE_WARNING = (
    "warning: running without credentials (--insecure): links are not encrypted and anyone who "
    "reaches the hub can join or speak for any robot or the auctioneer"
)


def add_security_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--keys DIR`` and ``--insecure``."""
    group = parser.add_argument_group("security")
    group.add_argument(
        "--keys",
        type=Path,
        default=None,
        metavar="DIR",
        help="the swarm's credentials (made by `meetmarket keys`): this piece speaks as its own identity",
    )
    group.add_argument(
        "--insecure",
        action="store_true",
        help="run without credentials (plain links, no authentication): for debugging only",
    )


def apply_credentials(args: argparse.Namespace, identity: str, swarm: str | None) -> KeySet | None:
    """Point ``args.zenoh_config`` at ``identity``'s config in ``--keys`` (checked against the
    other flags and ``swarm``); ``None`` with ``--insecure``.  :class:`CredentialsError` in one
    line otherwise."""
    if args.keys is not None and args.insecure:
        raise CredentialsError("give either --keys DIR or --insecure, not both")
    if args.keys is None:
        if args.insecure:
            return None
        raise CredentialsError(
            "no credentials: give --keys DIR (made by `meetmarket keys SCENARIO --out DIR`), "
            "or --insecure to run without authentication"
        )
    if getattr(args, "zenoh_config", None) is not None:
        raise CredentialsError("--keys sets the zenoh config; it cannot be combined with --zenoh-config")
    for flag in ("connect", "listen"):
        for endpoint in getattr(args, flag, None) or ():
            if not endpoint.startswith("tls/"):
                raise CredentialsError(
                    f"--{flag} {endpoint!r}: with --keys every link is TLS; give a tls/HOST:PORT endpoint"
                )
    key_set = read_key_set(args.keys)
    if swarm is not None and key_set.swarm != swarm:
        raise CredentialsError(
            f"--keys {str(args.keys)!r} holds keys for swarm {key_set.swarm!r}, not {swarm!r}"
        )
    args.zenoh_config = key_set.config_file(identity)
    return key_set
