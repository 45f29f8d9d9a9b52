"""A small JSON Schema (draft 2020-12) validator for the subset cpscene's schemas use.

Supported keywords: ``type`` (a name or a list), ``const``, ``enum``, ``properties``,
``required``, ``additionalProperties`` (boolean or schema), ``items``, ``minItems``,
``maxItems``, ``minimum``, ``maximum``, ``exclusiveMinimum``, ``exclusiveMaximum``,
``pattern``, ``$ref`` (local ``#/$defs/...`` only), ``allOf``, ``anyOf``, ``oneOf``.
Annotations (``title``, ``description``, ``$id``, ``$schema``, ``$defs``) are ignored; any
other keyword raises ``ValueError`` so that the schema cannot silently use something this
validator does not check. It exists so that cpscene needs no ``jsonschema`` dependency; the
tests cross-check it against ``jsonschema`` when that package happens to be installed.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

_ANNOTATIONS = {"title", "description", "$id", "$schema", "$defs", "$comment", "default", "examples"}
_KEYWORDS = {
    "type", "const", "enum", "properties", "required", "additionalProperties", "items", "minItems",
    "maxItems", "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "pattern", "$ref",
    "allOf", "anyOf", "oneOf",
}


def _is_type(value: Any, name: str) -> bool:
    if name == "null":
        return value is None
    if name == "boolean":
        return isinstance(value, bool)
    if name == "integer":
        return (isinstance(value, int) and not isinstance(value, bool)) or (
            isinstance(value, float) and math.isfinite(value) and value.is_integer()
        )
    if name == "number":
        return isinstance(value, int | float) and not isinstance(value, bool)
    if name == "string":
        return isinstance(value, str)
    if name == "array":
        return isinstance(value, list)
    if name == "object":
        return isinstance(value, Mapping)
    raise ValueError(f"unknown JSON Schema type {name!r}")


def _resolve(root: Mapping[str, Any], ref: str) -> Mapping[str, Any]:
    if not ref.startswith("#/"):
        raise ValueError(f"only local $ref are supported, got {ref!r}")
    node: Any = root
    for part in ref[2:].split("/"):
        node = node[part.replace("~1", "/").replace("~0", "~")]
    return node  # type: ignore[no-any-return]


def _errors(value: Any, schema: Any, root: Mapping[str, Any], path: str, out: list[str]) -> None:
    if schema is True:
        return
    if schema is False:
        out.append(f"{path}: no value is allowed here")
        return
    unknown = set(schema) - _KEYWORDS - _ANNOTATIONS
    if unknown:
        raise ValueError(f"unsupported JSON Schema keyword(s) {sorted(unknown)} at {path}")
    if "$ref" in schema:
        _errors(value, _resolve(root, schema["$ref"]), root, path, out)
    if "type" in schema:
        types = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        if not any(_is_type(value, t) for t in types):
            out.append(f"{path}: expected {' or '.join(types)}, got {type(value).__name__} {value!r:.60}")
            return
    if "const" in schema and value != schema["const"]:
        out.append(f"{path}: must be {schema['const']!r}, got {value!r:.60}")
    if "enum" in schema and value not in schema["enum"]:
        out.append(f"{path}: must be one of {schema['enum']!r}, got {value!r:.60}")
    for sub in schema.get("allOf", ()):
        _errors(value, sub, root, path, out)
    for key, many in (("anyOf", False), ("oneOf", True)):
        if key in schema:
            ok = 0
            for sub in schema[key]:
                trial: list[str] = []
                _errors(value, sub, root, path, trial)
                ok += not trial
            if ok == 0 or (many and ok > 1):
                out.append(f"{path}: matches {ok} of the {key} alternatives")
    if isinstance(value, Mapping):
        props = schema.get("properties", {})
        for req in schema.get("required", ()):
            if req not in value:
                out.append(f"{path}: missing required key {req!r}")
        extra = schema.get("additionalProperties", True)
        for k, v in value.items():
            sub_path = f"{path}.{k}"
            if k in props:
                _errors(v, props[k], root, sub_path, out)
            elif extra is not True:
                _errors(v, extra, root, sub_path, out)
    if isinstance(value, list):
        if "minItems" in schema and len(value) < schema["minItems"]:
            out.append(f"{path}: needs at least {schema['minItems']} items, has {len(value)}")
        if "maxItems" in schema and len(value) > schema["maxItems"]:
            out.append(f"{path}: allows at most {schema['maxItems']} items, has {len(value)}")
        if "items" in schema:
            for i, v in enumerate(value):
                _errors(v, schema["items"], root, f"{path}[{i}]", out)
    if _is_type(value, "number"):
        if "minimum" in schema and value < schema["minimum"]:
            out.append(f"{path}: must be >= {schema['minimum']}, got {value}")
        if "maximum" in schema and value > schema["maximum"]:
            out.append(f"{path}: must be <= {schema['maximum']}, got {value}")
        if "exclusiveMinimum" in schema and value <= schema["exclusiveMinimum"]:
            out.append(f"{path}: must be > {schema['exclusiveMinimum']}, got {value}")
        if "exclusiveMaximum" in schema and value >= schema["exclusiveMaximum"]:
            out.append(f"{path}: must be < {schema['exclusiveMaximum']}, got {value}")
    if isinstance(value, str) and "pattern" in schema and re.search(schema["pattern"], value) is None:
        out.append(f"{path}: {value!r:.60} does not match {schema['pattern']!r}")


def validation_errors(value: Any, schema: Mapping[str, Any]) -> list[str]:
    """Every violation of ``schema`` by ``value``, each prefixed by its JSON path (``$...``)."""
    out: list[str] = []
    _errors(value, schema, schema, "$", out)
    return out


def validate(value: Any, schema: Mapping[str, Any]) -> None:
    """Raise :class:`cpscene.errors.InputError` listing the violations, if any."""
    errs = validation_errors(value, schema)
    if errs:
        from cpscene.errors import InputError

        more = f" (and {len(errs) - 10} more)" if len(errs) > 10 else ""
        raise InputError("does not match the schema:\n  " + "\n  ".join(errs[:10]) + more)


__all__ = ["validate", "validation_errors"]
