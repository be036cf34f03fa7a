"""The format of ``results.json``, as a JSON Schema, and a small validator for it.

``anticipation reproduce`` writes one ``results.json`` per run; other people's scripts parse it,
so its shape is fixed here and checked in the tests (``docs/results-json.md`` describes every
field in prose). The schema is plain JSON Schema (draft 2020-12 keywords), usable with any
validator; :func:`validate` implements the subset it uses so that the library needs no extra
dependency: ``type``, ``properties``, ``required``, ``additionalProperties``, ``propertyNames``,
``items``, ``enum``, ``pattern``, ``minimum`` and ``$ref`` to ``#/$defs/...``.

Example:
    >>> errors = validate({"scale": "huge"}, RESULTS_SCHEMA)
    >>> errors[0]
    "$: the required field 'format_version' is missing"
    >>> [e for e in errors if e.startswith("$.scale")]
    ["$.scale: 'huge' is not one of ['tiny', 'quick', 'paper']"]
"""

from __future__ import annotations

import re
from typing import Any

from anticipation.errors import ExperimentError

FORMAT_VERSION = 1
"""Version of the ``results.json`` format; raised when a field changes meaning or goes away."""

_SECONDS = {"type": "number", "minimum": 0}

RESULTS_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "$id": "https://anticipation.invalid/results.schema.json",
    "title": "anticipation reproduce: results.json",
    "type": "object",
    "required": [
        "format_version",
        "scale",
        "seed",
        "version",
        "machine",
        "started_utc",
        "only",
        "seconds",
        "summary",
        "import_errors",
        "experiments",
    ],
    "additionalProperties": False,
    "properties": {
        "format_version": {"enum": [FORMAT_VERSION]},
        "scale": {"enum": ["tiny", "quick", "paper"]},
        "seed": {"type": "integer", "minimum": 0},
        "version": {"type": "string"},
        "machine": {
            "type": "object",
            "required": ["platform", "python", "cpu", "cpu_count", "executor"],
            "additionalProperties": {"type": ["string", "integer", "null"]},
            "properties": {
                "platform": {"type": "string"},
                "python": {"type": "string"},
                "cpu": {"type": "string"},
                "cpu_count": {"type": "integer", "minimum": 1},
                "executor": {"type": "string"},
            },
        },
        "started_utc": {
            "type": "string",
            "pattern": r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?(Z|[+-]\d\d:\d\d)$",
        },
        "only": {"type": ["array", "null"], "items": {"type": "string"}},
        "seconds": {
            "type": "object",
            "required": ["total", "discover", "stages", "experiments", "report"],
            "additionalProperties": False,
            "properties": {
                "total": _SECONDS,
                "discover": _SECONDS,
                "report": _SECONDS,
                "stages": {"type": "object", "additionalProperties": _SECONDS},
                "experiments": {"type": "object", "additionalProperties": _SECONDS},
            },
        },
        "summary": {
            "type": "object",
            "required": ["experiments", "ok", "failed", "targets", "met", "missed"],
            "additionalProperties": False,
            "properties": {
                name: {"type": "integer", "minimum": 0}
                for name in (
                    "experiments",
                    "ok",
                    "failed",
                    "targets",
                    "met",
                    "missed",
                    "software_checks",
                    "software_checks_met",
                )
            },
        },
        "import_errors": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["module", "error", "traceback"],
                "additionalProperties": False,
                "properties": {
                    "module": {"type": "string"},
                    "error": {"type": "string"},
                    "traceback": {"type": "string"},
                },
            },
        },
        "experiments": {
            "type": "object",
            "propertyNames": {"pattern": r"^(p[1-3]|act)\.[A-Za-z0-9_.-]+$"},
            "additionalProperties": {"$ref": "#/$defs/experiment"},
        },
    },
    "$defs": {
        "experiment": {
            "type": "object",
            "required": [
                "paper_id",
                "title",
                "status",
                "cached",
                "seconds",
                "computed_seconds",
                "error",
                "traceback",
                "values",
                "paper",
                "targets",
                "meets_target",
                "figures",
                "tables",
                "notes",
                "stages",
            ],
            "additionalProperties": False,
            "properties": {
                "paper_id": {"enum": ["p1", "p2", "p3"]},
                "title": {"type": "string"},
                "status": {"enum": ["ok", "failed"]},
                "cached": {"type": "boolean"},
                "seconds": _SECONDS,
                "computed_seconds": _SECONDS,
                "error": {"type": ["string", "null"]},
                "traceback": {"type": ["string", "null"]},
                "values": {"type": "object"},
                "paper": {"type": "object"},
                "targets": {"type": "array", "items": {"$ref": "#/$defs/target"}},
                "meets_target": {"type": ["boolean", "null"]},
                "figures": {
                    "type": "array",
                    "items": {
                        "type": "object",
                        "required": ["path", "caption"],
                        "additionalProperties": False,
                        "properties": {
                            "path": {"type": "string", "pattern": r"^[^/\\]"},
                            "caption": {"type": "string"},
                        },
                    },
                },
                "tables": {
                    "type": "object",
                    "additionalProperties": {"type": "array", "items": {"type": "object"}},
                },
                "notes": {"type": "string"},
                "stages": {
                    "type": "array",
                    "items": {
                        "type": "object",
                        "required": ["stage", "key", "cached", "seconds"],
                        "additionalProperties": False,
                        "properties": {
                            "stage": {"type": "string"},
                            "key": {"type": "string"},
                            "cached": {"type": "boolean"},
                            "seconds": _SECONDS,
                        },
                    },
                },
            },
        },
        "target": {
            "type": "object",
            "required": ["target", "measured", "paper", "meets_target"],
            "additionalProperties": False,
            "properties": {
                "target": {"type": "string"},
                "measured": {},
                "paper": {},
                "meets_target": {"type": "boolean"},
                "kind": {"enum": ["reproduction", "software"]},
                "basis": {"enum": ["paper", "project"]},
                "caveat": {"type": "string"},
            },
        },
    },
}
"""JSON Schema of ``results.json`` (see ``docs/results-json.md``)."""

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


def check_results(document: Any, source: str = "results.json") -> None:
    """Raise if ``document`` (a parsed ``results.json``) does not match :data:`RESULTS_SCHEMA`.

    Args:
        document: the parsed JSON object.
        source: the file name used in the message.

    Raises:
        ExperimentError: naming the file and every field that is wrong.
    """
    errors = validate(document, RESULTS_SCHEMA)
    if errors:
        shown = "\n  ".join(errors[:20])
        more = f"\n  ... and {len(errors) - 20} more" if len(errors) > 20 else ""
        raise ExperimentError(
            f"{source} does not match the results.json schema (format {FORMAT_VERSION}):"
            f"\n  {shown}{more}"
        )
