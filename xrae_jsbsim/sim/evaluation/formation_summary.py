"""The ``slots`` block of a run's summary: a formation in its moving frame, from the record.

:func:`slot_summary` composes the one-quantity functions of
:mod:`.formation_metrics` on what the loop recorded
(:attr:`~xrae_jsbsim.sim.record.RunRecord.slot_errors_m`, ``slot_m``,
``frame``) into a :class:`~.formation_types.SlotSummary`; None when the run
flew no formation frame (the paper's height formation), so the paper's
summaries gain a null and nothing else. :func:`formation_events` lists the
events the recovery times are measured from, as the scenario declares them.
"""

from __future__ import annotations

import math

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.sim.evaluation.formation_metrics import (
    RECOVERY_DISTANCE_M,
    control_rms,
    min_separation,
    recoveries,
    slot_error_figures,
    steady_turns,
    time_at_limits_s,
    turn_figures,
)
from xrae_jsbsim.sim.evaluation.formation_types import (
    AgentSlots,
    Recovery,
    Separation,
    SlotErrors,
    SlotSummary,
    SteadyTurn,
)
from xrae_jsbsim.sim.evaluation.result import RunOutput
from xrae_jsbsim.sim.scenario import FormationEvent, Scenario

__all__ = ["bank_limit_rad", "formation_events", "slot_summary"]


def _command_label(e: FormationEvent) -> str:
    """One line for a formation command: what it changes."""
    parts = []
    if e.heading_deg is not None:
        parts.append(f"heading {'by ' if e.relative else ''}{e.heading_deg:g} deg"
                     + ("" if e.direction == "shortest" else f" {e.direction}"))
    for value, text in ((e.bank_limit_deg, "bank limit {:g} deg"),
                        (e.turn_rate_dps, "turn rate cap {:g} deg/s"),
                        (e.airspeed_mps, "airspeed {:g} m/s"), (e.height_m, "height {:g} m"),
                        (e.spacing_m, "spacing {:g} m")):
        if value is not None:
            parts.append(text.format(value))
    if e.shape:
        parts.append(f"shape {e.shape}")
    return "command: " + (", ".join(parts) or "nothing")


def formation_events(scenario: Scenario) -> list[tuple[float, str]]:
    """(time [s], label) of every event of ``scenario`` that can move an aircraft off its
    slot, in time order: impulses, gust starts, link cuts and restores, reference steps,
    formation commands (``[[events]]``)."""
    d = scenario.disturbances
    marks = [(e.time_s, f"impulse on agent {e.agent}") for e in d.impulses]
    marks += [(g.start_s, f"gust on agent {g.agent}") for g in d.gusts]
    for c in scenario.comms.cuts:
        marks.append((c.at_s, f"link {c.link[0]}-{c.link[1]} lost"))
        if math.isfinite(c.restore_s):
            marks.append((c.restore_s, f"link {c.link[0]}-{c.link[1]} restored"))
    marks += [(r.time_s, f"reference step of agent {r.agent}") for r in scenario.references]
    marks += [(e.time_s, _command_label(e)) for e in scenario.events]
    return sorted(m for m in marks if m[0] <= scenario.duration_s)


def bank_limit_rad(scenario: Scenario, t_s: float) -> float | None:
    """The formation frame's bank limit in force at ``t_s`` [rad] (``formation.bank_limit_deg``
    or the last ``[[events]]`` bank limit before it); None when a turn rate cap in force
    makes the turn slower than the bank limit's (no g tan(phi) / V to set it against)."""
    limit, capped = scenario.formation.bank_limit_deg, False
    for e in sorted(scenario.events, key=lambda e: e.time_s):
        if e.time_s > t_s:
            break
        if e.bank_limit_deg is not None:
            limit = e.bank_limit_deg
        if e.heading_deg is not None:
            capped = e.turn_rate_dps is not None
    return None if capped else math.radians(limit)


def slot_summary(output: RunOutput, dt_s: float,
                 distance_m: float = RECOVERY_DISTANCE_M) -> SlotSummary | None:
    """The formation's figures in its frame (module docstring); None without a frame.

    ``dt_s``: the record's sample interval [s]; ``distance_m``: of "back at its
    slot" for the recovery times [m].
    """
    rec = output.record
    errors = rec.slot_errors_m
    if errors is None or rec.slot_m is None or rec.frame is None:
        return None
    t, op = rec.time_s, output.operating_point
    rms = control_rms(rec.controls, np.asarray(op.controls))
    at_limits = time_at_limits_s(rec.saturated, dt_s)
    agents = {str(a): AgentSlots(
        errors=SlotErrors(**slot_error_figures(errors[k:k + 1], t)),
        control_rms_elevator_rad=float(rms[k, st.ELEVATOR]),
        control_rms_aileron_rad=float(rms[k, st.AILERON]),
        control_rms_rudder_rad=float(rms[k, st.RUDDER]),
        control_rms_throttle=float(rms[k, st.THROTTLE]),
        time_at_limits_s=float(at_limits[k])) for k, a in enumerate(output.agent_ids)}
    separation = min_separation(rec.states, t)
    turns = tuple(SteadyTurn.from_dict(turn_figures(
        rec.states, rec.airspeed_mps, rec.slot_m, rec.frame, t, part,
        bank_limit_rad(output.scenario, float(t[part[0]]))))
        for part in steady_turns(t, rec.frame[:, 4]))
    events = formation_events(output.scenario)
    norm = np.linalg.norm(errors, axis=-1)
    return SlotSummary(
        errors=SlotErrors(**slot_error_figures(errors, t)),
        agents=agents,
        min_separation=None if separation is None else Separation(**separation),
        turns=turns,
        recovery_distance_m=float(distance_m),
        recoveries=tuple(Recovery(**r) for r in recoveries(t, norm, events, distance_m)),
        max_control_rms_surface_rad=float(rms[:, [st.ELEVATOR, st.AILERON, st.RUDDER]].max()),
        max_time_at_limits_s=float(at_limits.max()),
    )
