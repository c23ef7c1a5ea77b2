"""A swarm's credentials: one certificate authority, one certificate per identity, one zenoh config each.

Every identity (``hub``, ``auctioneer``, each robot, the launcher's read-only ``watch``) gets an
ECDSA P-256 key and a certificate whose subject common name *is* the identity: the hub's access
control (:mod:`access_control`) matches ``cert_common_names`` against it.  Certificates carry the
server and the client extended key usage (the same file serves the hub's listener and a
client's mTLS connection) and an IP/DNS subject alternative name per host the hub is reached at.

:func:`write_swarm_keys` writes, into a directory created 0700:

- ``ca.pem`` (the CA certificate; the CA's private key is **not** kept there: whoever holds it
  can mint members, so it is discarded unless written elsewhere on purpose);
- ``<id>.pem`` and ``<id>.key`` (the private key, created 0600, PKCS#8: what rustls reads);
- ``<id>.json5``: the zenoh config that opens a session as ``<id>``: the hub a router listening
  on TLS only with mTLS and the access control; everyone else a *client* of it (a client is
  reachable only through the hub, so the hub's rules see every message; listening peers would
  be connected to each other directly, bypassing them);
- ``swarm.json``: the swarm id, the hub endpoint and the identities.
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import json
import os
import re
import shutil
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from launch_scripts.runtime.access_control import access_control
from launch_scripts.runtime.zenoh_config import (
    CONNECT_RETRY,
    DEFAULT_CONNECT_TIMEOUT,
    DEFAULT_KEEP_ALIVE,
    DEFAULT_LEASE_MS,
)
from protocol.json_types import JsonObject, JsonValue
from protocol.keys import check_id
from protocol.messages import AUCTIONEER_ID

if TYPE_CHECKING:
    from cryptography import x509
    from cryptography.hazmat.primitives.asymmetric import ec

# cryptography is imported where keys are made, not where they are read: every robot process
# reads its key folder, and the library costs each of them a few MB.

HUB_ID = "hub"
WATCH_ID = "watch"
"""The read-only identity of ``meetmarket run``'s own session (progress and the run report)."""
RESERVED_IDS = frozenset({HUB_ID, AUCTIONEER_ID, WATCH_ID})
CA_FILE = "ca.pem"
SWARM_FILE = "swarm.json"
DEFAULT_VALIDITY = dt.timedelta(days=30)
"""How long certificates stay valid: a swarm's keys are per deployment, not forever."""
DEFAULT_HOSTS = ("127.0.0.1", "localhost")


class CredentialsError(ValueError):
    """A key directory is missing, incomplete or does not fit; the message names file and field."""


@dataclass(frozen=True, slots=True)
class Issued:
    """A private key and the certificate that binds it to a name."""

    key: ec.EllipticCurvePrivateKey
    cert: x509.Certificate

    @property
    def cert_pem(self) -> bytes:
        from cryptography.hazmat.primitives import serialization

        return self.cert.public_bytes(serialization.Encoding.PEM)

    @property
    def key_pem(self) -> bytes:
        from cryptography.hazmat.primitives import serialization

        return self.key.private_bytes(
            serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
        )


def _name(common_name: str) -> x509.Name:
    from cryptography import x509
    from cryptography.x509.oid import NameOID

    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common_name)])


def make_ca(name: str = "meetmarket swarm CA", validity: dt.timedelta = DEFAULT_VALIDITY) -> Issued:
    """A fresh self-signed certificate authority."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.hazmat.primitives.asymmetric import ec

    key = ec.generate_private_key(ec.SECP256R1())
    now = dt.datetime.now(dt.UTC)
    usage = x509.KeyUsage(
        digital_signature=True,
        key_cert_sign=True,
        crl_sign=True,
        content_commitment=False,
        key_encipherment=False,
        data_encipherment=False,
        key_agreement=False,
        encipher_only=False,
        decipher_only=False,
    )
    cert = (
        x509.CertificateBuilder()
        .subject_name(_name(name))
        .issuer_name(_name(name))
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(now + validity)
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(usage, critical=True)
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
        .sign(key, hashes.SHA256())
    )
    return Issued(key, cert)


def issue(
    ca: Issued, identity: str, hosts: Iterable[str] = DEFAULT_HOSTS, validity: dt.timedelta = DEFAULT_VALIDITY
) -> Issued:
    """A certificate for ``identity`` (its common name) signed by ``ca``, valid for ``hosts``."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID

    key = ec.generate_private_key(ec.SECP256R1())
    now = dt.datetime.now(dt.UTC)
    sans: list[x509.GeneralName] = []
    for host in hosts:
        try:
            sans.append(x509.IPAddress(ipaddress.ip_address(host)))
        except ValueError:
            sans.append(x509.DNSName(host))
    usage = x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH])
    cert = (
        x509.CertificateBuilder()
        .subject_name(_name(identity))
        .issuer_name(ca.cert.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(now + validity)
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(x509.SubjectAlternativeName(sans), critical=False)
        .add_extension(usage, critical=False)
        .add_extension(
            x509.AuthorityKeyIdentifier.from_issuer_public_key(ca.key.public_key()), critical=False
        )
        .sign(ca.key, hashes.SHA256())
    )
    return Issued(key, cert)


def write_secret(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` readable by the owner only (0600 from creation on, never chmod-ed)."""
    path.unlink(missing_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as out:
        out.write(data)


def _tls(key_dir: Path, identity: str, *, listen: bool) -> JsonObject:
    tls: JsonObject = {
        "root_ca_certificate": str(key_dir / CA_FILE),
        "enable_mtls": True,
        "connect_certificate": str(key_dir / f"{identity}.pem"),
        "connect_private_key": str(key_dir / f"{identity}.key"),
        "verify_name_on_connect": True,
        "close_link_on_expiration": True,
    }
    if listen:
        tls["listen_certificate"] = str(key_dir / f"{identity}.pem")
        tls["listen_private_key"] = str(key_dir / f"{identity}.key")
    return tls


def session_config(
    key_dir: Path,
    identity: str,
    hub_endpoint: str,
    *,
    acl: Mapping[str, JsonValue] | None = None,
    lease_ms: int = DEFAULT_LEASE_MS,
) -> JsonObject:
    """The zenoh config (a dict) that opens a session as ``identity`` (see the module docstring)."""
    is_hub = identity == HUB_ID
    config: JsonObject = {
        "mode": "router" if is_hub else "client",
        "scouting": {"multicast": {"enabled": False}, "delay": 0},
        "transport": {
            "link": {
                "protocols": ["tls"],  # no tcp listener or connector: every link is mTLS
                "tls": _tls(key_dir, identity, listen=is_hub),
                "tx": {"lease": lease_ms, "keep_alive": DEFAULT_KEEP_ALIVE},
            }
        },
    }
    if is_hub:
        config["listen"] = {"endpoints": [hub_endpoint]}
        if acl is not None:
            config["access_control"] = dict(acl)
    else:
        # A finite wait at open (a refused certificate looks exactly like an absent hub); once
        # open, a client keeps reconnecting to a restarted hub by itself, whatever
        # exit_on_failure says (it applies to the first connection only).
        config["connect"] = {
            "endpoints": [hub_endpoint],
            "timeout_ms": int(DEFAULT_CONNECT_TIMEOUT * 1000),
            "exit_on_failure": True,
            "retry": dict(CONNECT_RETRY),
        }
    return config


def check_hub_endpoint(endpoint: str) -> str:
    """``endpoint`` if it is a ``tls/HOST:PORT`` endpoint, else :class:`CredentialsError`."""
    host, _, port = endpoint.removeprefix("tls/").rpartition(":")
    if not endpoint.startswith("tls/") or not host or not port.isdigit():
        raise CredentialsError(
            f"hub endpoint {endpoint!r} must be tls/HOST:PORT (certificates need TLS links; "
            "zenoh has no certificate identity on tcp or unix sockets)"
        )
    if not 1 <= int(port) <= 65535:
        raise CredentialsError(f"hub endpoint {endpoint!r}: the port must be 1 to 65535, got {port}")
    check_host(f"hub endpoint {endpoint!r}", host.strip("[]") if host.startswith("[") else host)
    return endpoint


_DNS_LABEL = re.compile(r"[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?")


def check_host(what: str, host: str) -> str:
    """``host`` if a certificate can name it (an IP address, or an ASCII DNS name of at most 253
    characters), else :class:`CredentialsError` naming ``what`` and the value.  Checked before
    anything is written: the certificate library refused such a name only once the CA's
    certificate was on disk (``DNSName values should be passed as an A-label string``)."""
    try:
        ipaddress.ip_address(host)
        return host
    except ValueError:
        pass
    labels = host.removesuffix(".").split(".")
    if len(host) > 253 or not all(_DNS_LABEL.fullmatch(label) for label in labels):
        raise CredentialsError(
            f"{what}: {host!r} is neither an IP address nor a DNS name (letters, digits and '-' "
            "between dots; a name with other letters in its punycode form, xn--...)"
        )
    return host


def write_swarm_keys(
    out: Path,
    swarm: str,
    robots: Sequence[str],
    hub_endpoint: str,
    *,
    hosts: Iterable[str] = DEFAULT_HOSTS,
    ca_key_out: Path | None = None,
    lease_ms: int = DEFAULT_LEASE_MS,
) -> dict[str, Path]:
    """Make a CA and credentials for the hub, the auctioneer, ``robots`` and the watch; write them.

    Returns identity -> path of its ``<id>.json5``.  ``ca_key_out`` (outside ``out``) keeps the CA's
    private key, to issue more identities later; by default it is discarded.
    """
    check_id("swarm", swarm)
    check_hub_endpoint(hub_endpoint)
    for robot in robots:
        check_id("robot", robot)
        if robot in RESERVED_IDS:
            raise CredentialsError(f"robot id {robot!r} is reserved ({', '.join(sorted(RESERVED_IDS))})")
    check_file_names([HUB_ID, AUCTIONEER_ID, WATCH_ID, *robots])
    hosts = tuple(dict.fromkeys([*hosts, _endpoint_host(hub_endpoint)]))
    for host in hosts:
        check_host("--host", host)
    out = out.resolve()
    if ca_key_out is not None and ca_key_out.resolve().parent == out:
        raise CredentialsError(
            f"--ca-key {str(ca_key_out)!r} must not be inside the keys folder {str(out)!r}"
        )
    if ca_key_out is not None and ca_key_out.is_dir():
        raise CredentialsError(f"--ca-key {str(ca_key_out)!r} is a directory, expected a file name")
    out.mkdir(mode=0o700, parents=True, exist_ok=True)
    # Everything is written into a staging folder inside ``out`` and moved into place only once
    # it is all there: a failure half-way (``--force`` over a working set) used to leave a new
    # ``ca.pem`` beside the old certificates, and no piece of the swarm could connect.
    staging = Path(tempfile.mkdtemp(prefix=".writing-", dir=out))
    try:
        ca = make_ca()
        (staging / CA_FILE).write_bytes(ca.cert_pem)
        acl = access_control(swarm, robots, observers=[WATCH_ID])
        configs: dict[str, Path] = {}
        for identity in [HUB_ID, AUCTIONEER_ID, WATCH_ID, *robots]:
            issued = issue(ca, identity, hosts)
            (staging / f"{identity}.pem").write_bytes(issued.cert_pem)
            write_secret(staging / f"{identity}.key", issued.key_pem)
            config = session_config(out, identity, hub_endpoint, acl=acl, lease_ms=lease_ms)
            write_secret(staging / f"{identity}.json5", (json.dumps(config, indent=2) + "\n").encode())
            configs[identity] = out / f"{identity}.json5"
        summary = {"swarm": swarm, "hub": hub_endpoint, "robots": list(robots), "observers": [WATCH_ID]}
        (staging / SWARM_FILE).write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
        if ca_key_out is not None:
            write_secret(ca_key_out, ca.key_pem)
        # The summary last: a folder without it is no key set (``read_key_set``).
        for name in sorted(os.listdir(staging), key=lambda n: n == SWARM_FILE):
            os.replace(staging / name, out / name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return configs


IDENTITY_FILES = (".pem", ".key", ".json5")
"""What an identity's files are named: ``<id>`` and each of these."""


def check_file_names(identities: Sequence[str]) -> None:
    """:class:`CredentialsError` if two files of a keys folder would have one name: an identity's
    file and the CA certificate or the swarm summary (a robot ``ca`` wrote its own certificate
    over ``ca.pem``, and no piece could connect), or two identities' files.  Names are compared
    case-folded: a folder copied to a machine whose file system ignores case (``R1`` and ``r1``)
    must not give one identity another's key."""
    owners = {CA_FILE.casefold(): "the CA certificate", SWARM_FILE.casefold(): "the swarm summary"}
    for identity in identities:
        owner = f"identity {identity!r}"
        for suffix in IDENTITY_FILES:
            name = f"{identity}{suffix}"
            other = owners.setdefault(name.casefold(), owner)
            if other != owner:
                raise CredentialsError(
                    f"robot id {identity!r}: its file {name} would overwrite the file of {other} "
                    "(file names are compared ignoring case): rename the robot"
                )


def _endpoint_host(endpoint: str) -> str:
    host = endpoint.removeprefix("tls/").rpartition(":")[0]
    return host.strip("[]")


@dataclass(frozen=True, slots=True)
class KeySet:
    """A key directory made by :func:`write_swarm_keys`, as a piece reads it."""

    directory: Path
    swarm: str
    hub: str
    robots: tuple[str, ...]

    def config_file(self, identity: str) -> Path:
        """``<id>.json5``, or :class:`CredentialsError` naming what is missing or is no PEM file
        (found here: zenoh would only fail to connect, after its timeout)."""
        path = self.directory / f"{identity}.json5"
        for needed in (path, self.directory / f"{identity}.key", self.directory / f"{identity}.pem"):
            if not needed.is_file():
                raise CredentialsError(
                    f"--keys {str(self.directory)!r} has no credentials for {identity!r} "
                    f"({needed.name} missing; it holds {', '.join(self.identities())})"
                )
        for pem, marker, what in (
            (self.directory / CA_FILE, _CERTIFICATE_PEM, "the swarm's CA certificate"),
            (self.directory / f"{identity}.pem", _CERTIFICATE_PEM, f"the certificate of {identity!r}"),
            (self.directory / f"{identity}.key", _PRIVATE_KEY_PEM, f"the private key of {identity!r}"),
        ):
            _check_pem(pem, marker, what)
        return path

    def identities(self) -> list[str]:
        return sorted(p.stem for p in self.directory.glob("*.json5"))


def read_key_set(directory: Path) -> KeySet:
    """The key set in ``directory``, or :class:`CredentialsError` naming the file and field."""
    summary = directory / SWARM_FILE
    if not summary.is_file():
        raise CredentialsError(
            f"--keys {str(directory)!r} is not a keys folder (no {SWARM_FILE}; see `meetmarket keys`)"
        )
    where = repr(str(summary))
    try:
        fields = json.loads(summary.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise CredentialsError(f"{where} is not valid JSON: {error}") from None
    if not isinstance(fields, dict):
        raise CredentialsError(f"{where} is not valid: expected an object, got {type(fields).__name__}")
    for name, kind, what in (
        ("swarm", str, "a string"),
        ("hub", str, "a string"),
        ("robots", list, "a list"),
    ):
        if not isinstance(fields.get(name), kind):
            got = "nothing" if name not in fields else repr(fields[name])[:80]
            raise CredentialsError(f"{where} is not valid: {name!r} must be {what}, got {got}")
    robots = fields["robots"]
    if not all(isinstance(r, str) for r in robots):
        raise CredentialsError(f"{where} is not valid: 'robots' must list robot ids, got {robots!r:.80}")
    return KeySet(directory=directory, swarm=fields["swarm"], hub=fields["hub"], robots=tuple(robots))


_CERTIFICATE_PEM = "-----BEGIN CERTIFICATE-----"
_PRIVATE_KEY_PEM = "PRIVATE KEY-----"


def _check_pem(path: Path, marker: str, what: str) -> None:
    """:class:`CredentialsError` unless ``path`` is a readable PEM file holding ``marker``."""
    try:
        text = path.read_bytes()[: 1 << 20].decode("ascii", errors="replace")
    except OSError as error:
        raise CredentialsError(f"{str(path)!r} ({what}): cannot read it: {error.strerror or error}") from None
    if marker not in text:
        raise CredentialsError(
            f"{str(path)!r} is not {what} in PEM form: regenerate the folder with `meetmarket keys`"
        )
