"""The discrete-time design of a scenario (``controller.design = "discrete"``).

:func:`controllers.discrete.design_discrete` needs the loop it will fly in: the
control rate, the command delay and the actuators' lags. A scenario gives
them as follows:

- the lags are the aircraft's when ``aircraft.actuators = "realistic"``
  (elevator servo ``1 / surface_lag_rps``, throttle motor ``1 / motor_lag_rps``
  from the aircraft file, or the scenario's ``aircraft.servo_time_constant_s``
  and ``aircraft.motor_time_constant_s`` where given: :func:`scenario_actuators`,
  :func:`actuator_time_constants_s`), none when ideal;
- the delay is ``controller.design_delay_s``, or else the delay the loop
  flies: the plant's own plus the scenario's ``controller.command_delay_s``
  as flown (whole physics steps); both read from
  :attr:`~xrae_jsbsim.sim.command_delay.CommandDelay.design_s`, the one
  bookkeeping of the delay.

The weights are the scenario's (Q~_ii, Q~_ij, R, gamma, rho); the
realistic-aircraft scenarios set the ``controllers.discrete`` choice
(R = 50 I, rho = 50).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.discrete import (
    DiscreteDesign,
    DiscreteSpec,
    design_discrete,
    spectral_radius_discrete,
)
from controllers.graph import Graph
from controllers.integral import IntegralSpec
from xrae_jsbsim.aircraft_data import ActuatorData, load_aircraft
from xrae_jsbsim.sim.command_delay import CommandDelay
from xrae_jsbsim.sim.scenario import AircraftSpec

__all__ = ["actuator_time_constants_s", "discrete_design", "equivalent_abscissa",
           "scenario_actuators"]


def scenario_actuators(aircraft: AircraftSpec) -> ActuatorData:
    """The servo and motor dynamics the scenario's aircraft flies with (when realistic).

    The aircraft file's, with the scenario's ``servo_time_constant_s``,
    ``motor_time_constant_s`` and ``servo_rate_limit_rps`` in place of its own
    where given. Both plants
    and every design and certificate of a run take them from here.
    """
    return load_aircraft().actuators.replaced(
        aircraft.servo_time_constant_s, aircraft.motor_time_constant_s,
        aircraft.servo_rate_limit_rps)


def actuator_time_constants_s(aircraft: AircraftSpec) -> tuple[float, float]:
    """(elevator, throttle) first-order lags [s] of the scenario's aircraft; 0 when ideal."""
    if aircraft.actuators != "realistic":
        return (0.0, 0.0)
    return scenario_actuators(aircraft).time_constants_s()


def discrete_design(
    control_hz: float, delay: CommandDelay, actuator_lags_s: tuple[float, float],
    A: np.ndarray, B: np.ndarray, Q_ii: np.ndarray, Q_ij: np.ndarray, R: np.ndarray,
    graph: Graph, integral: IntegralSpec | None, a: float | None, b: float,
) -> DiscreteDesign:
    """The discrete design for a loop at ``control_hz`` [Hz] (module docstring).

    Designed for the delay :attr:`~xrae_jsbsim.sim.command_delay.CommandDelay.design_s`
    and the (elevator, throttle) lags ``actuator_lags_s`` [s] (0 when ideal).
    """
    spec = DiscreteSpec(float(control_hz), delay.design_s, actuator_lags_s)
    return design_discrete(A, B, Q_ii, Q_ij, R, graph, spec, integral, a, b)


def equivalent_abscissa(design: DiscreteDesign, lost: list[tuple[int, int]]) -> float:
    """``ln(spectral radius) * control_hz`` [1/s]: the discrete loop's slowest decay rate.

    Negative exactly when the design's own loop (fresh neighbour vectors) is stable.
    """
    rho = spectral_radius_discrete(design, lost)
    return math.log(rho) * design.spec.control_hz if rho > 0.0 else -math.inf
