"""The one schema engine of the testbed's TOML files: declared fields, checked tables.

A file's schema is a tree of frozen dataclasses. Each field declares its
type (the annotation), its default, its documentation (with the unit in
brackets, as in the key's name) and its constraints, in the field's
metadata (:func:`setting`, :func:`required`, :func:`described`):

- numbers: ``gt``, ``ge``, ``le`` (and ``allow_inf``); NaN is never a number,
  infinities only where allowed, integers only within TOML's 64-bit range;
- strings: ``choices`` (a wrong one is told the closest), ``name`` (a plain
  name that can name a folder, :func:`name_problem`);
- arrays: ``length`` (``empty_ok``: or empty), ``max_items``;
- a field of its own shape: ``parse`` (a function of the raw value).

:func:`build` turns a table (as :mod:`tomllib` reads it) into the dataclass,
checking every key on its way: an unknown key is refused with the closest
valid key (:mod:`difflib`), a missing required one says what it is for.
Every problem is one line, ``FILE: key.path: what is wrong``, raised through
a :class:`Context` which knows the file and the error type to raise (a
scenario's :class:`~xrae_jsbsim.sim.scenario.errors.ScenarioError`, a
campaign's :class:`~xrae_jsbsim.campaigns.campaign.CampaignError`), so that
scenario files and campaign files read alike and say the same things in the
same words. :func:`key_table` lists the declared keys (the documentation is
checked against it).

Why our own engine and not pydantic v2 or msgspec: the messages are the
product here (the closest valid key, the fix in words, one line naming the
file and the key path), and the tests hold them; either library would need
its errors translated back into these, and pydantic's import alone takes
about as long as the whole scenario layer's budget (the command line must
answer a bad file in under 0.5 s). The engine is this module: about 300
lines, numpy-free, imported in a few milliseconds.

Examples
--------
>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Pump:
...     rate_hz: int = setting(10, "pump rate [Hz]", gt=0, le=100)
>>> build(Pump, {"rate_hz": 20}, "", Context("pump.toml")).rate_hz
20
>>> try:
...     build(Pump, {"rate_hs": 20}, "", Context("pump.toml"))
... except SchemaError as exc:
...     print(exc)
pump.toml: rate_hs: unknown key (did you mean 'rate_hz'?)
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import re
import types
import typing
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.sim.scenario.limits import MAX_DEPTH, MAX_NAME_CHARS

__all__ = [
    "UNIT_SUFFIXES",
    "Context",
    "FieldRule",
    "KeyRow",
    "SchemaError",
    "build",
    "check_keys",
    "convert",
    "default_text",
    "depth_problem",
    "described",
    "join",
    "key_table",
    "name_problem",
    "one_line",
    "required",
    "rule_of",
    "setting",
    "show",
    "suggest",
    "type_name",
    "unit_of",
]

#: Integers past this are refused before any arithmetic (TOML's own 64-bit range).
_INT_LIMIT = 2**63
#: A plain name: names become folder and file names.
_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
#: A key written bare in a key path; any other key is quoted (one printable line).
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]{1,64}")


class SchemaError(XraeError):
    """A file's key is wrong: ``FILE: key.path: what is wrong``.

    The default error of a :class:`Context`; scenario files raise
    :class:`~xrae_jsbsim.sim.scenario.errors.ScenarioError`, campaign files
    their ``CampaignError``.
    """

    def __init__(self, source: str, key_path: str, problem: str) -> None:
        self.source = source
        self.key_path = key_path
        self.problem = problem
        where = f"{source}: {key_path}: " if key_path else f"{source}: "
        super().__init__(one_line(where + problem))


def one_line(text: str) -> str:
    """``text`` with control characters escaped: a message is always one printable line."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class Context:
    """The file being read and the error type its problems are raised as.

    Parameters
    ----------
    source
        File name (or ``<dict>``, ``--set ...``) that starts every message.
    error
        Builds the error of ``(source, key path, problem)``.
    """

    def __init__(self, source: str,
                 error: Callable[[str, str, str], XraeError] = SchemaError) -> None:
        self.source = source
        self.error = error

    def fail(self, path: str, problem: str) -> XraeError:
        """The error of ``problem`` at ``path`` (to be raised by the caller)."""
        return self.error(self.source, path, problem)


# ------------------------------------------------------------------ declaring fields
@dataclass(frozen=True)
class FieldRule:
    """What a declared field accepts, and what it means.

    doc
        One line for docs/scenarios.md, with the unit in brackets.
    ge, gt, le
        Bounds of a number (each None: no bound).
    choices
        The strings a string field accepts (None: any).
    length
        Exact number of entries of an array (None: any).
    empty_ok
        An array with ``length`` may also be empty; a ``name`` may be empty.
    allow_inf
        A number may be infinite.
    name
        A string is a plain name (:func:`name_problem`).
    max_items
        Most entries of an array.
    parse
        Reads the raw value itself: ``parse(value, key path, context)``.
    unit
        The unit, where the key's name does not carry it (:func:`unit_of`).
    """

    doc: str = ""
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    choices: tuple[str, ...] | None = None
    length: int | None = None
    empty_ok: bool = False
    allow_inf: bool = False
    name: bool = False
    max_items: int | None = None
    parse: Callable[[Any, str, Context], Any] | None = None
    unit: str | None = None


_PLAIN = FieldRule()

#: Units a key's name ends with (the house writes the unit into the name).
UNIT_SUFFIXES: dict[str, str] = {
    "_s": "s",
    "_m": "m",
    "_mps": "m/s",
    "_hz": "Hz",
    "_rps": "rad/s",
    "_deg": "deg",
}


def unit_of(key: str, rule: FieldRule = _PLAIN) -> str:
    """The unit of ``key``: the rule's, else its name's suffix (``""``: dimensionless).

    >>> unit_of("duration_s"), unit_of("delta_w_mps"), unit_of("seed")
    ('s', 'm/s', '')
    """
    if rule.unit is not None:
        return rule.unit
    return next((u for suffix, u in UNIT_SUFFIXES.items() if key.endswith(suffix)), "")


def rule_of(f: dataclasses.Field[Any]) -> FieldRule:
    """The :class:`FieldRule` a field was declared with (an empty one when none)."""
    rule = f.metadata.get("rule")
    return rule if isinstance(rule, FieldRule) else _PLAIN


def setting(default: Any, doc: str, **rule: Any) -> Any:
    """A field with a default, its documentation and what it accepts (:class:`FieldRule`)."""
    if isinstance(default, (list, dict)):
        raise TypeError("use tuples for sequence defaults")
    return field(default=default, metadata={"rule": FieldRule(doc, **rule)})


def required(doc: str, **rule: Any) -> Any:
    """A required field (no default): its documentation and what it accepts."""
    return field(metadata={"rule": FieldRule(doc, **rule)})


def described(doc: str, **rule: Any) -> dict[str, Any]:
    """The metadata of a field declared with :func:`dataclasses.field` itself.

    For a nested table or a table of free keys:
    ``field(default_factory=Turbulence, metadata=described("turbulence"))``.
    """
    return {"rule": FieldRule(doc, **rule)}


# ------------------------------------------------------------------ words of messages
def show(value: Any, limit: int = 40) -> str:
    """``repr(value)``, cut to ``limit`` characters (one line, whatever the input)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def suggest(key: str, valid: Sequence[str]) -> str:
    """``did you mean 'x'?`` for the closest valid key, or the list of valid keys."""
    close = difflib.get_close_matches(key, valid, n=1, cutoff=0.5)
    if close:
        return f"did you mean {close[0]!r}?"
    return "valid keys: " + ", ".join(valid)


def type_name(value: Any) -> str:
    """The TOML name of ``value``'s type (``integer``, ``table``, ...)."""
    return {
        bool: "boolean",
        int: "integer",
        float: "number",
        str: "string",
        list: "array",
        dict: "table",
    }.get(type(value), type(value).__name__)


def join(path: str, key: str | int) -> str:
    """``path.key`` (or ``path[key]`` for an index); an unusual key is quoted."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    if not _BARE_KEY.fullmatch(key):
        key = show(key)  # a key with dots, spaces, control characters: quoted, one line
    return f"{path}.{key}" if path else key


def name_problem(value: str) -> str | None:
    """Why ``value`` cannot name a folder or file of results (``None`` when it can).

    >>> name_problem("paper_fig7.v2") is None, name_problem("../elsewhere")
    (True, "'../elsewhere' is not a plain name: use letters, digits, '.', '_', '-', ...")
    """
    if not value:
        return "must not be empty (it names the results folder)"
    if len(value) > MAX_NAME_CHARS:
        return f"{show(value)} is longer than {MAX_NAME_CHARS} characters"
    if not _NAME_RE.fullmatch(value):
        return (f"{show(value)} is not a plain name: use letters, digits, '.', '_', '-', "
                "starting with a letter or digit (it names a folder, never a path)")
    return None


def depth_problem(data: Any) -> tuple[str, str] | None:
    """(key path, problem) of the first value nested deeper than :data:`MAX_DEPTH`, or None.

    Iterative, so a table nested 3000 deep is reported, not a RecursionError.
    """
    stack: list[tuple[Any, str, int]] = [(data, "", 0)]
    while stack:
        node, path, depth = stack.pop()
        if depth > MAX_DEPTH:
            return path, (f"nested {depth} levels deep; a scenario needs at most "
                          f"{MAX_DEPTH} (tables and arrays inside each other)")
        if isinstance(node, dict):
            stack.extend((v, f"{path}.{k}" if path else str(k), depth + 1)
                         for k, v in node.items())
        elif isinstance(node, list):
            stack.extend((v, f"{path}[{i}]", depth + 1) for i, v in enumerate(node))
    return None


# ------------------------------------------------------------------ checking values
def check_keys(data: Mapping[str, Any], valid: Sequence[str], path: str, ctx: Context) -> None:
    """Refuse the first key of ``data`` not in ``valid``, naming the closest valid key."""
    for key in data:
        if key not in valid:
            raise ctx.fail(join(path, str(key)), f"unknown key ({suggest(str(key), valid)})")


def _check_number(value: float, rule: FieldRule, path: str, ctx: Context) -> None:
    if isinstance(value, int) and not -_INT_LIMIT <= value < _INT_LIMIT:
        raise ctx.fail(path, f"{show(value, 24)} is out of range")
    if isinstance(value, float) and math.isnan(value):
        raise ctx.fail(path, "must be a number, got nan")
    if isinstance(value, float) and math.isinf(value) and not rule.allow_inf:
        raise ctx.fail(path, f"must be finite, got {value}")
    if rule.gt is not None and not value > rule.gt:
        raise ctx.fail(path, f"must be greater than {rule.gt:g}, got {value:g}")
    if rule.ge is not None and not value >= rule.ge:
        what = "negative" if rule.ge == 0 else f"below {rule.ge:g}"
        raise ctx.fail(path, f"must not be {what}, got {value:g}")
    if rule.le is not None and not value <= rule.le:
        raise ctx.fail(path, f"must be at most {rule.le:g}, got {value:g}")


def _convert_union(options: list[Any], value: Any, path: str, rule: FieldRule,
                   ctx: Context) -> Any:
    """The first of ``options`` that accepts ``value`` by type; its checks decide."""
    for tp in options:
        if _accepts(tp, value):
            return convert(tp, value, path, rule, ctx)
    return convert(options[0], value, path, rule, ctx)  # its message names the first type


def _accepts(tp: Any, value: Any) -> bool:
    """Whether ``value`` has the TOML type of ``tp`` (its checks aside)."""
    if tp is bool:
        return isinstance(value, bool)
    if tp is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if tp is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if tp is str:
        return isinstance(value, str)
    return True


def convert(tp: Any, value: Any, path: str, rule: FieldRule, ctx: Context) -> Any:
    """``value`` of a file as the field type ``tp``, checked against ``rule``."""
    origin = typing.get_origin(tp)
    if origin in (types.UnionType, typing.Union):
        inner = [a for a in typing.get_args(tp) if a is not type(None)]
        return _convert_union(inner, value, path, rule, ctx)
    if dataclasses.is_dataclass(tp):
        return build(tp, value, path, ctx)  # type: ignore[arg-type]
    if origin is tuple:
        return _convert_tuple(typing.get_args(tp), value, path, rule, ctx)
    if tp is list:  # an array of anything, kept as a list
        return list(_convert_tuple((Any, ...), value, path, rule, ctx))
    if tp is dict or origin is dict:
        if not isinstance(value, Mapping):
            raise ctx.fail(path, f"expected a table, got {type_name(value)} {value!r}")
        return copy.deepcopy(dict(value))
    if tp is bool:
        if not isinstance(value, bool):
            raise ctx.fail(path, f"expected true or false, got {type_name(value)} {show(value)}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ctx.fail(path, f"expected an integer, got {type_name(value)} {show(value)}")
        _check_number(value, rule, path, ctx)
        return value
    if tp is float:
        return _convert_float(value, path, rule, ctx)
    if tp is str:
        return _convert_str(value, path, rule, ctx)
    if tp is Any:
        return copy.deepcopy(value)
    raise ctx.fail(path, f"unsupported field type {tp!r}")  # pragma: no cover


def _convert_float(value: Any, path: str, rule: FieldRule, ctx: Context) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.fail(path, f"expected a number, got {type_name(value)} {show(value)}")
    if isinstance(value, int) and not -_INT_LIMIT <= value < _INT_LIMIT:
        raise ctx.fail(path, f"{show(value, 24)} is out of range")
    number = float(value)
    _check_number(number, rule, path, ctx)
    return number


def _convert_tuple(args: tuple[Any, ...], value: Any, path: str, rule: FieldRule,
                   ctx: Context) -> tuple[Any, ...]:
    if not isinstance(value, list):
        raise ctx.fail(path, f"expected an array, got {type_name(value)} {show(value)}")
    most = rule.max_items
    if most is not None and len(value) > most:
        raise ctx.fail(path, f"{len(value)} entries; at most {most} are supported")
    if args[-1] is Ellipsis:
        each = dataclasses.replace(rule, length=None, max_items=None)
        items = [convert(args[0], v, join(path, k), each, ctx) for k, v in enumerate(value)]
        length = rule.length
        if length is not None and len(items) != length and (items or not rule.empty_ok):
            raise ctx.fail(path, f"expected {length} values, got {len(items)}")
        return tuple(items)
    if len(value) != len(args):
        raise ctx.fail(path, f"expected {len(args)} values, got {len(value)}")
    return tuple(
        convert(a, v, join(path, k), _PLAIN, ctx)
        for k, (a, v) in enumerate(zip(args, value, strict=True))
    )


def _convert_str(value: Any, path: str, rule: FieldRule, ctx: Context) -> str:
    if not isinstance(value, str):
        raise ctx.fail(path, f"expected a string, got {type_name(value)} {show(value)}")
    if rule.name and (value or not rule.empty_ok):
        problem = name_problem(value)
        if problem is not None:
            raise ctx.fail(path, problem)
    choices = rule.choices
    if choices and value not in choices:
        close = difflib.get_close_matches(value, choices, n=1, cutoff=0.4)
        hint = f"did you mean {close[0]!r}?" if close else "choose one of " + ", ".join(choices)
        raise ctx.fail(path, f"{show(value)} is not one of {', '.join(choices)} ({hint})")
    return value


# ------------------------------------------------------------------ tables
_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    """The resolved annotations of ``cls`` (cached: a campaign builds thousands)."""
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def _file_fields(cls: type) -> list[dataclasses.Field[Any]]:
    """The fields of ``cls`` a file may set (``init=False`` fields are the loader's)."""
    return [f for f in dataclasses.fields(cls) if f.init and not f.metadata.get("internal")]


def build(cls: type, data: Any, path: str, ctx: Context) -> Any:
    """The dataclass ``cls`` of the table ``data`` at ``path``, every key checked."""
    if not isinstance(data, Mapping):
        raise ctx.fail(path, f"expected a table, got {type_name(data)} {show(data)}")
    fields = _file_fields(cls)
    check_keys(data, [f.name for f in fields], path, ctx)
    hints = _hints(cls)
    kwargs: dict[str, Any] = {}
    for f in fields:
        sub = join(path, f.name)
        rule = rule_of(f)
        if f.name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ctx.fail(sub, f"missing required key ({rule.doc})")
            continue
        if rule.parse is not None:
            kwargs[f.name] = rule.parse(data[f.name], sub, ctx)
        else:
            kwargs[f.name] = convert(hints[f.name], data[f.name], sub, rule, ctx)
    return cls(**kwargs)


# ------------------------------------------------------------------ documentation
@dataclass(frozen=True)
class KeyRow:
    """One documented key: its dotted path (``[]`` for an array of tables), type, unit, default."""

    path: str
    type: str
    unit: str
    default: str
    doc: str


def _type_text(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin in (types.UnionType, typing.Union):
        inner = [a for a in typing.get_args(tp) if a is not type(None)]
        return " or ".join(_type_text(a) for a in inner)
    if origin is tuple:
        args = typing.get_args(tp)
        if args[-1] is Ellipsis:
            return f"array of {_type_text(args[0])}"
        return "[" + ", ".join(_type_text(a) for a in args) + "]"
    return {bool: "boolean", int: "integer", float: "number", str: "string",
            dict: "table"}.get(tp, getattr(tp, "__name__", str(tp)))


def default_text(f: dataclasses.Field[Any]) -> str:
    """A field's default as docs/scenarios.md writes it (``**required**``, ``omitted``...)."""
    if f.default is dataclasses.MISSING:
        if f.default_factory is dataclasses.MISSING:
            return "**required**"
        made = f.default_factory()
        return "{}" if isinstance(made, dict) else ""
    value = f.default
    if value is None:
        return "omitted"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, float):
        return "inf" if math.isinf(value) else f"{value:g}"
    if isinstance(value, tuple):
        return repr(list(value))
    return str(value)


def key_table(cls: type, prefix: str = "", skip: Sequence[str] = ()) -> Iterator[KeyRow]:
    """Every key a file may set in ``cls``, depth first (nested tables by their keys).

    An array of tables is one row ``[[prefix.key]]`` followed by its keys as
    ``prefix.key[].field``; fields named in ``skip`` (at any depth) are left out.
    """
    hints = _hints(cls)
    for f in _file_fields(cls):
        if f.name in skip:
            continue
        tp = hints[f.name]
        args = typing.get_args(tp)
        if dataclasses.is_dataclass(tp):
            yield from key_table(tp, f"{prefix}{f.name}.", skip)  # type: ignore[arg-type]
        elif args and args[-1] is Ellipsis and dataclasses.is_dataclass(args[0]):
            yield KeyRow(f"[[{prefix}{f.name}]]", "array of tables", "", "[]", rule_of(f).doc)
            yield from key_table(args[0], f"{prefix}{f.name}[].", skip)  # type: ignore[arg-type]
        else:
            rule = rule_of(f)
            yield KeyRow(prefix + f.name, _type_text(tp), unit_of(f.name, rule), default_text(f),
                         rule.doc)
