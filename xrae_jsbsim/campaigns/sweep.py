"""Sweep axes, their expansion into variants, and stable variant ids.

A campaign varies *parameters*. A parameter is either a scenario key itself
(``key = "network.loss_rate"``: the value goes straight into the override
``network.loss_rate=<value>``) or a named quantity that only feeds templates
(``name = "gap_s"``). Templates (``[[sweep.derived]]``) build further
overrides from the parameters with small arithmetic expressions written as
``"${link_fail_s + gap_s}"``; a string that is exactly one ``${...}`` becomes
the number, so the scenario sees a float, not text.

A variant is one point of the sweep: its parameters and the overrides they
produce. Its id is a hash of the overrides (canonical JSON), so the same
point gets the same id in every run and a re-run can skip it.

Examples
--------
>>> axes = (Axis("a_s", None, (1.0, 2.0)), Axis("b", "x.b", (0, 1)))
>>> [p for p in grid_points(axes)]
[{'a_s': 1.0, 'b': 0}, {'a_s': 1.0, 'b': 1}, {'a_s': 2.0, 'b': 0}, {'a_s': 2.0, 'b': 1}]
>>> evaluate_expression("a_s * 2 + 1", {"a_s": 1.5})
4.0
>>> toml_literal([{"agent": 1, "time_s": 9.0}])
'[{agent = 1, time_s = 9.0}]'
"""

from __future__ import annotations

import ast
import hashlib
import itertools
import json
import math
import operator
import random
import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from xrae_jsbsim.errors import XraeError

__all__ = [
    "PLANT_KEY",
    "Axis",
    "Derived",
    "ExpressionError",
    "Variant",
    "build_variant",
    "evaluate_expression",
    "grid_points",
    "random_points",
    "render_template",
    "toml_literal",
    "variant_id",
]

#: The override key that chooses the plant; passed to the runner, not to the scenario.
PLANT_KEY = "plant"

_TEMPLATE = re.compile(r"\$\{([^}]*)\}")
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


class ExpressionError(XraeError):
    """A template expression is malformed or names an unknown parameter."""


@dataclass(frozen=True)
class Axis:
    """One sweep axis.

    name
        Parameter name (identifier usable in expressions); a scenario key's
        last part carries its unit (``delta_w_mps``).
    key
        Scenario key path the value overrides, or None for a parameter that
        only feeds templates (or is read by a search).
    values
        Grid values, in order. For random sampling, empty and ``low``/``high`` set.
    low, high
        Sampling range of a random axis (same unit as the parameter).
    log
        Sample uniformly in log space (``low`` > 0).
    cases
        Value -> overrides (templates allowed) applied when the axis takes
        that value: an axis of named alternatives ("lost" / "kept").
    """

    name: str
    key: str | None
    values: tuple[Any, ...]
    low: float | None = None
    high: float | None = None
    log: bool = False
    cases: Mapping[str, Mapping[str, Any]] | None = None


@dataclass(frozen=True)
class Derived:
    """An override built from parameters: ``key`` gets ``template`` rendered."""

    key: str
    template: Any


@dataclass(frozen=True)
class Variant:
    """One point of a campaign.

    params
        Parameter values by name (axes and search variable).
    overrides
        Scenario key path -> value, including ``plant`` when swept.
    id
        Stable id: hash of the overrides.
    """

    params: Mapping[str, Any]
    overrides: Mapping[str, Any]
    id: str

    def override_strings(self) -> list[str]:
        """The overrides as ``key.path=value`` strings (TOML values), ``plant`` left out."""
        return [f"{k}={toml_literal(v)}" for k, v in self.overrides.items() if k != PLANT_KEY]

    @property
    def plant(self) -> str | None:
        """The plant this variant runs on, or None for the scenario's own."""
        value = self.overrides.get(PLANT_KEY)
        return None if value is None else str(value)


def grid_points(axes: Sequence[Axis]) -> Iterator[dict[str, Any]]:
    """Every combination of the axes' values, the last axis varying fastest."""
    names = [a.name for a in axes]
    for combo in itertools.product(*(a.values for a in axes)):
        yield dict(zip(names, combo, strict=True))


def random_points(axes: Sequence[Axis], samples: int, seed: int) -> Iterator[dict[str, Any]]:
    """``samples`` points drawn with a seeded generator (same seed, same points).

    Axes with ``values`` draw one of them; axes with ``low``/``high`` draw
    uniformly (in log space when ``log``).
    """
    rng = random.Random(seed)
    for _ in range(samples):
        point: dict[str, Any] = {}
        for a in axes:
            if a.values:
                point[a.name] = a.values[rng.randrange(len(a.values))]
            else:
                assert a.low is not None and a.high is not None
                if a.log:
                    value = math.exp(rng.uniform(math.log(a.low), math.log(a.high)))
                else:
                    value = rng.uniform(a.low, a.high)
                point[a.name] = float(f"{value:.12g}")  # stable text, stable id
        yield point


_BINARY: dict[type[ast.operator], Callable[[Any, Any], Any]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
    ast.FloorDiv: operator.floordiv,
    ast.Mod: operator.mod,
}
_FUNCTIONS: dict[str, Callable[..., Any]] = {"min": min, "max": max, "abs": abs, "round": round}
_COMPARE: dict[type[ast.cmpop], Callable[[Any, Any], bool]] = {
    ast.Eq: operator.eq,
    ast.NotEq: operator.ne,
    ast.Lt: operator.lt,
    ast.LtE: operator.le,
    ast.Gt: operator.gt,
    ast.GtE: operator.ge,
}


def evaluate_expression(text: str, params: Mapping[str, Any]) -> Any:
    """Evaluate arithmetic ``text`` over ``params``.

    Allowed: numbers, strings, parameter names, + - * / ** // %, min, max,
    abs, round, comparisons and ``a if condition else b``.

    Raises
    ------
    ExpressionError
        Syntax error, an unknown name or a construct other than arithmetic.
    """
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"cannot parse expression {text!r}: {exc.msg}") from None

    def ev(node: ast.AST) -> Any:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float | str):
            return node.value
        if isinstance(node, ast.Name):
            if node.id not in params:
                known = ", ".join(sorted(params)) or "none"
                raise ExpressionError(
                    f"unknown parameter {node.id!r} in {text!r} (parameters: {known})"
                )
            return params[node.id]
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            return _BINARY[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            value = ev(node.operand)
            return -value if isinstance(node.op, ast.USub) else +value
        if isinstance(node, ast.IfExp):
            return ev(node.body) if ev(node.test) else ev(node.orelse)
        if (isinstance(node, ast.Compare) and len(node.ops) == 1
                and type(node.ops[0]) in _COMPARE):
            return _COMPARE[type(node.ops[0])](ev(node.left), ev(node.comparators[0]))
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in _FUNCTIONS
            and not node.keywords
        ):
            return _FUNCTIONS[node.func.id](*(ev(a) for a in node.args))
        raise ExpressionError(f"only arithmetic is allowed in {text!r}")

    try:
        return ev(tree)
    except (TypeError, ZeroDivisionError, OverflowError) as exc:
        raise ExpressionError(f"cannot evaluate {text!r}: {exc}") from None


def render_template(template: Any, params: Mapping[str, Any]) -> Any:
    """Replace ``${expr}`` in every string of ``template`` (nested lists and tables).

    A string that is exactly one ``${expr}`` becomes the expression's value
    (a number stays a number); otherwise the values are formatted into the text.
    """
    if isinstance(template, str):
        whole = _TEMPLATE.fullmatch(template)
        if whole:
            return evaluate_expression(whole.group(1), params)
        return _TEMPLATE.sub(lambda m: str(evaluate_expression(m.group(1), params)), template)
    if isinstance(template, list | tuple):
        return [render_template(v, params) for v in template]
    if isinstance(template, Mapping):
        return {k: render_template(v, params) for k, v in template.items()}
    return template


def toml_literal(value: Any) -> str:
    """The TOML text of ``value`` (what an override's right-hand side is parsed as)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return ("-" if value < 0 else "") + ("nan" if math.isnan(value) else "inf")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a valid TOML basic string
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_literal(v) for v in value) + "]"
    if isinstance(value, Mapping):
        items = []
        for k, v in value.items():
            key = k if _BARE_KEY.match(str(k)) else json.dumps(str(k))
            items.append(f"{key} = {toml_literal(v)}")
        return "{" + ", ".join(items) + "}"
    raise ExpressionError(f"cannot write {value!r} ({type(value).__name__}) as a TOML value")


def _canonical(value: Any) -> Any:
    """JSON-ready form in which 2 and 2.0 hash differently but 1e-1 and 0.1 alike."""
    if isinstance(value, float):
        return {"f": repr(float(value))}
    if isinstance(value, list | tuple):
        return [_canonical(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _canonical(v) for k, v in sorted(value.items())}
    return value


def variant_id(overrides: Mapping[str, Any]) -> str:
    """Stable 16-hex-digit id of a variant: SHA-256 of its overrides, key order ignored.

    >>> variant_id({"a": 1.0, "b": 2}) == variant_id({"b": 2, "a": 1.0})
    True
    """
    text = json.dumps(_canonical(dict(overrides)), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def build_variant(
    params: Mapping[str, Any],
    axes: Sequence[Axis],
    fixed: Mapping[str, Any],
    derived: Sequence[Derived],
) -> Variant:
    """The variant of ``params``: fixed overrides, axis keys and cases, then derived ones.

    Parameters
    ----------
    params
        Parameter values by name (may include a search variable beyond the axes).
    axes
        The sweep axes (those with a ``key`` become overrides directly).
    fixed
        Overrides every variant shares.
    derived
        Templated overrides, rendered with ``params``.
    """
    overrides: dict[str, Any] = dict(fixed)
    for a in axes:
        if a.key is not None:
            overrides[a.key] = params[a.name]
        if a.cases is not None:
            for key, template in a.cases[str(params[a.name])].items():
                overrides[key] = render_template(template, params)
    for d in derived:
        overrides[d.key] = render_template(d.template, params)
    return Variant(params=dict(params), overrides=overrides, id=variant_id(overrides))
