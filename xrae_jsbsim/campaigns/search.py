"""Bisection of a pass/fail boundary, many lines at once.

A *line* is one point of the sweep's other axes (a plant, an agent, integral
action on or off); along it one variable is searched for the boundary
between runs that recover and runs that do not. Every step evaluates the
midpoint of every unfinished line together, so a step is a batch of
independent runs that Dask spreads over the workers.

The search assumes the outcome is monotone along the line: below the answer
everything passes, above it everything fails (``largest_passing``), or the
reverse (``smallest_passing``). It reports the bracket it ends with: the
answer is the passing end, within ``tolerance`` of the first failing value.

Examples
--------
>>> lines = [{"k": 1.0}, {"k": 2.0}]
>>> def batch(points):  # passes while v <= 3 k: the answer is 3 k
...     return [p["v"] <= 3.0 * p["k"] for p in points]
>>> out = bisect_lines(lines, "v", 0.0, 10.0, 0.01, "largest_passing", batch)
>>> [r.answer <= 3.0 * line["k"] < r.high_fail for r, line in zip(out, lines)]
[True, True]
>>> all(r.high_fail - r.answer <= 0.01 for r in out)
True
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["BatchEvaluator", "LineResult", "bisect_lines"]

#: Evaluates a batch of parameter points; True where the run passed.
BatchEvaluator = Callable[[list[dict[str, Any]]], list[bool]]


@dataclass
class LineResult:
    """The outcome of one line.

    params
        The line's fixed parameters.
    status
        "found" (a bracket within tolerance), "passes_everywhere" (even the far
        end of the bracket passes: the answer is beyond it), "fails_everywhere"
        (even the near end fails: the answer is before it).
    answer
        Passing end of the final bracket, or None when nothing passed.
    low_pass, high_fail
        The bracket: for ``largest_passing`` answer = low_pass < high_fail; for
        ``smallest_passing`` the names keep their roles (pass end, fail end).
    evaluations
        Runs this line needed (cached ones included).
    """

    params: Mapping[str, Any]
    status: str
    answer: float | None
    low_pass: float | None
    high_fail: float | None
    evaluations: int

    @property
    def width(self) -> float | None:
        """Final bracket width, same unit as the variable."""
        if self.low_pass is None or self.high_fail is None:
            return None
        return abs(self.high_fail - self.low_pass)


def bisect_lines(
    lines: Sequence[Mapping[str, Any]],
    variable: str,
    low: float,
    high: float,
    tolerance: float,
    find: str,
    evaluate: BatchEvaluator,
) -> list[LineResult]:
    """Find the pass/fail boundary of ``variable`` on every line, to ``tolerance``.

    Parameters
    ----------
    lines
        Fixed parameters of each line.
    variable
        Name of the searched parameter.
    low, high
        Initial bracket [same unit as the variable].
    tolerance
        Stop when the bracket is at most this wide.
    find
        "largest_passing" or "smallest_passing".
    evaluate
        Called once per step with every line's next point; returns pass flags.

    Returns
    -------
    list of LineResult
        One per line, in order. At most ``2 + ceil(log2((high - low) / tolerance))``
        calls of ``evaluate`` are made.
    """
    if find not in ("largest_passing", "smallest_passing"):
        raise ValueError(f"find must be largest_passing or smallest_passing, got {find!r}")
    if not (high > low and tolerance > 0):
        raise ValueError("need high > low and tolerance > 0")
    # Orient every line so that `good` is the end expected to pass.
    good_end, bad_end = (low, high) if find == "largest_passing" else (high, low)

    def at(values: Sequence[float], idx: Sequence[int]) -> list[bool]:
        return evaluate([{**lines[i], variable: v} for i, v in zip(idx, values, strict=True)])

    everyone = list(range(len(lines)))
    near = at([good_end] * len(lines), everyone)
    far = at([bad_end] * len(lines), everyone)
    done: dict[int, LineResult] = {}
    open_: dict[int, _Bracket] = {}
    for i in everyone:
        if far[i]:
            done[i] = LineResult(lines[i], "passes_everywhere", bad_end, bad_end, None, 2)
        elif not near[i]:
            done[i] = LineResult(lines[i], "fails_everywhere", None, None, good_end, 2)
        else:
            open_[i] = _Bracket(good_end, bad_end)
    _narrow(open_, max(0, math.ceil(math.log2((high - low) / tolerance))), tolerance, at)
    for i, b in open_.items():
        done[i] = LineResult(lines[i], "found", b.good, b.good, b.bad, b.evaluations)
    return [done[i] for i in everyone]


@dataclass
class _Bracket:
    """An unfinished line: ``good`` passed, ``bad`` failed [unit of the variable]."""

    good: float
    bad: float
    evaluations: int = 2  # the two ends


def _narrow(
    brackets: Mapping[int, _Bracket],
    steps: int,
    tolerance: float,
    at: Callable[[Sequence[float], Sequence[int]], list[bool]],
) -> None:
    """Halve every bracket wider than ``tolerance``, all lines in one batch per step.

    ``at(values, lines)`` evaluates ``values`` on the numbered lines; at most
    ``steps`` batches are evaluated.
    """
    for _ in range(steps):
        active = [i for i, b in brackets.items() if abs(b.bad - b.good) > tolerance]
        if not active:
            return
        mids = [0.5 * (brackets[i].good + brackets[i].bad) for i in active]
        for i, mid, ok in zip(active, mids, at(mids, active), strict=True):
            b = brackets[i]
            b.evaluations += 1
            if ok:
                b.good = mid
            else:
                b.bad = mid
