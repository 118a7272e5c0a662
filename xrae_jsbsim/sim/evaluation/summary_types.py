"""What one run reports, as frozen dataclasses: the schema of a run's entry in ``summary.json``.

:class:`RunSummary` is the whole of it (per agent, formation, sampled-data
certificate, environment, lateral loop), built once by
:func:`~xrae_jsbsim.sim.evaluation.summary.summarize`. :meth:`RunSummary.to_dict`
is the JSON form (field names are the JSON keys, in field order; tuples and
dataclasses become lists and objects), :meth:`RunSummary.to_json` its text;
:meth:`RunSummary.from_dict` reads it back and refuses a key the schema does
not have. An optional figure is ``X | None`` and is written as null, never
left out nor given a sentinel value.
:func:`~xrae_jsbsim.sim.evaluation.schema.summary_schema` derives the JSON
Schema (``docs/summary.schema.json``) from these type hints.

:data:`SCHEMA_VERSION` is written in every run's summary. Raise it by one
with every change of the schema's structure: a key added, removed or
renamed, a type changed (an optional made required, a number made a
table), and also when a figure keeps its key but changes its unit or its
meaning (measured differently), which no test can see. The schema allows
no key it does not name, so a reader validating against version 1 knows
exactly what it reads. ``tests/test_summary_schema.py`` fails until the
shipped schema equals the generated one, and until the structure's
fingerprint (:func:`~xrae_jsbsim.sim.evaluation.schema.schema_fingerprint`)
is recorded there for the current version: a change of these classes
without a new version does not pass.

Units are in the names (SI, angles in radians); per-agent tables are keyed
by the agent id as a string ("1".."N"), as JSON keys must be.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from xrae_jsbsim.sim.evaluation.formation_types import (
    AgentSlots,
    ClaimResult,
    ClaimsSummary,
    PlantComparison,
    Recovery,
    Separation,
    SlotErrors,
    SlotSummary,
    SteadyTurn,
)
from xrae_jsbsim.sim.evaluation.summary_json import SummaryError, _Json, from_dict, to_dict

__all__ = [
    "SCHEMA_VERSION",
    "AgentSlots",
    "AgentSummary",
    "ClaimRecord",
    "ClaimResult",
    "ClaimsSummary",
    "ControllerFaults",
    "EnvironmentSummary",
    "EstimatorConsistency",
    "ExternalAgentsSummary",
    "FlightChecks",
    "FormationSummary",
    "GrowthTest",
    "LateralSummary",
    "LateralTiming",
    "LimitCycle",
    "LinkCounts",
    "LinkTotals",
    "LoopCertificate",
    "NeesEnsemble",
    "NeesFigures",
    "OutsideChanges",
    "PaperFile",
    "PlantComparison",
    "Recovery",
    "RefusedClaimant",
    "RefusedSender",
    "RunEntry",
    "RunFolderFile",
    "RunSummary",
    "SampledData",
    "Separation",
    "SlotErrors",
    "SlotSummary",
    "SteadyTurn",
    "SummaryError",
    "TrimSummary",
    "from_dict",
    "to_dict",
]

#: Version of the run summary's schema (module docstring: when it must change).
SCHEMA_VERSION = 3


@dataclass(frozen=True)
class TrimSummary(_Json):
    """The operating point the run started from (:meth:`OperatingPoint.as_dict`).

    Attributes: ``plant``; ``airspeed_mps`` [m/s]; ``height_m`` [m]; ``alpha_rad``,
    ``theta_rad``, ``elevator_rad`` [rad]; ``throttle`` [0..1]; ``u_mps``,
    ``w_mps`` body velocities [m/s]; ``residual`` of the trim's equations.
    """

    plant: str
    airspeed_mps: float
    height_m: float
    alpha_rad: float
    theta_rad: float
    elevator_rad: float
    throttle: float
    u_mps: float
    w_mps: float
    residual: float


@dataclass(frozen=True)
class AgentSummary(_Json):
    """One agent's figures (:mod:`~xrae_jsbsim.sim.evaluation.metrics`, one function each).

    Attributes
    ----------
    outcome
        "completed", the agent's own divergence, or "stopped: agent K diverged at t=... s".
    height_tracked, airspeed_tracked
        Whether the agent's law has a height / airspeed integrator.
    final_height_m, final_height_deviation_m
        Last height, and its deviation from the trim height [m].
    final_height_error_m
        Last height minus the demand then [m]; None when the height is not tracked.
    settling_time_2pct_s
        2 % settling time after the scenario's last event [s]; None when the
        response was under :data:`~.metrics.SETTLING_MIN_EXCURSION_M` (reason in
        ``null_reasons``).
    overshoot_m, overshoot_pct
        Beyond the last height-reference change [m, %]; None without one.
    peak_height_deviation_m, peak_airspeed_deviation_mps
        Largest deviation from the references held [m, m/s].
    final_airspeed_error_mps
        Last airspeed minus the reference then [m/s].
    control_effort_elevator_rad2s, control_effort_throttle_s, control_effort
        Integral of the squared deviation from trim [rad^2 s, s] and their sum.
    saturation_time_s, saturation_fraction
        Elevator or throttle at a limit [s, fraction of samples].
    failsafe_activations, failsafe_time_s
        Entries into failsafe, time in failsafe [s].
    neighbour_vectors_dropped
        Neighbour vectors the law dropped (stale or absent) over the run; None
        when the controller does not report its neighbour use (a plug-in).
    null_reasons
        Why each figure above that could be a number is null, by field name.
    """

    outcome: str
    height_tracked: bool
    airspeed_tracked: bool
    final_height_m: float
    final_height_deviation_m: float
    final_height_error_m: float | None
    settling_time_2pct_s: float | None
    overshoot_m: float | None
    overshoot_pct: float | None
    peak_height_deviation_m: float
    peak_airspeed_deviation_mps: float
    final_airspeed_error_mps: float
    control_effort_elevator_rad2s: float
    control_effort_throttle_s: float
    control_effort: float
    saturation_time_s: float
    saturation_fraction: float
    failsafe_activations: int
    failsafe_time_s: float
    neighbour_vectors_dropped: int | None
    null_reasons: dict[str, str]


@dataclass(frozen=True)
class FlightChecks(_Json):
    """What the flight says about stability (:func:`~.metrics.flight_checks`); ``ok`` the verdict.

    Attributes
    ----------
    ok
        No reason against stability in the flight.
    finite_and_in_envelope
        No state left the flight envelope.
    vehicles_in_failsafe
        Agent ids that were in failsafe at some time.
    max_saturation_fraction, saturation_fraction_max
        Worst agent's fraction of samples at a limit, and the bound of "saturation-limited".
    saturation_limited
        The worst fraction exceeds the bound (the run did not fly its linear design).
    final_window_saturation_fraction
        Worst agent's fraction at a limit over the final settled window.
    linear_loop_stable
        The flown loop's sampled-data certificate; None when unknown (plug-in controller).
    settling_expected, settled
        Nothing excites the formation; every |height rate| small at the end.
    reasons
        One line per failed check.
    """

    ok: bool
    finite_and_in_envelope: bool
    vehicles_in_failsafe: tuple[int, ...]
    max_saturation_fraction: float
    saturation_fraction_max: float
    saturation_limited: bool
    final_window_saturation_fraction: float
    linear_loop_stable: bool | None
    settling_expected: bool
    settled: bool
    reasons: tuple[str, ...]


@dataclass(frozen=True)
class LinkCounts(_Json):
    """Frames on neighbour links: sent, delivered, dropped (of which cut and lost)."""

    sent: int
    delivered: int
    dropped: int
    dropped_cut: int
    dropped_loss: int


@dataclass(frozen=True)
class LinkTotals(_Json):
    """All neighbour links together, and each link that dropped a frame (``"agentI->agentJ"``)."""

    neighbour: LinkCounts
    with_drops: dict[str, LinkCounts]


@dataclass(frozen=True)
class ControllerFaults(_Json):
    """Controller faults: total, per agent id (agents with faults only), per kind (kinds
    seen only: ``controller_fault``, ``controller_timeout``, ``controller_hung``,
    ``controller_base_exception``; xrae_jsbsim.faults), last line of each agent."""

    total: int
    by_agent: dict[str, int]
    by_kind: dict[str, int]
    last: tuple[str, ...]


@dataclass(frozen=True)
class RefusedClaimant(_Json):
    """A sender an external agent port refused: its ``address`` ("others": past 16), the
    ids it claimed (-1: no MAVLink 2 frame), ``reason`` (:data:`~xrae_jsbsim.sim.port_guard.
    REASONS`), ``frames`` [count], the first at ``first_t_s`` [s of simulated time]."""

    agent: int
    address: str
    system_id: int
    component_id: int
    reason: str
    frames: int
    first_t_s: float


@dataclass(frozen=True)
class ExternalAgentsSummary(_Json):
    """Agents flown as separate processes (``--agents external``).

    Attributes: ``connect_wall_s``, ``flight_wall_s`` wall times [s];
    ``sim_to_wall_ratio`` of the flight (None when no wall time passed);
    ``lockstep``; ``lost`` and ``absent_at_end`` agent ids; ``events``, one
    line each; ``tick_timeouts``; ``refused_claimants``, senders the ports refused.
    """

    connect_wall_s: float
    flight_wall_s: float
    sim_to_wall_ratio: float | None
    lockstep: bool
    lost: tuple[int, ...]
    absent_at_end: tuple[int, ...]
    events: tuple[str, ...]
    tick_timeouts: int
    refused_claimants: tuple[RefusedClaimant, ...]


@dataclass(frozen=True)
class OutsideChanges(_Json):
    """Reference and parameter changes the vehicles took beyond the scenario's own."""

    references: int
    parameters: int


@dataclass(frozen=True)
class RefusedSender(_Json):
    """Who sent neighbour frames the network refused
    (:class:`~xrae_jsbsim.mavlink.neighbour_guard.RefusedSender`).

    Attributes: ``agent``, whose radio they came from (the links' source);
    ``system_id`` and ``component_id`` the frames claimed (-1: too short for a
    header); the ``links`` they were meant for (``"agent1->agent2"``); the refused
    frames ``by_kind`` (``spoofed_sender``, ``future_stamp``, ``non_finite``,
    ``out_of_range``, ``rate_limited``, ``not_shared_vector``) and their ``total``.
    """

    agent: int
    system_id: int
    component_id: int
    links: tuple[str, ...]
    by_kind: dict[str, int]
    total: int


@dataclass(frozen=True)
class SampledData(_Json):
    """The sampled-data certificate of the loop flown (:func:`~.stability.flown_loop_margins`).

    The fields of :class:`controllers.margins.LoopMargins` in its order (its
    docstring has each one; written out here so that this module imports no
    design code, and ``tests/test_summary_schema.py`` checks the two agree),
    then how they were obtained.

    Attributes
    ----------
    control_hz
        Control rate [Hz].
    command_delay_s
        Command delay certified [s]: ``plant_command_delay_s`` + ``loop_command_delay_s``.
    neighbour_timing
        How old the neighbour vectors are ("one_tick_old").
    actuator_time_constants_s
        Elevator and throttle lags [s]; None without actuator states.
    spectral_radius, spectral_radius_after_faults
        Of the sampled-data formation, before and after the link faults (< 1: stable).
    lost_links
        The links the scenario cuts, lower agent first.
    stable
        Both radii below 1.
    delay_margin_s, min_stable_delay_s, design_delay_s, delay_margin_fresh_s,
    delay_margin_one_tick_old_s, delay_margin_after_faults_s
        Delay margins and the delays they are measured from [s].
    delay_margin_found
        False when a margin is only a lower bound.
    model
        The linearization certified ("model (3)" or "<plant> linearization").
    plant_command_delay_s, loop_command_delay_s
        The plant's part and the loop's part of ``command_delay_s`` [s].
    """

    control_hz: float
    command_delay_s: float
    neighbour_timing: str
    actuator_time_constants_s: tuple[float, ...] | None
    spectral_radius: float
    spectral_radius_after_faults: float
    lost_links: tuple[tuple[int, int], ...]
    stable: bool
    delay_margin_s: float
    min_stable_delay_s: float
    design_delay_s: float
    delay_margin_fresh_s: float
    delay_margin_one_tick_old_s: float
    delay_margin_after_faults_s: float
    delay_margin_found: bool
    model: str
    plant_command_delay_s: float
    loop_command_delay_s: float


@dataclass(frozen=True)
class NeesFigures(_Json):
    """Mean NEES of one agent or of the pooled formation (:func:`~.metrics.nees_consistency`).

    Attributes: ``mean_nees`` and its ``ratio`` to the error states; ``samples``,
    ``dof`` and the strict 95 % ``interval`` of the mean with its verdict
    ``consistent``; ``effective_samples``, ``effective_dof``,
    ``effective_interval`` and ``consistent_effective`` for the correlated
    samples; ``optimistic`` (mean above the effective interval);
    ``fraction_above_95`` of the samples above the chi-square 95 % point.
    """

    mean_nees: float
    ratio: float
    samples: int
    dof: int
    interval: tuple[float, ...]
    consistent: bool
    effective_samples: float
    effective_dof: float
    effective_interval: tuple[float, ...]
    consistent_effective: bool
    optimistic: bool
    fraction_above_95: float


@dataclass(frozen=True)
class NeesEnsemble(_Json):
    """The agents' NEES averaged at each time (:func:`~.metrics.nees_ensemble_consistency`).

    Attributes: ``runs`` (here the agents), ``times``, ``dof``, ``confidence``,
    the 95 % ``interval`` of the average; ``fraction_inside``,
    ``fraction_above``, ``fraction_below`` of the times; ``time_average`` and
    ``time_average_inside``.
    """

    runs: int
    times: int
    dof: int
    confidence: float
    interval: tuple[float, ...]
    fraction_inside: float
    fraction_above: float
    fraction_below: float
    time_average: float
    time_average_inside: bool


@dataclass(frozen=True)
class EstimatorConsistency(_Json):
    """The onboard estimates' NEES against the truth (:func:`~.metrics.nees_consistency`)."""

    error_states: int
    confidence: float
    formation: NeesFigures
    agents: dict[str, NeesFigures]
    across_agents: NeesEnsemble


@dataclass(frozen=True)
class GrowthTest(_Json):
    """The growth test over an interval (:func:`~.growth.response_growth`).

    Attributes
    ----------
    growing
        The response tripled against the early windows of the interval and still grows.
    windows
        Complete windows of :data:`~.growth.GROWTH_WINDOW_S` in the interval.
    ratio
        Largest last-window RMS over the reference (median of the early windows); None
        with fewer windows than the test needs.
    factor_per_window
        ``(r_n / r_{n-2}) ** 0.5`` of that signal; None when not defined.
    agent, signal
        The worst signal ("q_rps", "w_mps", "elevator_rad") and its agent; None
        without a ratio.
    window_rms
        Its RMS per window, oldest first [the signal's unit].
    """

    growing: bool
    windows: int
    ratio: float | None
    factor_per_window: float | None
    agent: int | None
    signal: str | None
    window_rms: tuple[float, ...]


@dataclass(frozen=True)
class LoopCertificate(_Json):
    """One loop the run flew: its graph's certificate over the interval it governed.

    Attributes
    ----------
    t0_s, t1_s
        The interval ``[t0_s, t1_s)`` the loop governed [s] (a link change or the run's ends).
    lost_links
        The links lost in it, lower agent first.
    spectral_radius
        Of the sampled-data loop with those links lost, at the delay flown (< 1: stable);
        None without a certificate (plug-in controller).
    command_delay_s
        The command delay certified [s]; None without a certificate.
    stable
        The certificate's verdict; None without one.
    growth
        The growth test over the interval.
    """

    t0_s: float
    t1_s: float
    lost_links: tuple[tuple[int, ...], ...]
    spectral_radius: float | None
    command_delay_s: float | None
    stable: bool | None
    growth: GrowthTest


@dataclass(frozen=True)
class LimitCycle(_Json):
    """A surface cycling between its limits (:func:`~.growth.limit_cycles`).

    Attributes: ``agent``; ``surface`` ("elevator", "aileron" or "rudder");
    ``frequency_hz`` of the spectral peak [Hz]; ``amplitude_rad``, half the peak-to-peak deviation
    from trim [rad]; ``at_limit_fraction`` of the samples; ``peak_power_share``
    of the power within +-2 bins of the peak.
    """

    agent: int
    surface: str
    frequency_hz: float
    amplitude_rad: float
    at_limit_fraction: float
    peak_power_share: float


@dataclass(frozen=True)
class FormationSummary(_Json):
    """The formation's figures (:func:`~xrae_jsbsim.sim.evaluation.summary.summarize`).

    Attributes
    ----------
    n_agents
        Agents flown.
    spectral_abscissa, spectral_abscissa_before_faults, spectral_abscissa_after_faults
        Of the design model's formation, before and after the link faults [1/s]
        (the first is the second); None when unknown (a plug-in controller
        without ``closed_loop``, external agents: reason in ``null_reasons``).
    lost_links
        The links the scenario cuts, lower agent first.
    stable
        The verdict (:mod:`~.verdict`): True only when every loop flown is
        certified stable (or the design model is, for a design without a
        sampled-data certificate), the flight gave no reason against, nothing
        grew and no surface is in a limit cycle; None when the run is too
        short to judge or no certificate is known and the flight gave no
        reason against.
    stability_verdict
        "stable", "unstable" (a certificate unstable and the flight too),
        "unstable by the model" (a certificate unstable, the flight not yet),
        "unstable from the flight" (certificates stable or unknown, the flight
        not), "limit cycle", "too short to judge" or "no certificate".
    stability_reasons
        One line per reason behind the verdict.
    loops
        Each loop flown with its certificate and the interval it governed.
    growth
        The growth test over the whole run.
    limit_cycles
        Each surface in a limit cycle.
    stable_design, stable_flight, saturation_limited, flight_checks
        The design model's verdict, the flight's checks (:class:`FlightChecks`)
        and their verdict; saturation-limited: at a limit more than 10 % of the
        run and not cycling.
    cost
        Measured quadratic cost of eqs. (5)/(6); None when not finite.
    final_height_spread_m
        Largest minus smallest final height [m].
    max_abs_final_height_error_m
        Over the agents that track height [m]; None when none does.
    max_abs_final_airspeed_error_mps, max_final_height_rate_mps
        [m/s].
    settled
        ``max_final_height_rate_mps`` below the settled bound.
    saturation_time_s, failsafe_time_s, failsafe_activations
        Any agent at a limit / in failsafe [s], entries into failsafe (all agents).
    links, controller_faults
        Neighbour-link totals, controller faults.
    external_agents
        Separate agent processes; None when the agents ran in the simulator.
    mavlink_rejected
        Frames the vehicles and the neighbour links refused, by kind, and ``total``;
        None on the direct path.
    refused_senders
        Each sender of refused neighbour frames (:class:`RefusedSender`), empty when
        none; None on the direct path.
    outside_changes
        Changes from outside the scenario; None on the direct path.
    sampled_data
        The loop's certificate; None for a plug-in controller or external agents.
    estimator_consistency
        None when the agents read the true state.
    null_reasons
        Why each design figure is null, by summary name (``spectral_abscissa``,
        ``stable_design``, ``sampled_data``, ``lateral``); empty when every figure
        is of the loop flown.
    """

    n_agents: int
    spectral_abscissa: float | None
    spectral_abscissa_before_faults: float | None
    spectral_abscissa_after_faults: float | None
    lost_links: tuple[tuple[int, ...], ...]
    stable: bool | None
    stability_verdict: str
    stability_reasons: tuple[str, ...]
    loops: tuple[LoopCertificate, ...]
    growth: GrowthTest
    limit_cycles: tuple[LimitCycle, ...]
    stable_design: bool | None
    stable_flight: bool
    saturation_limited: bool
    flight_checks: FlightChecks
    cost: float | None
    final_height_spread_m: float
    max_abs_final_height_error_m: float | None
    max_abs_final_airspeed_error_mps: float
    max_final_height_rate_mps: float
    settled: bool
    saturation_time_s: float
    failsafe_time_s: float
    failsafe_activations: int
    links: LinkTotals
    controller_faults: ControllerFaults
    external_agents: ExternalAgentsSummary | None
    mavlink_rejected: dict[str, int] | None
    refused_senders: tuple[RefusedSender, ...] | None
    outside_changes: OutsideChanges | None
    sampled_data: SampledData | None
    estimator_consistency: EstimatorConsistency | None
    null_reasons: dict[str, str]


@dataclass(frozen=True)
class EnvironmentSummary(_Json):
    """The air and the sensing the run flew with.

    Attributes: ``turbulence`` ("none", "dryden", "von_karman", ...);
    ``wind_20ft_mps`` [m/s] from ``wind_from_deg`` [deg] with its
    ``wind_profile``; ``sensing`` model; for the MIL-F-8785C forms the
    ``severity`` and the intensities ``sigma_uvw_mps`` [m/s] and scales
    ``length_uvw_m`` [m] of u, v, w (None for the other forms).
    """

    turbulence: str
    wind_20ft_mps: float
    wind_from_deg: float
    wind_profile: str
    sensing: str
    severity: str | None
    sigma_uvw_mps: tuple[float, ...] | None
    length_uvw_m: tuple[float, ...] | None


@dataclass(frozen=True)
class LateralTiming(_Json):
    """The wings-level loop's timing (:meth:`controllers.LoopTiming.as_dict`).

    Attributes: ``control_hz``, ``physics_hz`` [Hz]; ``delay_steps``,
    ``command_delay_steps`` [physics steps]; ``servo_lag_rps`` [rad/s], None
    without servo states.
    """

    control_hz: float
    physics_hz: float
    delay_steps: float
    command_delay_steps: float
    servo_lag_rps: tuple[float, ...] | None


@dataclass(frozen=True)
class LateralSummary(_Json):
    """The wings-level loop's sampled-data design (:meth:`controllers.LateralRegulator.summary`).

    Attributes: ``timing``; ``states`` and ``inputs`` named; gain ``K`` (rows:
    inputs); closed-loop ``poles_z`` and ``poles_equivalent_1ps`` (ln z
    control_hz) as [real, imaginary]; ``spectral_radius``;
    ``equivalent_abscissa_1ps`` [1/s]; ``surface_at_limit_fraction`` of the
    samples with a surface at a limit.
    """

    timing: LateralTiming
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    K: tuple[tuple[float, ...], ...]
    poles_z: tuple[tuple[float, ...], ...]
    poles_equivalent_1ps: tuple[tuple[float, ...], ...]
    spectral_radius: float
    equivalent_abscissa_1ps: float
    surface_at_limit_fraction: float


@dataclass(frozen=True)
class RunSummary(_Json):
    """Everything one run reports: one entry of ``summary.json``'s ``runs``.

    Attributes
    ----------
    schema_version
        :data:`SCHEMA_VERSION` of the writer.
    scenario, variant, plant, transport
        What ran ("" for no variant) and the control path used.
    outcome
        "completed", or the divergence that ended the run.
    duration_s, simulated_s
        Scenario duration and time actually flown [s].
    control_hz, physics_hz
        Rates [Hz].
    trim
        The operating point.
    wall_time_s, sim_to_wall_ratio
        Wall time of the loop [s] and simulated over wall time (None at 0 s).
    untracked_reference_steps
        One line per reference step the agent's law cannot track.
    agents
        Per agent id.
    formation, environment
        The formation's figures; the air and sensing.
    lateral
        The wings-level loop; None when the plant has no lateral loop.
    slots
        The formation in its moving frame (slot errors, separation, turns,
        recoveries, control effort: :class:`~.formation_types.SlotSummary`); None
        when the run flew no formation frame (the paper's height formation).
    claims
        The scenario's ``[[claims]]`` judged on this run; None when it declares none.
    """

    schema_version: int
    scenario: str
    variant: str
    plant: str
    transport: str
    outcome: str
    duration_s: float
    simulated_s: float
    control_hz: int
    physics_hz: int
    trim: TrimSummary
    wall_time_s: float
    sim_to_wall_ratio: float | None
    untracked_reference_steps: tuple[str, ...]
    agents: dict[str, AgentSummary]
    formation: FormationSummary
    environment: EnvironmentSummary
    lateral: LateralSummary | None
    slots: SlotSummary | None
    claims: ClaimsSummary | None


@dataclass(frozen=True)
class RunEntry(RunSummary):
    """A run's summary in a run folder's ``summary.json``, with its time series' file name."""

    timeseries: str

    @classmethod
    def of(cls, summary: RunSummary, timeseries: str) -> RunEntry:
        """``summary`` with the name of its time-series file."""
        fields = {f.name: getattr(summary, f.name) for f in dataclasses.fields(RunSummary)}
        return cls(**fields, timeseries=timeseries)


@dataclass(frozen=True)
class ClaimRecord(_Json):
    """One of the paper's claims on one plant (:meth:`~.claims.Claim.as_dict`).

    Attributes: ``claim`` ("i".."iv"), its ``text``, the ``plant`` and the
    ``design`` flown, whether it ``holds``, the ``measured`` figures in one
    line and their ``values`` (by name, units in the names).
    """

    claim: str
    text: str
    plant: str
    design: str
    holds: bool
    measured: str
    values: dict[str, Any]


@dataclass(frozen=True)
class RunFolderFile(_Json):
    """``summary.json`` of ``xrae-jsbsim run``: the scenario, its figures, one entry per run.

    ``claims``: every claim of the scenario judged on these runs (each run's own and
    those on plants comparisons), None when it declares none; ``plants``: the
    comparisons of two plants' slot errors those claims read, None without claims.
    """

    scenario: str
    source: str
    figures: tuple[str, ...]
    runs: dict[str, RunEntry]
    claims: ClaimsSummary | None
    plants: tuple[PlantComparison, ...] | None


@dataclass(frozen=True)
class PaperFile(_Json):
    """``summary.json`` of ``xrae-jsbsim paper``: the claims, the figures, every run."""

    all_claims_hold: bool
    claims: tuple[ClaimRecord, ...]
    wall_time_s: float
    figures: tuple[str, ...]
    runs: dict[str, RunSummary]
