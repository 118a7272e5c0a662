"""Campaign files: many runs of one scenario, swept or searched, judged by a criterion.

A campaign file (TOML) names a base scenario, the parameters to vary, the
metrics to record and the criterion for "the formation recovered"::

    [campaign]
    name = "loss_latency_map"
    scenario = "../paper_fig7_link_loss.toml"    # relative to this file
    description = "packet loss x latency against the worst height error"

    [sweep]
    mode = "grid"                                # or "random" (samples, seed)
    set = { duration_s = 30.0 }                  # overrides every variant shares

    [[sweep.axis]]
    key = "network.loss_rate"                    # any scenario key
    values = [0.0, 0.1, 0.2]

    [[sweep.axis]]
    name = "latency_s"                           # a parameter for templates
    start = 0.0
    stop = 0.2
    step = 0.05

    [[sweep.derived]]
    key = "network.latency_s"
    value = "${latency_s}"

    [[sweep.axis]]                               # named alternatives, each a set of overrides
    name = "link_1_2"
    cases.lost = { "comms.cuts" = [{ link = [1, 2], at_s = "${fail_s}" }] }
    cases.kept = { "comms.cuts" = [] }

    [search]                                     # optional: bisection instead of a grid
    variable = "delta_w_mps"
    low = 0.0
    high = 40.0
    tolerance = 0.25
    find = "largest_passing"                     # or "smallest_passing"

    [criterion]
    height_tolerance_m = 0.1
    recover_within_s = 15.0
    after_s = "${impulse_s}"
    max_saturation_s = 2.0
    max_height_error_m = 10.0
    divergence_m = 100.0
    height_reference = "demand"                  # or "final"

    [metrics]
    record = ["worst_height_error_m", "summary.formation.spectral_abscissa"]

    [report]
    question = "..."
    summarize_by = ["plant"]
    [[report.figure]]
    kind = "heatmap"                             # curve | heatmap | bars
    x = "loss_rate"
    y = "latency_s"
    metric = "worst_height_error_m"

The key ``plant`` (an axis or a fixed override) chooses the plant and goes to
the runner, not into the scenario. Every error names the file and the key:
``FILE: sweep.axis[1].stop: must be >= start (did you mean ...)``.
"""

from __future__ import annotations

import difflib
import hashlib
import math
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar, cast

from xrae_jsbsim.campaigns.campaign_schema import (
    AxisTable,
    CampaignFile,
    CriterionTable,
    DerivedTable,
    FigureTable,
    HeadTable,
    MetricsTable,
    ReportTable,
    SearchTable,
    SweepTable,
)
from xrae_jsbsim.campaigns.metric_paths import MetricPathError, check_metric_paths
from xrae_jsbsim.campaigns.recovery import RECOVERY_METRICS, Criterion
from xrae_jsbsim.campaigns.sweep import (
    PLANT_KEY,
    Axis,
    Derived,
    ExpressionError,
    Variant,
    build_variant,
    grid_points,
    random_points,
    render_template,
)
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.sim.scenario.schema import Context, build, one_line, show, type_name

__all__ = [
    "FIGURE_KINDS",
    "SEARCH_FINDS",
    "Campaign",
    "CampaignError",
    "Figure",
    "ReportSpec",
    "SearchSpec",
    "Task",
    "campaign_from_dict",
    "load_campaign",
]

#: A task maps a variant's overrides (scenario key path -> value, and ``plant``) to its
#: metrics; the engine ships it to the Dask workers (see :mod:`xrae_jsbsim.campaigns.run`).
Task = Callable[[dict[str, Any]], dict[str, Any]]
#: Plot kinds a ``[[report.figure]]`` may ask for.
FIGURE_KINDS: tuple[str, ...] = ("curve", "heatmap", "bars")
#: What a search looks for: the largest value that passes, or the smallest.
SEARCH_FINDS: tuple[str, ...] = ("largest_passing", "smallest_passing")
#: What a height error is measured from (see :mod:`xrae_jsbsim.campaigns.recovery`).
HEIGHT_REFERENCES: tuple[str, ...] = ("demand", "final")
#: Most variants a grid may expand to (a typo in a step should not launch a million runs).
MAX_VARIANTS = 200_000


T = TypeVar("T")


class CampaignError(XraeError):
    """A campaign file or its results directory is wrong; the message names file and key."""


@dataclass(frozen=True)
class SearchSpec:
    """Bisection of one parameter per line of the sweep.

    variable
        Parameter searched (its name carries its unit).
    key
        Scenario key it overrides directly, or None when templates use it.
    low, high
        Search bracket, same unit as the variable.
    tolerance
        Final bracket width, same unit.
    find
        "largest_passing" (pass below the answer) or "smallest_passing".
    """

    variable: str
    key: str | None
    low: float
    high: float
    tolerance: float
    find: str

    @property
    def max_steps(self) -> int:
        """Bisection steps after the two bracket ends, enough for ``tolerance``."""
        return max(0, math.ceil(math.log2((self.high - self.low) / self.tolerance)))


@dataclass(frozen=True)
class Figure:
    """One plot of the report (see :mod:`xrae_jsbsim.campaigns.report`)."""

    kind: str
    x: str
    metric: str
    y: str | None = None
    group: str | None = None
    facet: str | None = None
    title: str | None = None


@dataclass(frozen=True)
class ReportSpec:
    """What the Markdown report states."""

    question: str = ""
    summarize_by: tuple[str, ...] = ()
    figures: tuple[Figure, ...] = ()


@dataclass(frozen=True)
class Campaign:
    """A parsed campaign file.

    name
        Short name (results directory, report title).
    source
        File it was read from (for messages and the manifest).
    scenario_path
        Base scenario file.
    mode
        "grid" or "random".
    axes
        Sweep axes (for a search: the lines).
    fixed
        Overrides every variant shares.
    derived
        Templated overrides.
    samples, seed
        Random sampling only.
    search
        Bisection, or None for a plain sweep.
    criterion
        Recovery criterion, or None (metrics only).
    record
        Metric names recorded per variant.
    report
        Report contents.
    """

    name: str
    source: str
    scenario_path: Path
    description: str = ""
    mode: str = "grid"
    axes: tuple[Axis, ...] = ()
    fixed: Mapping[str, Any] = field(default_factory=dict)
    derived: tuple[Derived, ...] = ()
    samples: int = 0
    seed: int = 0
    search: SearchSpec | None = None
    criterion: Criterion | None = None
    record: tuple[str, ...] = RECOVERY_METRICS
    report: ReportSpec = ReportSpec()
    text_sha256: str = ""

    @property
    def param_names(self) -> tuple[str, ...]:
        """Axis names, then the search variable."""
        names = tuple(a.name for a in self.axes)
        return (*names, self.search.variable) if self.search else names

    @property
    def all_axes(self) -> tuple[Axis, ...]:
        """The axes plus the search variable as an axis (for building variants)."""
        if self.search is None:
            return self.axes
        return (*self.axes, Axis(self.search.variable, self.search.key, ()))

    def points(self) -> list[dict[str, Any]]:
        """The sweep's parameter points (for a search: one per line)."""
        if self.mode == "random":
            return list(random_points(self.axes, self.samples, self.seed))
        return list(grid_points(self.axes))

    def variant(self, params: Mapping[str, Any]) -> Variant:
        """The variant of ``params`` (axis names, and the search variable for a search)."""
        return build_variant(params, self.all_axes, self.fixed, self.derived)

    def variants(self) -> list[Variant]:
        """Every variant of a plain sweep, in sweep order."""
        return [self.variant(p) for p in self.points()]


# --------------------------------------------------------------------------- parsing


def _campaign_error(source: str, key_path: str, problem: str) -> CampaignError:
    """The one-line error of a campaign file: ``FILE: key.path: what is wrong``."""
    return CampaignError(one_line(f"{source}: {key_path or '<top>'}: {problem}"))


class _Reader:
    """One table of a campaign file: its declared table read, and its key path for messages.

    Every key, type and range goes through the scenario files' schema engine
    (:mod:`xrae_jsbsim.sim.scenario.schema`) against the tables declared in
    :mod:`xrae_jsbsim.campaigns.campaign_schema`: the same checks, the same
    words, the closest valid key for an unknown one. What spans keys is
    checked by the ``_parse_*`` functions below, through :meth:`error`.
    """

    def __init__(self, source: str, path: str, data: Any) -> None:
        self.source = source
        self.path = path
        self.ctx = Context(source, _campaign_error)
        if not isinstance(data, Mapping):
            raise self.error(f"expected a table, got {type_name(data)} {show(data)}")
        self.data = data

    def error(self, message: str, key: str | None = None) -> CampaignError:
        """The error of ``message`` at ``key`` of this table (the table itself: None)."""
        where = self.path if key is None else (f"{self.path}.{key}" if self.path else key)
        return _campaign_error(self.source, where, message)

    def read(self, table: type[T]) -> T:
        """This table as the declared ``table``: every key, type and range checked."""
        return cast("T", build(table, self.data, self.path, self.ctx))

    def sub(self, key: str, default: Any = None) -> _Reader:
        """The reader of the table at ``key`` (``default``, or an empty table, when absent)."""
        value = self.data.get(key, {} if default is None else default)
        return _Reader(self.source, f"{self.path}.{key}" if self.path else key, value)

    def item(self, key: str, index: int, data: Any) -> _Reader:
        """The reader of entry ``index`` of the array of tables at ``key``."""
        return _Reader(self.source, f"{self.path}.{key}[{index}]", data)


def _identifier(reader: _Reader, key: str, value: str) -> str:
    if not value.isidentifier():
        raise reader.error(f"{value!r} is not a usable parameter name (letters, digits, _)", key)
    return value


def _axis_values(r: _Reader, t: AxisTable, mode: str
                 ) -> tuple[tuple[Any, ...], float | None, float | None, bool]:
    values = t.values if t.values is not None or t.cases is None else tuple(t.cases)
    forms = [v for v in (values, t.start, t.low) if v is not None]
    if len(forms) != 1:
        raise r.error("give exactly one of values = [...], start/stop/step (or num), "
                      "low/high (random sampling)")
    if values is not None:
        if not values:
            raise r.error("must not be empty", "values")
        return tuple(values), None, None, False
    if t.start is not None:
        return _axis_range(r, t), None, None, False
    if mode != "random":
        raise r.error('low/high sample a range: only with sweep.mode = "random"', "low")
    low, high = t.low, t.high
    if low is None or high is None:
        raise r.error("missing (required: random sampling: upper bound)", "high")
    if high <= low:
        raise r.error(f"must be > low ({low:g}), got {high:g}", "high")
    if t.log and low <= 0:
        raise r.error("log sampling needs low > 0", "low")
    return (), low, high, t.log


def _axis_range(r: _Reader, t: AxisTable) -> tuple[float, ...]:
    """The values of ``start``, ``stop`` and ``step`` (or ``num``)."""
    start, stop = t.start, t.stop
    assert start is not None
    if stop is None:
        raise r.error("missing (required: range: last value)", "stop")
    if stop < start:
        raise r.error(f"must be >= start ({start:g}), got {stop:g}", "stop")
    if (t.step is None) == (t.num is None):
        raise r.error("give exactly one of step or num", "start")
    if t.step is not None:
        step = t.step
        count = math.floor((stop - start) / step + 1e-9) + 1
    else:
        count = int(t.num or 0)
        if count < 1:
            raise r.error(f"must be >= 1, got {count}", "num")
        step = (stop - start) / (count - 1) if count > 1 else 0.0
    if count > MAX_VARIANTS:
        raise r.error(f"expands to {count} values (more than {MAX_VARIANTS})", "step")
    return tuple(float(f"{start + i * step:.12g}") for i in range(count))


def _parse_axes(sweep: _Reader, raw: Sequence[Any], mode: str) -> tuple[Axis, ...]:
    axes: list[Axis] = []
    for i, item in enumerate(raw):
        r = sweep.item("axis", i, item)
        t = r.read(AxisTable)
        for case, table in (t.cases or {}).items():
            if not isinstance(table, Mapping):
                raise r.error("must be a table of overrides (key.path = value)", f"cases.{case}")
        name = t.name
        if name is None:
            if t.key is None:
                raise r.error("give key (a scenario key) or name (a parameter), or both")
            name = t.key.rsplit(".", 1)[-1]
        _identifier(r, "name", name)
        if any(a.name == name for a in axes):
            raise r.error(f"parameter {name!r} is already an axis; give this one a name", "name")
        values, low, high, log = _axis_values(r, t, mode)
        if t.cases is not None:
            for v in values:
                if str(v) not in t.cases:
                    raise r.error(_unknown_name(str(v), list(t.cases), "case"), "values")
        axes.append(Axis(name=name, key=t.key, values=values, low=low, high=high, log=log,
                         cases=t.cases))
    return tuple(axes)


def _parse_search(root: _Reader, axes: Sequence[Axis]) -> SearchSpec | None:
    if "search" not in root.data:
        return None
    r = root.sub("search")
    t = r.read(SearchTable)
    variable = _identifier(r, "variable", t.variable)
    if any(a.name == variable for a in axes):
        raise r.error(f"{variable!r} is also a sweep axis; the search variable must not be",
                      "variable")
    if t.high <= t.low:
        raise r.error(f"must be > low ({t.low:g}), got {t.high:g}", "high")
    if t.find not in SEARCH_FINDS:
        close = difflib.get_close_matches(t.find, SEARCH_FINDS, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise r.error(f"must be one of {', '.join(SEARCH_FINDS)}{hint}", "find")
    return SearchSpec(variable, t.key, t.low, t.high, t.tolerance, t.find)


def _parse_criterion(root: _Reader) -> Criterion | None:
    if "criterion" not in root.data:
        return None
    r = root.sub("criterion")
    t = r.read(CriterionTable)
    if t.height_reference not in HEIGHT_REFERENCES:
        raise r.error(_unknown_name(t.height_reference, HEIGHT_REFERENCES, "height reference"),
                      "height_reference")
    return Criterion(
        claims=_parse_claims(r, t.claims),
        sampled_data_stable=t.sampled_data_stable,
        height_tolerance_m=t.height_tolerance_m,
        recover_within_s=t.recover_within_s,
        after_s=t.after_s,
        max_saturation_s=t.max_saturation_s,
        max_height_error_m=t.max_height_error_m,
        divergence_m=t.divergence_m,
        height_reference=t.height_reference,
    )


def _parse_claims(r: _Reader, claims: Sequence[Any]) -> tuple[str, ...]:
    """``criterion.claims``: distinct claims of ``sim.evaluation.claims.SINGLE_RUN_CLAIMS``."""
    from xrae_jsbsim.sim.evaluation.claims import SINGLE_RUN_CLAIMS

    for k, c in enumerate(claims):
        if c == "iii":
            raise r.error("claim iii compares a nonlinear run with a linear one: it cannot "
                          f"be judged on one run (choose from {', '.join(SINGLE_RUN_CLAIMS)})",
                          f"claims[{k}]")
        if not isinstance(c, str) or c not in SINGLE_RUN_CLAIMS:
            raise r.error(_unknown_name(str(c), SINGLE_RUN_CLAIMS, "claim"), f"claims[{k}]")
        if c in claims[:k]:
            raise r.error(f"{c!r} is listed twice", f"claims[{k}]")
    return tuple(claims)


def _parse_report(root: _Reader, params: Sequence[str], record: Sequence[str],
                  search: SearchSpec | None) -> ReportSpec:
    r = root.sub("report")
    t = r.read(ReportTable)
    for name in t.summarize_by:
        if name not in params:
            raise r.error(_unknown_name(name, params, "parameter"), "summarize_by")
    columns = [*params, *record, "recovered"]
    if search is not None:
        columns += ["answer"]
    figures = [_parse_figure(r.item("figure", i, item), params, columns)
               for i, item in enumerate(t.figure)]
    return ReportSpec(question=t.question, summarize_by=t.summarize_by, figures=tuple(figures))


def _parse_figure(f: _Reader, params: Sequence[str], columns: Sequence[str]) -> Figure:
    """One ``[[report.figure]]``: its parameters and its column exist."""
    t = f.read(FigureTable)
    if t.kind not in FIGURE_KINDS:
        raise f.error(_unknown_name(t.kind, FIGURE_KINDS, "kind"), "kind")
    names = {"x": t.x, "y": t.y, "group": t.group, "facet": t.facet}
    for k, v in names.items():
        if v is not None and v not in params:
            raise f.error(_unknown_name(v, params, "parameter"), k)
    if t.x is None:
        raise f.error("missing (the parameter on the horizontal axis)", "x")
    if t.kind == "heatmap" and t.y is None:
        raise f.error("a heatmap needs y (the parameter on the vertical axis)", "y")
    if t.metric not in columns:
        raise f.error(_unknown_name(t.metric, columns, "column"), "metric")
    return Figure(kind=t.kind, x=t.x, metric=t.metric, y=t.y, group=t.group, facet=t.facet,
                  title=t.title)


def _unknown_name(name: str, valid: Sequence[str], what: str) -> str:
    close = difflib.get_close_matches(name, list(valid), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else f" (known: {', '.join(valid)})"
    return f"unknown {what} {name!r}{hint}"


def campaign_from_dict(
    data: Mapping[str, Any],
    source: str = "<dict>",
    base_dir: Path | None = None,
    text_sha256: str = "",
) -> Campaign:
    """Parse and check campaign ``data`` (a TOML document as a dict).

    Parameters
    ----------
    data
        The document.
    source
        File name used in messages.
    base_dir
        Directory relative scenario paths start from (default: current directory).
    text_sha256
        Hash of the file text, kept for the results manifest.

    Raises
    ------
    CampaignError
        ``SOURCE: key.path: what is wrong (did you mean ...)``.
    """
    root = _Reader(source, "", data)
    root.read(CampaignFile)  # its tables, by name (each is read below by its own)
    name, scenario, description = _parse_head(root, base_dir)
    sweep = _parse_sweep(root)
    search = _parse_search(root, sweep.axes)
    criterion = _parse_criterion(root)
    if search is not None and criterion is None:
        raise root.error("a search bisects on the recovery criterion: add [criterion]",
                         "criterion")
    record = _parse_record(root)
    if criterion is not None:  # what the criterion reads is recorded too
        record += tuple(m for m in criterion.required_metrics() if m not in record)
    try:  # summary.* paths against the run summary's schema (campaigns/metric_paths.py)
        check_metric_paths(record)
    except MetricPathError as exc:
        raise root.error(str(exc), "metrics.record") from None
    params = [a.name for a in sweep.axes] + ([search.variable] if search else [])
    campaign = Campaign(
        name=name, source=source, scenario_path=scenario, description=description,
        mode=sweep.mode, axes=sweep.axes, fixed=sweep.fixed, derived=sweep.derived,
        samples=sweep.samples, seed=sweep.seed, search=search, criterion=criterion,
        record=record, text_sha256=text_sha256,
        report=_parse_report(root, params, record, search),
    )
    _check_expansion(campaign, root)
    return campaign


def _parse_head(root: _Reader, base_dir: Path | None) -> tuple[str, Path, str]:
    """``[campaign]``: (name, absolute path of the base scenario, description)."""
    head = root.sub("campaign")
    t = head.read(HeadTable)
    scenario = Path(t.scenario)
    if not scenario.is_absolute():
        scenario = (base_dir or Path.cwd()) / scenario
    if not scenario.is_file():
        raise head.error(f"scenario file {scenario} not found", "scenario")
    default_name = Path(root.source).stem if root.source != "<dict>" else "campaign"
    return t.name if t.name is not None else default_name, scenario, t.description


@dataclass(frozen=True)
class _Sweep:
    """What ``[sweep]`` holds, checked (see :class:`Campaign` for the fields)."""

    mode: str
    samples: int
    seed: int
    fixed: dict[str, Any]
    axes: tuple[Axis, ...]
    derived: tuple[Derived, ...]


def _parse_sweep(root: _Reader) -> _Sweep:
    """``[sweep]``: mode, sampling, shared overrides, axes and derived keys."""
    sweep = root.sub("sweep")
    t = sweep.read(SweepTable)
    if t.mode not in ("grid", "random"):
        raise sweep.error(_unknown_name(t.mode, ("grid", "random"), "mode"), "mode")
    if t.mode == "random" and t.samples < 1:
        raise sweep.error("random sampling needs samples >= 1", "samples")
    axes = _parse_axes(sweep, t.axis, t.mode)
    return _Sweep(t.mode, t.samples, t.seed, dict(t.set), axes, _parse_derived(sweep, t.derived))


def _parse_derived(sweep: _Reader, raw: Sequence[Any]) -> tuple[Derived, ...]:
    """``[[sweep.derived]]``: scenario keys computed from the parameters."""
    tables = [sweep.item("derived", i, item).read(DerivedTable) for i, item in enumerate(raw)]
    return tuple(Derived(key=t.key, template=t.value) for t in tables)


def _parse_record(root: _Reader) -> tuple[str, ...]:
    """``[metrics]``: the metrics each row records (default: the recovery metrics)."""
    t = root.sub("metrics").read(MetricsTable)
    return tuple(str(m) for m in t.record)


def _check_expansion(campaign: Campaign, root: _Reader) -> None:
    """Render every variant so that template errors surface now, not on a worker."""
    count = math.prod(len(a.values) for a in campaign.axes) if campaign.mode == "grid" else (
        campaign.samples)
    if count > MAX_VARIANTS:
        raise root.error(f"expands to {count} variants (more than {MAX_VARIANTS})", "sweep")
    for point in campaign.points() or [{}]:
        params = dict(point)
        if campaign.search is not None:
            params[campaign.search.variable] = campaign.search.low
        try:
            campaign.variant(params)
        except ExpressionError as exc:
            raise root.error(str(exc), "sweep") from None
        if campaign.criterion is not None:
            for key in ("after_s", "sampled_data_stable"):
                try:
                    render_template(getattr(campaign.criterion, key), params)
                except ExpressionError as exc:
                    raise root.error(str(exc), f"criterion.{key}") from None
    plant = campaign.fixed.get(PLANT_KEY)
    if plant is not None and not isinstance(plant, str):
        raise root.error("must be a plant name string", f"sweep.set.{PLANT_KEY}")


def load_campaign(path: Path) -> Campaign:
    """Read and check the campaign file at ``path``.

    Raises
    ------
    CampaignError
        Missing file, TOML syntax error, or any check of :func:`campaign_from_dict`.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise CampaignError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise CampaignError(f"{path}: not valid TOML: {exc}") from None
    return campaign_from_dict(data, str(path), path.parent, hashlib.sha256(raw).hexdigest())
