"""The linear plant's lateral-directional and position model (issue 27).

Model (3) is longitudinal only. For a formation in three dimensions the
linear plant also flies, per aircraft,

- the lateral deviations ``y = (v, p, r, phi)`` on a linear model
  ``y' = A_lat y_air + B_lat (c - c0)`` (aileron, rudder), the aerodynamic
  v column acting on ``v - v_wind`` (the wind's body-y component at the
  aircraft's heading), with the aircraft file's servo lag in front of both
  surfaces when the actuators are realistic; advanced exactly by the
  zero-order-hold transition matrix, as the longitudinal part;
- the heading and the position by the kinematics, not linearized, so that a
  turn through 90 degrees flies as a turn: ``psi' = (q sin(phi) + r cos(phi)) /
  cos(theta)`` and the ground velocity ``R(phi, theta, psi) (u, v, w)`` for north
  and east (height stays the longitudinal model's linear row), by the
  midpoint rule over each physics step.

Built with the lateral data the caller passes (the testbed: the native
aircraft's finite-difference lateral model at the same trim). Without it the
linear plant is model (3) exactly as before (its lateral columns stay zero).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from xrae_jsbsim import states as st
from xrae_jsbsim.errors import XraeError

__all__ = ["LateralMotion"]

# Columns of y = [v, p, r, phi, (d_aileron, d_rudder)]; held inputs [d_ail, d_rud, v_wind].
_YV, _YP, _YR, _YPHI = range(4)


class LateralMotion:
    """N aircraft's lateral deviations, heading and horizontal position (module docstring).

    Parameters
    ----------
    A_lat, B_lat
        (v, p, r, phi) -> (aileron, rudder), 4x4 / 4x2.
    n_aircraft, physics_hz
        Aircraft and integration rate [Hz].
    surface_lag_rps
        The servos' first-order lag [1/s] of both surfaces, or None (ideal).
    """

    def __init__(self, A_lat: np.ndarray, B_lat: np.ndarray, n_aircraft: int,
                 physics_hz: float, surface_lag_rps: float | None) -> None:
        A = np.asarray(A_lat, dtype=float)
        B = np.asarray(B_lat, dtype=float)
        if A.shape != (4, 4) or B.shape != (4, 2) or not (
                np.isfinite(A).all() and np.isfinite(B).all()):
            raise XraeError(f"the linear plant's lateral model must be finite 4x4 / 4x2 over "
                            f"(v, p, r, phi) and (aileron, rudder), got {A.shape} / {B.shape}")
        n = 4 if surface_lag_rps is None else 6
        F = np.zeros((n, n))
        G = np.zeros((n, 3))
        F[:4, :4] = A
        if surface_lag_rps is None:
            G[:4, :2] = B
        else:
            w = float(surface_lag_rps)
            F[:4, 4:6] = B
            F[4:6, 4:6] = -w * np.eye(2)
            G[4:6, :2] = w * np.eye(2)
        G[:4, 2] = -A[:, _YV]  # the aerodynamic v column acts on v - v_wind
        M = np.zeros((n + 3, n + 3))
        M[:n, :n], M[:n, n:] = F, G
        E = scipy.linalg.expm(M / float(physics_hz))
        self._phi_t, self._gamma_t = E[:n, :n].T.copy(), E[:n, n:].T.copy()
        self._h = 1.0 / float(physics_hz)
        self.lagged = surface_lag_rps is not None
        self.y = np.zeros((n_aircraft, n))
        self.inputs = np.zeros((n_aircraft, 3))
        self.north_m = np.zeros(n_aircraft)
        self.east_m = np.zeros(n_aircraft)
        self.psi_rad = np.zeros(n_aircraft)

    def set_initial(self, x: np.ndarray) -> None:
        """Lateral columns, heading and position of full states (N, 12)."""
        self.y[:, :4] = x[:, [st.V, st.P, st.R, st.PHI]]
        self.north_m[:] = x[:, st.NORTH]
        self.east_m[:] = x[:, st.EAST]
        self.psi_rad[:] = x[:, st.PSI]

    def set_surfaces(self, d_aileron: np.ndarray, d_rudder: np.ndarray) -> None:
        """Hold the applied aileron and rudder deviations from trim [rad]."""
        self.inputs[:, 0] = d_aileron
        self.inputs[:, 1] = d_rudder

    def set_wind(self, wind_ned_mps: np.ndarray) -> None:
        """Hold the wind's body-y component at each aircraft's heading (wings level)."""
        s, c = np.sin(self.psi_rad), np.cos(self.psi_rad)
        self.inputs[:, 2] = -s * wind_ned_mps[:, 0] + c * wind_ned_mps[:, 1]

    def surfaces(self) -> np.ndarray:
        """(d_aileron, d_rudder) the aircraft flies with [rad] (N, 2): the lags' outputs."""
        return self.y[:, 4:6].copy() if self.lagged else self.inputs[:, :2].copy()

    @staticmethod
    def _rates(lon: np.ndarray, y: np.ndarray, psi: np.ndarray) -> tuple[np.ndarray, ...]:
        """(psi', north', east') of the kinematics at (u, w, q, theta) ``lon`` (N, 4), ``y``."""
        u, w, q, theta = lon.T
        v, r, phi = y[:, _YV], y[:, _YR], y[:, _YPHI]
        sf, cf = np.sin(phi), np.cos(phi)
        st_, ct = np.sin(theta), np.cos(theta)
        x_h = u * ct + (v * sf + w * cf) * st_
        y_h = v * cf - w * sf
        sp, cp = np.sin(psi), np.cos(psi)
        return (q * sf + r * cf) / ct, x_h * cp - y_h * sp, x_h * sp + y_h * cp

    def step(self, lon_before: np.ndarray, lon_after: np.ndarray, moving: np.ndarray) -> None:
        """One physics step, given the longitudinal (u, w, q, theta) absolute before and after
        it (N, 4) and which aircraft move (not crashed)."""
        y0 = self.y
        y1 = y0 @ self._phi_t + self.inputs @ self._gamma_t
        mid_lon = 0.5 * (lon_before + lon_after)
        mid_y = 0.5 * (y0 + y1)
        psi_dot0, _, _ = self._rates(lon_before, y0, self.psi_rad)
        psi_mid = self.psi_rad + 0.5 * self._h * psi_dot0
        psi_dot, n_dot, e_dot = self._rates(mid_lon, mid_y, psi_mid)
        keep = ~moving
        y1[keep] = y0[keep]
        self.y = y1
        h = np.where(moving, self._h, 0.0)
        self.psi_rad = self.psi_rad + h * psi_dot
        self.north_m = self.north_m + h * n_dot
        self.east_m = self.east_m + h * e_dot

    def write(self, out: np.ndarray) -> None:
        """Put the lateral columns, heading (wrapped to +-pi) and position into states (N, 12)."""
        out[:, [st.V, st.P, st.R, st.PHI]] = self.y[:, :4]
        out[:, st.PSI] = (self.psi_rad + math.pi) % (2.0 * math.pi) - math.pi
        out[:, st.NORTH] = self.north_m
        out[:, st.EAST] = self.east_m
