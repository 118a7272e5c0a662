"""The JSON Schema of ``summary.json``, generated from the summary dataclasses, and summary paths.

:func:`summary_schema` walks the type hints of :mod:`.summary_types` (a
``summary.json`` is either a run folder's :class:`~.summary_types.RunFolderFile`
or the paper's :class:`~.summary_types.PaperFile`) and returns a JSON Schema
(draft 2020-12): every dataclass an object with all its keys required and no
other key, ``X | None`` a value or null, ``tuple[X, ...]`` an array
(``tuple[X, X]`` one of two items),
``dict[str, X]`` an object of X keyed by strings. The shipped copy is
``docs/summary.schema.json``; write it anew after changing the dataclasses::

    python -m xrae_jsbsim.sim.evaluation.schema docs/summary.schema.json

:func:`resolve_path` checks a dotted path into a run's summary (a campaign's
``summary.formation.spectral_abscissa``) against the same type hints, so a
misspelled path is found when the campaign file is loaded, with the closest
valid key.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import sys
import types
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.sim.evaluation.summary_types import (
    SCHEMA_VERSION,
    PaperFile,
    RunFolderFile,
    RunSummary,
)

__all__ = ["SCHEMA_ID", "SummaryPathError", "main", "resolve_path", "schema_fingerprint",
           "schema_text", "summary_schema"]

#: The ``$id`` of the shipped schema (its path in the checkout).
SCHEMA_ID = "docs/summary.schema.json"

_PRIMITIVES: dict[Any, dict[str, Any]] = {
    bool: {"type": "boolean"}, int: {"type": "integer"}, float: {"type": "number"},
    str: {"type": "string"}, type(None): {"type": "null"}, Any: {},
}


class SummaryPathError(XraeError):
    """A dotted path names no entry of a run's summary; the message names the closest one."""


def _optional(hint: Any) -> Any | None:
    """X of ``X | None`` (None when ``hint`` is not an optional)."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return None


def _schema_of(hint: Any, defs: dict[str, Any]) -> dict[str, Any]:
    """The JSON Schema of one type hint; dataclasses go to ``defs`` and are referenced."""
    if hint in _PRIMITIVES:
        return dict(_PRIMITIVES[hint])
    inner = _optional(hint)
    if inner is not None:
        return {"anyOf": [_schema_of(inner, defs), {"type": "null"}]}
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is tuple:
        out: dict[str, Any] = {"type": "array", "items": _schema_of(args[0], defs)}
        if Ellipsis not in args:  # tuple[int, int]: a fixed length
            out.update(minItems=len(args), maxItems=len(args))
        return out
    if origin is dict:
        return {"type": "object", "additionalProperties": _schema_of(args[1], defs)}
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        if hint.__name__ not in defs:
            defs[hint.__name__] = {}  # placeholder: a recursive reference ends here
            hints = typing.get_type_hints(hint)
            names = [f.name for f in dataclasses.fields(hint)]
            defs[hint.__name__] = {
                "type": "object",
                "description": (hint.__doc__ or "").strip().splitlines()[0],
                "properties": {n: _schema_of(hints[n], defs) for n in names},
                "required": names,
                "additionalProperties": False,
            }
        return {"$ref": f"#/$defs/{hint.__name__}"}
    raise TypeError(f"no JSON Schema for the type hint {hint!r}")


def summary_schema() -> dict[str, Any]:
    """The JSON Schema of a ``summary.json`` (a run folder's or the paper's)."""
    defs: dict[str, Any] = {}
    files = [_schema_of(PaperFile, defs), _schema_of(RunFolderFile, defs)]
    run = defs["RunSummary"]["properties"]
    run["schema_version"] = {"const": SCHEMA_VERSION}
    defs["RunEntry"]["properties"]["schema_version"] = {"const": SCHEMA_VERSION}
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": SCHEMA_ID,
        "title": "summary.json of xrae-jsbsim",
        "description": (f"Run summary schema version {SCHEMA_VERSION}: generated from "
                        "xrae_jsbsim.sim.evaluation.summary_types; do not edit by hand."),
        "anyOf": files,
        "$defs": dict(sorted(defs.items())),
    }


def _structure(node: Any) -> Any:
    """``node`` without its descriptions (prose, not structure)."""
    if isinstance(node, dict):
        return {k: _structure(v) for k, v in node.items() if k != "description"}
    if isinstance(node, list):
        return [_structure(v) for v in node]
    return node


def schema_fingerprint() -> str:
    """SHA-256 of the schema's structure: keys, types, required, no descriptions.

    Changes exactly when :data:`~.summary_types.SCHEMA_VERSION` must (its
    docstring): a docstring edit leaves it alone.
    """
    text = json.dumps(_structure(summary_schema()), sort_keys=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def schema_text() -> str:
    """:func:`summary_schema` as the text of the shipped file (sorted keys kept in order)."""
    return json.dumps(summary_schema(), indent=2) + "\n"


def _step(hint: Any, part: str, done: str) -> Any:
    """The type one path ``part`` below ``hint`` (``done``: the path so far, for messages)."""
    hint = _optional(hint) or hint
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        hints = typing.get_type_hints(hint)
        if part not in hints:
            close = difflib.get_close_matches(part, list(hints), n=1, cutoff=0.0)
            hint_text = f"; did you mean '{done}.{close[0]}'?" if close else ""
            raise SummaryPathError(f"{done}.{part}: no such entry in the run summary "
                                   f"(schema {SCHEMA_VERSION}{hint_text})")
        return hints[part]
    if origin is dict:
        return args[1]
    if origin is tuple and (part == "*" or part.lstrip("-").isdigit()):
        return args[0]
    raise SummaryPathError(f"{done}.{part}: {done} is a single figure; it has no {part!r}")


def resolve_path(path: str, prefix: str = "summary") -> Any:
    """The type hint at dotted ``path`` of a run's summary (``*``: any entry of a table).

    ``path`` is written as a campaign records it, without ``prefix``
    (``formation.sampled_data.spectral_radius``, ``agents.*.overshoot_m``).

    >>> resolve_path("formation.sampled_data.spectral_radius")
    <class 'float'>

    Raises
    ------
    SummaryPathError
        A part names no entry (the message names the closest valid path), or
        the path ends on a table of tables rather than a figure.
    """
    hint: Any = RunSummary
    done = prefix
    for part in path.split("."):
        hint = _step(hint, part, done)
        done = f"{done}.{part}"
    leaf = _optional(hint) or hint
    if dataclasses.is_dataclass(leaf) or typing.get_origin(leaf) is dict:
        if isinstance(leaf, type) and dataclasses.is_dataclass(leaf):
            keys = ", ".join(f.name for f in dataclasses.fields(leaf))
        else:
            keys = "an entry key or *"
        raise SummaryPathError(f"{done} is a table, not a figure; name one of its "
                               f"entries ({keys})")
    return hint


def main(argv: Sequence[str] | None = None) -> int:
    """Write the schema to the path given (default: stdout)."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args:
        sys.stdout.write(schema_text())
        return 0
    Path(args[0]).write_text(schema_text(), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
