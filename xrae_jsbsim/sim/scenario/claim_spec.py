"""A claim a scenario declares about its own runs: a figure of the summary against a bound.

``[[claims]]`` in a scenario file: each names a figure of the run's summary
by its path (the paths campaigns record: ``slots.errors.peak_3d_m``,
``slots.recoveries.*.recovery_s`` for the worst entry), a comparison and a
threshold, and says why; a path under ``plants.`` reads the comparison of
two plants' slot errors instead (``plants.fraction_of_peak``). The claims are
judged in the run's summary (:mod:`xrae_jsbsim.sim.evaluation.scenario_claims`:
its ``claims`` block), and ``xrae-jsbsim run`` exits 1 when one fails. The
paths are checked against the summary's schema by
:func:`~xrae_jsbsim.sim.evaluation.scenario_claims.check_claims` (the
evaluation layer: this package imports nothing of it).
"""

from __future__ import annotations

from dataclasses import dataclass

from xrae_jsbsim.sim.scenario.schema import required, setting

__all__ = ["COMPARISONS", "ClaimSpec"]

#: The comparisons a claim may make of its figure with its threshold.
COMPARISONS: tuple[str, ...] = ("<", "<=", ">", ">=")


@dataclass(frozen=True)
class ClaimSpec:
    """One claim: ``metric compare threshold`` on every plant listed."""

    name: str = required("what the claim says, one line")
    metric: str = required(
        "path of the figure in the run's summary.json (slots.errors.peak_3d_m; * = the "
        "worst entry, a null entry fails), or plants.fraction_of_peak (two plants' slot "
        "errors)")
    compare: str = required("<, <=, > or >=", choices=COMPARISONS)
    threshold: float = required("the bound, in the figure's unit")
    why: str = setting("", "where the threshold comes from")
    plants: tuple[str, ...] = setting(
        (), "plants it is judged on; empty = every plant flown (plants.*: the first is the "
        "reference the others are compared with; empty = native against the others)")
