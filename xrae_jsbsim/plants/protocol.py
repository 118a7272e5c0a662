"""The two small interfaces every plant offers.

``DerivativeModel`` is what trim and linearization need: the state derivative
of one aircraft for a given state and controls. ``Plant`` is what the
simulation loop needs: N aircraft stepped together at a fixed physics rate
with controls held between control ticks.

The native 6-DOF model, JSBSim and the linear model (3) all implement both, so
trim, linearize, the MAVLink vehicles and the scenario runner never know which
plant they drive. Arrays follow :mod:`xrae_jsbsim.states`: a state is a row of
12 (``STATE_NAMES``), controls a row of 4 (``CONTROL_NAMES``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from xrae_jsbsim.aircraft_data import AircraftData
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.operating_point import OperatingPoint

__all__ = [
    "DEFAULT_PHYSICS_HZ",
    "DerivativeModel",
    "HasAeroAngles",
    "HasOwnTurbulence",
    "HasTerrain",
    "Plant",
    "PlantCapabilities",
    "TakesGustRates",
    "capabilities",
    "control_limits",
    "initial_states",
]

#: Default physics rate of every plant [Hz] (JSBSim's default 120 Hz).
DEFAULT_PHYSICS_HZ = 120.0


def control_limits(data: AircraftData) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper control limits (4,) in :data:`~xrae_jsbsim.states.CONTROL_NAMES` order."""
    hi = np.array([data.elevator_max_rad, data.aileron_max_rad, data.rudder_max_rad, 1.0])
    lo = np.array([-data.elevator_max_rad, -data.aileron_max_rad, -data.rudder_max_rad, 0.0])
    return lo, hi


@runtime_checkable
class DerivativeModel(Protocol):
    """State derivative of one aircraft, without wind."""

    #: Short name of the plant ("native", "jsbsim", "linear").
    name: str

    def derivatives(self, state: np.ndarray, controls: np.ndarray) -> np.ndarray:
        """Return d(state)/dt, shape (12,), for ``state`` (12,) and ``controls`` (4,).

        Controls are applied as given (no saturation), so that finite
        differences can straddle a limit. The Euler-angle and position rows
        are the kinematic rates [rad/s, m/s].
        """
        ...


@runtime_checkable
class Plant(Protocol):
    """N aircraft integrated together at ``physics_hz``."""

    name: str
    #: Number of aircraft.
    n_aircraft: int
    #: Physics (integration) rate [Hz].
    physics_hz: float

    @property
    def time_s(self) -> float:
        """Simulation time [s]."""
        ...

    def states(self) -> np.ndarray:
        """Return a copy of the full states, shape (N, 12)."""
        ...

    def airspeeds_mps(self) -> np.ndarray:
        """Return the true airspeed of each aircraft [m/s], shape (N,)."""
        ...

    def set_controls(self, controls: np.ndarray) -> None:
        """Command the controls (N, 4); held until the next call.

        The plant saturates them at the aircraft's limits; see
        :meth:`applied_controls` and :meth:`saturated`. A NaN command counts
        as 0, ``+/-inf`` saturates at the limit (the one rule of
        :mod:`xrae_jsbsim.plants.core`).
        """
        ...

    def applied_controls(self) -> np.ndarray:
        """Return the controls actually applied after saturation, shape (N, 4)."""
        ...

    def saturated(self) -> np.ndarray:
        """Return which commanded controls hit a limit, boolean, shape (N, 4)."""
        ...

    def surface_positions(self) -> np.ndarray:
        """Return the positions the surfaces and throttle fly with, shape (N, 4).

        Equal to :meth:`applied_controls` with ideal actuators; the actuator
        states with realistic ones.
        """
        ...

    def step(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` physics steps of 1 / physics_hz each."""
        ...

    def apply_w_impulse(self, index: int, delta_w_mps: float) -> None:
        """Add ``delta_w_mps`` to aircraft ``index``'s body w at once (momentum kick)."""
        ...

    def set_wind_ned(self, wind_ned_mps: np.ndarray) -> None:
        """Set the wind at each aircraft, NED components [m/s], shape (N, 3).

        Positive down component is a sinking air mass. A wrong shape or a
        value that is not finite is refused (``PlantInputError``).
        """
        ...

    def wind_ned(self) -> np.ndarray:
        """Return the wind each aircraft flies in, NED [m/s], shape (N, 3).

        What the plant's aerodynamics see: the wind last set, plus any
        turbulence of the plant's own (JSBSim's).
        """
        ...


# Optional capabilities: what some plants offer beyond :class:`Plant`. Each is a
# typed protocol; :func:`capabilities` resolves them once per plant, so that the
# loop and the environment never probe a plant by attribute name.


@runtime_checkable
class HasTerrain(Protocol):
    """A plant with flat terrain: an aircraft that reaches it has crashed and is held."""

    #: Terrain height above mean sea level [m].
    terrain_height_m: float

    def crashed(self) -> np.ndarray:
        """Return which aircraft are held on the terrain, boolean, shape (N,)."""
        ...


@runtime_checkable
class HasAeroAngles(Protocol):
    """A plant that knows each aircraft's air-relative angles and its model's range."""

    def aero_angles_rad(self) -> np.ndarray:
        """Return angle of attack and sideslip per aircraft [rad], shape (N, 2)."""
        ...

    def outside_validity(self) -> np.ndarray:
        """Return which aircraft fly outside the aerodynamic model's range, shape (N,)."""
        ...


@runtime_checkable
class TakesGustRates(Protocol):
    """A plant whose aerodynamics take the turbulence's angular gusts."""

    def set_gust_rates_b(self, gust_rates_b_rps: np.ndarray) -> None:
        """Set the gust angular rates (p, q, r) per aircraft, body axes [rad/s], (N, 3)."""
        ...


@runtime_checkable
class HasOwnTurbulence(Protocol):
    """A plant with a turbulence model of its own (JSBSim's FGWinds)."""

    def set_turbulence(self, kind: str, wind_20ft_mps: float, poe_row: int, seed: int) -> None:
        """Switch the plant's own turbulence on: model, wind at 20 ft [m/s], POE row, seed."""
        ...


@dataclass(frozen=True)
class PlantCapabilities:
    """The optional capabilities of one plant, resolved once (None: the plant has none)."""

    #: Terrain height [m] of a plant with ground, else None.
    terrain_height_m: float | None
    crashed: Callable[[], np.ndarray] | None
    aero_angles_rad: Callable[[], np.ndarray] | None
    outside_validity: Callable[[], np.ndarray] | None
    set_gust_rates_b: Callable[[np.ndarray], None] | None
    set_turbulence: Callable[[str, float, int, int], None] | None


def capabilities(plant: object) -> PlantCapabilities:
    """Resolve ``plant``'s optional capabilities against the protocols above."""
    terrain = plant if isinstance(plant, HasTerrain) else None
    aero = plant if isinstance(plant, HasAeroAngles) else None
    return PlantCapabilities(
        terrain_height_m=None if terrain is None else float(terrain.terrain_height_m),
        crashed=None if terrain is None else terrain.crashed,
        aero_angles_rad=None if aero is None else aero.aero_angles_rad,
        outside_validity=None if aero is None else aero.outside_validity,
        set_gust_rates_b=(plant.set_gust_rates_b if isinstance(plant, TakesGustRates)
                          else None),
        set_turbulence=plant.set_turbulence if isinstance(plant, HasOwnTurbulence) else None,
    )


def initial_states(operating_point: OperatingPoint, n_aircraft: int, physics_hz: float,
                   given: np.ndarray | None = None) -> np.ndarray:
    """Validate a plant's size and rate and return its starting states (N, 12).

    Every aircraft starts at ``operating_point`` unless ``given`` full states
    (N, 12) are passed. Shared by the plants so they refuse the same inputs.
    """
    if n_aircraft < 1:
        raise XraeError(f"n_aircraft must be at least 1, got {n_aircraft}")
    if not physics_hz > 0:
        raise XraeError(f"physics_hz must be positive, got {physics_hz}")
    x0 = np.tile(operating_point.state, (int(n_aircraft), 1)).astype(float)
    if given is not None:
        arr = np.asarray(given, dtype=float)
        if arr.shape != x0.shape:
            raise XraeError(f"initial_states must have shape {x0.shape}, got {arr.shape}")
        x0[:] = arr
    return x0
