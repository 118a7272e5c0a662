"""Trim for straight, level, wings-level flight, for any plant.

The unknowns are the angle of attack alpha (= pitch angle theta in level
flight without wind), the elevator and the throttle; the equations are
u_dot = w_dot = q_dot = 0 evaluated by the plant's
:meth:`~xrae_jsbsim.plants.protocol.DerivativeModel.derivatives`. The native model and
JSBSim are trimmed by this same routine.

A condition that cannot be trimmed raises :class:`~xrae_jsbsim.errors.TrimError`
naming the limit that was hit (lift coefficient, throttle, elevator).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from scipy.optimize import root

from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import AircraftData, load_aircraft
from xrae_jsbsim.atmosphere import density_kgm3
from xrae_jsbsim.errors import TrimError
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.protocol import DerivativeModel

__all__ = [
    "DEFAULT_AIRSPEED_MPS",
    "DEFAULT_HEIGHT_M",
    "TRIM_TOLERANCE",
    "level_flight_state",
    "trim",
]

#: Default trim condition: the paper's VT0 = 30 m/s, at 300 m in the ISA [assumed height].
DEFAULT_AIRSPEED_MPS = 30.0
DEFAULT_HEIGHT_M = 300.0
#: Largest acceleration left at a converged trim [m/s^2 and rad/s^2].
TRIM_TOLERANCE = 1e-9


def level_flight_state(airspeed_mps: float, height_m: float, alpha_rad: float) -> np.ndarray:
    """Full state (12,) of straight level flight heading north with theta = alpha."""
    x = np.zeros(st.N_STATES)
    x[st.HEIGHT] = height_m
    x[st.U] = airspeed_mps * math.cos(alpha_rad)
    x[st.W] = airspeed_mps * math.sin(alpha_rad)
    x[st.THETA] = alpha_rad
    return x


def _accelerations(model: DerivativeModel, airspeed_mps: float, height_m: float,
                   z: np.ndarray) -> np.ndarray:
    alpha, elevator, throttle = z
    u = np.zeros(st.N_CONTROLS)
    u[st.ELEVATOR] = elevator
    u[st.THROTTLE] = throttle
    xdot = model.derivatives(level_flight_state(airspeed_mps, height_m, alpha), u)
    return np.array([xdot[st.U], xdot[st.W], xdot[st.Q]])


def _not_converged(condition: str, alpha_rad: float, aero: Mapping[str, float],
                   message: str) -> TrimError:
    """Why the solver found no trim: the stall when the static lift reached CL_max."""
    cl_reached = aero["CL0"] + aero["CL_alpha"] * alpha_rad
    if cl_reached >= aero["CL_max"]:
        return TrimError(
            f"no trim at {condition}: the wing stalls before it carries the weight "
            f"(CL {cl_reached:.2f} at alpha {math.degrees(alpha_rad):.1f} deg reaches CL_max "
            f"{aero['CL_max']:.2f} with the elevator the pitch balance needs); fly faster"
        )
    return TrimError(f"no trim at {condition}: solver did not converge ({message})")


def trim(
    model: DerivativeModel,
    airspeed_mps: float = DEFAULT_AIRSPEED_MPS,
    height_m: float = DEFAULT_HEIGHT_M,
    data: AircraftData | None = None,
) -> OperatingPoint:
    """Trim ``model`` in straight level flight at ``airspeed_mps`` and ``height_m``.

    Parameters
    ----------
    model
        Any plant's derivative model (native, JSBSim, ...).
    airspeed_mps
        True airspeed [m/s].
    height_m
        Height above mean sea level [m].
    data
        Aircraft numbers for the limit checks (read from aircraft/xrae1/ when omitted).

    Raises
    ------
    TrimError
        When the lift needed exceeds CL_max, or the throttle or elevator
        needed lies outside its limits, or the solver does not converge.
    """
    if not (math.isfinite(airspeed_mps) and airspeed_mps > 0.0):
        raise TrimError(f"airspeed must be a positive number of m/s, got {airspeed_mps}")
    if not (math.isfinite(height_m) and -500.0 <= height_m <= 20000.0):
        raise TrimError(f"height must be between -500 and 20000 m, got {height_m}")
    ac = load_aircraft() if data is None else data
    condition = f"{airspeed_mps:g} m/s at {height_m:g} m"

    rho = float(density_kgm3(height_m))
    qbar_s = 0.5 * rho * airspeed_mps**2 * ac.wing_area_m2
    cl_needed = ac.mass_kg * ac.gravity_mps2(height_m) / qbar_s
    cl_max = ac.aero["CL_max"]
    if cl_needed > cl_max:
        raise TrimError(
            f"no trim at {condition}: required lift coefficient {cl_needed:.2f} "
            f"exceeds CL_max {cl_max:.2f} (fly faster than "
            f"{airspeed_mps * math.sqrt(cl_needed / cl_max):.1f} m/s)"
        )

    a = ac.aero
    alpha0 = (cl_needed - a["CL0"]) / a["CL_alpha"]
    z0 = np.array([alpha0, 0.0, 0.5])
    sol = root(lambda z: _accelerations(model, airspeed_mps, height_m, z), z0,
               method="hybr", options={"xtol": 1e-13})
    alpha, elevator, throttle = (float(v) for v in sol.x)
    residual = float(np.max(np.abs(_accelerations(model, airspeed_mps, height_m, sol.x))))
    if not sol.success and residual > 1e-6:
        raise _not_converged(condition, alpha, a, str(sol.message))
    thrust_full_n = ac.thrust_n(1.0, airspeed_mps, rho)
    if thrust_full_n <= 0.0:
        raise TrimError(
            f"no trim at {condition}: the propeller gives no thrust at this airspeed "
            f"(full-throttle thrust {thrust_full_n:.1f} N: it windmills); fly slower"
        )
    if throttle > 1.0:
        raise TrimError(
            f"no trim at {condition}: required throttle {throttle:.2f} exceeds the maximum 1.0 "
            f"(drag exceeds the full-throttle thrust {thrust_full_n:.1f} N at this airspeed)"
        )
    if throttle < 0.0:
        raise TrimError(
            f"no trim at {condition}: required throttle {throttle:.2f} is below idle 0.0 "
            "(the aircraft would need reverse thrust)"
        )
    if abs(elevator) > ac.elevator_max_rad:
        raise TrimError(
            f"no trim at {condition}: required elevator {math.degrees(elevator):.1f} deg "
            f"exceeds the limit +/-{math.degrees(ac.elevator_max_rad):.1f} deg"
        )
    cl_static = a["CL0"] + a["CL_alpha"] * alpha
    if cl_static > cl_max:
        raise TrimError(
            f"no trim at {condition}: the wing would be stalled "
            f"(CL {cl_static:.2f} > CL_max {cl_max:.2f})"
        )
    return OperatingPoint(
        airspeed_mps=float(airspeed_mps),
        height_m=float(height_m),
        alpha_rad=alpha,
        elevator_rad=elevator,
        throttle=throttle,
        residual=residual,
        plant=model.name,
    )
