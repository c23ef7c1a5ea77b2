"""The wire format as JSON Schema: one schema per message kind, generated from the pydantic models.

What :func:`protocol.codec.decode` accepts is exactly a JSON text (RFC 8259: no NaN, no duplicate
keys, at most ``MAX_FRAME_BYTES``) that validates against the schema of its ``kind``, but for one
rule a schema cannot state: an integer must be written as a JSON integer (``3``, not ``3.0``,
which JSON Schema's ``integer`` matches).  Integers are bounded
(:data:`protocol.fields.MAX_WIRE_INTEGER`), so ``1e300`` for a count is refused by both.  The
schemas are generated, never written by hand: a new kind or field appears here as soon as it is
in :mod:`protocol.messages`.
"""

from __future__ import annotations

import typing
from typing import Any

from pydantic import BaseModel

from protocol.messages import KNOWN_PROTOCOL_VERSIONS, PROTOCOL_VERSION, Message

JSON_SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"


def message_models() -> dict[str, type[BaseModel]]:
    """Every message model of the union :data:`~protocol.messages.Message`, by its ``kind``."""
    union = typing.get_args(Message)[0]  # Annotated[Union[...], Field(discriminator=...)]
    models: dict[str, type[BaseModel]] = {}
    for model in typing.get_args(union):
        kind = model.model_fields["kind"].default
        models[kind] = model
    return models


def schema_id(kind: str, version: int = PROTOCOL_VERSION) -> str:
    """The ``$id`` of ``kind``'s schema: a relative URI, the same as the file name it is written to."""
    return f"meetmarket-v{version}-{kind}.schema.json"


def message_schema(kind: str) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of one message kind, in the current protocol version.

    The envelope's ``v`` and the ``kind`` are required (the codec refuses a frame without them,
    though the models default them), ``v`` is one of the versions this code speaks.
    """
    model = message_models()[kind]
    schema = model.model_json_schema(mode="validation")
    properties = schema["properties"]
    properties["v"] = {
        "title": "Protocol version",
        "description": "checked before any other field",
        "enum": sorted(KNOWN_PROTOCOL_VERSIONS),
    }
    properties["kind"] = {"title": "Kind", "const": kind}
    schema["required"] = ["v", "kind", *[f for f in schema.get("required", []) if f not in ("v", "kind")]]
    return {
        "$schema": JSON_SCHEMA_DIALECT,
        "$id": schema_id(kind),
        "x-protocol-version": PROTOCOL_VERSION,
        **schema,
    }


def message_schemas() -> dict[str, dict[str, Any]]:
    """:func:`message_schema` of every kind, by kind."""
    return {kind: message_schema(kind) for kind in message_models()}
