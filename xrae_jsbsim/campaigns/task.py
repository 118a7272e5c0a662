"""The default campaign task: load the base scenario with a variant's overrides, run it, measure.

A task is any picklable callable ``task(overrides) -> metrics`` (overrides:
scenario key path -> value, plus ``plant``); the campaign engine ships it to
the Dask workers. :class:`ScenarioTask` is the one campaigns use unless a
caller injects another (tests use closed-form ones).

Metrics are flat: the recovery scalars of :mod:`xrae_jsbsim.campaigns.recovery`
computed from the run's time series, and any entry of the runner's
``summary`` addressed as a dotted path (``summary.formation.spectral_abscissa``,
``summary.agents.1.overshoot_m``); a path that names a list of numbers or a
per-agent table records its maximum, so ``summary.agents.*.saturation_time_s``
is the worst agent's value.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.campaigns.recovery import recovery_metrics
from xrae_jsbsim.campaigns.sweep import PLANT_KEY
from xrae_jsbsim.plants.registry import PLANT_NAMES

if TYPE_CHECKING:
    from xrae_jsbsim.sim.evaluation.result import RunResult
    from xrae_jsbsim.sim.scenario import Scenario

__all__ = ["ScenarioTask", "lookup_summary", "metrics_from_result"]


def lookup_summary(summary: Any, path: str) -> Any:
    """The value at dotted ``path`` of ``summary`` (``*`` takes the max over all entries).

    Under ``*`` an entry without the rest of the path is skipped (an agent whose
    height is not tracked has no ``final_height_error_m``).

    >>> s = {"agents": {"1": {"e": 0.5}, "2": {"e": 2.0}}, "formation": {"cost": 3.0}}
    >>> lookup_summary(s, "agents.*.e"), lookup_summary(s, "formation.cost")
    (2.0, 3.0)
    """
    parts = path.split(".")
    node: Any = summary
    for i, part in enumerate(parts):
        if part == "*":
            children = list(node.values()) if isinstance(node, Mapping) else list(node)
            rest = ".".join(parts[i + 1:])
            values = [_lookup_or_none(c, rest) if rest else c for c in children]
            nums = [float(v) for v in values if _is_number(v)]
            return max(nums) if nums else None
        if isinstance(node, Mapping):
            if part not in node:
                raise KeyError(f"summary has no {'.'.join(parts[:i + 1])!r} "
                               f"(has: {', '.join(map(str, node))})")
            node = node[part]
        elif isinstance(node, Sequence) and part.lstrip("-").isdigit():
            node = node[int(part)]
        else:
            raise KeyError(f"summary has no {'.'.join(parts[:i + 1])!r}")
    if isinstance(node, Sequence) and not isinstance(node, str):
        nums = [float(v) for v in node if _is_number(v)]
        return max(nums) if nums else None
    return node


def _lookup_or_none(node: Any, path: str) -> Any:
    """:func:`lookup_summary`, None where an entry lacks the path (e.g. an untracked height)."""
    try:
        return lookup_summary(node, path)
    except KeyError:
        return None


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def height_error_series(result: RunResult) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Time (T,), height error (N, T) and longitudinal-saturation flags (N, T) of a run.

    Reads :class:`xrae_jsbsim.sim.evaluation.result.RunResult`: ``time_s``, ``height_m``,
    ``height_ref_m`` and ``saturated`` (N, T, 4), of which elevator and
    throttle count (as in the runner's summary).
    """
    t = np.asarray(result.time_s, dtype=float)
    err = np.asarray(result.height_m, dtype=float) - np.asarray(result.height_ref_m, dtype=float)
    flags = np.asarray(result.saturated, dtype=bool)[:, :, [st.ELEVATOR, st.THROTTLE]]
    return t, err, np.asarray(flags.any(axis=2))


def metrics_from_result(
    result: RunResult,
    record: Sequence[str],
    height_tolerance_m: float,
    divergence_m: float,
    height_reference: str = "demand",
    claims: Sequence[str] = (),
) -> dict[str, Any]:
    """The recorded metrics of one run (recovery scalars and ``summary.*`` paths).

    Always includes ``outcome``: "completed", or the divergence that ended the
    run ("diverged: ... at t=... s"), so a diverged run is a row like any other.
    Each of the paper's ``claims`` adds ``claim_<c>`` (met or not, as ``paper``
    judges it: :func:`~xrae_jsbsim.sim.evaluation.claims.single_run_claims`) and
    ``claim_<c>_measured`` (its figures in one line).
    """
    t, err, sat = height_error_series(result)
    metrics: dict[str, Any] = dict(recovery_metrics(t, err, sat, height_tolerance_m,
                                                    divergence_m, height_reference))
    summary = result.summary
    outcome = str(summary.get("outcome", "completed"))
    metrics["outcome"] = outcome
    metrics["diverged"] = bool(metrics["diverged"]) or outcome.startswith("diverged")
    for name in record:
        if name.startswith("summary."):
            metrics[name] = lookup_summary(summary, name.removeprefix("summary."))
    if claims:
        from xrae_jsbsim.sim.evaluation.claims import single_run_claims

        for claim in single_run_claims(result, claims):
            metrics[f"claim_{claim.claim}"] = bool(claim.holds)
            metrics[f"claim_{claim.claim}_measured"] = claim.measured
    return metrics


@dataclass(frozen=True)
class ScenarioTask:
    """Run the base scenario with one variant's overrides and measure it.

    scenario_path
        Base scenario file.
    record
        Metrics to return.
    height_tolerance_m, divergence_m
        Of the criterion (settling band, divergence bound) [m].
    height_reference
        Of the criterion: "demand" or "final".
    claims
        Of the criterion: the paper's claims judged on each run.
    """

    scenario_path: str
    record: tuple[str, ...]
    height_tolerance_m: float = 0.1
    divergence_m: float = 100.0
    height_reference: str = "demand"
    claims: tuple[str, ...] = ()

    def scenario(self, overrides: Mapping[str, Any]) -> Scenario:
        """The validated scenario of ``overrides`` (without running it).

        Raises
        ------
        xrae_jsbsim.sim.scenario.ScenarioError
            An override names no key of the scenario, or gives a bad value.
        """
        from xrae_jsbsim.sim.scenario import ScenarioError, load_scenario

        values = {k: v for k, v in overrides.items() if k != PLANT_KEY}  # typed, no TOML text
        scenario = load_scenario(Path(self.scenario_path), values=values)
        plant = overrides.get(PLANT_KEY)
        if plant is not None and str(plant) not in PLANT_NAMES:
            raise ScenarioError(self.scenario_path, PLANT_KEY,
                                f"unknown plant {plant!r} (choose one of {', '.join(PLANT_NAMES)})")
        return scenario

    def __call__(self, overrides: dict[str, Any]) -> dict[str, Any]:
        from xrae_jsbsim.sim.runner import run_scenario

        scenario = self.scenario(overrides)
        plant = overrides.get(PLANT_KEY)
        result = run_scenario(scenario, plant=None if plant is None else str(plant),
                              progress=False)
        metrics = metrics_from_result(result, self.record, self.height_tolerance_m,
                                      self.divergence_m, self.height_reference, self.claims)
        return {k: (v.item() if isinstance(v, np.generic) else v) for k, v in metrics.items()}
