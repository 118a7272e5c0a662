"""N native X-RAE1 aircraft integrated together (the :class:`~.protocol.Plant` protocol).

Fixed-step RK4 at ``physics_hz`` on the compiled equations of
:mod:`xrae_jsbsim.plants.native_model`; controls are held between calls to
:meth:`NativePlant.set_controls` (the control ticks). Saturation, the wind
and gust inputs, the impulse on w, the crash bookkeeping and the range of
validity are the plant core's (:mod:`xrae_jsbsim.plants.core`); this module
is the backend: the states, the integrator and the actuators.

With ``actuators="realistic"`` the saturated commands drive the servo and
motor filters of :mod:`xrae_jsbsim.plants.actuators` (JSBSim's
``<actuator>`` discretisation), updated once per physics step before the
step is integrated; "ideal" (the default) applies the commands at once.
"""

from __future__ import annotations

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import AircraftData
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.actuators import Actuators
from xrae_jsbsim.plants.core import NonlinearPlantCore
from xrae_jsbsim.plants.native_model import pack_params, rk4_steps
from xrae_jsbsim.plants.protocol import DEFAULT_PHYSICS_HZ
from xrae_jsbsim.plants.protocol import initial_states as plant_initial_states
from xrae_jsbsim.plants.validity import DEFAULT_TERRAIN_HEIGHT_M, air_velocity_b_mps

__all__ = ["NativePlant"]


class NativePlant(NonlinearPlantCore):
    """N native 6-DOF aircraft, vectorized.

    Parameters
    ----------
    operating_point
        Trim condition every aircraft starts from (state and controls).
    n_aircraft
        Number of aircraft.
    physics_hz
        Integration rate [Hz].
    initial_states
        Full states (N, 12) to start from; default every aircraft at trim.
    data
        Aircraft numbers; read from aircraft/xrae1/ when omitted.
    actuators
        "ideal" (commands act at once) or "realistic" (servo and motor dynamics).
    terrain_height_m
        Flat terrain height above mean sea level [m]; an aircraft that
        reaches it has crashed and is no longer integrated (:meth:`crashed`).
    """

    name = "native"

    def __init__(
        self,
        operating_point: OperatingPoint,
        n_aircraft: int = 1,
        physics_hz: float = DEFAULT_PHYSICS_HZ,
        initial_states: np.ndarray | None = None,
        data: AircraftData | None = None,
        actuators: str = "ideal",
        terrain_height_m: float = DEFAULT_TERRAIN_HEIGHT_M,
    ) -> None:
        self._x = plant_initial_states(operating_point, n_aircraft, physics_hz, initial_states)
        super().__init__(operating_point, self._x, physics_hz, data, actuators, terrain_height_m)
        self._params = pack_params(self.data)
        # The kernel reads the core's arrays in place: applied controls, wind, gusts, crashed.
        self._servos = (Actuators(self.data.actuators, self._dt, self._u, self._lo, self._hi)
                        if self.actuators == "realistic" else None)

    def states(self) -> np.ndarray:
        """Copy of the full states (N, 12)."""
        return self._x.copy()

    def airspeeds_mps(self) -> np.ndarray:
        """True airspeed of each aircraft [m/s] (N,)."""
        return np.linalg.norm(air_velocity_b_mps(self._x, self._wind), axis=1)

    def surface_positions(self) -> np.ndarray:
        """Positions of the surfaces and throttle the aircraft flies with (N, 4)."""
        return self._u.copy() if self._servos is None else self._servos.positions.copy()

    def step(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` RK4 steps of 1 / physics_hz."""
        if self._servos is None:
            rk4_steps(self._x, self._u, self._wind, self._gust_rates, self._dt, self._params,
                      int(n_steps), self.terrain_height_m, self._crashed)
        else:
            for _ in range(int(n_steps)):
                rk4_steps(self._x, self._servos.update(self._u), self._wind, self._gust_rates,
                          self._dt, self._params, 1, self.terrain_height_m, self._crashed)
        self._steps += int(n_steps)

    def _add_w(self, index: int, delta_w_mps: float) -> None:
        """Add ``delta_w_mps`` [m/s] to aircraft ``index``'s body w (momentum kick)."""
        self._x[index, st.W] += delta_w_mps
