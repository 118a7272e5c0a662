"""Bisection on closed-form monotone pass/fail functions."""

from __future__ import annotations

import math
from typing import Any

import pytest

from xrae_jsbsim.campaigns.search import bisect_lines


class Counting:
    """Passes while v <= limit(line) (or >= for the reverse); counts calls and points."""

    def __init__(self, larger_fails: bool = True) -> None:
        self.calls = 0
        self.points = 0
        self.larger_fails = larger_fails

    def __call__(self, points: list[dict[str, Any]]) -> list[bool]:
        self.calls += 1
        self.points += len(points)
        limit = [math.sqrt(p["k"]) * 10.0 for p in points]  # 10, 14.14.., 20
        if self.larger_fails:
            return [p["v"] <= lim for p, lim in zip(points, limit, strict=True)]
        return [p["v"] >= lim for p, lim in zip(points, limit, strict=True)]


LINES = [{"k": 1.0}, {"k": 2.0}, {"k": 4.0}]


def test_largest_passing_brackets_the_closed_form_within_tolerance() -> None:
    tol = 0.01  # [same unit as v]
    ev = Counting()
    out = bisect_lines(LINES, "v", 0.0, 50.0, tol, "largest_passing", ev)
    for line, r in zip(LINES, out, strict=True):
        exact = math.sqrt(line["k"]) * 10.0
        assert r.status == "found"
        assert r.answer is not None
        assert r.high_fail is not None
        # The bracket holds the exact boundary and is at most tol wide.
        assert r.answer <= exact < r.high_fail
        assert r.high_fail - r.answer <= tol
        assert exact - r.answer <= tol
    # Two ends, then ceil(log2(50 / 0.01)) = 13 steps; every step batches all lines.
    assert ev.calls == 2 + 13
    assert ev.points == 3 * (2 + 13)


def test_smallest_passing_mirrors() -> None:
    tol = 0.05
    out = bisect_lines(LINES, "v", 0.0, 50.0, tol, "smallest_passing", Counting(False))
    for line, r in zip(LINES, out, strict=True):
        exact = math.sqrt(line["k"]) * 10.0
        assert r.answer is not None
        assert r.high_fail is not None
        assert r.high_fail < exact <= r.answer  # fail end below, pass end above
        assert r.answer - exact <= tol


def test_boundary_outside_the_bracket_is_reported_not_guessed() -> None:
    ev = Counting()
    low_out = bisect_lines([{"k": 1.0}], "v", 12.0, 20.0, 0.1, "largest_passing", ev)
    assert low_out[0].status == "fails_everywhere"
    assert low_out[0].answer is None
    high_out = bisect_lines([{"k": 4.0}], "v", 0.0, 15.0, 0.1, "largest_passing", Counting())
    assert high_out[0].status == "passes_everywhere"
    assert high_out[0].answer == 15.0
    assert ev.calls == 2  # no bisection steps when nothing is bracketed


def test_lines_finish_independently() -> None:
    # A line decided at the ends is not evaluated again; the others keep bisecting.
    ev = Counting()
    out = bisect_lines([{"k": 1.0}, {"k": 100.0}], "v", 0.0, 50.0, 0.5, "largest_passing", ev)
    assert [r.status for r in out] == ["found", "passes_everywhere"]
    assert out[1].evaluations == 2
    assert out[0].evaluations == 2 + 7  # ceil(log2(50 / 0.5)) = 7
    assert ev.points == 2 * 2 + 7


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="find must be"):
        bisect_lines(LINES, "v", 0.0, 1.0, 0.1, "largest", Counting())
    with pytest.raises(ValueError, match="high > low"):
        bisect_lines(LINES, "v", 1.0, 1.0, 0.1, "largest_passing", Counting())
