"""Compare two ``summary.json`` files figure by figure: a net under a refactor of the summary.

``python -m xrae_jsbsim.sim.evaluation.compare OLD NEW`` prints one line per
difference and exits 1 when there is one. Numbers compare within a relative
and absolute tolerance (1e-9 by default); strings, booleans and nulls
exactly. Keys ignored by default: the wall times and the ratios of simulated
to wall time (they measure the machine, not the run), ``schema_version``
(new in schema 1). A key missing on one side and null on the other is
counted apart (``null_for_missing``): schema 1 writes an optional figure as
null where the writer before it left the key out.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["IGNORED_KEYS", "Comparison", "compare", "main"]

#: Keys whose values measure the machine (or the writer), not the run.
IGNORED_KEYS: frozenset[str] = frozenset({
    "wall_time_s", "sim_to_wall_ratio", "connect_wall_s", "flight_wall_s", "schema_version"})


@dataclass
class Comparison:
    """What :func:`compare` found: figures compared, differences, keys null on one side only."""

    numbers: int = 0
    differences: list[str] = field(default_factory=list)
    null_for_missing: list[str] = field(default_factory=list)
    max_abs_difference: float = 0.0


def _number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _walk(old: Any, new: Any, path: str, tol: float, out: Comparison,
          ignored: frozenset[str]) -> None:
    if isinstance(old, dict) and isinstance(new, dict):
        for key in dict.fromkeys([*old, *new]):
            if key in ignored:
                continue
            where = f"{path}.{key}" if path else str(key)
            if key not in new or key not in old:
                present = new.get(key) if key in new else old.get(key)
                (out.null_for_missing if present is None else out.differences).append(
                    where + (" only in the old" if key in old else " only in the new"))
                continue
            _walk(old[key], new[key], where, tol, out, ignored)
    elif isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            out.differences.append(f"{path}: {len(old)} entries, now {len(new)}")
            return
        for i, (a, b) in enumerate(zip(old, new, strict=True)):
            _walk(a, b, f"{path}[{i}]", tol, out, ignored)
    elif _number(old) and _number(new):
        out.numbers += 1
        d = abs(float(old) - float(new))
        if math.isfinite(d):
            out.max_abs_difference = max(out.max_abs_difference, d)
        if not math.isclose(float(old), float(new), rel_tol=tol, abs_tol=tol):
            out.differences.append(f"{path}: {old!r} -> {new!r}")
    elif old != new or type(old) is not type(new):
        out.differences.append(f"{path}: {old!r} -> {new!r}")


def compare(old: Any, new: Any, tol: float = 1e-9,
            ignored: frozenset[str] = IGNORED_KEYS) -> Comparison:
    """Every figure of ``old`` against ``new`` (parsed JSON) within ``tol``.

    >>> c = compare({"a": 1.0, "b": [1, 2], "w": None}, {"a": 1.0 + 1e-12, "b": [1, 3]})
    >>> c.numbers, c.differences, c.null_for_missing
    (3, ['b[1]: 2 -> 3'], ['w only in the old'])
    """
    out = Comparison()
    _walk(old, new, "", tol, out, ignored)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``OLD NEW``: print the comparison; 0 when equal, 1 when not, 2 on bad input.

    Each of OLD and NEW is a ``summary.json`` or a results folder holding one.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 2:
        print("usage: python -m xrae_jsbsim.sim.evaluation.compare OLD NEW (each a "
              "summary.json or a results folder)", file=sys.stderr)
        return 2
    docs = []
    for a in args:
        path = Path(a) / "summary.json" if Path(a).is_dir() else Path(a)
        try:
            docs.append(json.loads(path.read_text(encoding="utf-8")))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            print(f"{path}: not a readable summary.json: {exc}", file=sys.stderr)
            return 2
    old, new = docs
    c = compare(old, new)
    for line in c.differences:
        print(f"differs: {line}")
    print(f"{c.numbers} numbers compared, largest |difference| {c.max_abs_difference:.3g}; "
          f"{len(c.differences)} differences; {len(c.null_for_missing)} keys null on one "
          "side and absent on the other")
    return 1 if c.differences else 0


if __name__ == "__main__":
    raise SystemExit(main())
