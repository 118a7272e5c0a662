"""The metrics of a run, one function per quantity, read from its :class:`RunRecord`.

Every function takes the recorded series (agent-major: agent first, sample
second) and returns plain floats, ints or booleans; the runner's
:func:`~xrae_jsbsim.sim.evaluation.summary.summarize` only composes them. Nothing here
recomputes what the loop recorded: references, saturation and failsafe are
read as the loop saw them.

Definitions and constants (the paper's claims use the same ones):

- settling time: last time the height leaves a band of
  :data:`SETTLING_FRACTION` of the peak excursion about its final value,
  counted from the last event [s]; None when that peak excursion is under
  :data:`SETTLING_MIN_EXCURSION_M` (nothing moved the agent: no response to settle);
- settled: every |height rate| under :data:`SETTLED_RATE_MPS` over the last
  :data:`SETTLED_WINDOW_S` of the run;
- saturation: elevator or throttle at a limit (the longitudinal loop);
- excited: something keeps exciting the formation to the end of the run
  (turbulence, or sensors with noise: ``sensing.model`` other than ideal),
  so a stable formation does not settle; settling is expected only when
  nothing excites it and its last event comes before the final settled window;
- saturation-limited (:func:`flight_checks`): an agent had elevator or
  throttle at a limit for more than :data:`SATURATION_FRACTION_MAX` of its
  samples. The run then did not fly its linear design: claims about linear
  behaviour (the paper's (iii)) do not hold on it. It is a figure of the
  disturbance against the control authority, not a verdict on stability;
- stable from the flight (:func:`flight_checks`, ``stable_flight``):
  bounded and, where nothing excites it, convergent. Every state finite and
  in the envelope (:mod:`~xrae_jsbsim.sim.envelope`: the run's bound), no
  vehicle in failsafe, and no limit cycle:

  - when settling is expected and the run has not settled with a control
    still at a limit in the final window, a limit cycle (a bang-bang limit
    cycle with no disturbance acting never settles); not settled with every
    control inside its limits is a slow law, not an unstable one: "settled"
    (false) says so, and it is no reason against stability;
  - when the run is excited, a run that is saturation-limited on a loop
    whose linear sampled-data certificate is unstable (``sampled_data``
    spectral radius >= 1: the physics_hz = 40 JSBSim loop) is a limit cycle
    held by the limits; saturation on a loop whose certificate is stable is
    the disturbance exceeding the control authority (throttle at idle in a
    gust, released when the gust passes), which a bounded run survives.
    With no certificate (a plug-in controller) the flight alone cannot tell
    the two apart under excitation, and saturation does not count against it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.sim.record import RunRecord
from xrae_jsbsim.sim.scenario import Scenario

__all__ = [
    "NEES_CONFIDENCE",
    "SATURATION_FRACTION_MAX",
    "SETTLED_RATE_MPS",
    "SETTLED_WINDOW_S",
    "SETTLING_FRACTION",
    "SETTLING_MIN_EXCURSION_M",
    "control_effort",
    "excited",
    "expects_settling",
    "failsafe_activations",
    "failsafe_time_s",
    "final_error",
    "final_height_rates_mps",
    "final_height_spread_m",
    "flight_checks",
    "integrated_autocorrelation",
    "last_event_s",
    "link_totals",
    "longitudinal_saturation",
    "lost_links",
    "measured_cost",
    "nees_consistency",
    "nees_ensemble_consistency",
    "none_if_nan",
    "overshoot",
    "peak_deviation",
    "saturation_fraction",
    "settling_time_s",
]

#: Settling band of the settling time: 2 % of the peak excursion after the last event.
SETTLING_FRACTION = 0.02
#: Smallest peak height excursion [m] (about the final height, after the last event) that
#: has a settling time. 2 % of 1 mm is 20 micrometres, under the float32 spacing of a height
#: near 300 m (2**-15 m = 30.5 micrometres) that MAVLink carries to the vehicles: a smaller
#: response's settling band is below what the loop resolves, and its "settling time" would
#: be the time of numerical noise (a trim-holding agent moves 1e-6 m).
SETTLING_MIN_EXCURSION_M = 1e-3
#: Window at the end of a run over which "settled" is judged [s].
SETTLED_WINDOW_S = 2.0
#: Largest |height rate| over that window for a settled formation [m/s].
SETTLED_RATE_MPS = 0.01
#: Largest fraction of an agent's samples with elevator or throttle at a limit for a run
#: to count as flying its (linear) design; beyond it the run is saturation-limited.
SATURATION_FRACTION_MAX = 0.10


#: Two-sided confidence of the estimator's NEES consistency intervals.
NEES_CONFIDENCE = 0.95


def integrated_autocorrelation(x: np.ndarray, window_c: float = 5.0) -> float:
    """Integrated autocorrelation time of the series ``x`` (K,) [samples].

    ``1 + 2 sum_{m=1..M} rho_m`` with Sokal's automatic window (the first M
    with ``M >= window_c`` times the estimate); 1 for a white series.

    >>> round(integrated_autocorrelation(np.random.default_rng(0).standard_normal(4000)), 1)
    1.0
    """
    x = np.asarray(x, dtype=float) - float(np.mean(x))
    k = x.size
    var = float(x @ x)
    if k < 2 or var == 0.0:
        return 1.0
    spectrum = np.fft.rfft(x, 2 * k)
    rho = np.fft.irfft(spectrum * np.conj(spectrum))[:k] / var
    tau = np.cumsum(2.0 * rho) - 1.0  # tau[m] = 1 + 2 sum_{1..m} rho
    m = np.nonzero(np.arange(k) >= window_c * tau)[0]
    return float(max(1.0, tau[m[0]] if m.size else tau[-1]))


def _chi2_interval(n_states: int, samples: float) -> list[float]:
    """Where the mean NEES of ``samples`` independent samples lies at :data:`NEES_CONFIDENCE`."""
    from scipy.stats import chi2

    dof, tail = n_states * samples, 0.5 * (1.0 - NEES_CONFIDENCE)
    return [float(chi2.ppf(tail, dof) / samples), float(chi2.ppf(1.0 - tail, dof) / samples)]


def _nees_figures(series: Sequence[np.ndarray], n_states: int, above: float) -> dict[str, Any]:
    """Mean NEES of independent series with both intervals (:func:`nees_consistency`)."""
    flat = np.concatenate(series)
    mean, k = float(flat.mean()), int(flat.size)
    k_eff = float(sum(row.size / integrated_autocorrelation(row) for row in series))
    strict, effective = _chi2_interval(n_states, k), _chi2_interval(n_states, k_eff)
    return {"mean_nees": mean, "ratio": mean / n_states, "samples": k, "dof": n_states * k,
            "interval": strict, "consistent": bool(strict[0] <= mean <= strict[1]),
            "effective_samples": k_eff, "effective_dof": n_states * k_eff,
            "effective_interval": effective,
            "consistent_effective": bool(effective[0] <= mean <= effective[1]),
            "optimistic": bool(mean > effective[1]),
            "fraction_above_95": float(np.mean(flat > above))}


def nees_consistency(nees: np.ndarray, n_states: int) -> dict[str, Any] | None:
    """Consistency of the onboard estimates: mean NEES against chi-square intervals.

    ``nees`` (N, K) is the normalized estimation error squared ``e' P^-1 e``
    of each agent's estimate (``n_states`` error states) at K samples. For a
    consistent filter and independent samples, K times the mean is chi-square
    with ``n_states * K`` degrees of freedom: ``interval`` is its two-sided
    95 % range of the mean, ``[chi2.ppf(0.025, nK), chi2.ppf(0.975, nK)] / K``,
    and ``consistent`` says whether the mean lies in it. One run's errors are
    correlated over seconds, so that strict test fails far more often than
    5 %; ``effective_interval`` is the same range for the run's effective
    samples ``K / tau`` (``tau``: the integrated autocorrelation time of the
    NEES series, :func:`integrated_autocorrelation`; this matches the mean's
    variance, ``2 n tau / K``), ``consistent_effective`` the verdict on it,
    and ``optimistic`` a mean above it: errors larger than the covariance
    the estimator reports. The formation pools the N agents (independent
    sensors: samples and effective samples add). ``fraction_above_95`` is the
    fraction of samples above ``chi2.ppf(0.95, n_states)`` (0.05 when
    consistent). ``across_agents`` is :func:`nees_ensemble_consistency`
    over the N agents (N independent draws of sensors, biases and initial
    errors: at each time their average NEES is chi-square with ``n_states N``
    degrees of freedom over N when the estimators are consistent, whatever
    each one flies), without the per-time series.

    What one run can show: a mean far above ``effective_interval`` means
    optimistic estimates. What it cannot: consistency. A run holds one draw
    of each slowly observable error (the biases, and in straight flight the
    roll / lateral accelerometer bias pair), which barely changes over a
    run, so one run's mean scatters far more than its integrated
    autocorrelation time says (measured over 40 seeds of a 30 s cruise:
    standard deviation 3.1 about 15, about 3 effective samples per run
    against the 16 Sokal's window gives; 15 of the 40 runs of a consistent
    filter fall outside their effective interval, 7 above and 8 below).
    ``across_agents`` is the valid test within one run, but on N draws only;
    the ensemble over many seeds (:func:`nees_ensemble_consistency` on
    :func:`xrae_jsbsim.sensing.monte_carlo_nees`) is the verdict. None
    without samples.

    >>> out = nees_consistency(np.full((2, 100), 15.0), 15)["formation"]
    >>> out["consistent"], [round(x, 2) for x in out["interval"]]
    (True, [14.25, 15.77])
    """
    from scipy.stats import chi2

    nees = np.asarray(nees, dtype=float)
    if nees.ndim != 2 or nees.shape[1] == 0:
        return None
    above = float(chi2.ppf(NEES_CONFIDENCE, n_states))
    return {"error_states": n_states, "confidence": NEES_CONFIDENCE,
            "formation": _nees_figures(list(nees), n_states, above),
            "agents": {str(i + 1): _nees_figures([row], n_states, above)
                       for i, row in enumerate(nees)},
            "across_agents": {k: v for k, v in nees_ensemble_consistency(nees, n_states).items()
                              if k != "ensemble_average"}}


def nees_ensemble_consistency(nees: np.ndarray, n_states: int) -> dict[str, Any]:
    """The textbook consistency test: the NEES averaged over M Monte Carlo runs.

    ``nees`` (M, K) is ``e' P^-1 e`` of M independent runs of one estimator
    (``n_states`` error states, independent seeds, the same trajectory) at K
    common times. At each time, M times the ensemble average is chi-square
    with ``n_states * M`` degrees of freedom when the filter is consistent
    (Bar-Shalom, Li and Kirubarajan, *Estimation with Applications to
    Tracking and Navigation*, 2001, sec. 5.4.2): ``interval`` is its
    two-sided 95 % range of the average, ``fraction_inside`` the fraction of
    the K times whose average lies in it (0.95 expected), ``time_average``
    the average over runs and times and ``time_average_inside`` whether it
    lies in the same interval (an average of averages, each in the interval
    with 95 %: the interval is wide enough for it). ``fraction_above`` and
    ``fraction_below`` split the times outside: above is optimistic,
    below conservative. Unlike one run's figures
    (:func:`nees_consistency`), this needs no correlation model: each run's
    slowly observable errors (the biases) are one draw per run, and the M
    runs hold M draws.

    >>> out = nees_ensemble_consistency(np.full((20, 10), 15.0), 15)
    >>> out["fraction_inside"], [round(x, 2) for x in out["interval"]]
    (1.0, [12.7, 17.49])
    """
    nees = np.asarray(nees, dtype=float)
    runs = nees.shape[0]
    average = nees.mean(axis=0)
    lo, hi = _chi2_interval(n_states, runs)
    time_average = float(average.mean())
    return {"runs": runs, "times": int(average.size), "dof": n_states * runs,
            "confidence": NEES_CONFIDENCE, "interval": [lo, hi],
            "fraction_inside": float(np.mean((average >= lo) & (average <= hi))),
            "fraction_above": float(np.mean(average > hi)),
            "fraction_below": float(np.mean(average < lo)),
            "time_average": time_average, "time_average_inside": bool(lo <= time_average <= hi),
            "ensemble_average": average}


def none_if_nan(x: float) -> float | None:
    """``x`` as a float, or None when it is not finite (JSON has no NaN)."""
    return None if not math.isfinite(x) else float(x)


def last_event_s(scenario: Scenario) -> float:
    """Time of the scenario's last event (impulse, gust end, reference step, cut, restore) [s]."""
    d = scenario.disturbances
    times = [0.0]
    times += [e.time_s for e in d.impulses]
    times += [g.start_s + g.duration_s for g in d.gusts]
    times += [r.time_s for r in scenario.references]
    times += [c.at_s for c in scenario.comms.cuts]
    times += [c.restore_s for c in scenario.comms.cuts if math.isfinite(c.restore_s)]
    return min(max(times), scenario.duration_s)


def lost_links(scenario: Scenario) -> list[tuple[int, int]]:
    """Links the scenario cuts (lower agent first), each once, sorted."""
    return sorted({(min(c.link), max(c.link)) for c in scenario.comms.cuts})


def excited(scenario: Scenario) -> bool:
    """Turbulence or noisy sensors excite the formation to the end of the run."""
    return scenario.disturbances.turbulence.active or scenario.sensing.model != "ideal"


def expects_settling(scenario: Scenario) -> bool:
    """Nothing excites the formation, and its last event comes before the final window."""
    return (not excited(scenario)
            and last_event_s(scenario) <= scenario.duration_s - SETTLED_WINDOW_S)


def settling_time_s(t: np.ndarray, y: np.ndarray, t0: float,
                    min_excursion: float = SETTLING_MIN_EXCURSION_M) -> float | None:
    """2 % settling time of the height ``y`` (T,) [m] about its final value, from ``t0`` [s].

    None when the peak excursion after ``t0`` is under ``min_excursion`` [m]
    (:data:`SETTLING_MIN_EXCURSION_M`): no response to settle.

    >>> t = np.linspace(0.0, 10.0, 10001)
    >>> round(settling_time_s(t, np.exp(-t), 0.0), 2)  # ln(50) = 3.91
    3.91
    >>> settling_time_s(t, 2.4e-6 * np.exp(-t), 0.0) is None
    True
    """
    after = t >= t0 - 1e-9
    e = np.abs(y[after] - y[-1])
    peak = float(e.max()) if e.size else 0.0
    if peak < min_excursion:
        return None
    outside = np.nonzero(e > SETTLING_FRACTION * peak)[0]
    return float(t[after][outside[-1]] - t0) if outside.size else 0.0


def final_error(y: np.ndarray, ref: np.ndarray) -> float:
    """Last sample of ``y`` minus the reference in force then."""
    return float(y[-1] - ref[-1])


def peak_deviation(y: np.ndarray, ref: np.ndarray) -> float:
    """Largest |y - ref| over the run."""
    return float(np.max(np.abs(y - ref)))


def overshoot(t: np.ndarray, y: np.ndarray, ref: np.ndarray) -> tuple[float | None, float | None]:
    """Overshoot [unit of y, %] beyond the last change of the reference ``ref`` (T,).

    Measured from the sample the new reference is first in force; None, None
    when the reference never changed.

    >>> t = np.arange(5.0); ref = np.array([0.0, 0.0, 2.0, 2.0, 2.0])
    >>> overshoot(t, np.array([0.0, 0.0, 1.0, 2.5, 2.0]), ref)
    (0.5, 25.0)
    """
    changes = np.nonzero(np.diff(ref) != 0.0)[0]
    if not changes.size:
        return None, None
    j = int(changes[-1]) + 1
    before, target = float(ref[j - 1]), float(ref[-1])
    delta = target - before
    if delta == 0.0:
        return None, None
    over = max(0.0, float(np.max(np.sign(delta) * (y[j:] - target), initial=0.0)))
    return over, 100.0 * over / abs(delta)


def control_effort(controls: np.ndarray, trim: float, dt_s: float) -> float:
    """Integral of the squared deviation of one control (T,) from trim [unit^2 s]."""
    return float(np.sum((controls - trim) ** 2) * dt_s)


def longitudinal_saturation(record: RunRecord) -> np.ndarray:
    """Elevator or throttle at a limit (N, T), as the loop recorded it."""
    return np.asarray(record.saturated[:, :, [st.ELEVATOR, st.THROTTLE]].any(axis=2))


def saturation_fraction(saturated: np.ndarray) -> float:
    """Fraction of samples (T,) flagged."""
    return float(np.mean(saturated)) if saturated.size else 0.0


def failsafe_activations(failsafe: np.ndarray) -> int:
    """Times the vehicle entered failsafe (rising edges of ``failsafe`` (T,), from off)."""
    on = np.asarray(failsafe, dtype=bool)
    return int(np.count_nonzero(on[1:] & ~on[:-1]) + (1 if on.size and on[0] else 0))


def failsafe_time_s(failsafe: np.ndarray, dt_s: float) -> float:
    """Time spent in failsafe [s]."""
    return float(np.count_nonzero(failsafe) * dt_s)


def final_height_spread_m(height_m: np.ndarray) -> float:
    """Largest minus smallest final height of the agents (N, T) [m]."""
    final = height_m[:, -1]
    return float(final.max() - final.min())


def final_height_rates_mps(t: np.ndarray, height_m: np.ndarray) -> np.ndarray:
    """|height rate| (N, W) over the last :data:`SETTLED_WINDOW_S` [m/s]."""
    window = t >= t[-1] - SETTLED_WINDOW_S
    if window.sum() <= 1:
        return np.zeros((1, 1))
    return np.abs(np.gradient(height_m[:, window], t[window], axis=1))


def measured_cost(record: RunRecord, op: OperatingPoint, edges: Sequence[tuple[int, int]],
                  q_own: np.ndarray, w: np.ndarray, r: np.ndarray, dt_s: float) -> float:
    """Quadratic cost of eqs. (5)/(6) over the run.

    ``sum_i x_i' Q_own x_i + sum_edges (x_i - x_j)' W (x_i - x_j) + sum_i du_i' R du_i``
    times ``dt_s``; x are the (u, w, q, theta) deviations from trim, du the
    elevator and throttle deviations.
    """
    x = np.stack([record.u_mps - op.u_mps, record.w_mps - op.w_mps, record.q_rps,
                  record.theta_rad - op.theta_rad], axis=-1)  # (N, T, 4)
    du = np.stack([record.controls[:, :, st.ELEVATOR] - op.elevator_rad,
                   record.controls[:, :, st.THROTTLE] - op.throttle], axis=-1)
    cost = np.einsum("ntk,kl,ntl->", x, q_own, x)
    cost += np.einsum("ntk,kl,ntl->", du, r, du)
    e = np.array(edges, dtype=int).reshape(-1, 2) - 1
    if e.size:
        diff = x[e[:, 0]] - x[e[:, 1]]
        cost += np.einsum("etk,kl,etl->", diff, w, diff)
    return float(cost * dt_s)


def link_totals(counters: Mapping[str, Any]) -> dict[str, Any]:
    """Neighbour-link totals (sent, delivered, dropped, ...) and the links that dropped."""
    links = counters.get("links", {})
    total = {"sent": 0, "delivered": 0, "dropped": 0, "dropped_cut": 0, "dropped_loss": 0}
    faulted: dict[str, Any] = {}
    for name, c in links.items():
        if not name.startswith("agent") or "->agent" not in name:
            continue
        for key in total:
            total[key] += int(c.get(key, 0))
        if c.get("dropped", 0):
            faulted[name] = c
    return {"neighbour": total, "with_drops": faulted}


def _final_window_saturation(record: RunRecord) -> float:
    """Largest fraction of an agent's samples at a limit over the final settled window."""
    t = record.time_s
    if t.size == 0:
        return 0.0
    window = t >= t[-1] - SETTLED_WINDOW_S
    sat = longitudinal_saturation(record)[:, window]
    return float(sat.mean(axis=1).max()) if sat.size else 0.0


def flight_checks(record: RunRecord, diverged: bool, settled: bool, settling_expected: bool,
                  linear_loop_stable: bool | None = None) -> dict[str, Any]:
    """What the flight says about stability (module docstring); ``ok`` is the verdict.

    ``linear_loop_stable`` is the flown loop's sampled-data certificate
    (``formation.sampled_data.stable``; None when unknown). Returns the checks
    with their measured figures, ``saturation_limited``, and ``reasons``, one
    line per failed check.
    """
    fractions = [saturation_fraction(s) for s in longitudinal_saturation(record)]
    worst = max(fractions, default=0.0)
    final = _final_window_saturation(record)
    limited = worst > SATURATION_FRACTION_MAX
    in_failsafe = [int(i + 1) for i, fs in enumerate(record.failsafe) if fs.any()]
    reasons = []
    if diverged:
        reasons.append("a state left the flight envelope")
    if in_failsafe:
        reasons.append(f"vehicle(s) {in_failsafe} in failsafe")
    if settling_expected and not settled and final > 0.0:
        # Not settled alone is slow, not unstable: "settled" says it apart.
        reasons.append(
            f"limit cycle: elevator/throttle at a limit {100 * final:.0f} % of the final "
            f"{SETTLED_WINDOW_S:g} s with no disturbance acting")
    elif not settling_expected and limited and linear_loop_stable is False:
        reasons.append(f"limit cycle: elevator/throttle at a limit {100 * worst:.0f} % of "
                       "the run on a loop whose linear sampled-data certificate is unstable")
    return {
        "ok": not reasons,
        "finite_and_in_envelope": not diverged,
        "vehicles_in_failsafe": in_failsafe,
        "max_saturation_fraction": worst,
        "saturation_fraction_max": SATURATION_FRACTION_MAX,
        "saturation_limited": limited,
        "final_window_saturation_fraction": final,
        "linear_loop_stable": linear_loop_stable,
        "settling_expected": settling_expected,
        "settled": settled,
        "reasons": reasons,
    }
