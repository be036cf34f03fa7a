"""The format of ``results.json``, as a JSON Schema, and a small validator for it.

``anticipation reproduce`` writes one ``results.json`` per run; other people's scripts parse it,
so its shape is fixed here and checked in the tests (``docs/results-json.md`` describes every
field in prose). The schema is plain JSON Schema (draft 2020-12 keywords), usable with any
validator; :func:`~anticipation.experiments.driver.json_schema.validate` (importable from here)
implements the subset it uses so that the library needs no extra dependency.

Example:
    >>> errors = validate({"scale": "huge"}, RESULTS_SCHEMA)
    >>> errors[0]
    "$: the required field 'format_version' is missing"
    >>> [e for e in errors if e.startswith("$.scale")]
    ["$.scale: 'huge' is not one of ['tiny', 'quick', 'paper']"]
"""

from __future__ import annotations

from typing import Any

from anticipation.errors import ExperimentError
from anticipation.experiments.driver.json_schema import validate

__all__ = ["FORMAT_VERSION", "RESULTS_SCHEMA", "check_results", "validate"]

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
                            "ahead": {"type": "boolean"},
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
