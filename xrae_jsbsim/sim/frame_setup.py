"""A scenario's formation frame: built from ``[formation]``, its aircraft started in their slots,
its ``[[events]]`` as frame commands.

:func:`scenario_frame` is the one place a scenario's keys become a
:class:`~xrae_jsbsim.formation_frame.FormationFrame` (the runner's and the external
agents' alike); None for the paper's height formation (no ``shape`` and no ``slots``),
which then runs bit for bit as before. :func:`start_in_slots` puts every aircraft at
its slot on the frame's course at trim (body velocities and rates unchanged, heading
and position rotated), before the scenario's per-agent ``offsets``.
"""

from __future__ import annotations

import math

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.formation_frame import (
    FormationFrame,
    FrameCommand,
    FrameLimits,
    shape_offsets,
)
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.sim.scenario import FormationEvent, Scenario

__all__ = ["event_command", "frame_limits", "scenario_frame", "start_in_slots"]

#: An event's turn direction as MAV_CMD_CONDITION_YAW's param3.
_DIRECTION = {"shortest": 0, "left": -1, "right": 1}


def frame_limits(scenario: Scenario) -> FrameLimits:
    """The frame's limits from ``[formation]``."""
    f = scenario.formation
    return FrameLimits(math.radians(f.bank_limit_deg), math.radians(f.roll_rate_dps),
                       f.climb_rate_mps, f.acceleration_mps2, f.transition_s)


def scenario_frame(scenario: Scenario, op: OperatingPoint) -> FormationFrame | None:
    """The scenario's formation frame at t = 0 (None: the paper's height formation).

    The reference point starts at ``formation.north_m, east_m``, the trim height, on
    ``formation.heading_deg`` at the trim airspeed.
    """
    f = scenario.formation
    if not f.in_frame:
        return None
    n = scenario.n_agents
    if f.shape:
        offsets, shape, spacing = shape_offsets(f.shape, n, f.spacing_m), f.shape, f.spacing_m
    else:
        offsets, shape, spacing = np.array(f.slots, dtype=float), None, None
    return FormationFrame(offsets, frame_limits(scenario), f.north_m, f.east_m, op.height_m,
                          math.radians(f.heading_deg), op.airspeed_mps, 0.0, shape, spacing)


def start_in_slots(states: np.ndarray, frame: FormationFrame) -> np.ndarray:
    """Trim states (N, 12) moved to the frame's slots at t = 0, on its course.

    Body velocities, rates, bank and pitch stay the trim's (a trimmed aircraft on any
    heading is trimmed); heading and position are the slot's.
    """
    out = np.array(states, dtype=float)
    out[:, [st.NORTH, st.EAST, st.HEIGHT]] = frame.slot_positions(0.0)
    out[:, st.PSI] = math.remainder(frame.state(0.0).course_rad, 2.0 * math.pi)
    return out


def event_command(event: FormationEvent) -> FrameCommand:
    """The frame command of a scenario event (degrees to radians, names to numbers)."""
    return FrameCommand(
        heading_rad=None if event.heading_deg is None else math.radians(event.heading_deg),
        direction=_DIRECTION[event.direction],
        relative=event.relative,
        rate_rps=0.0 if event.turn_rate_dps is None else math.radians(event.turn_rate_dps),
        bank_limit_rad=(None if event.bank_limit_deg is None
                        else math.radians(event.bank_limit_deg)),
        airspeed_mps=event.airspeed_mps,
        height_m=event.height_m,
        shape=event.shape or None,
        spacing_m=event.spacing_m,
    )
