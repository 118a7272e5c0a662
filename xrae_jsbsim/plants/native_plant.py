"""N native X-RAE1 aircraft integrated together (the :class:`~.protocol.Plant` protocol).

Fixed-step RK4 at ``physics_hz`` on the compiled equations of
:mod:`xrae_jsbsim.plants.native_model`; controls are held between calls to
:meth:`NativePlant.set_controls` (the control ticks). Commanded controls are
saturated at the aircraft's limits (surfaces symmetric about zero, throttle
0..1) and the saturation is reported.

With ``actuators="realistic"`` the saturated commands drive the servo and
motor filters of :mod:`xrae_jsbsim.plants.actuators` (JSBSim's
``<actuator>`` discretisation), updated once per physics step before the
step is integrated; "ideal" (the default) applies the commands at once.
"""

from __future__ import annotations

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import AircraftData, load_aircraft
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.frames import ned_to_body
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.actuators import Actuators, check_mode
from xrae_jsbsim.plants.native_model import pack_params, rk4_steps
from xrae_jsbsim.plants.protocol import DEFAULT_PHYSICS_HZ, control_limits
from xrae_jsbsim.plants.protocol import initial_states as plant_initial_states
from xrae_jsbsim.plants.validity import (
    DEFAULT_TERRAIN_HEIGHT_M,
    aero_angles_rad,
    check_above_terrain,
    outside_validity,
)

__all__ = ["NativePlant"]

class NativePlant:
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
        self.actuators = check_mode(actuators)
        self._x = plant_initial_states(operating_point, n_aircraft, physics_hz, initial_states)
        self.terrain_height_m = check_above_terrain(self._x, terrain_height_m)
        self._crashed = np.zeros(int(n_aircraft), dtype=np.bool_)
        self.data = load_aircraft() if data is None else data
        self.n_aircraft = int(n_aircraft)
        self.physics_hz = float(physics_hz)
        self._dt = 1.0 / self.physics_hz
        self._params = pack_params(self.data)
        self._lo, self._hi = control_limits(self.data)
        self._cmd = np.tile(operating_point.controls, (self.n_aircraft, 1)).astype(float)
        self._u = self._cmd.copy()
        self._servos = (Actuators(self.data.actuators, self._dt, self._u, self._lo, self._hi)
                        if self.actuators == "realistic" else None)
        self._wind = np.zeros((self.n_aircraft, 3))
        self._gust_rates = np.zeros((self.n_aircraft, 3))
        self._steps = 0

    @property
    def time_s(self) -> float:
        """Simulation time [s]."""
        return self._steps * self._dt

    def states(self) -> np.ndarray:
        """Copy of the full states (N, 12)."""
        return self._x.copy()

    def airspeeds_mps(self) -> np.ndarray:
        """True airspeed of each aircraft [m/s] (N,)."""
        x = self._x
        v_air = x[:, st.U:st.W + 1]
        if self._wind.any():  # still air (the common case) needs no rotation
            phi, theta, psi = x[:, st.PHI], x[:, st.THETA], x[:, st.PSI]
            v_air = v_air - np.einsum("nij,nj->ni", ned_to_body(phi, theta, psi), self._wind)
        return np.linalg.norm(v_air, axis=1)

    def set_controls(self, controls: np.ndarray) -> None:
        """Command (N, 4) controls; saturated at the limits and held until the next call."""
        c = np.asarray(controls, dtype=float)
        if c.shape != self._cmd.shape:
            raise XraeError(f"controls must have shape {self._cmd.shape}, got {c.shape}")
        self._cmd[:] = c
        np.clip(c, self._lo, self._hi, out=self._u)
        if not np.isfinite(self._u).all():  # NaN commands count as 0 (cheap check first)
            self._cmd[~np.isfinite(self._cmd)] = 0.0
            np.clip(self._cmd, self._lo, self._hi, out=self._u)

    def applied_controls(self) -> np.ndarray:
        """Controls applied after saturation (N, 4) (the actuators' commands)."""
        return self._u.copy()

    def surface_positions(self) -> np.ndarray:
        """Positions of the surfaces and throttle the aircraft flies with (N, 4)."""
        return self._u.copy() if self._servos is None else self._servos.positions.copy()

    def saturated(self) -> np.ndarray:
        """Which commanded controls hit a limit (N, 4), boolean."""
        return (self._cmd <= self._lo) | (self._cmd >= self._hi)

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

    def apply_w_impulse(self, index: int, delta_w_mps: float) -> None:
        """Add ``delta_w_mps`` to aircraft ``index``'s body w (momentum kick); not if crashed."""
        if self._crashed[index]:
            return
        self._x[index, st.W] += float(delta_w_mps)

    def set_wind_ned(self, wind_ned_mps: np.ndarray) -> None:
        """Set the wind (N, 3) NED [m/s] at each aircraft; held until changed."""
        w = np.asarray(wind_ned_mps, dtype=float)
        if w.shape != self._wind.shape:
            raise XraeError(f"wind must have shape {self._wind.shape}, got {w.shape}")
        self._wind[:] = w

    def set_gust_rates_b(self, gust_rates_b_rps: np.ndarray) -> None:
        """Set the angular gusts (N, 3) (p_g, q_g, r_g) body axes [rad/s]; held until changed.

        The aerodynamic damping terms then see p - p_g, q - q_g, r - r_g.
        """
        g = np.asarray(gust_rates_b_rps, dtype=float)
        if g.shape != self._gust_rates.shape:
            raise XraeError(f"gust rates must have shape {self._gust_rates.shape}, got {g.shape}")
        self._gust_rates[:] = g

    def wind_ned(self) -> np.ndarray:
        """The wind (N, 3) NED [m/s] each aircraft flies in (as last set)."""
        return self._wind.copy()

    # ------------------------------------------ model limits (plants/validity.py)
    def crashed(self) -> np.ndarray:
        """Which aircraft have reached the terrain (N,), boolean; they stay where they hit."""
        return self._crashed.copy()

    def aero_angles_rad(self) -> np.ndarray:
        """Angle of attack and sideslip of each aircraft (N, 2) [rad], with the current wind."""
        return aero_angles_rad(self._x, self._wind)

    def outside_validity(self) -> np.ndarray:
        """Which aircraft are outside the aerodynamic model's range of validity (N,)."""
        return outside_validity(self.aero_angles_rad(), self.data)
