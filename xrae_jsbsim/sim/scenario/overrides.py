"""Overrides of a scenario file's data, before it is checked: typed values or ``--set`` text.

Two ways in, one way through (:func:`set_path`):

- typed overrides, ``{key.path: value}`` with values as TOML would read them
  (:func:`apply_values`): what the command line's flags (``--transport``,
  ``--realtime``, ``--allow-large-runs``, ...) and a campaign's variants give;
  nothing is written as text and parsed back;
- ``--set key.path=value`` text (:func:`apply_overrides`): each value is read
  as TOML (``3``, ``'native'``, ``[1, 2]``, ``{a = 1}``) or, when that fails,
  taken as a plain string.

A path runs through tables and, with numbers, through arrays
(``references.0.time_s``). The result is checked by the loader like the
file itself: an override is never trusted more than the file.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Mapping, Sequence
from typing import Any

from xrae_jsbsim.sim.scenario.errors import ScenarioError
from xrae_jsbsim.sim.scenario.limits import MAX_DEPTH
from xrae_jsbsim.sim.scenario.schema import show

__all__ = ["apply_overrides", "apply_values", "set_path"]


def _parse_value(text: str, source: str, key: str) -> Any:
    """``text`` read as a TOML value, or the text itself when it is not one."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:
        raise ScenarioError(source, key, f"value nested more than {MAX_DEPTH} levels "
                            "deep") from None


def set_path(data: dict[str, Any], path: str, value: Any, source: str) -> None:
    """Set ``value`` at the dotted ``path`` of ``data`` (tables made as needed).

    Raises
    ------
    ScenarioError
        An empty path element, an array indexed by a name or past its end, or a
        path through a value that is not a table.
    """
    parts = path.split(".")
    if not path or any(not p for p in parts):
        raise ScenarioError(source, path, "empty key path element")
    node: Any = data
    for k, part in enumerate(parts):
        last = k == len(parts) - 1
        where = ".".join(parts[: k + 1])
        if isinstance(node, list):
            if not part.isdigit():
                raise ScenarioError(source, where, f"{'.'.join(parts[:k])} is an array: "
                                    "index it with a number (key.0.field)")
            index = int(part)
            if index >= len(node):
                raise ScenarioError(source, where, f"index {index} is out of range "
                                    f"({len(node)} entries)")
            if last:
                node[index] = value
            else:
                node = node[index]
            continue
        if not isinstance(node, dict):
            raise ScenarioError(source, where, f"{'.'.join(parts[:k])} is not a table")
        if last:
            node[part] = value
        else:
            node = node.setdefault(part, {})


def apply_values(data: Mapping[str, Any], values: Mapping[str, Any],
                 source: str = "override") -> dict[str, Any]:
    """Return a deep copy of ``data`` with each typed override ``key.path -> value`` set.

    >>> apply_values({"transport": {"kind": "udp"}}, {"transport.realtime_factor": 2.0})
    {'transport': {'kind': 'udp', 'realtime_factor': 2.0}}
    """
    out = copy.deepcopy(dict(data))
    for key, value in values.items():
        set_path(out, key, copy.deepcopy(value), f"{source} {key!r}")
    return out


def apply_overrides(data: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Return a deep copy of ``data`` with each ``key.path=value`` text override applied.

    Raises
    ------
    ScenarioError
        An override without ``=`` or whose path runs through a value that is not a table.

    Examples
    --------
    >>> apply_overrides({"controller": {"a": 2.0}}, ["controller.a=3", "plants=['native']"])
    {'controller': {'a': 3}, 'plants': ['native']}
    """
    out = copy.deepcopy(data)
    for text in overrides:
        source = f"--set {text!r}"
        key, sep, value = str(text).partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(source, "", "expected key.path=value")
        if len(key.split(".")) > MAX_DEPTH:
            raise ScenarioError(source, show(key), f"key path deeper than {MAX_DEPTH} levels")
        set_path(out, key, _parse_value(value.strip(), source, key), source)
    return out
