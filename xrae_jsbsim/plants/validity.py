"""Where a plant's aircraft stands against the model's limits: range of validity and ground.

Two plant-side facts a run must not hide:

- **Range of validity.** The aerodynamic model of aircraft/xrae1/xrae1.xml
  is meant for an angle of attack in ``AircraftData.alpha_valid_rad`` and a
  sideslip within ``+/- AircraftData.beta_valid_rad`` (attached flow, the
  stall and early separated flow; linear lateral derivatives). Outside, the
  plants still integrate, but the numbers are no longer the aircraft's.
- **Ground.** Terrain at ``terrain_height_m`` above mean sea level (flat, 0 m
  by default). An aircraft whose height reaches it has *crashed*: the plant
  stops integrating it and holds its last state with the height on the
  terrain, so no aircraft ever flies underground.

Both nonlinear plants offer the same three methods on top of the
:class:`~xrae_jsbsim.plants.protocol.Plant` protocol, from their common
core (:class:`~xrae_jsbsim.plants.core.NonlinearPlantCore`):
``aero_angles_rad()`` (N, 2), ``outside_validity()`` (N,) and ``crashed()``
(N,); this module holds the shared arithmetic, with the air-relative body
velocity (:func:`air_velocity_b_mps`) that the plants' airspeeds use too.
"""

from __future__ import annotations

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import AircraftData
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.frames import ned_to_body

__all__ = ["DEFAULT_TERRAIN_HEIGHT_M", "aero_angles_rad", "air_velocity_b_mps",
           "check_above_terrain", "outside_validity"]

#: Terrain height above mean sea level [m] when a scenario names none.
DEFAULT_TERRAIN_HEIGHT_M = 0.0


def air_velocity_b_mps(states: np.ndarray, wind_ned_mps: np.ndarray) -> np.ndarray:
    """Air-relative body velocity (u, v, w) - C_bn wind (N, 3) [m/s] of states (N, 12).

    In still air (every wind component 0, the common case) the body velocity
    itself, without the rotation: then a view of ``states``, to read, not to
    write into.
    """
    x = np.asarray(states, dtype=float)
    if x.ndim == 1:
        x = x[None, :]
    v_air = x[:, st.U:st.W + 1]
    wind = np.asarray(wind_ned_mps, dtype=float)
    if wind.any():
        c_bn = ned_to_body(x[:, st.PHI], x[:, st.THETA], x[:, st.PSI])
        v_air = v_air - np.einsum("nij,nj->ni", c_bn, np.broadcast_to(wind, (x.shape[0], 3)))
    return v_air


def aero_angles_rad(states: np.ndarray, wind_ned_mps: np.ndarray) -> np.ndarray:
    """Angle of attack and sideslip (N, 2) [rad] of full states (N, 12) in a wind (N, 3).

    alpha = atan2(w_a, u_a), beta = atan2(v_a, sqrt(u_a^2 + w_a^2)) of the
    air-relative body velocity, as both plants compute them.
    """
    v_air = air_velocity_b_mps(states, wind_ned_mps)
    ua, va, wa = v_air[:, 0], v_air[:, 1], v_air[:, 2]
    return np.column_stack((np.arctan2(wa, ua), np.arctan2(va, np.hypot(ua, wa))))


def outside_validity(angles_rad: np.ndarray, data: AircraftData) -> np.ndarray:
    """Which rows of (alpha, beta) (N, 2) [rad] leave the model's range of validity (N,)."""
    a = np.atleast_2d(np.asarray(angles_rad, dtype=float))
    lo, hi = data.alpha_valid_rad
    return (a[:, 0] < lo) | (a[:, 0] > hi) | (np.abs(a[:, 1]) > data.beta_valid_rad)


def check_above_terrain(states: np.ndarray, terrain_height_m: float) -> float:
    """Return ``terrain_height_m`` [m] after checking every start state (N, 12) is above it.

    Raises
    ------
    XraeError
        The terrain height is not a finite number, or an aircraft would
        start at or below it.
    """
    terrain = float(terrain_height_m)
    if not np.isfinite(terrain):
        raise XraeError(f"terrain height must be a finite number of metres, got {terrain}")
    heights = np.asarray(states, dtype=float)[:, st.HEIGHT]
    low = np.flatnonzero(heights <= terrain)
    if low.size:
        raise XraeError(
            f"aircraft {low.tolist()} would start at or below the terrain ({terrain:g} m): "
            f"lowest start height {heights.min():g} m; raise the trim height or the offsets"
        )
    return terrain
