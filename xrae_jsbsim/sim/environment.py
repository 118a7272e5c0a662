"""The air a run's aircraft fly through: steady wind with shear, turbulence and 1-cos gusts.

:class:`Environment` gives, once per control tick, the wind at each aircraft
(NED [m/s]), from the scenario's ``[disturbances]``:

- ``wind``: a mean wind from ``from_deg`` whose speed grows with height above
  the terrain (MIL-F-8785C's log profile, a power law, or uniform);
- ``turbulence``: the standard's Dryden or von Karman turbulence as one frozen
  field for the formation (:class:`~xrae_jsbsim.turbulence.FrozenTurbulence`,
  carried by the mean wind at the trim height), or the first-order process
  per aircraft of earlier versions, or JSBSim's own turbulence
  (``jsbsim_milspec``, ``jsbsim_tustin``: the JSBSim plant's FGWinds, set once
  by :meth:`Environment.configure`; the environment then adds none of ours);
- ``gusts``: 1-cos gusts at single agents.

Angular gusts (p_g, q_g, r_g) of the standard's field come about the track
axes (:attr:`Environment.angular_rps`); :meth:`Environment.apply` rotates them
into each aircraft's body axes (:attr:`Environment.gust_rates_b_rps`, through
NED with the aircraft's attitude, as the linear gusts go through NED) and hands
them to the plants that take them (native and JSBSim: their damping terms see
p - p_g, q - q_g, r - r_g). At the formation's attitudes (theta a few degrees,
psi along the track) the rotation changes p_g and r_g by a few per cent of each
other; it is applied rather than argued away. The linear plant (model (3))
takes the linear gusts only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import load_aircraft
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.frames import body_to_ned, ned_to_body
from xrae_jsbsim.plants.protocol import capabilities
from xrae_jsbsim.sim.scenario import Scenario, SteadyWind, Turbulence
from xrae_jsbsim.turbulence import FORMS, SEVERITIES, FrozenTurbulence, mil_f_8785c

__all__ = ["FT20_M", "Environment", "air_relative_start", "mean_wind_ned"]

#: The standard's reference height for the wind, 20 ft [m].
FT20_M = 20.0 * 0.3048


def mean_wind_ned(spec: SteadyWind, height_agl_m: np.ndarray) -> np.ndarray:
    """Mean wind (N, 3) NED [m/s] at heights above the terrain (N,) [m]."""
    h = np.maximum(np.asarray(height_agl_m, dtype=float), spec.roughness_m * 1.0001)
    if spec.speed_20ft_mps == 0.0:
        return np.zeros((h.size, 3))
    if spec.profile == "log":
        speed = spec.speed_20ft_mps * np.log(h / spec.roughness_m) / math.log(
            FT20_M / spec.roughness_m)
    elif spec.profile == "power":
        speed = spec.speed_20ft_mps * (h / FT20_M) ** spec.power_exponent
    else:
        speed = np.full(h.size, spec.speed_20ft_mps)
    towards = math.radians(spec.from_deg) + math.pi
    return np.column_stack([speed * math.cos(towards), speed * math.sin(towards),
                            np.zeros(h.size)])


def air_relative_start(scenario: Scenario, states: np.ndarray, terrain_m: float) -> np.ndarray:
    """Initial states that fly the trim relative to the air: ground velocity + mean wind."""
    out = np.array(states, dtype=float)
    wind = mean_wind_ned(scenario.disturbances.wind, out[:, st.HEIGHT] - terrain_m)
    for row, w in zip(out, wind, strict=True):
        c = np.asarray(body_to_ned(row[st.PHI], row[st.THETA], row[st.PSI]))
        row[[st.U, st.V, st.W]] += c.T @ w
    return out


class Environment:
    """The wind at each aircraft of one run (module docstring).

    Parameters
    ----------
    scenario
        The run's scenario.
    initial_states
        The aircraft's states at t = 0 (N, 12): the turbulence field's lines
        are their lateral and vertical offsets.
    terrain_m
        Terrain height [m] (heights above it drive the wind profile).
    """

    def __init__(self, scenario: Scenario, initial_states: np.ndarray,
                 terrain_m: float = 0.0) -> None:
        self.dt_s = 1.0 / scenario.control_hz
        self.n = scenario.n_agents
        self.gusts = scenario.disturbances.gusts
        self.wind_spec = scenario.disturbances.wind
        self.terrain_m = float(terrain_m)
        turb = scenario.disturbances.turbulence
        self.model = turb.model
        self.angular_rps = np.zeros((self.n, 3))
        #: Angular gusts in each aircraft's body axes (N, 3) [rad/s], as last applied.
        self.gust_rates_b_rps = np.zeros((self.n, 3))
        self._field: FrozenTurbulence | None = None
        self._gust_plant: object = None
        self._gust_sink: Callable[[np.ndarray], None] | None = None
        self._gm_sigma = turb.sigma_mps if turb.model == "gauss_markov" else 0.0
        self._engine = turb if turb.model.startswith("jsbsim_") else None
        if turb.model in FORMS:
            self._field = self._frozen_field(scenario, np.asarray(initial_states), turb)
        elif self._gm_sigma:
            tau = turb.length_scale_m / scenario.aircraft.airspeed_mps
            self._gm_phi = math.exp(-self.dt_s / tau)
            self._gm_rng = np.random.default_rng(turb.seed)
            self._gm_state = np.zeros((self.n, 3))  # calm at t = 0: the trim is still exact
        ours = turb.active and self._engine is None
        self.active = bool(self.gusts) or ours or self.wind_spec.speed_20ft_mps > 0.0

    def configure(self, plant: Any) -> None:
        """Switch on the plant's own turbulence when the scenario asks for JSBSim's.

        Raises :class:`~xrae_jsbsim.errors.XraeError` if the plant has none
        (the scenario checks refuse such a run at load already).
        """
        turb = self._engine
        if turb is None:
            return
        set_turbulence = capabilities(plant).set_turbulence
        if set_turbulence is None:
            raise XraeError(f"turbulence model {turb.model!r} is JSBSim's own; the "
                            f"{type(plant).__name__} has none: use the jsbsim plant")
        w20, row = SEVERITIES[turb.severity]
        set_turbulence(turb.model.removeprefix("jsbsim_"), turb.wind_20ft_mps or w20, row,
                       turb.seed)

    def apply(self, t_s: float, plant: Any) -> None:
        """Set the wind (and the field's angular gusts, if the plant takes them) for ``t_s``.

        Call once a tick, before the plant advances.
        """
        x = plant.states()
        plant.set_wind_ned(self.at(t_s, x))
        if self._gust_plant is not plant:  # resolved once per plant, not probed each tick
            self._gust_plant, self._gust_sink = plant, capabilities(plant).set_gust_rates_b
        set_rates = self._gust_sink
        if self._field is None or set_rates is None:
            return
        angular_ned = self.angular_rps @ self._field.track_axes_ned
        c_bn = ned_to_body(x[:, st.PHI], x[:, st.THETA], x[:, st.PSI])
        self.gust_rates_b_rps = np.einsum("nij,nj->ni", c_bn, angular_ned)
        set_rates(self.gust_rates_b_rps)

    def _frozen_field(self, scenario: Scenario, x0: np.ndarray, turb: Turbulence
                      ) -> FrozenTurbulence:
        h_ref = scenario.aircraft.height_m - self.terrain_m
        intensity = mil_f_8785c(h_ref, turb.severity, turb.wind_20ft_mps or None,
                                form=turb.model)
        offsets = np.column_stack([x0[:, st.EAST], -(x0[:, st.HEIGHT] - x0[:, st.HEIGHT].mean())])
        mean = mean_wind_ned(self.wind_spec, np.array([h_ref]))[0]
        v = scenario.aircraft.airspeed_mps
        extent = float(np.ptp(x0[:, st.NORTH])) + 2.0 * float(np.linalg.norm(mean)) * (
            scenario.duration_s)
        wind_ned = (float(mean[0]), float(mean[1]), float(mean[2]))
        return FrozenTurbulence(intensity, v, load_aircraft().span_m, self.dt_s, turb.seed,
                                offsets, v * scenario.duration_s + extent + 100.0,
                                mean_wind_ned_mps=wind_ned)

    def at(self, t_s: float, states: np.ndarray) -> np.ndarray:
        """Wind at each aircraft (N, 3) NED [m/s] for the tick at ``t_s``; call once a tick."""
        wind = mean_wind_ned(self.wind_spec, states[:, st.HEIGHT] - self.terrain_m)
        if self._field is not None:
            pos = np.column_stack([states[:, st.NORTH], states[:, st.EAST], -states[:, st.HEIGHT]])
            linear, self.angular_rps = self._field.sample(pos, t_s)
            wind += linear
        elif self._gm_sigma:
            wind += self._gm_state
            noise = self._gm_rng.standard_normal((self.n, 3))
            self._gm_state = (self._gm_phi * self._gm_state
                              + self._gm_sigma * math.sqrt(1 - self._gm_phi**2) * noise)
        for g in self.gusts:
            tau = (t_s - g.start_s) / g.duration_s
            if 0.0 <= tau <= 1.0:
                wind[g.agent - 1] += 0.5 * (1.0 - math.cos(2.0 * math.pi * tau)) * np.asarray(
                    g.amplitude_ned_mps)
        return wind
