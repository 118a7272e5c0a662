"""The wings-level loop of each plant, designed on that plant's own linearization.

:func:`loop_timing` says what lies between a command and the surfaces of a
plant (:class:`controllers.LoopTiming`): the control and physics rates, the
plant's command delay (:data:`~xrae_jsbsim.plants.actuators.COMMAND_DELAY_STEPS`),
the loop's own (a scenario's ``controller.command_delay_s``) and, with
``actuators="realistic"``, the servo lag of the aircraft file.
:func:`lateral_report` designs :class:`controllers.LateralRegulator` for each
plant with and without actuators and reports its sampled-data closed loop
(``design --json``, ``crosscheck``).
"""

from __future__ import annotations

import numpy as np

from controllers import LateralRegulator, LoopTiming
from xrae_jsbsim.aircraft_data import load_aircraft
from xrae_jsbsim.analysis.linearize import LinearModel, linearize
from xrae_jsbsim.analysis.trim import DEFAULT_AIRSPEED_MPS, DEFAULT_HEIGHT_M, trim
from xrae_jsbsim.plants.actuators import ACTUATOR_MODES, COMMAND_DELAY_STEPS, check_mode
from xrae_jsbsim.plants.protocol import DEFAULT_PHYSICS_HZ
from xrae_jsbsim.plants.registry import derivative_model

__all__ = ["DEFAULT_CONTROL_HZ", "design", "design_for_plant", "lateral_report", "loop_timing"]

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


def design_for_plant(plant: str, airspeed_mps: float = DEFAULT_AIRSPEED_MPS,
                     height_m: float = DEFAULT_HEIGHT_M, control_hz: float = DEFAULT_CONTROL_HZ,
                     physics_hz: float = DEFAULT_PHYSICS_HZ,
                     actuators: str = "ideal") -> LateralRegulator:
    """Trim and linearize ``plant`` and design its wings-level loop."""
    model = derivative_model(plant)
    lat = linearize(model, trim(model, airspeed_mps, height_m)).lateral
    return design(lat, loop_timing(plant, control_hz, physics_hz, actuators))


def lateral_report(plants: tuple[str, ...] = ("native",),
                   control_hz: float = DEFAULT_CONTROL_HZ,
                   physics_hz: float = DEFAULT_PHYSICS_HZ) -> dict[str, object]:
    """``{plant: {actuators: LateralRegulator.summary()}}`` at 30 m/s, 300 m."""
    return {p: {mode: design_for_plant(p, control_hz=control_hz, physics_hz=physics_hz,
                                       actuators=mode).summary()
                for mode in ACTUATOR_MODES}
            for p in plants}
