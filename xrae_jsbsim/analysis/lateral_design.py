"""The wings-level loop of each plant, designed on that plant's own linearization.

:func:`loop_timing` says what lies between a command and the surfaces of a
plant (:class:`controllers.LoopTiming`): the control and physics rates, the
plant's command delay (:data:`~xrae_jsbsim.plants.actuators.COMMAND_DELAY_STEPS`),
the loop's own (a scenario's ``controller.command_delay_s``) and, with
``actuators="realistic"``, the servo lag of the aircraft file.
:func:`design` designs :class:`controllers.LateralRegulator` on a plant's
lateral linearization; the trim and linearization it is given come from the
design service (:mod:`xrae_jsbsim.sim.design`: a run's wings-level loop, and
``design --json``'s ``lateral`` report).
"""

from __future__ import annotations

import numpy as np

from controllers import LateralRegulator, LoopTiming
from xrae_jsbsim.aircraft_data import load_aircraft
from xrae_jsbsim.analysis.linearize import LinearModel
from xrae_jsbsim.plants.actuators import COMMAND_DELAY_STEPS, check_mode
from xrae_jsbsim.plants.protocol import DEFAULT_PHYSICS_HZ

__all__ = ["DEFAULT_CONTROL_HZ", "design", "loop_timing"]

#: Control rate of the scenarios [Hz].
DEFAULT_CONTROL_HZ = 40.0


def loop_timing(plant: str, control_hz: float = DEFAULT_CONTROL_HZ,
                physics_hz: float = DEFAULT_PHYSICS_HZ, actuators: str = "ideal",
                command_delay_steps: int = 0,
                surface_lag_rps: float | None = None) -> LoopTiming:
    """The wings-level loop of ``plant`` ("native", "jsbsim") at these rates.

    ``command_delay_steps``: whole physics steps the loop holds each command
    (the scenario's ``controller.command_delay_s``). ``surface_lag_rps``: the
    servos' lag [1/s] when realistic; None = the aircraft file's.
    """
    lag = load_aircraft().actuators.surface_lag_rps if surface_lag_rps is None \
        else float(surface_lag_rps)
    return LoopTiming(float(control_hz), float(physics_hz), COMMAND_DELAY_STEPS[plant],
                      (lag, lag) if check_mode(actuators) == "realistic" else None,
                      int(command_delay_steps))


def design(lateral: LinearModel, timing: LoopTiming) -> LateralRegulator:
    """The regulator on a lateral model, its command weight from the aircraft's surface limits.

    Bryson's rule: R = diag(1 / limit^2) over (aileron, rudder); the state
    weights are the controller's (:data:`controllers.lateral.DEFAULT_MAX_STATE`).
    """
    data = load_aircraft()
    R = np.diag([data.aileron_max_rad**-2, data.rudder_max_rad**-2])
    return LateralRegulator.design(lateral.A, lateral.B, timing, R=R)
