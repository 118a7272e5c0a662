"""The summary of a run: per-agent and formation figures, composed from :mod:`.metrics`.

:func:`summarize` reads the run's output (:class:`~.result.RunOutput`: the
:class:`~xrae_jsbsim.sim.record.RunRecord` as the loop left it, the counters)
and what the runner knows of the design (:class:`DesignFacts`, the
sampled-data certificate), composes the one-quantity functions of
:mod:`.metrics`, and returns the typed :class:`~.summary_types.RunSummary`
the :class:`~.result.RunResult` is built with (``summary.json`` per run).
It never imports the runner.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any, Protocol

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.sim.evaluation.formation_summary import slot_summary
from xrae_jsbsim.sim.evaluation.growth import limit_cycles, response_growth, too_short_reason
from xrae_jsbsim.sim.evaluation.metrics import (
    SETTLED_RATE_MPS,
    SETTLING_MIN_EXCURSION_M,
    control_effort,
    expects_settling,
    failsafe_activations,
    failsafe_time_s,
    final_error,
    final_height_rates_mps,
    final_height_spread_m,
    flight_checks,
    last_event_s,
    link_totals,
    longitudinal_saturation,
    lost_links,
    measured_cost,
    nees_consistency,
    none_if_nan,
    overshoot,
    peak_deviation,
    saturation_fraction,
    settling_time_s,
)
from xrae_jsbsim.sim.evaluation.result import RunOutput
from xrae_jsbsim.sim.evaluation.scenario_claims import judge_run
from xrae_jsbsim.sim.evaluation.summary_types import (
    SCHEMA_VERSION,
    AgentSummary,
    ControllerFaults,
    EnvironmentSummary,
    EstimatorConsistency,
    ExternalAgentsSummary,
    FlightChecks,
    FormationSummary,
    GrowthTest,
    LateralSummary,
    LimitCycle,
    LinkTotals,
    OutsideChanges,
    RefusedSender,
    RunSummary,
    SampledData,
    TrimSummary,
)
from xrae_jsbsim.sim.evaluation.verdict import Certify, flown_loops, stability_verdict
from xrae_jsbsim.sim.record import RunRecord
from xrae_jsbsim.sim.scenario import Scenario

__all__ = [
    "NEIGHBOURS_UNREPORTED_REASON",
    "DesignFacts",
    "LateralDesign",
    "outside_changes",
    "summarize",
    "untracked_steps",
]

#: Why an agent's ``neighbour_vectors_dropped`` is null.
NEIGHBOURS_UNREPORTED_REASON = ("the controller does not report which neighbour vectors it "
                                "used (only the built-in law does)")


class LateralDesign(Protocol):
    """The wings-level regulator as the summary reads it (:class:`controllers.LateralRegulator`)."""

    def summary(self) -> dict[str, object]:
        """JSON-ready timing, gain and poles."""
        ...


class DesignFacts(Protocol):
    """What the summary needs of the run's design (the runner's ``Controller`` has it).

    ``abscissa_fn``: the design model's spectral abscissa [1/s] with the given
    links lost (NaN when unknown); ``Q_own``, ``W``, ``R``: the weights of
    the measured cost; ``lateral``: the wings-level regulator, or None;
    ``figure_reasons``: why each design figure is null, by summary name.
    """

    @property
    def figure_reasons(self) -> Mapping[str, str]: ...

    @property
    def abscissa_fn(self) -> Callable[[list[tuple[int, int]]], float]: ...
    @property
    def Q_own(self) -> np.ndarray: ...  # noqa: N802 (the cost's matrices, as named)
    @property
    def W(self) -> np.ndarray: ...  # noqa: N802 (the cost's matrices, as named)
    @property
    def R(self) -> np.ndarray: ...  # noqa: N802 (the cost's matrices, as named)
    @property
    def lateral(self) -> LateralDesign | None: ...


def untracked_steps(scenario: Scenario, record: RunRecord) -> list[str]:
    """One line per reference step the agent's law cannot track (reported, never applied)."""
    notes = []
    for r in sorted(scenario.references, key=lambda e: e.time_s):
        k = r.agent - 1
        for name, value, unit, on in (
                ("height", r.height_step_m, "m", record.height_tracked[k]),
                ("airspeed", r.airspeed_step_mps, "m/s", record.airspeed_tracked[k])):
            if value is not None and not on:
                notes.append(f"agent {r.agent}: {name} step of {value:+g} {unit} at "
                             f"{r.time_s:g} s not tracked (the law has no {name} integrator)")
    return notes


def _agent_outcome(result: RunOutput, agent_id: int) -> str:
    d = result.divergence
    if d is None:
        return "completed"
    if d.agent_id == agent_id:
        return d.outcome
    return f"stopped: agent {d.agent_id} diverged at t={d.t_s:.3f} s"


def _agent_summary(result: RunOutput, k: int, t_event: float, dt: float) -> AgentSummary:
    """The metrics of agent row ``k``."""
    rec, op, t = result.record, result.operating_point, result.time_s
    h, href = rec.height_m[k], rec.height_ref_m[k]
    v, vref = rec.airspeed_mps[k], rec.airspeed_ref_mps[k]
    tracked = rec.height_tracked[k]
    over_m, over_pct = overshoot(t, h, href) if tracked else (None, None)
    effort_el = control_effort(rec.controls[k, :, st.ELEVATOR], op.elevator_rad, dt)
    effort_thr = control_effort(rec.controls[k, :, st.THROTTLE], op.throttle, dt)
    sat = longitudinal_saturation(rec)[k]
    settling = settling_time_s(t, h, t_event)
    dropped = rec.neighbours_dropped[k]
    unreported = bool(np.any(dropped < 0))  # the loop's per-tick mark: not reported
    reasons = {}
    if settling is None:
        reasons["settling_time_2pct_s"] = (
            f"height excursion after the last event under {SETTLING_MIN_EXCURSION_M:g} m: "
            "no response to settle")
    if unreported:
        reasons["neighbour_vectors_dropped"] = NEIGHBOURS_UNREPORTED_REASON
    return AgentSummary(
        outcome=_agent_outcome(result, result.agent_ids[k]),
        height_tracked=tracked,
        airspeed_tracked=rec.airspeed_tracked[k],
        final_height_m=float(h[-1]),
        final_height_deviation_m=float(h[-1] - op.height_m),
        final_height_error_m=final_error(h, href) if tracked else None,
        settling_time_2pct_s=settling,
        overshoot_m=over_m,
        overshoot_pct=over_pct,
        peak_height_deviation_m=peak_deviation(h, href),
        peak_airspeed_deviation_mps=peak_deviation(v, vref),
        final_airspeed_error_mps=final_error(v, vref),
        control_effort_elevator_rad2s=effort_el,
        control_effort_throttle_s=effort_thr,
        control_effort=effort_el + effort_thr,
        saturation_time_s=float(np.sum(sat) * dt),
        saturation_fraction=saturation_fraction(sat),
        failsafe_activations=failsafe_activations(rec.failsafe[k]),
        failsafe_time_s=failsafe_time_s(rec.failsafe[k], dt),
        neighbour_vectors_dropped=None if unreported else int(np.sum(dropped)),
        null_reasons=reasons,
    )


def _abscissae(scenario: Scenario, controller: DesignFacts
               ) -> tuple[float, float, list[tuple[int, int]]]:
    lost = lost_links(scenario)
    before = controller.abscissa_fn([])
    return before, (controller.abscissa_fn(lost) if lost else before), lost


def _certify_from(sampled_data: SampledData | None, lost_all: list[tuple[int, int]]
                  ) -> Certify | None:
    """The certificates ``sampled_data`` holds: intact, and with every cut link lost."""
    if sampled_data is None:
        return None
    d = sampled_data.to_dict()
    return lambda lost: d if lost in ([], lost_all) else None


def _stability(result: RunOutput, flight: FlightChecks, stable_design: bool | None,
               certify: Certify | None, dt: float) -> dict[str, Any]:
    """The verdict's fields of :class:`FormationSummary` (:mod:`.verdict`; ``dt`` [s]
    the record's sample interval)."""
    s, rec, op = result.scenario, result.record, result.operating_point
    t = result.time_s
    # the time flown: to the scenario's end, or one sample past the last before a divergence
    end = min(float(t[-1]) + dt, float(s.duration_s)) if t.size else 0.0
    loops = flown_loops(s, rec, certify, op.elevator_rad, op.w_mps, end)
    growth = GrowthTest.from_dict(response_growth(rec, op.elevator_rad, op.w_mps, 0.0, end))
    cycles = tuple(LimitCycle.from_dict(c) for c in limit_cycles(rec, op.controls))
    short = too_short_reason(end)
    stable, verdict, reasons = stability_verdict(flight.reasons, stable_design, loops, growth,
                                                 cycles, short)
    return {"stable": stable, "stability_verdict": verdict, "stability_reasons": reasons,
            "loops": loops, "growth": growth, "limit_cycles": cycles,
            "stable_flight": flight.ok and not growth.growing and not cycles
            and not any(c.growth.growing for c in loops),
            "saturation_limited": flight.saturation_limited and not cycles}


def _formation_summary(result: RunOutput, controller: DesignFacts, dt: float,
                       sampled_data: SampledData | None,
                       certify: Certify | None) -> FormationSummary:
    s, rec, op = result.scenario, result.record, result.operating_point
    sa_before, sa_after, lost = _abscissae(s, controller)
    known = math.isfinite(sa_before)  # a plug-in controller's abscissa is unknown (NaN)
    rate = float(final_height_rates_mps(result.time_s, rec.height_m).max())
    settled = bool(rate < SETTLED_RATE_MPS)
    stable_design = bool(sa_before < 0.0 and sa_after < 0.0) if known else None
    certificate = None if sampled_data is None else sampled_data.stable
    flight = FlightChecks.from_dict(flight_checks(
        rec, result.divergence is not None, settled, expects_settling(s),
        None if certificate is None else bool(certificate)))
    verdict = _stability(result, flight, stable_design,
                         certify if certify is not None else _certify_from(sampled_data, lost),
                         dt)
    tracked = [k for k, on in enumerate(rec.height_tracked) if on]
    h, v = rec.height_m, rec.airspeed_mps
    counters = result.counters
    external = counters.get("external_agents")
    rejected = counters.get("rejected")
    return FormationSummary(
        n_agents=len(result.agent_ids),
        spectral_abscissa=none_if_nan(sa_before),
        spectral_abscissa_before_faults=none_if_nan(sa_before),
        spectral_abscissa_after_faults=none_if_nan(sa_after),
        lost_links=tuple(tuple(e) for e in lost),
        **verdict,
        stable_design=stable_design,
        flight_checks=flight,
        cost=none_if_nan(measured_cost(rec, op, s.edges, controller.Q_own, controller.W,
                                       controller.R, dt)),
        final_height_spread_m=final_height_spread_m(h),
        max_abs_final_height_error_m=(
            float(np.max(np.abs(h[tracked, -1] - rec.height_ref_m[tracked, -1])))
            if tracked else None),
        max_abs_final_airspeed_error_mps=float(np.max(np.abs(v[:, -1]
                                                             - rec.airspeed_ref_mps[:, -1]))),
        max_final_height_rate_mps=rate,
        settled=settled,
        saturation_time_s=float(np.sum(longitudinal_saturation(rec).any(axis=0)) * dt),
        failsafe_time_s=failsafe_time_s(np.asarray(rec.failsafe.any(axis=0)), dt),
        failsafe_activations=int(sum(failsafe_activations(f) for f in rec.failsafe)),
        links=LinkTotals.from_dict(link_totals(counters)),
        controller_faults=ControllerFaults.from_dict(
            counters.get("controller_faults", {"total": 0, "by_agent": {}, "by_kind": {},
                                               "last": []})),
        external_agents=None if external is None else ExternalAgentsSummary.from_dict(external),
        mavlink_rejected=None if rejected is None else {k: int(n) for k, n in rejected.items()},
        refused_senders=None if rejected is None else tuple(
            RefusedSender.from_dict(r) for r in counters.get("refused_senders", ())),
        outside_changes=outside_changes(counters),
        sampled_data=sampled_data,
        estimator_consistency=_estimator(counters),
        null_reasons=dict(controller.figure_reasons),
    )


def _estimator(counters: Mapping[str, Any]) -> EstimatorConsistency | None:
    """NEES of the onboard estimates against the truth (None: the agents read the truth)."""
    nees = counters.get("estimator_nees")
    if nees is None:
        return None
    from xrae_jsbsim.sensing import N_ERR

    figures = nees_consistency(nees, N_ERR)
    return None if figures is None else EstimatorConsistency.from_dict(figures)


def outside_changes(counters: Mapping[str, Any]) -> OutsideChanges | None:
    """Reference and parameter changes the vehicles took beyond the scenario's own.

    The scenario's reference steps reach the vehicles as the run's own
    ground-station commands (one per height or airspeed demand, counted by the
    loop); every further change came from outside (a ground station or a
    script on the UDP port). None on the direct path (no vehicles).
    """
    vehicles = counters.get("vehicles")
    if not vehicles:
        return None
    own = int(counters.get("reference_commands_sent", 0))
    taken = sum(int(v.get("reference_changes", 0)) for v in vehicles.values())
    return OutsideChanges(
        references=max(0, taken - own),
        parameters=max(0, sum(int(v.get("param_changes", 0)) for v in vehicles.values())
                       - int(counters.get("parameter_commands_sent", 0))))


def summarize(result: RunOutput, controller: DesignFacts,
              sampled_data: SampledData | None = None,
              certify: Certify | None = None) -> RunSummary:
    """Per-agent and formation metrics of ``result`` (:mod:`.metrics`), typed.

    Per agent: outcome, whether height and airspeed are tracked, final
    height error [m] (tracked height only), 2 % settling time after the last
    event [s], overshoot beyond a height-reference change [m and %], peak
    height and airspeed deviation from the references held [m, m/s], final
    airspeed error [m/s], control effort, saturation and failsafe time [s].
    Formation: spectral abscissa before and after the link faults [1/s],
    ``stable`` with its ``stability_verdict`` and reasons (:mod:`.verdict`:
    the certificate of every loop flown, ``loops``, each with the interval it
    governed, from ``certify``, the design's ``sampled_data(lost)``; without
    it the intact and all-cut certificates of ``sampled_data``; the growth
    test and the limit cycles of :mod:`.growth`; None when the run is too
    short to judge or nothing certifies the controller),
    ``stable_flight`` (bounded, in no failsafe, no growth, no limit cycle; a
    run that has not settled is slow, which ``settled`` says, not unstable),
    ``null_reasons`` (why a design figure is null: a plug-in without
    ``closed_loop``, external agents; :attr:`DesignFacts.figure_reasons`),
    ``saturation_limited`` (a control at a limit more than 10 % of the run
    and not cycling: not flying the linear design),
    ``estimator_consistency`` (the onboard estimates' NEES against its
    chi-square intervals, :func:`~.metrics.nees_consistency`; None with ideal
    sensing),
    the measured cost of eqs. (5)/(6), final height spread [m], settled,
    links, controller faults, ``sampled_data`` (the certificate of the loop
    flown, :func:`~.stability.flown_loop_margins`, from the runner).
    Lateral: the wings-level loop's timing, gain and sampled-data poles
    (spectral radius, ln|z| control_hz) and the fraction of samples with a
    surface at a limit. Slots (a formation in a moving frame only:
    :func:`~.formation_summary.slot_summary`): slot errors, separation, turns,
    recoveries, control effort. Claims: the scenario's ``[[claims]]`` judged on
    the rest of this summary (:func:`~.scenario_claims.judge_run`).
    """
    s, op = result.scenario, result.operating_point
    dt = 1.0 / (s.record_hz or s.control_hz)
    t_event = last_event_s(s)
    agents = {str(a): _agent_summary(result, k, t_event, dt)
              for k, a in enumerate(result.agent_ids)}
    summary = RunSummary(
        schema_version=SCHEMA_VERSION,
        scenario=s.name,
        variant=s.variant,
        plant=result.plant,
        transport=result.transport,
        outcome=result.outcome,
        duration_s=float(s.duration_s),
        simulated_s=float(result.time_s[-1]),
        control_hz=s.control_hz,
        physics_hz=s.physics_hz,
        trim=TrimSummary.from_dict(op.as_dict()),
        wall_time_s=result.wall_time_s,
        sim_to_wall_ratio=float(s.duration_s / result.wall_time_s)
        if result.wall_time_s > 0 else None,
        untracked_reference_steps=tuple(untracked_steps(s, result.record)),
        agents=agents,
        formation=_formation_summary(result, controller, dt, sampled_data, certify),
        environment=_environment(s),
        lateral=_lateral_summary(result, controller),
        slots=slot_summary(result, dt),
        claims=None,
    )
    claims = judge_run(s, summary.to_dict(), result.plant)
    return summary if claims is None else dataclasses.replace(summary, claims=claims)


def _environment(s: Scenario) -> EnvironmentSummary:
    """The air and the sensing the run flew with (turbulence intensities of the standard)."""
    turb, wind = s.disturbances.turbulence, s.disturbances.wind
    severity, sigma, length = None, None, None
    if turb.model in ("dryden", "von_karman"):
        from xrae_jsbsim.turbulence import mil_f_8785c

        it = mil_f_8785c(s.aircraft.height_m - s.aircraft.terrain_height_m, turb.severity,
                         turb.wind_20ft_mps or None, form=turb.model)
        severity, sigma, length = turb.severity, tuple(it.sigma_mps), tuple(it.length_m)
    return EnvironmentSummary(
        turbulence=turb.model if turb.active else "none", wind_20ft_mps=wind.speed_20ft_mps,
        wind_from_deg=wind.from_deg, wind_profile=wind.profile, sensing=s.sensing.model,
        severity=severity, sigma_uvw_mps=sigma, length_uvw_m=length)


def _lateral_summary(result: RunOutput, controller: DesignFacts) -> LateralSummary | None:
    """The wings-level loop's sampled-data design and how long a surface sat at a limit."""
    if controller.lateral is None:
        return None
    sat = result.saturated[:, :, [st.ELEVATOR, st.AILERON, st.RUDDER]]
    return LateralSummary.from_dict({
        **controller.lateral.summary(),
        "surface_at_limit_fraction": float(np.mean(sat.any(axis=(0, 2))))})
