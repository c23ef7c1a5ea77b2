"""``meetmarket protocol``: the wire spec, generated from the code.

``meetmarket protocol schema --out DIR`` writes one JSON Schema (draft 2020-12) per message kind,
``DIR/meetmarket-v<version>-<kind>.schema.json``.  ``meetmarket protocol doc [FILE]`` rewrites the
generated tables of the spec (``docs/PROTOCOL.md``: key expressions, message kinds, refusal
reasons) and leaves its prose alone; ``--check`` only says whether they are up to date (exit 1
if not).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def configure(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    schema = sub.add_parser("schema", help="write one JSON Schema per message kind")
    schema.add_argument("--out", type=Path, required=True, help="directory to write the schemas to")
    doc = sub.add_parser("doc", help="regenerate the tables of the protocol spec (Markdown)")
    doc.add_argument("file", type=Path, nargs="?", default=Path("docs/PROTOCOL.md"))
    doc.add_argument("--check", action="store_true", help="only check; exit 1 if the tables are stale")


def run(args: argparse.Namespace) -> int:
    if args.action == "schema":
        return _write_schemas(args.out)
    return _update_doc(args.file, check=args.check)


def _write_schemas(out: Path) -> int:
    from protocol.schema import message_schemas, schema_id

    try:
        out.mkdir(parents=True, exist_ok=True)
        for kind, schema in message_schemas().items():
            path = out / schema_id(kind)
            path.write_text(json.dumps(schema, indent=2, sort_keys=True) + "\n", encoding="utf-8")
            print(path)
    except OSError as error:
        print(f"meetmarket protocol schema: error: --out {str(out)!r}: {error.strerror}", file=sys.stderr)
        return 2
    return 0


def _update_doc(path: Path, *, check: bool) -> int:
    from launch_scripts.commands.protocol_spec import SpecError, update_document

    prog = "meetmarket protocol doc"
    try:
        text = path.read_text(encoding="utf-8")
        new = update_document(text)
    except OSError as error:
        print(f"{prog}: error: {str(path)!r}: {error.strerror}", file=sys.stderr)
        return 2
    except SpecError as error:
        print(f"{prog}: error: {path}: {error}", file=sys.stderr)
        return 2
    if check:
        if new != text:
            print(f"{prog}: {path} is out of date; run `{prog} {path}`", file=sys.stderr)
            return 1
        return 0
    if new != text:
        path.write_text(new, encoding="utf-8")
        print(f"updated {path}")
    return 0
