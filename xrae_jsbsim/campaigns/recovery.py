""""The formation recovered", stated in numbers.

Two halves. :func:`recovery_metrics` turns a run's time series (height
error and saturation flags per agent) into a few scalars; it runs on the
worker, next to the data. :class:`Criterion` decides pass or fail from
those scalars and the variant's parameters; it runs anywhere, and is what
a search bisects on.

The criterion (every part optional except the tolerance):

- every agent's height error is back inside ``height_tolerance_m`` and stays
  there, at most ``recover_within_s`` after ``after_s`` (a number or a
  ``${expression}`` of the variant's parameters, e.g. the time of the last
  impulse); the error is measured from the height demand
  (``height_reference = "demand"``) or, for a law without integral action
  whose agents settle at heights of their own, from each agent's final
  height (``"final"``: the formation settles, wherever it settles);
- the height error (from the demand) never exceeds ``max_height_error_m``,
  the formation's vertical envelope;
- no control is saturated for longer than ``max_saturation_s`` in one stretch;
- no divergence: every sample finite and no height error beyond ``divergence_m``;
- the paper's claims ``claims`` (any of "i", "ii", "iv"), judged on the run by
  :func:`xrae_jsbsim.sim.evaluation.claims.single_run_claims` exactly as ``paper`` judges
  them (metrics ``claim_<c>`` and ``claim_<c>_measured`` from the task);
- ``sampled_data_stable``: the sampled-data loop the run flew (its control
  rate, command delay, actuators; ``summary.formation.sampled_data.stable``)
  has every pole inside the unit circle, with and without the lost links: a
  run beyond its delay margin never passes, however slowly it diverges
  (true, false, or a ``${expression}`` of the parameters, so that one
  campaign can judge lines with and without it).

Examples
--------
>>> c = Criterion(height_tolerance_m=0.1, recover_within_s=5.0, after_s=2.0)
>>> c.evaluate({"settled_at_s": 6.5, "diverged": False}, {})
(True, 'recovered')
>>> c.evaluate({"settled_at_s": 8.0, "diverged": False}, {})[1]
'height error outside 0.1 m until 8 s: 6 s after 2 s > 5 s'
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from xrae_jsbsim.campaigns.sweep import render_template

__all__ = [
    "RECOVERY_METRICS",
    "SAMPLED_DATA_STABLE",
    "Criterion",
    "longest_run_s",
    "recovery_metrics",
    "settled_at_s",
]

#: The scalars :func:`recovery_metrics` returns, in the order tables list them.
RECOVERY_METRICS: tuple[str, ...] = (
    "worst_height_error_m",
    "final_height_error_m",
    "settled_at_s",
    "max_saturation_s",
    "diverged",
)

#: The summary entry ``sampled_data_stable`` reads.
SAMPLED_DATA_STABLE = "summary.formation.sampled_data.stable"


def settled_at_s(time_s: np.ndarray, error: np.ndarray, tolerance: float) -> float:
    """First time from which every ``|error|`` stays inside ``tolerance``.

    Parameters
    ----------
    time_s
        Sample times (T,) [s].
    error
        Errors (N, T) or (T,), same unit as ``tolerance``.
    tolerance
        Band half-width.

    Returns
    -------
    float
        ``time_s[0]`` if always inside, ``inf`` if outside at the last sample
        (or any sample is not finite there), else the first sample after the
        last excursion [s].

    >>> settled_at_s(np.arange(5.0), np.array([0.0, 0.5, 0.2, 0.05, 0.0]), 0.1)
    3.0
    """
    t = np.asarray(time_s, dtype=float)
    err = np.atleast_2d(np.asarray(error, dtype=float))
    outside = ~(np.abs(err) <= tolerance)  # NaN counts as outside
    bad = np.any(outside, axis=0)
    if not bad.any():
        return float(t[0])
    last = int(np.flatnonzero(bad)[-1])
    return math.inf if last == len(t) - 1 else float(t[last + 1])


def longest_run_s(time_s: np.ndarray, flags: np.ndarray) -> float:
    """Longest stretch during which any one row of ``flags`` stays true [s].

    Each true sample counts for the sample interval that follows it (the
    last sample for the one before it), so a flag held over k samples lasts k dt.

    >>> longest_run_s(np.arange(6.0) * 0.5, np.array([0, 1, 1, 1, 0, 1], bool))
    1.5
    """
    t = np.asarray(time_s, dtype=float)
    f = np.atleast_2d(np.asarray(flags, dtype=bool))
    if len(t) < 2 or not f.any():
        return 0.0
    dt = np.diff(t)
    dt = np.append(dt, dt[-1])
    best = 0.0
    for row in f:
        run = 0.0
        for on, step in zip(row, dt, strict=True):
            run = run + step if on else 0.0
            best = max(best, run)
    return float(best)


def recovery_metrics(
    time_s: np.ndarray,
    height_error_m: np.ndarray,
    saturated: np.ndarray | None,
    height_tolerance_m: float,
    divergence_m: float,
    height_reference: str = "demand",
) -> dict[str, float | bool]:
    """The scalars the criterion reads, from one run's time series.

    Parameters
    ----------
    time_s
        Sample times (T,) [s].
    height_error_m
        Height minus height demand per agent (N, T) [m].
    saturated
        Whether any control of each agent is saturated (N, T), or None.
    height_tolerance_m
        Band of :func:`settled_at_s` [m].
    divergence_m
        A height error beyond this, or a non-finite sample, is divergence [m].
    height_reference
        "demand": ``settled_at_s`` of the error itself; "final": of the error
        minus its final value (each agent settles to a height of its own).
    """
    err = np.atleast_2d(np.asarray(height_error_m, dtype=float))
    finite = bool(np.all(np.isfinite(err)))
    abs_err = np.abs(np.where(np.isfinite(err), err, np.inf))
    worst = float(abs_err.max()) if abs_err.size else 0.0
    return {
        "worst_height_error_m": worst,
        "final_height_error_m": float(abs_err[:, -1].max()) if abs_err.size else 0.0,
        "settled_at_s": settled_at_s(
            time_s, err - err[:, -1:] if height_reference == "final" else err,
            height_tolerance_m),
        "max_saturation_s": 0.0 if saturated is None else longest_run_s(time_s, saturated),
        "diverged": (not finite) or worst > divergence_m,
    }


def _number(metrics: Mapping[str, Any], name: str) -> float:
    value = metrics.get(name)
    if value is None or value == "":
        raise KeyError(name)
    return float(value)


@dataclass(frozen=True)
class Criterion:
    """Pass or fail of one run, from its scalar metrics.

    height_tolerance_m
        Band every agent's height error must return to [m].
    recover_within_s
        Allowed time, after ``after_s``, to get inside the band for good [s];
        None: only the end of the run must be inside.
    after_s
        When the recovery clock starts: a number [s] or ``"${expr}"`` over
        the variant's parameters.
    max_saturation_s
        Longest allowed stretch of one saturated control [s]; None: no limit.
    max_height_error_m
        Largest allowed height error from the demand at any time [m]; None: no limit.
    divergence_m
        Height error beyond which the run counts as diverged [m].
    height_reference
        "demand" or "final" (see the module docstring).
    claims
        The paper's claims the run must meet (of "i", "ii", "iv"); () none.
    sampled_data_stable
        Whether the run's own sampled-data loop must be stable: a boolean or
        ``"${expr}"`` over the variant's parameters.
    """

    height_tolerance_m: float = 0.1
    recover_within_s: float | None = None
    after_s: float | str = 0.0
    max_saturation_s: float | None = None
    max_height_error_m: float | None = None
    divergence_m: float = 100.0
    height_reference: str = "demand"
    claims: tuple[str, ...] = ()
    sampled_data_stable: bool | str = False

    def required_metrics(self) -> tuple[str, ...]:
        """Metrics the task must record for :meth:`evaluate` (beyond :data:`RECOVERY_METRICS`)."""
        needed = [f"claim_{c}" for c in self.claims]
        return tuple(needed + ([SAMPLED_DATA_STABLE] if self.sampled_data_stable else []))

    def needs_sampled_data_stable(self, params: Mapping[str, Any]) -> bool:
        """``sampled_data_stable`` for the variant with ``params``."""
        return _truthy(render_template(self.sampled_data_stable, params))

    def start_s(self, params: Mapping[str, Any]) -> float:
        """``after_s`` for the variant with ``params`` [s]."""
        return float(render_template(self.after_s, params))

    def evaluate(self, metrics: Mapping[str, Any], params: Mapping[str, Any]) -> tuple[bool, str]:
        """Return (recovered, reason); the reason names the first part that failed."""
        try:
            if _truthy(metrics.get("diverged", False)):
                return False, (f"diverged (height error beyond {self.divergence_m:g} m "
                               "or not finite)")
            if self.max_height_error_m is not None:
                worst = _number(metrics, "worst_height_error_m")
                if worst > self.max_height_error_m:
                    return False, (f"height error reached {worst:.3g} m > "
                                   f"{self.max_height_error_m:g} m")
            failed = self._model_and_claims(metrics, params)
            if failed is not None:
                return False, failed
            settled = _number(metrics, "settled_at_s")
            tol = self.height_tolerance_m
            if not math.isfinite(settled):
                return False, f"height error still outside {tol:g} m at the end"
            if self.recover_within_s is not None:
                start = self.start_s(params)
                took = max(settled - start, 0.0)
                if took > self.recover_within_s:
                    return False, (
                        f"height error outside {tol:g} m until {settled:g} s: "
                        f"{took:g} s after {start:g} s > {self.recover_within_s:g} s"
                    )
            if self.max_saturation_s is not None:
                sat = _number(metrics, "max_saturation_s")
                if sat > self.max_saturation_s:
                    return False, f"a control saturated for {sat:g} s > {self.max_saturation_s:g} s"
        except KeyError as exc:
            return False, f"metric {exc.args[0]} missing: cannot judge recovery"
        return True, "recovered"

    def _model_and_claims(self, metrics: Mapping[str, Any],
                          params: Mapping[str, Any]) -> str | None:
        """The first failed part of ``sampled_data_stable`` and ``claims``, or None."""
        if self.needs_sampled_data_stable(params):
            if metrics.get(SAMPLED_DATA_STABLE) in (None, ""):
                raise KeyError(SAMPLED_DATA_STABLE)
            if not _truthy(metrics[SAMPLED_DATA_STABLE]):
                return "sampled-data loop flown not stable (a pole on or outside the unit circle)"
        for c in self.claims:
            if metrics.get(f"claim_{c}") in (None, ""):
                raise KeyError(f"claim_{c}")
            if not _truthy(metrics[f"claim_{c}"]):
                return f"claim ({c}) not met: {metrics.get(f'claim_{c}_measured', '')}"
        return None


def _truthy(value: Any) -> bool:
    if isinstance(value, str):
        return value.strip().lower() in ("true", "1", "yes")
    return bool(value)
