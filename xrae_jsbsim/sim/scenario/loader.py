"""Reading a scenario: the file, its overrides, every key checked, its variants expanded.

:func:`load_scenario` reads a TOML file (UTF-8, at most
:data:`~.limits.MAX_FILE_BYTES`), applies the overrides (``--set`` text,
then typed values, so that a flag wins over a ``--set`` of the same key:
:mod:`.overrides`) and validates the result with
:func:`scenario_from_dict`: each key by its field (:mod:`.spec`, through the
schema engine :mod:`.schema`), then what spans keys (:mod:`.checks`). Each
``[variants.NAME]`` is validated once, here, and kept on the scenario, so
:func:`expand_variants` returns the checked variants without checking them
again. Nothing but :class:`~.errors.ScenarioError` escapes.
"""

from __future__ import annotations

import copy
import dataclasses
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from xrae_jsbsim.sim.scenario.checks import check_controller_kind, check_scenario
from xrae_jsbsim.sim.scenario.errors import ScenarioError, scenario_context
from xrae_jsbsim.sim.scenario.limits import MAX_DEPTH, MAX_FILE_BYTES
from xrae_jsbsim.sim.scenario.overrides import apply_overrides, apply_values, set_path
from xrae_jsbsim.sim.scenario.schema import Context, build, depth_problem, name_problem, show
from xrae_jsbsim.sim.scenario.spec import Scenario, Variant

__all__ = ["expand_variants", "load_scenario", "scenario_from_dict"]


def _finalize(data: Mapping[str, Any], ctx: Context) -> Scenario:
    """The scenario of ``data``: every key by its field, then the checks that span keys."""
    scenario = build(Scenario, data, "", ctx)
    check_controller_kind(scenario.controller.kind, ctx)
    check_scenario(scenario, ctx)
    return dataclasses.replace(scenario, source=ctx.source, raw=copy.deepcopy(dict(data)))


def _variant(base: Scenario, v: Variant) -> Scenario:
    """The scenario of variant ``v``: the base's table with ``v``'s overrides, checked."""
    data = copy.deepcopy(dict(base.raw))
    data.pop("variants", None)
    for path, value in v.overrides:
        set_path(data, path, value, f"variants.{v.name}")
    data["variant"] = v.name
    return _finalize(data, scenario_context(base.source))


def _check_depth(data: Any, ctx: Context) -> None:
    deep = depth_problem(data)
    if deep is not None:
        raise ctx.fail(*deep)


def scenario_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> Scenario:
    """Validate a raw table (as :func:`tomllib.load` returns it) into a :class:`Scenario`.

    Every variant is validated too, once, and kept for :func:`expand_variants`.

    Raises
    ------
    ScenarioError
        The first problem found, as ``SOURCE: key.path: what is wrong``.
    """
    ctx = scenario_context(source)
    _check_depth(data, ctx)
    scenario = _finalize(data, ctx)
    expanded = []
    for v in scenario.variants:
        try:
            expanded.append(_variant(scenario, v))
        except ScenarioError as exc:
            raise ctx.fail(f"variants.{v.name} -> {exc.key_path}", exc.problem) from None
    object.__setattr__(scenario, "expanded", tuple(expanded))
    return scenario


def expand_variants(scenario: Scenario) -> list[Scenario]:
    """One scenario per ``[variants.NAME]`` (in file order), or ``[scenario]`` without variants.

    The variants checked when the scenario was loaded; a scenario made some
    other way (``dataclasses.replace``) has its variants checked now.
    """
    if not scenario.variants:
        return [scenario]
    if len(scenario.expanded) == len(scenario.variants):
        return list(scenario.expanded)
    return [_variant(scenario, v) for v in scenario.variants]


def _read_text(path: Path, source: str) -> str:
    """The file's text: UTF-8, at most :data:`MAX_FILE_BYTES`."""
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise ScenarioError(source, "", "no such scenario file") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the path
        raise ScenarioError(source, "", f"cannot read the file ({exc})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(source, "", f"larger than {MAX_FILE_BYTES // 1024} KiB: not a "
                            "scenario file")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(source, "", f"not UTF-8 text (byte {exc.start}: "
                            f"{raw[exc.start:exc.start + 1]!r})") from None


def _read_table(path: Path, source: str) -> dict[str, Any]:
    """The file's TOML table, its nesting checked, ``name`` defaulting to the file's stem."""
    text = _read_text(path, source)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, "", f"not valid TOML ({exc})") from None
    except RecursionError:
        raise ScenarioError(source, "", f"not a scenario: arrays or inline tables nested "
                            f"more than {MAX_DEPTH} levels deep") from None
    _check_depth(data, scenario_context(source))
    if "name" not in data and name_problem(path.stem) is not None:
        raise ScenarioError(source, "name", f"the file's stem {show(path.stem)} is not a plain "
                            "name (letters, digits, '.', '_', '-'): set name = \"...\" in the "
                            "file or rename it")
    data.setdefault("name", path.stem)
    return data


def load_scenario(path: Path, overrides: Sequence[str] = (),
                  values: Mapping[str, Any] | None = None) -> Scenario:
    """Read a TOML scenario file, apply its overrides and validate it.

    ``name`` defaults to the file's stem.

    Parameters
    ----------
    path
        The scenario file.
    overrides
        ``--set key.path=value`` texts (values read as TOML), applied first.
    values
        Typed overrides ``{key.path: value}`` (the command line's flags, a
        campaign's variant), applied after them.

    Raises
    ------
    ScenarioError
        Unreadable file, TOML syntax error, or any validation problem.
    """
    path = Path(path)
    source = str(path)
    data = _read_table(path, source)
    data = apply_overrides(data, overrides)
    if values:
        data = apply_values(data, values)
    return scenario_from_dict(data, source)
