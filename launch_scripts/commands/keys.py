"""``meetmarket keys SCENARIO --out DIR``: credentials for every identity of a swarm.

Writes a fresh certificate authority's certificate, a certificate and private key for the hub, the
auctioneer, each robot of the scenario and the launcher's read-only ``watch``, and for each a
zenoh config ``DIR/<id>.json5`` that opens a session as that identity (see
:mod:`launch_scripts.runtime.credentials`); the hub's config carries the access control that lets
each identity put only on its own keys.  Private keys and configs are created with mode 0600 in a
0700 folder.  The CA's private key is discarded unless ``--ca-key FILE`` (outside DIR) asks to
keep it: whoever holds it can mint members of the swarm.

Then ``meetmarket hub --keys DIR``, ``meetmarket auctioneer --keys DIR --scenario SCENARIO`` and
``meetmarket agent --keys DIR --id r1 --scenario SCENARIO``, or ``meetmarket run SCENARIO --keys
DIR``.  Exit codes: 0 written, 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

DEFAULT_HUB = "tls/127.0.0.1:7447"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="the scenario TOML file (or the name of a bundled one)")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="where to write the keys")
    parser.add_argument(
        "--hub",
        default=DEFAULT_HUB,
        metavar="ENDPOINT",
        help=f"where the hub listens and everyone connects, tls/HOST:PORT (default {DEFAULT_HUB})",
    )
    parser.add_argument(
        "--host",
        action="append",
        default=[],
        metavar="NAME",
        help="another name or address the hub's certificate is valid for (repeatable; the --hub "
        "host, 127.0.0.1 and localhost always are)",
    )
    parser.add_argument(
        "--robots",
        type=int,
        default=None,
        metavar="N",
        help="keys for N robots (as `meetmarket run --robots`)",
    )
    parser.add_argument("--swarm", default=None, metavar="ID", help="swarm id (default: the scenario's name)")
    parser.add_argument(
        "--ca-key",
        type=Path,
        default=None,
        metavar="FILE",
        help="keep the CA's private key here (not in DIR)",
    )
    parser.add_argument("--force", action="store_true", help="overwrite keys already in DIR")


def run(args: argparse.Namespace) -> int:
    from launch_scripts.runtime.credentials import CredentialsError, write_swarm_keys
    from launch_scripts.scenario.robot_count import scenario_with_robot_count
    from launch_scripts.scenario.schema import ScenarioError, load_scenario, resolve_scenario_path
    from protocol.codec import ProtocolError

    try:
        scenario = load_scenario(resolve_scenario_path(args.scenario))
        if args.robots is not None:
            scenario = scenario_with_robot_count(scenario, args.robots)
        if (args.out / "swarm.json").exists() and not args.force:
            raise CredentialsError(
                f"--out {str(args.out)!r} already holds keys (give --force to replace them)"
            )
        swarm = args.swarm or scenario.name
        configs = write_swarm_keys(
            args.out,
            swarm,
            scenario.robot_ids,
            args.hub,
            hosts=("127.0.0.1", "localhost", *args.host),
            ca_key_out=args.ca_key,
        )
    except (ScenarioError, CredentialsError, ProtocolError, ValueError) as error:
        print(f"meetmarket keys: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"meetmarket keys: error: cannot write {error.filename}: {error.strerror}", file=sys.stderr)
        return 2
    print(
        f"wrote credentials for {len(configs)} identities of swarm {swarm!r} "
        f"({', '.join(configs)}) to {args.out}; the hub listens on {args.hub}"
    )
    return 0
