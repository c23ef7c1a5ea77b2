"""JSON documents as types: what a log line, a results document or a zenoh config holds.

:data:`JsonValue` is pydantic's recursive alias (``str | int | float | bool | None`` and lists and
string-keyed objects of those), so a pydantic model can validate a field of this type too.
"""

from __future__ import annotations

from typing import TypeAlias

from pydantic import JsonValue

JsonObject: TypeAlias = dict[str, JsonValue]
"""A JSON object: string keys, JSON values."""

__all__ = ["JsonObject", "JsonValue"]
