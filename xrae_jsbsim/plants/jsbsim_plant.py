"""The X-RAE1 flown by JSBSim: a derivative model and an N-aircraft plant.

Both are built of :class:`~xrae_jsbsim.plants.jsbsim_aircraft.JSBSimAircraft`
(one ``FGFDMExec`` per aircraft, with aircraft/xrae1/xrae1.xml loaded by the
stock ``jsbsim`` package); that module holds the property table, every unit
conversion and how state, controls, actuators, wind, the impulse on w and the
planet map onto JSBSim. This one holds what is made of them:

- **Derivatives.** :class:`JSBSimModel` writes the state into the initial
  condition, calls ``run_ic()`` until the M_wdot term has settled and reads
  the derivatives back, with the FCS's clip bounds widened so that it sees
  the controls unsaturated (as the native model).
- **The plant.** :class:`JSBSimPlant` is a backend of the plant core
  (:class:`~xrae_jsbsim.plants.core.NonlinearPlantCore`: saturation and its
  NaN rule, wind and gust inputs with their checks, the impulse's checks,
  crash bookkeeping, range of validity) that writes the saturated commands,
  the wind and the gusts into each aircraft's FDM and runs them.
- **Ground.** Flat terrain at ``terrain_height_m``; an aircraft whose height
  drops below it has crashed: it is no longer run and its state is held
  with the height on the terrain (:mod:`xrae_jsbsim.plants.validity`).
- **Integration.** ``fdm.run()`` at ``physics_hz`` with JSBSim's
  third-order Adams-Bashforth for all four ``simulation/integrator/*``
  (:data:`~xrae_jsbsim.plants.jsbsim_aircraft.DEFAULT_INTEGRATORS`).

The names of :mod:`~xrae_jsbsim.plants.jsbsim_aircraft` that a caller of the
plant chooses from (the integrators, planets, turbulence models) are
re-exported here; the FDM itself (:func:`~.jsbsim_aircraft.new_fdm`,
:class:`~.jsbsim_aircraft.JSBSimAircraft`) is imported from there.
"""

from __future__ import annotations

from collections.abc import Mapping

import jsbsim
import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import AircraftData, load_aircraft
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.core import NonlinearPlantCore
from xrae_jsbsim.plants.jsbsim_aircraft import (
    DEFAULT_INTEGRATORS,
    INTEGRATOR_CODES,
    JSBSIM_DEFAULT_INTEGRATORS,
    PLANETS,
    TURBULENCE_TYPES,
    JSBSimAircraft,
)
from xrae_jsbsim.plants.protocol import DEFAULT_PHYSICS_HZ
from xrae_jsbsim.plants.protocol import initial_states as plant_initial_states
from xrae_jsbsim.plants.validity import DEFAULT_TERRAIN_HEIGHT_M, air_velocity_b_mps

__all__ = [
    "DEFAULT_INTEGRATORS",
    "INTEGRATOR_CODES",
    "JSBSIM_DEFAULT_INTEGRATORS",
    "PLANETS",
    "TURBULENCE_TYPES",
    "JSBSimModel",
    "JSBSimPlant",
]


class JSBSimModel:
    """JSBSim's X-RAE1 as a :class:`~xrae_jsbsim.plants.protocol.DerivativeModel` (no wind).

    Each call writes the state into JSBSim's initial condition, runs
    ``run_ic()`` until the M_wdot input is consistent and reads the
    derivatives back in SI. The FCS's clip bounds are widened in this
    model's FDM, so the controls act unsaturated as in the native model
    (finite differences may straddle a limit, and the trim finds the
    throttle or elevator a condition needs even beyond its limit); the
    propeller force of the aircraft file scales with the throttle on both
    sides of 0, as the native model's.

    Parameters
    ----------
    data
        Aircraft numbers; read from aircraft/xrae1/ when omitted.
    planet
        One of :data:`PLANETS`.

    Examples
    --------
    >>> from xrae_jsbsim.analysis.trim import trim
    >>> op = trim(JSBSimModel())
    >>> round(op.throttle, 3)
    0.337
    """

    name = "jsbsim"

    def __init__(self, data: AircraftData | None = None, planet: str = "test_sphere") -> None:
        self.data = load_aircraft() if data is None else data
        self.aircraft = JSBSimAircraft(self.data, planet=planet)
        self.aircraft.widen_command_clips()

    @property
    def fdm(self) -> jsbsim.FGFDMExec:
        """The ``FGFDMExec`` behind the model (for JSBSim's own trim and linearization)."""
        return self.aircraft.fdm

    def derivatives(self, state: np.ndarray, controls: np.ndarray) -> np.ndarray:
        """d(state)/dt (12,) for ``state`` (12,) and ``controls`` (4,), SI."""
        ac = self.aircraft
        ac.write_ic(np.asarray(state, dtype=float))
        ac.write_controls(np.asarray(controls, dtype=float), force=True)
        ac.settle_ic()
        return ac.read_rates()


class JSBSimPlant(NonlinearPlantCore):
    """N X-RAE1 aircraft flown by JSBSim (the :class:`~xrae_jsbsim.plants.protocol.Plant` protocol).

    Same behaviour as :class:`~xrae_jsbsim.plants.native_plant.NativePlant` (the
    same core): fixed steps at ``physics_hz``, controls saturated at the
    aircraft's limits and held between calls to :meth:`set_controls`, wind
    per aircraft, and the "impulse on w" as a jump of w.

    Parameters
    ----------
    operating_point
        Trim condition every aircraft starts from (state and controls).
    n_aircraft
        Number of aircraft (one ``FGFDMExec`` each).
    physics_hz
        Integration rate [Hz].
    initial_states
        Full states (N, 12) to start from; default every aircraft at trim.
    data
        Aircraft numbers; read from aircraft/xrae1/ when omitted.
    integrators
        JSBSim integrator choice (see :func:`~.jsbsim_aircraft.new_fdm`); default
        :data:`DEFAULT_INTEGRATORS`.
    actuators
        "ideal" (commands act at once) or "realistic" (the FCS's servos and motor lag).
    planet
        One of :data:`PLANETS`.
    terrain_height_m
        Flat terrain height above mean sea level [m]; an aircraft that
        reaches it has crashed and is no longer run (:meth:`crashed`).
    """

    name = "jsbsim"

    def __init__(
        self,
        operating_point: OperatingPoint,
        n_aircraft: int = 1,
        physics_hz: float = DEFAULT_PHYSICS_HZ,
        initial_states: np.ndarray | None = None,
        data: AircraftData | None = None,
        integrators: Mapping[str, str] | None = None,
        actuators: str = "ideal",
        planet: str = "test_sphere",
        terrain_height_m: float = DEFAULT_TERRAIN_HEIGHT_M,
    ) -> None:
        x0 = plant_initial_states(operating_point, n_aircraft, physics_hz, initial_states)
        super().__init__(operating_point, x0, physics_hz, data, actuators, terrain_height_m)
        self.planet = planet
        #: Held state of each crashed aircraft (height on the terrain), else None.
        self._crashed_states: list[list[float] | None] = [None] * self.n_aircraft
        self._engine_turbulence = False
        self._aircraft = [JSBSimAircraft(self.data, self.physics_hz, integrators, self.actuators,
                                         planet)
                          for _ in range(self.n_aircraft)]
        for ac, x, u in zip(self._aircraft, x0, self._u.tolist(), strict=True):
            ac.write_ic(x)
            ac.write_controls(u)
            ac.settle_ic()
            ac.refresh()
        self._runs = [ac.fdm.run for ac in self._aircraft]
        # Caches, valid until the next step, impulse or wind change.
        self._state_cache: np.ndarray | None = None
        self._wind_changed = False

    @property
    def fdms(self) -> tuple[jsbsim.FGFDMExec, ...]:
        """The ``FGFDMExec`` of each aircraft (read-only use: benchmarks, diagnostics)."""
        return tuple(ac.fdm for ac in self._aircraft)

    def states(self) -> np.ndarray:
        """Copy of the full states (N, 12), SI (read from JSBSim once per step)."""
        if self._state_cache is None:
            self._state_cache = np.array([
                ac.read_state_list() if held is None else held
                for ac, held in zip(self._aircraft, self._crashed_states, strict=True)])
        return self._state_cache.copy()

    def airspeeds_mps(self) -> np.ndarray:
        """True airspeed of each aircraft [m/s] (N,), with the current wind.

        JSBSim's own ``velocities/vt-fps`` unless the wind changed since the
        last step; then from the state and the new wind, as the native plant.
        """
        if not self._wind_changed:
            return np.array([ac.read_airspeed() for ac in self._aircraft])
        return np.linalg.norm(air_velocity_b_mps(self.states(), self._wind), axis=1)

    def _controls_set(self) -> None:
        """Write the saturated commands into each FDM (only those that changed)."""
        for ac, u in zip(self._aircraft, self._u.tolist(), strict=True):
            ac.write_controls(u)

    def surface_positions(self) -> np.ndarray:
        """Positions of the surfaces and throttle the aircraft flies with (N, 4)."""
        return np.array([ac.read_positions() for ac in self._aircraft])

    def step(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` JSBSim steps of 1 / physics_hz (``fdm.run()`` each)."""
        n = int(n_steps)
        if n <= 0:
            return
        terrain_m = self.terrain_height_m
        for i, (run, ac) in enumerate(zip(self._runs, self._aircraft, strict=True)):
            if self._crashed_states[i] is not None:
                continue
            for _ in range(n):
                if not run():
                    raise XraeError("JSBSim stopped the simulation (run() returned False)")
                if ac.read_height_m() < terrain_m:
                    held = ac.read_state_list()
                    held[st.HEIGHT] = terrain_m
                    self._crashed_states[i] = held
                    self._crashed[i] = True
                    break
        self._steps += n
        self._state_cache = None
        self._wind_changed = False

    def _add_w(self, index: int, delta_w_mps: float) -> None:
        """Add ``delta_w_mps`` [m/s] to aircraft ``index``'s body w at once (momentum kick).

        The rest of the state is kept: it is read back and rewritten through
        JSBSim's initial condition with ``run_ic()``; the wind is restored and
        the derivatives refreshed at zero time step
        (:meth:`JSBSimAircraft.kick_w`).
        """
        self._aircraft[index].kick_w(delta_w_mps)
        self._state_cache = None

    def set_turbulence(self, kind: str, wind_20ft_mps: float, poe_row: int, seed: int) -> None:
        """Fly every aircraft in JSBSim's own turbulence (:meth:`JSBSimAircraft.set_turbulence`).

        JSBSim's model is a random process per FDM, not a shared field:
        aircraft ``i`` is seeded with ``seed + i`` (modulo 2^31 - 1), so the
        aircraft feel independent turbulence of the same statistics.
        """
        for i, ac in enumerate(self._aircraft):
            ac.set_turbulence(kind, wind_20ft_mps, poe_row, (int(seed) + i) % (2**31 - 1))
        self._engine_turbulence = True

    def total_wind_ned(self) -> np.ndarray:
        """The wind (N, 3) NED [m/s] JSBSim flies each aircraft in, its turbulence included."""
        return np.array([ac.total_wind_ned() for ac in self._aircraft])

    def wind_ned(self) -> np.ndarray:
        """The wind (N, 3) NED [m/s] each aircraft flies in.

        With JSBSim's own turbulence on (:meth:`set_turbulence`), JSBSim's
        total wind (``atmosphere/total-wind-*-fps``: ours plus its
        turbulence); otherwise the wind as last set.
        """
        return self.total_wind_ned() if self._engine_turbulence else self._wind.copy()

    def _gust_rates_set(self) -> None:
        """Write the angular gusts into each FDM (``xrae1/gust/*-rad_sec``).

        The aircraft file's damping terms then see ``velocities/*-aero-rad_sec``
        minus them, as the native plant.
        """
        for ac, row in zip(self._aircraft, self._gust_rates.tolist(), strict=True):
            ac.write_gust_rates(row)

    def _wind_set(self, wind_ned_mps: np.ndarray) -> None:
        """Write the aircraft's wind whose row changed into its FDM."""
        for i, ac in enumerate(self._aircraft):
            if not np.array_equal(wind_ned_mps[i], self._wind[i]):
                ac.write_wind(wind_ned_mps[i])
                self._wind_changed = True
