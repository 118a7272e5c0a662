"""The shape of the house: short modules, short functions (docs/architecture.md).

The rules, as this file checks them:

- **Modules**: at most :data:`MODULE_LIMIT` lines (a module that passes it is
  two concepts).
- **Functions** (and methods, and functions nested in them): the body, counted
  from its first statement after the docstring to its last line, blank and
  comment lines included, is at most :data:`FUNCTION_LIMIT` lines. The
  signature and the docstring do not count: a well-documented function is
  not penalised for its documentation.
- **Data tables** do not count: the continuation lines of a multi-line literal
  (a list, tuple, set or dict display whose items are only constants, names,
  attributes or nested such literals) are taken off the body's count; its
  first line still counts. Tables that are data belong at module level anyway.

Checked over the packages, the tests, the benchmarks and the examples.
Known offenders in files being split by other engineers sit in
:data:`ALLOWED_LONG` (functions) and :data:`ALLOWED_LONG_MODULES`, each with
the length it had when listed: it may not grow, and an entry that is back
within the limit (or gone) fails :func:`test_allowlist_is_not_stale`, so
the lists only shrink.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: Folders whose ``*.py`` files are checked.
CHECKED = ("xrae_jsbsim", "controllers", "tests", "benchmarks", "examples")

#: Most lines a module may have.
MODULE_LIMIT = 800

#: Most lines a function body may have (see the module docstring for the count).
FUNCTION_LIMIT = 60

#: Functions over the limit that are being split in other branches (issue 12),
#: ``"path::qualified.name": body lines when listed``. Remove an entry once its
#: function is split; never add one for new code.
ALLOWED_LONG: dict[str, int] = {
}

#: Modules over the limit that are being split in other branches, with their
#: line counts when listed (same rules as :data:`ALLOWED_LONG`).
ALLOWED_LONG_MODULES: dict[str, int] = {
}

_LEAF = (ast.Constant, ast.Name, ast.Attribute)


def _is_table(node: ast.AST) -> bool:
    """True for a literal display of constants, names, attributes or such displays."""
    if isinstance(node, _LEAF):
        return True
    if isinstance(node, ast.UnaryOp):
        return _is_table(node.operand)
    if isinstance(node, ast.List | ast.Tuple | ast.Set):
        return all(_is_table(e) for e in node.elts)
    if isinstance(node, ast.Dict):
        return all(k is not None and _is_table(k) for k in node.keys) and all(
            _is_table(v) for v in node.values
        )
    return False


def _table_lines(body: list[ast.stmt]) -> set[int]:
    """Continuation lines of the multi-line data tables inside ``body``."""
    lines: set[int] = set()
    for stmt in body:
        for node in ast.walk(stmt):
            if (
                isinstance(node, ast.List | ast.Tuple | ast.Set | ast.Dict)
                and node.end_lineno is not None
                and node.end_lineno > node.lineno
                and _is_table(node)
            ):
                lines.update(range(node.lineno + 1, node.end_lineno + 1))
    return lines


def body_lines(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines of ``fn``'s body by the rule of this module (docstring and tables off)."""
    body = fn.body
    first = body[0]
    if (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    ):
        body = body[1:]
    if not body:
        return 0
    start = body[0].lineno
    decorators = getattr(body[0], "decorator_list", [])
    if decorators:
        start = min(start, *(d.lineno for d in decorators))
    end = fn.end_lineno if fn.end_lineno is not None else body[-1].lineno
    span = set(range(start, end + 1))
    return len(span - _table_lines(body))


def _functions(
    node: ast.AST, prefix: str = ""
) -> Iterator[tuple[str, ast.FunctionDef | ast.AsyncFunctionDef]]:
    """Every function under ``node`` with its dotted qualified name."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
            name = f"{prefix}{child.name}"
            yield name, child
            yield from _functions(child, f"{name}.")
        elif isinstance(child, ast.ClassDef):
            yield from _functions(child, f"{prefix}{child.name}.")
        else:
            yield from _functions(child, prefix)


def _sources() -> list[Path]:
    files = [p for folder in CHECKED for p in sorted((ROOT / folder).rglob("*.py"))]
    return [p for p in files if "__pycache__" not in p.parts]


def function_lengths() -> dict[str, int]:
    """``"path::qualified.name": body lines`` for every checked function."""
    out: dict[str, int] = {}
    for path in _sources():
        rel = path.relative_to(ROOT).as_posix()
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=rel)
        for name, fn in _functions(tree):
            out[f"{rel}::{name}"] = body_lines(fn)
    return out


def test_rule_counts_body_without_docstring_or_tables() -> None:
    source = '''
def f(x):
    """Docstring.

    Three lines long.
    """
    table = {
        "a": 1,
        "b": -2,
    }
    rows = [
        x + 1,
        x + 2,
    ]
    return table, rows
'''
    fn = ast.parse(source).body[0]
    assert isinstance(fn, ast.FunctionDef)
    # table: 1 line (its 3 continuation lines are data); rows: 4 (x + 1 is not data);
    # return: 1. Docstring: 0.
    assert body_lines(fn) == 6


def test_every_checked_folder_has_sources() -> None:
    folders = {p.relative_to(ROOT).parts[0] for p in _sources()}
    assert folders == set(CHECKED)


def module_lengths() -> dict[str, int]:
    """``"path": lines`` for every checked module."""
    return {
        p.relative_to(ROOT).as_posix(): len(p.read_text(encoding="utf-8").splitlines())
        for p in _sources()
    }


def test_no_module_over_the_limit() -> None:
    long_modules = {
        name: n
        for name, n in module_lengths().items()
        if n > max(MODULE_LIMIT, ALLOWED_LONG_MODULES.get(name, 0))
    }
    assert long_modules == {}, (
        f"modules over {MODULE_LIMIT} lines (allowlisted ones over their listed length): "
        "split by concept"
    )


def test_no_function_over_the_limit() -> None:
    lengths = function_lengths()
    assert len(lengths) > 500  # the walk found the code (about 1,100 functions)
    too_long = {
        name: n
        for name, n in lengths.items()
        if n > max(FUNCTION_LIMIT, ALLOWED_LONG.get(name, 0))
    }
    assert too_long == {}, (
        f"function bodies over {FUNCTION_LIMIT} lines (allowlisted ones over their listed "
        "length): split them, one concept per function"
    )


def test_allowlist_is_not_stale() -> None:
    functions, modules = function_lengths(), module_lengths()
    stale = {
        name: functions.get(name)
        for name in ALLOWED_LONG
        if functions.get(name, 0) <= FUNCTION_LIMIT
    } | {
        name: modules.get(name)
        for name in ALLOWED_LONG_MODULES
        if modules.get(name, 0) <= MODULE_LIMIT
    }
    assert stale == {}, "split or gone (None): remove these entries from the allowlists"
