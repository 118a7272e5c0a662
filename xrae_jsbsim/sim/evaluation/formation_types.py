"""What a formation flown in a moving frame reports, and the claims a scenario declares.

The ``slots`` block of a run's summary (:class:`SlotSummary`, built by
:func:`~xrae_jsbsim.sim.evaluation.formation_summary.slot_summary` from the
:mod:`.formation_metrics`; null for a run without a formation frame: the
paper's height formation), the ``claims`` block (:class:`ClaimsSummary`,
judged by :mod:`.scenario_claims`; null for a scenario that declares none)
and the comparison of two plants' slot errors a run folder holds
(:class:`PlantComparison`). They belong to the summary's schema
(:mod:`.summary_types` imports them; :data:`~.summary_types.SCHEMA_VERSION`
covers them).
"""

from __future__ import annotations

from dataclasses import dataclass

from xrae_jsbsim.sim.evaluation.summary_json import _Json

__all__ = [
    "AgentSlots",
    "ClaimResult",
    "ClaimsSummary",
    "PlantComparison",
    "Recovery",
    "Separation",
    "SlotErrors",
    "SlotSummary",
    "SteadyTurn",
]


@dataclass(frozen=True)
class SlotErrors(_Json):
    """RMS and peak slot errors (:func:`~.formation_metrics.slot_error_figures`).

    Attributes: ``rms_along_m``, ``rms_cross_m``, ``rms_height_m``, ``rms_3d_m``
    over the samples (and the agents, for the formation) [m];
    ``peak_along_m``, ``peak_cross_m``, ``peak_height_m``, ``peak_3d_m`` the
    largest absolute values [m]; ``peak_3d_t_s`` when the 3D peak was [s].
    """

    rms_along_m: float
    rms_cross_m: float
    rms_height_m: float
    rms_3d_m: float
    peak_along_m: float
    peak_cross_m: float
    peak_height_m: float
    peak_3d_m: float
    peak_3d_t_s: float


@dataclass(frozen=True)
class AgentSlots(_Json):
    """One aircraft in its slot: errors, control effort, time at limits.

    Attributes: ``errors``; ``control_rms_elevator_rad``,
    ``control_rms_aileron_rad``, ``control_rms_rudder_rad`` [rad] and
    ``control_rms_throttle`` [fraction]: RMS deviation from trim;
    ``time_at_limits_s``: with any control at a limit [s].
    """

    errors: SlotErrors
    control_rms_elevator_rad: float
    control_rms_aileron_rad: float
    control_rms_rudder_rad: float
    control_rms_throttle: float
    time_at_limits_s: float


@dataclass(frozen=True)
class Separation(_Json):
    """The smallest distance between two aircraft: ``distance_m`` [m] at ``t_s`` [s]
    between ``agents`` (ids)."""

    distance_m: float
    t_s: float
    agents: tuple[int, ...]


@dataclass(frozen=True)
class SteadyTurn(_Json):
    """The steady part of one turn of the frame (:func:`~.formation_metrics.turn_figures`).

    Attributes
    ----------
    t0_s, t1_s
        The steady part [s].
    frame_turn_rate_rps, frame_airspeed_mps
        The frame's mean turn rate [rad/s, positive right] and airspeed [m/s] in it.
    bank_limit_rad
        The scenario's bank limit [rad]; None when it has none.
    expected_turn_rate_rps
        g tan(bank limit) / frame airspeed, with the turn's sign [rad/s]; None without
        a bank limit.
    frame_turn_rate_error_fraction
        The frame's rate over the expected, minus 1; None without a bank limit.
    measured_turn_rate_rps
        Each aircraft's ground-track course change over the part's duration [rad/s].
    max_abs_turn_rate_error_fraction
        Largest |measured / expected - 1| over the aircraft; None without a bank limit.
    mean_turn_rate_error_fraction
        The aircraft's mean measured rate over the expected, minus 1 (the formation's
        turn as a whole); None without a bank limit.
    outer_agent, inner_agent, outer_radius_m, inner_radius_m
        The aircraft whose slots are farthest from and nearest to the turn's centre,
        and those radii [m].
    outer_airspeed_mps, inner_airspeed_mps
        Their mean true airspeeds in the part [m/s].
    airspeed_ratio, radius_ratio, airspeed_ratio_error_fraction
        Outer over inner airspeed, outer over inner radius, |airspeed ratio / radius
        ratio - 1|.
    """

    t0_s: float
    t1_s: float
    frame_turn_rate_rps: float
    frame_airspeed_mps: float
    bank_limit_rad: float | None
    expected_turn_rate_rps: float | None
    frame_turn_rate_error_fraction: float | None
    measured_turn_rate_rps: dict[str, float]
    max_abs_turn_rate_error_fraction: float | None
    mean_turn_rate_error_fraction: float | None
    outer_agent: int
    inner_agent: int
    outer_radius_m: float
    inner_radius_m: float
    outer_airspeed_mps: float
    inner_airspeed_mps: float
    airspeed_ratio: float
    radius_ratio: float
    airspeed_ratio_error_fraction: float


@dataclass(frozen=True)
class Recovery(_Json):
    """Back at the slots after one event (:func:`~.formation_metrics.recoveries`).

    Attributes: the event's time ``t_s`` [s] and ``event`` (one line);
    ``recovered_at_s`` and ``recovery_s`` [s] (None: not back within the
    summary's ``recovery_distance_m`` by the end of the run);
    ``peak_error_m``, the largest 3D slot error from the event to then [m].
    """

    t_s: float
    event: str
    recovered_at_s: float | None
    recovery_s: float | None
    peak_error_m: float


@dataclass(frozen=True)
class SlotSummary(_Json):
    """The formation in its moving frame (:func:`~.formation_summary.slot_summary`).

    Attributes
    ----------
    errors
        Slot errors over every aircraft and sample.
    agents
        Per agent id.
    min_separation
        The closest two aircraft came; None with one aircraft.
    turns
        The steady part of each turn of the frame, in time order (empty: straight).
    recovery_distance_m
        The distance of "back at its slot" of ``recoveries`` [m].
    recoveries
        After each event, in time order.
    max_control_rms_surface_rad
        Largest RMS surface deviation from trim of any aircraft and surface [rad].
    max_time_at_limits_s
        Largest time with a control at a limit of any aircraft [s].
    """

    errors: SlotErrors
    agents: dict[str, AgentSlots]
    min_separation: Separation | None
    turns: tuple[SteadyTurn, ...]
    recovery_distance_m: float
    recoveries: tuple[Recovery, ...]
    max_control_rms_surface_rad: float
    max_time_at_limits_s: float


@dataclass(frozen=True)
class ClaimResult(_Json):
    """One claim of the scenario judged on one run (or on two plants' runs).

    Attributes: its ``name``, ``metric`` (a summary path), ``compare`` and
    ``threshold`` and ``why`` as the scenario declares them; the ``plant`` it
    was judged on ("native/jsbsim" for a comparison of plants) and the
    ``variant`` ("" for none); the measured ``value`` (None when the run has no
    such figure: the claim does not hold) and whether it ``holds``;
    ``measured``, one line.
    """

    name: str
    metric: str
    compare: str
    threshold: float
    why: str
    plant: str
    variant: str
    value: float | None
    holds: bool
    measured: str


@dataclass(frozen=True)
class ClaimsSummary(_Json):
    """The scenario's claims judged: ``all_hold`` (every judged claim holds), each claim's
    result (``judged``) and, one line each, the claims that could not be judged on these
    runs (``not_judged``: a plants comparison whose plants were not both flown)."""

    all_hold: bool
    judged: tuple[ClaimResult, ...]
    not_judged: tuple[str, ...]


@dataclass(frozen=True)
class PlantComparison(_Json):
    """Two plants' slot errors on one variant (:func:`~.formation_metrics.plant_difference`).

    Attributes: ``variant`` ("" for none); ``reference`` and ``other`` plant;
    ``rms_difference_m``, the RMS 3D difference of their slot errors [m];
    ``peak_m``, the reference's peak 3D slot error [m]; ``fraction_of_peak``,
    the first over the second (None when the peak is 0).
    """

    variant: str
    reference: str
    other: str
    rms_difference_m: float
    peak_m: float
    fraction_of_peak: float | None
