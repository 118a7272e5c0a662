"""The tables of a campaign file, declared: keys, types, defaults, ranges and what each is for.

Read by the scenario files' schema engine (:mod:`xrae_jsbsim.sim.scenario.schema`),
so a campaign file is checked key by key as a scenario file is, in the same
words: an unknown key names the closest valid one, a wrong type or range is one
line ``FILE: key.path: what is wrong``. What spans keys (an axis's form, a
search variable that is also an axis, a figure's parameters) is checked by
:mod:`xrae_jsbsim.campaigns.campaign`, which turns these tables into a
:class:`~xrae_jsbsim.campaigns.campaign.Campaign`. docs/campaigns.md, "A
campaign file", shows every table.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from xrae_jsbsim.campaigns.recovery import RECOVERY_METRICS
from xrae_jsbsim.sim.scenario.schema import described, required, setting

__all__ = [
    "AxisTable",
    "CampaignFile",
    "CriterionTable",
    "DerivedTable",
    "FigureTable",
    "HeadTable",
    "MetricsTable",
    "ReportTable",
    "SearchTable",
    "SweepTable",
]


@dataclass(frozen=True)
class HeadTable:
    """``[campaign]``: what the campaign is and which scenario it varies."""

    scenario: str = required("path of the base scenario file, relative to the campaign file")
    name: str | None = setting(None, "short name (results directory, report title); "
                               "omitted = the file's stem")
    description: str = setting("", "free text")


@dataclass(frozen=True)
class AxisTable:
    """``[[sweep.axis]]``: one parameter, by its values, a range with a step, or named cases."""

    name: str | None = setting(None, "parameter name (templates use it); omitted = the key's "
                               "last part")
    key: str | None = setting(None, "scenario key the parameter overrides directly")
    values: tuple[Any, ...] | None = setting(None, "the values, in order")
    start: float | None = setting(None, "range: first value")
    stop: float | None = setting(None, "range: last value (included when the step reaches it)")
    step: float | None = setting(None, "range: step", gt=0.0)
    num: int | None = setting(None, "range: number of values (instead of step)")
    low: float | None = setting(None, "random sampling: lower bound")
    high: float | None = setting(None, "random sampling: upper bound")
    log: bool = setting(False, "random sampling: uniform in log(value)")
    cases: dict[str, Any] | None = field(default=None, metadata=described(
        "named alternatives, each a table of overrides (key.path = value)"))


@dataclass(frozen=True)
class DerivedTable:
    """``[[sweep.derived]]``: a scenario key computed from the parameters."""

    value: Any = field(metadata=described("the value, with ${expressions} of parameters"))
    key: str = required("scenario key it overrides")


@dataclass(frozen=True)
class SweepTable:
    """``[sweep]``: how the variants are made."""

    mode: str = setting("grid", "grid (every combination) | random (samples)")
    samples: int = setting(0, "random: number of variants")
    seed: int = setting(0, "random: seed of the sampling")
    set: dict[str, Any] = field(default_factory=dict,
                                metadata=described("overrides every variant shares"))
    axis: tuple[Any, ...] = setting((), "the axes ([[sweep.axis]])")
    derived: tuple[Any, ...] = setting((), "templated overrides ([[sweep.derived]])")


@dataclass(frozen=True)
class SearchTable:
    """``[search]``: bisection of one parameter per line of the sweep."""

    variable: str = required("parameter to search")
    low: float = required("bracket: lower end (same unit as the variable)")
    high: float = required("bracket: upper end")
    tolerance: float = required("final bracket width", gt=0.0)
    key: str | None = setting(None, "scenario key it overrides directly (None: templates use it)")
    find: str = setting("largest_passing", "largest_passing | smallest_passing")


@dataclass(frozen=True)
class CriterionTable:
    """``[criterion]``: when a variant counts as recovered (see campaigns.recovery)."""

    height_tolerance_m: float = setting(0.1, "settling band [m]", gt=0.0)
    recover_within_s: float | None = setting(None, "settle within this time after after_s [s]",
                                             ge=0.0)
    after_s: float | str = setting(0.0, "time the recovery is measured from [s] (or a "
                                   "${template})")
    max_saturation_s: float | None = setting(None, "longest time at a control limit [s]", ge=0.0)
    max_height_error_m: float | None = setting(None, "largest height error allowed [m]", gt=0.0)
    divergence_m: float = setting(100.0, "height error that counts as diverged [m]", gt=0.0)
    height_reference: str = setting("demand", "demand | final: what the error is measured from")
    claims: tuple[Any, ...] = setting((), "the paper's claims judged on each run")
    sampled_data_stable: bool | str = setting(False, "the sampled-data loop must be stable "
                                              "(or a ${template})")


@dataclass(frozen=True)
class MetricsTable:
    """``[metrics]``: what each row records."""

    record: tuple[Any, ...] = setting(RECOVERY_METRICS,
                                      "metric names (default: the recovery metrics)")


@dataclass(frozen=True)
class FigureTable:
    """``[[report.figure]]``: one plot of the report."""

    kind: str = required("curve | heatmap | bars")
    metric: str = required("the column plotted")
    x: str | None = setting(None, "the parameter on the horizontal axis")
    y: str | None = setting(None, "heatmap: the parameter on the vertical axis")
    group: str | None = setting(None, "one line or bar colour per value of this parameter")
    facet: str | None = setting(None, "one panel per value of this parameter")
    title: str | None = setting(None, "the figure's title")


@dataclass(frozen=True)
class ReportTable:
    """``[report]``: what the Markdown report states."""

    question: str = setting("", "the question the campaign answers")
    summarize_by: tuple[str, ...] = setting((), "parameters the summary table groups by")
    figure: tuple[Any, ...] = setting((), "the figures ([[report.figure]])")


@dataclass(frozen=True)
class CampaignFile:
    """The file's top level: its tables (each read by its own declared table)."""

    campaign: dict[str, Any] = field(default_factory=dict, metadata=described("[campaign]"))
    sweep: dict[str, Any] = field(default_factory=dict, metadata=described("[sweep]"))
    search: dict[str, Any] | None = field(default=None, metadata=described("[search]"))
    criterion: dict[str, Any] | None = field(default=None, metadata=described("[criterion]"))
    metrics: dict[str, Any] = field(default_factory=dict, metadata=described("[metrics]"))
    report: dict[str, Any] = field(default_factory=dict, metadata=described("[report]"))
