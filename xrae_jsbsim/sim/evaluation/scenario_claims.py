"""The claims a scenario declares (``[[claims]]``), judged on its runs' summaries.

A claim (:class:`~xrae_jsbsim.sim.scenario.ClaimSpec`) names a figure by its
path in a run's summary (the paths a campaign records, checked against the
same schema: :func:`~.schema.resolve_path`), a comparison and a threshold.
:func:`judge_run` judges the claims of one run on its summary (the run's
``claims`` block); :func:`judge_folder` adds the claims on two plants' slot
errors (``plants.fraction_of_peak``: :class:`~.formation_types.PlantComparison`,
the cross-check's RMS difference over the reference's peak) and gathers every
result for the run folder's ``summary.json``.

A path with ``*`` takes the worst entry for the comparison (the largest for
``<``/``<=``, the smallest for ``>``/``>=``); a null figure, or a ``*`` with a
null entry or none, has no value and the claim does not hold: a figure
that was not measured never passes.
"""

from __future__ import annotations

import dataclasses
import math
import operator
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from xrae_jsbsim.sim.evaluation.formation_metrics import plant_difference
from xrae_jsbsim.sim.evaluation.formation_types import ClaimResult, ClaimsSummary, PlantComparison
from xrae_jsbsim.sim.evaluation.result import RunResult
from xrae_jsbsim.sim.evaluation.schema import SummaryPathError, resolve_path
from xrae_jsbsim.sim.scenario import ClaimSpec, Scenario, ScenarioError

__all__ = ["PLANTS_PREFIX", "check_claims", "claim_value", "judge", "judge_folder",
           "judge_run", "plant_comparisons"]

#: A claim's metric with this prefix reads the comparison of two plants' runs.
PLANTS_PREFIX = "plants."

_OPERATORS: dict[str, Callable[[float, float], bool]] = {
    "<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}


def check_claims(scenario: Scenario) -> None:
    """Every claim's metric names a figure of the summary (or of a plants comparison).

    Raises
    ------
    ScenarioError
        ``FILE: claims[K].metric: slots.errors.peak_3d: no such entry ... (did you
        mean ...)``.
    """
    figures = [f.name for f in dataclasses.fields(PlantComparison)
               if f.name not in ("variant", "reference", "other")]
    for k, c in enumerate(scenario.claims):
        where = f"claims[{k}].metric"
        if c.metric.startswith(PLANTS_PREFIX):
            name = c.metric.removeprefix(PLANTS_PREFIX)
            if name not in figures:
                raise ScenarioError(scenario.source, where,
                                    f"{c.metric}: no such figure of a plants comparison "
                                    f"(choose plants.{', plants.'.join(figures)})")
            continue
        try:
            resolve_path(c.metric)
        except SummaryPathError as exc:
            raise ScenarioError(scenario.source, where, str(exc)) from None


def claim_value(summary: Any, path: str, worst: Callable[..., float] = max
                ) -> tuple[float | None, str]:
    """The figure at ``path`` of ``summary`` (its JSON form), and why it is None if it is.

    ``worst`` picks among the entries a ``*`` names (``max`` or ``min``).

    >>> s = {"agents": {"1": {"e": 0.5}, "2": {"e": 2.0}}, "x": None}
    >>> claim_value(s, "agents.*.e"), claim_value(s, "x")
    ((2.0, ''), (None, 'x is null'))
    """
    node = summary
    parts = path.split(".")
    for i, part in enumerate(parts):
        done = ".".join(parts[:i + 1])
        if node is None:
            return None, f"{'.'.join(parts[:i])} is null"
        if part == "*":
            children = list(node.values()) if isinstance(node, Mapping) else list(node)
            rest = ".".join(parts[i + 1:])
            values = [claim_value(c, rest, worst) if rest else (_number(c), "")
                      for c in children]
            if not values:
                return None, f"{'.'.join(parts[:i])} has no entries"
            nulls = [k for k, (v, _) in enumerate(values) if v is None]
            if nulls:
                return None, f"{done} entry {nulls[0]} is null"
            return worst(v for v, _ in values), ""
        if isinstance(node, Mapping):
            node = node.get(part)
        elif isinstance(node, Sequence) and part.lstrip("-").isdigit() and (
                -len(node) <= int(part) < len(node)):
            node = node[int(part)]
        else:
            return None, f"{done} is absent"
    value = _number(node)
    return (value, "") if value is not None else (None, f"{path} is null")


def _number(value: Any) -> float | None:
    if isinstance(value, bool | int | float) and math.isfinite(float(value)):
        return float(value)
    return None


def judge(claim: ClaimSpec, summary: Any, plant: str, variant: str) -> ClaimResult:
    """``claim`` on the figures ``summary`` (a run's summary or a plants comparison, as JSON)."""
    path = claim.metric.removeprefix(PLANTS_PREFIX)
    value, why_null = claim_value(summary, path,
                                  max if claim.compare in ("<", "<=") else min)
    holds = value is not None and _OPERATORS[claim.compare](value, claim.threshold)
    shown = why_null if value is None else f"{value:.4g}"
    measured = (f"{claim.metric} = {shown} (needs {claim.compare} {claim.threshold:g}): "
                + ("holds" if holds else "NOT met"))
    return ClaimResult(name=claim.name, metric=claim.metric, compare=claim.compare,
                       threshold=float(claim.threshold), why=claim.why, plant=plant,
                       variant=variant, value=value, holds=bool(holds), measured=measured)


def _applies(claim: ClaimSpec, plant: str) -> bool:
    return not claim.metric.startswith(PLANTS_PREFIX) and (not claim.plants
                                                            or plant in claim.plants)


def judge_run(scenario: Scenario, summary: Mapping[str, Any], plant: str) -> ClaimsSummary | None:
    """The claims of ``scenario`` on one run's ``summary`` (JSON form) on ``plant``; None when
    the scenario declares none (claims on plants comparisons are judged by the folder)."""
    if not scenario.claims:
        return None
    judged = tuple(judge(c, summary, plant, scenario.variant)
                   for c in scenario.claims if _applies(c, plant))
    return ClaimsSummary(all_hold=all(r.holds for r in judged), judged=judged, not_judged=())


def _pairs(claim: ClaimSpec, plants: Sequence[str]) -> list[tuple[str, str]]:
    """(reference, other) plants a plants claim compares, of the scenario's ``plants``."""
    listed = list(claim.plants) or (["native", *[p for p in plants if p != "native"]]
                                    if "native" in plants else list(plants))
    return [(listed[0], other) for other in listed[1:]]


def plant_comparisons(results: Sequence[RunResult], pairs: Sequence[tuple[str, str]]
                      ) -> list[PlantComparison]:
    """Slot errors of each pair of plants flown on the same variant (both with a frame)."""
    by = {(r.scenario.variant, r.plant): r for r in results}
    out = []
    for variant in dict.fromkeys(r.scenario.variant for r in results):
        for ref, other in dict.fromkeys(pairs):
            a, b = by.get((variant, ref)), by.get((variant, other))
            if a is None or b is None:
                continue
            ea, eb = a.record.slot_errors_m, b.record.slot_errors_m
            if ea is None or eb is None:
                continue
            out.append(PlantComparison(variant=variant, reference=ref, other=other,
                                       **plant_difference(ea, eb)))  # type: ignore[arg-type]
    return out


def judge_folder(scenario: Scenario, results: Sequence[RunResult]
                 ) -> tuple[ClaimsSummary | None, tuple[PlantComparison, ...] | None]:
    """Every claim of ``scenario`` on ``results`` (the runs of one ``xrae-jsbsim run``): each
    run's own (from its summary) and those on plants comparisons, with the comparisons made;
    (None, None) when the scenario declares no claim."""
    if not scenario.claims:
        return None, None
    judged = [c for r in results if r.run_summary.claims is not None
              for c in r.run_summary.claims.judged]
    flown = list(dict.fromkeys(r.plant for r in results))
    plants_claims = [c for c in scenario.claims if c.metric.startswith(PLANTS_PREFIX)]
    pairs = [p for c in plants_claims for p in _pairs(c, scenario.plants)]
    comparisons = plant_comparisons(results, pairs)
    not_judged = []
    for c in plants_claims:
        for ref, other in _pairs(c, scenario.plants):
            found = [m for m in comparisons if (m.reference, m.other) == (ref, other)]
            if not found:
                not_judged.append(f"{c.name}: needs the runs of {ref} and {other} with a "
                                  f"formation frame (flown: {', '.join(flown)})")
            judged += [judge(c, m.to_dict(), f"{ref}/{other}", m.variant) for m in found]
    return (ClaimsSummary(all_hold=all(r.holds for r in judged), judged=tuple(judged),
                          not_judged=tuple(not_judged)),
            tuple(comparisons))
