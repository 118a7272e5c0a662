"""The plant core: what every plant does the same way, whatever integrates it.

The native 6-DOF model, JSBSim and the linear model (3) differ only in how
they advance their aircraft and where their states live. Everything else a
:class:`~xrae_jsbsim.plants.protocol.Plant` promises is done here, once:

- **Command saturation.** The commands are held (a NaN as 0) and saturated at
  the aircraft's limits (surfaces symmetric about zero, throttle 0..1). The
  one rule for values that are not numbers: *a NaN command counts as 0*
  (the surface centred, the throttle closed), and is then saturated like any
  other; ``+/-inf`` is a command beyond the limit and saturates there. A
  command *at or beyond* a limit is reported as saturated (:meth:`PlantCore.saturated`),
  a NaN by its 0. The start commands (the trim's controls) go through the
  same rule, so no plant ever flies a control beyond its limit.
- **Wind and gust inputs.** :meth:`PlantCore.set_wind_ned` and
  :meth:`NonlinearPlantCore.set_gust_rates_b` take one row of 3 per aircraft
  and refuse a wrong shape or a value that is not finite
  (:class:`PlantInputError`) before any plant state changes.
- **Impulse on w.** :meth:`PlantCore.apply_w_impulse` checks the aircraft
  index (0 .. N-1, no wrap-around from the end) and leaves a crashed
  aircraft where it lies.
- **Crash bookkeeping and validity** (plants with terrain and aerodynamics:
  :class:`NonlinearPlantCore`; the linear plant keeps the terrain and
  ``crashed()`` itself, on the core's crash flags): which aircraft have
  reached the terrain, the angles of attack and sideslip with the current
  wind, and the model's range of validity (:mod:`xrae_jsbsim.plants.validity`).

A backend subclasses :class:`PlantCore` (the linear plant) or
:class:`NonlinearPlantCore` (native, JSBSim), implements ``states``,
``airspeeds_mps``, ``surface_positions``, ``step`` and ``_add_w``, and hooks
its own writes into :meth:`~PlantCore._controls_set`,
:meth:`~PlantCore._wind_set` and :meth:`~NonlinearPlantCore._gust_rates_set`
(each called after the inputs are checked and saturated). The arrays the
core keeps are updated in place, so a backend may hand them to compiled code
once (the native kernel reads the applied controls, the wind and the gusts
where the core writes them).
"""

from __future__ import annotations

import operator
from abc import ABC, abstractmethod
from typing import SupportsIndex

import numpy as np
from numba import njit

from xrae_jsbsim.aircraft_data import AircraftData, load_aircraft
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.actuators import check_mode
from xrae_jsbsim.plants.protocol import control_limits
from xrae_jsbsim.plants.validity import (
    DEFAULT_TERRAIN_HEIGHT_M,
    aero_angles_rad,
    check_above_terrain,
    outside_validity,
)

__all__ = [
    "NonlinearPlantCore",
    "PlantCore",
    "PlantInputError",
    "checked_rows",
    "saturate_commands",
]


class PlantInputError(XraeError):
    """A plant was given an input of the wrong shape, a non-finite value or no such aircraft."""


def checked_rows(values: np.ndarray, shape: tuple[int, int], what: str,
                 unit: str) -> np.ndarray:
    """Return ``values`` as a float array after checking its shape and that it is finite.

    Parameters
    ----------
    values
        One row per aircraft.
    shape
        The shape the plant needs, (N, columns).
    what, unit
        Name and unit of the input, for the message ("wind", "m/s").

    Raises
    ------
    PlantInputError
        Another shape, or a NaN or infinite entry (the message names the aircraft).
    """
    a = np.ascontiguousarray(values, dtype=float)  # one compiled layout
    if a.shape != shape:
        raise PlantInputError(f"{what} must have shape {shape}, got {a.shape}")
    if not _all_finite(a):
        rows = np.flatnonzero(~np.isfinite(a).all(axis=1)).tolist()
        raise PlantInputError(
            f"{what} must be finite [{unit}]; aircraft {rows} got "
            f"{a[rows].tolist()}: check what produced it (a wind field or turbulence "
            "evaluated outside its range, a division by zero)"
        )
    return a


@njit(cache=True, fastmath=False)
def _all_finite(a: np.ndarray) -> bool:  # pragma: no cover - compiled
    """Whether every entry of a 2-D array is finite (the same in numpy costs ~5x the call)."""
    return bool(np.isfinite(a).all())


@njit(cache=True, fastmath=False)
def saturate_commands(commanded: np.ndarray, lo: np.ndarray, hi: np.ndarray, held: np.ndarray,
                      applied: np.ndarray, saturated: np.ndarray) -> None:  # pragma: no cover
    """The one saturation rule (module docstring), compiled, into the last three arrays in place.

    Parameters
    ----------
    commanded
        Commands (N, 4) as given.
    lo, hi
        Lower and upper limits (4,).
    held
        Out: the commands with each NaN replaced by 0 (N, 4).
    applied
        Out: ``held`` clipped to [lo, hi] (N, 4), as ``np.clip`` would.
    saturated
        Out: ``held`` at or beyond a limit (N, 4), boolean.

    One compiled pass: ``np.clip`` and a finiteness test on rows of 4 cost
    some 15 us of numpy call overhead per call (measured), this under 1 us.
    """
    n, m = commanded.shape
    for i in range(n):
        for j in range(m):
            v = commanded[i, j]
            if v != v:  # NaN
                v = 0.0
            held[i, j] = v
            a = v if v >= lo[j] else lo[j]
            applied[i, j] = a if a <= hi[j] else hi[j]
            saturated[i, j] = v <= lo[j] or v >= hi[j]


class PlantCore(ABC):
    """Saturation, wind, impulse and the step count of N aircraft (module docstring).

    Parameters
    ----------
    n_aircraft
        Number of aircraft (checked by
        :func:`~xrae_jsbsim.plants.protocol.initial_states` before).
    physics_hz
        Integration rate [Hz] (checked likewise).
    trim_controls
        Controls (4,) every aircraft starts with, saturated by the one rule.
    limits
        Lower and upper control limits (4,) each, ``CONTROL_NAMES`` order.
    actuators
        "ideal" or "realistic" (:func:`~xrae_jsbsim.plants.actuators.check_mode`).
    """

    #: Short name of the plant ("native", "jsbsim", "linear").
    name: str

    def __init__(self, n_aircraft: int, physics_hz: float, trim_controls: np.ndarray,
                 limits: tuple[np.ndarray, np.ndarray], actuators: str) -> None:
        self.actuators = check_mode(actuators)
        #: Number of aircraft.
        self.n_aircraft = int(n_aircraft)
        #: Physics (integration) rate [Hz].
        self.physics_hz = float(physics_hz)
        self._dt = 1.0 / self.physics_hz
        self._steps = 0
        self._lo = np.array(limits[0], dtype=float)
        self._hi = np.array(limits[1], dtype=float)
        # Commands as held (NaN already 0), the saturated controls applied, and which hit a limit.
        trim = np.tile(np.asarray(trim_controls, dtype=float), (self.n_aircraft, 1))
        self._cmd = np.empty_like(trim)
        self._u = np.empty_like(trim)
        self._sat = np.empty(trim.shape, dtype=np.bool_)
        saturate_commands(trim, self._lo, self._hi, self._cmd, self._u, self._sat)
        self._wind = np.zeros((self.n_aircraft, 3))
        # Which aircraft have crashed (only plants with terrain ever set one).
        self._crashed = np.zeros(self.n_aircraft, dtype=np.bool_)

    # ------------------------------------------------------------- time
    @property
    def time_s(self) -> float:
        """Simulation time [s]."""
        return self._steps * self._dt

    # ------------------------------------------------------------- controls
    def set_controls(self, controls: np.ndarray) -> None:
        """Command (N, 4) controls; saturated at the limits and held until the next call.

        A NaN command counts as 0; ``+/-inf`` saturates at the limit (module docstring).

        Raises
        ------
        PlantInputError
            ``controls`` is not of shape (N, 4).
        """
        c = np.ascontiguousarray(controls, dtype=float)  # one compiled layout
        if c.shape != self._cmd.shape:
            raise PlantInputError(f"controls must have shape {self._cmd.shape}, got {c.shape}")
        saturate_commands(c, self._lo, self._hi, self._cmd, self._u, self._sat)
        self._controls_set()

    # Hooks are empty on purpose, not abstract: a backend overrides only those it needs.
    def _controls_set(self) -> None:  # noqa: B027
        """Hook: the applied controls changed (``self._u``); write them where the backend flies."""

    def applied_controls(self) -> np.ndarray:
        """Controls applied after saturation (N, 4) (the actuators' commands)."""
        return self._u.copy()

    def saturated(self) -> np.ndarray:
        """Which commanded controls are at or beyond a limit (N, 4), boolean (a NaN by its 0)."""
        return self._sat.copy()

    # ------------------------------------------------------------- wind
    def set_wind_ned(self, wind_ned_mps: np.ndarray) -> None:
        """Set the wind (N, 3) NED [m/s] at each aircraft; held until changed.

        Positive down component is a sinking air mass.

        Raises
        ------
        PlantInputError
            Not of shape (N, 3), or not finite; the plant is unchanged.
        """
        w = checked_rows(wind_ned_mps, self._wind.shape, "wind", "m/s")
        self._wind_set(w)
        self._wind[:] = w

    def _wind_set(self, wind_ned_mps: np.ndarray) -> None:  # noqa: B027 (a hook, as above)
        """Hook: a checked new wind (N, 3), called while ``self._wind`` still holds the old."""

    def wind_ned(self) -> np.ndarray:
        """The wind (N, 3) NED [m/s] each aircraft flies in (as last set)."""
        return self._wind.copy()

    # ------------------------------------------------------------- impulse
    def apply_w_impulse(self, index: SupportsIndex, delta_w_mps: float) -> None:
        """Add ``delta_w_mps`` [m/s] to aircraft ``index``'s body w at once (momentum kick).

        A crashed aircraft stays where it lies. A kick that is not finite is
        applied as given: the state it makes is the loop's to catch (its
        flight envelope ends the run as "diverged: non-finite state").

        Raises
        ------
        PlantInputError
            ``index`` is not one of 0 .. N-1.
        """
        try:
            i = operator.index(index)
        except TypeError:
            raise PlantInputError(f"aircraft index must be an integer, got {index!r}") from None
        if not 0 <= i < self.n_aircraft:
            raise PlantInputError(f"no aircraft {i}: the plant flies 0 .. {self.n_aircraft - 1}")
        if self._crashed[i]:
            return
        self._add_w(i, float(delta_w_mps))

    @abstractmethod
    def _add_w(self, index: int, delta_w_mps: float) -> None:
        """Backend: add ``delta_w_mps`` [m/s] to aircraft ``index``'s body w.

        Called with a checked index and kick, for an aircraft not crashed.
        """

    # ------------------------------------------------------------- backend
    @abstractmethod
    def states(self) -> np.ndarray:
        """Copy of the full states (N, 12)."""

    @abstractmethod
    def airspeeds_mps(self) -> np.ndarray:
        """True airspeed of each aircraft [m/s] (N,), with the current wind."""

    @abstractmethod
    def surface_positions(self) -> np.ndarray:
        """Positions of the surfaces and throttle the aircraft fly with (N, 4)."""

    @abstractmethod
    def step(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` physics steps of 1 / physics_hz."""


class NonlinearPlantCore(PlantCore):
    """:class:`PlantCore` of a plant with terrain, angular gusts and a range of validity.

    Parameters
    ----------
    operating_point
        Trim condition every aircraft starts from (its controls).
    start_states
        Full states (N, 12) the aircraft start from, as
        :func:`~xrae_jsbsim.plants.protocol.initial_states` returned them.
    physics_hz
        Integration rate [Hz].
    data
        Aircraft numbers (limits, range of validity); read from
        aircraft/xrae1/ when omitted.
    actuators
        "ideal" or "realistic".
    terrain_height_m
        Flat terrain height above mean sea level [m]; every start state must
        be above it. An aircraft that reaches it has crashed (:meth:`crashed`).
    """

    def __init__(self, operating_point: OperatingPoint, start_states: np.ndarray,
                 physics_hz: float, data: AircraftData | None, actuators: str,
                 terrain_height_m: float = DEFAULT_TERRAIN_HEIGHT_M) -> None:
        #: Terrain height above mean sea level [m].
        self.terrain_height_m = check_above_terrain(start_states, terrain_height_m)
        #: Aircraft numbers the plant flies.
        self.data = load_aircraft() if data is None else data
        super().__init__(len(start_states), physics_hz, operating_point.controls,
                         control_limits(self.data), actuators)
        self._gust_rates = np.zeros((self.n_aircraft, 3))

    def set_gust_rates_b(self, gust_rates_b_rps: np.ndarray) -> None:
        """Set the angular gusts (N, 3) (p_g, q_g, r_g) body axes [rad/s]; held until changed.

        The aerodynamic damping terms then see p - p_g, q - q_g, r - r_g.

        Raises
        ------
        PlantInputError
            Not of shape (N, 3), or not finite; the plant is unchanged.
        """
        g = checked_rows(gust_rates_b_rps, self._gust_rates.shape, "gust rates", "rad/s")
        self._gust_rates[:] = g
        self._gust_rates_set()

    def _gust_rates_set(self) -> None:
        """Hook: new gust rates in ``self._gust_rates``; write them where the backend flies."""

    # ------------------------------------------ model limits (plants/validity.py)
    def crashed(self) -> np.ndarray:
        """Which aircraft have reached the terrain (N,), boolean; they stay where they hit."""
        return self._crashed.copy()

    def aero_angles_rad(self) -> np.ndarray:
        """Angle of attack and sideslip of each aircraft (N, 2) [rad], with the current wind."""
        return aero_angles_rad(self.states(), self._wind)

    def outside_validity(self) -> np.ndarray:
        """Which aircraft are outside the aerodynamic model's range of validity (N,)."""
        return outside_validity(self.aero_angles_rad(), self.data)
