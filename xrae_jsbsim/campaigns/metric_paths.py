"""A campaign's ``summary.*`` metrics checked against the run summary's schema at load.

A campaign records entries of each run's summary by dotted path
(``summary.formation.spectral_abscissa``, ``summary.agents.*.overshoot_m``;
:func:`~xrae_jsbsim.campaigns.task.lookup_summary`). :func:`check_metric_paths`
resolves each against the typed summary
(:func:`~xrae_jsbsim.sim.evaluation.schema.resolve_path`), so a misspelled
path is one line when the campaign file is loaded, naming the closest valid
path, instead of a KeyError on a worker hours into the campaign.
"""

from __future__ import annotations

from collections.abc import Sequence

from xrae_jsbsim.errors import XraeError

__all__ = ["SUMMARY_PREFIX", "MetricPathError", "check_metric_paths"]

#: Metrics with this prefix are read from the run's summary.
SUMMARY_PREFIX = "summary."


class MetricPathError(XraeError):
    """A recorded metric names no entry of the run summary (the message names the closest)."""


def check_metric_paths(metrics: Sequence[str]) -> None:
    """Check every ``summary.*`` name of ``metrics`` against the run summary's schema.

    Names without the prefix (the recovery metrics) are not summary paths and
    pass unchecked here; the campaign loader knows those.

    >>> check_metric_paths(["worst_height_error_m", "summary.agents.*.overshoot_m"])

    Raises
    ------
    MetricPathError
        ``summary.formation.stabel: no such entry in the run summary (schema 1;
        did you mean 'summary.formation.stable'?)``
    """
    from xrae_jsbsim.sim.evaluation.schema import SummaryPathError, resolve_path

    for name in metrics:
        if not name.startswith(SUMMARY_PREFIX):
            continue
        try:
            resolve_path(name.removeprefix(SUMMARY_PREFIX))
        except SummaryPathError as exc:
            raise MetricPathError(str(exc)) from None
