"""JSBSim's own tools on the X-RAE1: its trimmer and its linearization, in SI and our variables.

:func:`jsbsim_trimmer` runs ``FGFDMExec::do_trim`` (full or longitudinal);
:func:`jsbsim_linearization` runs ``FGLinearization`` and changes its
variables into the project's. The cross-check (:mod:`.crosscheck`) and the
envelope (:mod:`.envelope`) compare them with our trim and finite differences.
"""

from __future__ import annotations

import math

import jsbsim
import numpy as np

from xrae_jsbsim.aircraft_data import FT
from xrae_jsbsim.analysis.linearize import (
    LATERAL_INPUTS,
    LATERAL_STATES,
    LONGITUDINAL_INPUTS,
    LONGITUDINAL_STATES,
    LinearModel,
)
from xrae_jsbsim.analysis.trim import DEFAULT_AIRSPEED_MPS, DEFAULT_HEIGHT_M
from xrae_jsbsim.errors import TrimError
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.jsbsim_plant import JSBSimModel

__all__ = ["jsbsim_linearization", "jsbsim_trimmer", "write_trim_state"]


def write_trim_state(model: JSBSimModel, op: OperatingPoint) -> None:
    """Set the model's FDM to the state and controls of ``op`` (run_ic until settled)."""
    ac = model.aircraft
    ac.write_ic(op.state)
    ac.write_controls(op.controls, force=True)
    ac.settle_ic()


def jsbsim_trimmer(model: JSBSimModel, airspeed_mps: float = DEFAULT_AIRSPEED_MPS,
                   height_m: float = DEFAULT_HEIGHT_M, mode: int = 1) -> tuple[float, float, float]:
    """Trim with JSBSim's own trimmer, ``do_trim(mode)``.

    ``mode`` 1 is JSBSim's full trim (all six accelerations, with alpha,
    throttle, pitch trim, beta, phi, aileron and rudder), 0 the longitudinal
    one. Both need the aircraft file's ``<alphalimits>`` wherever trim alpha
    is below -5 deg (JSBSim's default range is -5..20 deg).

    Returns
    -------
    alpha_rad, elevator_rad, throttle
        The elevator is ``fcs/elevator-pos-rad``: JSBSim's trimmer moves
        ``fcs/pitch-trim-cmd-norm``, not the elevator command.

    Raises
    ------
    TrimError
        JSBSim's trimmer did not converge.
    """
    fdm = model.fdm
    # Start from level flight at zero alpha, elevator and half throttle.
    write_trim_state(model, OperatingPoint(airspeed_mps, height_m, 0.0, 0.0, 0.5, 0.0,
                                            model.name))
    try:
        fdm.do_trim(int(mode))
    except jsbsim.TrimFailureError as exc:
        raise TrimError(f"JSBSim's trimmer (mode {mode}) failed at {airspeed_mps:g} m/s, "
                        f"{height_m:g} m: {exc}") from exc
    return (float(fdm["aero/alpha-rad"]), float(fdm["fcs/elevator-pos-rad"]),
            float(fdm["fcs/throttle-cmd-norm"]))


def _jsbsim_matrices(model: JSBSimModel, op: OperatingPoint) -> tuple[
        np.ndarray, np.ndarray, tuple[str, ...], tuple[str, ...]]:
    write_trim_state(model, op)
    fdm = model.fdm
    # FGLinearization re-initializes the FDM for each perturbation; with
    # integration suspended those initializations do not advance the state.
    fdm.suspend_integration()
    try:
        lin = jsbsim.FGLinearization(fdm)
        A, B = np.array(lin.system_matrix), np.array(lin.input_matrix)
        x_names, u_names = tuple(lin.x_names), tuple(lin.u_names)
    finally:
        fdm.resume_integration()
    return A, B, x_names, u_names


def jsbsim_linearization(model: JSBSimModel, op: OperatingPoint) -> tuple[LinearModel,
                                                                            LinearModel]:
    """JSBSim's own ``FGLinearization`` about ``op``, in the project's variables.

    JSBSim's states are Vt [ft/s], alpha, theta, q, beta, phi, p, psi, r, ...
    and its inputs normalized commands. With no wind, u = Vt cos(alpha),
    w = Vt sin(alpha) and (beta = 0 at trim) v = Vt beta to first order, so
    with S = d(u, w, q, theta)/d(Vt, alpha, theta, q): A = S A_J S^-1 and
    B = S B_J N, N the command-per-radian scaling.

    Returns
    -------
    longitudinal, lateral
        (u, w, q, theta; elevator, throttle) and (v, p, r, phi; aileron, rudder).
    """
    A_J, B_J, x_names, u_names = _jsbsim_matrices(model, op)
    xi = {n: i for i, n in enumerate(x_names)}
    ui = {n: i for i, n in enumerate(u_names)}
    vt = op.airspeed_mps
    a = op.alpha_rad
    lim = model.data

    # Longitudinal: JSBSim (Vt [m/s], alpha, theta, q) -> (u, w, q, theta).
    lon_j = [xi["Vt"], xi["Alpha"], xi["Theta"], xi["Q"]]
    unit = np.diag([FT, 1.0, 1.0, 1.0])  # Vt in m/s
    A_lon = unit @ A_J[np.ix_(lon_j, lon_j)] @ np.linalg.inv(unit)
    B_lon = unit @ B_J[np.ix_(lon_j, [ui["DeCmd"], ui["ThtlCmd"]])]
    B_lon = B_lon @ np.diag([1.0 / lim.elevator_max_rad, 1.0])
    S = np.array([
        [math.cos(a), -vt * math.sin(a), 0.0, 0.0],
        [math.sin(a), vt * math.cos(a), 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [0.0, 0.0, 1.0, 0.0],
    ])
    lon = LinearModel(A=S @ A_lon @ np.linalg.inv(S), B=S @ B_lon,
                      states=LONGITUDINAL_STATES, inputs=LONGITUDINAL_INPUTS)

    # Lateral: JSBSim (beta, p, r, phi) -> (v, p, r, phi), v = Vt beta.
    lat_j = [xi["Beta"], xi["P"], xi["R"], xi["Phi"]]
    T = np.diag([vt, 1.0, 1.0, 1.0])
    B_lat = B_J[np.ix_(lat_j, [ui["DaCmd"], ui["DrCmd"]])]
    B_lat = B_lat @ np.diag([1.0 / lim.aileron_max_rad, 1.0 / lim.rudder_max_rad])
    lat = LinearModel(A=T @ A_J[np.ix_(lat_j, lat_j)] @ np.linalg.inv(T), B=T @ B_lat,
                      states=LATERAL_STATES, inputs=LATERAL_INPUTS)
    return lon, lat
