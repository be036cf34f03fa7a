"""A small JSON Schema validator: the subset of draft 2020-12 that ``results.json`` uses.

Implemented keywords: ``type``, ``properties``, ``required``, ``additionalProperties``,
``propertyNames``, ``items``, ``enum``, ``pattern``, ``minimum`` and ``$ref`` to
``#/$defs/...``; any other keyword raises, so a schema never silently checks less than it says.
The library needs no extra dependency for it, and any full validator accepts the same schema
(:data:`~anticipation.experiments.driver.schema.RESULTS_SCHEMA`).

Example:
    >>> validate({"n": -1}, {"type": "object", "properties": {"n": {"minimum": 0}}})
    ['$.n: -1 is below the minimum 0']
"""

from __future__ import annotations

import re
from typing import Any

__all__ = ["validate"]

_TYPES: dict[str, Any] = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "number": lambda v: isinstance(v, int | float) and not isinstance(v, bool),
}


def validate(
    instance: Any, schema: dict[str, Any], root: dict[str, Any] | None = None
) -> list[str]:
    """Check ``instance`` against ``schema``; return the problems found (empty when valid).

    Args:
        instance: the parsed JSON document (dicts, lists, str, int, float, bool, None).
        schema: a JSON Schema that uses only the keywords named in the module docstring.
        root: the document ``$ref`` pointers resolve against (default ``schema``).

    Returns:
        One message per problem, each starting with a JSONPath-like location such as
        ``$.experiments['p1.fig7'].targets[0].meets_target``.

    Raises:
        ValueError: the schema uses a keyword this validator does not implement.
    """
    errors: list[str] = []
    _check(instance, schema, root if root is not None else schema, "$", errors)
    return errors


_KNOWN = {
    "$schema",
    "$id",
    "$defs",
    "$ref",
    "title",
    "description",
    "type",
    "properties",
    "required",
    "additionalProperties",
    "propertyNames",
    "items",
    "enum",
    "pattern",
    "minimum",
}


def _check(value: Any, schema: dict[str, Any], root: dict[str, Any], at: str, errors: list[str]):
    unknown = set(schema) - _KNOWN
    if unknown:
        raise ValueError(f"schema keyword(s) {sorted(unknown)} at {at} are not implemented")
    if "$ref" in schema:
        ref = schema["$ref"]
        if not ref.startswith("#/"):
            raise ValueError(f"only local $ref pointers are implemented; got {ref!r} at {at}")
        target: Any = root
        for part in ref[2:].split("/"):
            target = target[part]
        _check(value, target, root, at, errors)
    if "type" in schema:
        types = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        if not any(_TYPES[t](value) for t in types):
            errors.append(f"{at}: expected {' or '.join(types)}, got {_describe(value)}")
            return
    if "enum" in schema and not any(_same(value, e) for e in schema["enum"]):
        errors.append(f"{at}: {value!r} is not one of {schema['enum']!r}")
        return
    if "pattern" in schema and isinstance(value, str) and not re.search(schema["pattern"], value):
        errors.append(f"{at}: {value!r} does not match the pattern {schema['pattern']!r}")
    if (
        "minimum" in schema
        and _TYPES["number"](value)
        and not (value >= schema["minimum"])  # also catches NaN
    ):
        errors.append(f"{at}: {value!r} is below the minimum {schema['minimum']!r}")
    if isinstance(value, dict):
        for name in schema.get("required", []):
            if name not in value:
                errors.append(f"{at}: the required field {name!r} is missing")
        properties = schema.get("properties", {})
        extra = schema.get("additionalProperties", True)
        for name, item in value.items():
            where = f"{at}.{name}" if re.fullmatch(r"[A-Za-z_]\w*", name) else f"{at}[{name!r}]"
            if "propertyNames" in schema:
                _check(name, schema["propertyNames"], root, f"{where} (name)", errors)
            if name in properties:
                _check(item, properties[name], root, where, errors)
            elif extra is False:
                errors.append(f"{at}: unexpected field {name!r}")
            elif isinstance(extra, dict):
                _check(item, extra, root, where, errors)
    if isinstance(value, list) and "items" in schema:
        for i, item in enumerate(value):
            _check(item, schema["items"], root, f"{at}[{i}]", errors)


def _same(a: Any, b: Any) -> bool:
    """JSON equality (``True`` is not ``1``)."""
    return type(a) is type(b) and a == b or (_TYPES["number"](a) and _TYPES["number"](b) and a == b)


def _describe(value: Any) -> str:
    names = {dict: "object", list: "array", str: "string", bool: "boolean", type(None): "null"}
    kind = names.get(type(value), "integer" if isinstance(value, int) else type(value).__name__)
    if isinstance(value, float):
        kind = "number"
    text = repr(value)
    return f"{kind} {text if len(text) <= 60 else text[:57] + '...'}"
