"""The operating point and the linear models every design is made on: one trim, one linearization.

A scenario's run, a campaign's variant and the ``design`` subcommand take
their trim and their finite-difference linearization from here, each cached
on what decides it: the plant, the planet its derivative model is built for
(:data:`~xrae_jsbsim.aircraft_data.PLANETS`), the trim airspeed and height.
The linearization is made on the same derivative model as the trim, so a
WGS84 trim is linearized on the WGS84 model (before this module the lateral
design linearized the test-sphere model about a WGS84 trim).

The linear plant flies model (3) about the native aircraft's trim, of which
(3) is the linearization; it has no linearization of its own here (its
designs and certificates use :data:`controllers.paper.A_PAPER`, ``B_PAPER``).

Everything returned is shared between callers (cached): read it, never
write into its arrays.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import TYPE_CHECKING

import numpy as np

from controllers.paper import A_PAPER, AIRSPEED_TRIM_MPS, B_PAPER, INPUTS, STATES
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.operating_point import OperatingPoint

if TYPE_CHECKING:
    from controllers.full_motion import FullMotionModel
    from controllers.law3d import TurnFeedforward
    from xrae_jsbsim.analysis.linearize import Linearization

__all__ = [
    "DEFAULT_PLANET",
    "TURN_FEEDFORWARD_BANKS_DEG",
    "RunError",
    "full_motion_plant_model",
    "longitudinal_model",
    "model_linearization",
    "paper_condition_model",
    "trim_operating_point",
    "turn_feedforward",
]

#: Banks of the steady turns the full-motion law's feedforward is tabulated at [deg].
TURN_FEEDFORWARD_BANKS_DEG: tuple[float, ...] = (0.0, 10.0, 20.0, 30.0, 40.0)

#: The planet of a derivative model when none is named (the native plant's gravity).
DEFAULT_PLANET = "test_sphere"


class RunError(XraeError):
    """The scenario could not be run on this plant (no trim, design failed, bad plant)."""


@functools.lru_cache(maxsize=32)
def trim_operating_point(plant: str, airspeed_mps: float, height_m: float,
                         planet: str = DEFAULT_PLANET) -> OperatingPoint:
    """Trim of ``plant`` (on ``planet``) at ``airspeed_mps`` [m/s] and ``height_m`` [m].

    The linear plant's trim is the native aircraft's, relabelled, at 30 m/s only.

    Raises
    ------
    RunError
        The linear plant asked for another airspeed than model (3)'s.
    """
    from xrae_jsbsim.analysis.trim import trim
    from xrae_jsbsim.plants.registry import derivative_model

    if plant == "linear":
        if not math.isclose(airspeed_mps, 30.0):
            raise RunError(f"the linear plant is model (3) at 30 m/s; aircraft.airspeed_mps = "
                           f"{airspeed_mps:g} needs a nonlinear plant (native, jsbsim)")
        # Model (3) is the X-RAE1 linearized about its trim: the linear plant
        # flies about that same trim (alpha, elevator, throttle of the
        # identified aircraft), so absolute controls and limits agree.
        return dataclasses.replace(trim(derivative_model("native"), airspeed_mps, height_m),
                                   plant="linear")
    return trim(derivative_model(plant, planet), airspeed_mps, height_m)


@functools.lru_cache(maxsize=32)
def model_linearization(plant: str, airspeed_mps: float, height_m: float,
                        planet: str = DEFAULT_PLANET) -> Linearization:
    """Finite-difference linearization of ``plant``'s model on ``planet`` about its trim there.

    The trim is :func:`trim_operating_point` of the same arguments; the
    model linearized is a fresh one of the same plant and planet, so that the
    linearization is a function of (model, trim) only: JSBSim's derivatives
    carry the history of the model they are evaluated on into the last
    digits (linearizing the very model that was trimmed differs by about
    1e-11 relative). Nonlinear plants only (the linear plant is model (3)).
    """
    from xrae_jsbsim.analysis.linearize import linearize
    from xrae_jsbsim.plants.registry import derivative_model

    op = trim_operating_point(plant, airspeed_mps, height_m, planet)
    return linearize(derivative_model(plant, planet), op)


def longitudinal_model(plant: str, airspeed_mps: float, height_m: float,
                       planet: str = DEFAULT_PLANET) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) over (u, w, q, theta) and (elevator, throttle) of ``plant`` at this condition.

    Model (3) for the linear plant; the plant's own linearization otherwise.
    The arrays are the cache's: copy them before writing.
    """
    if plant == "linear":
        return A_PAPER, B_PAPER
    lon = model_linearization(plant, airspeed_mps, height_m, planet).longitudinal
    return np.asarray(lon.A, dtype=float), np.asarray(lon.B, dtype=float)


def paper_condition_model(model: str) -> tuple[np.ndarray, np.ndarray, float]:
    """(A, B, trim airspeed [m/s]) of ``model`` ("paper" or a plant) at the paper's condition.

    The paper's (3), or a nonlinear plant linearized about its trim at 30 m/s
    and the default height on the test sphere (``design --model``). Copies:
    the caller may write into them.

    Raises
    ------
    RunError
        The plant's linearization is not over the design's states and inputs.
    """
    from xrae_jsbsim.analysis.trim import DEFAULT_HEIGHT_M

    if model == "paper":
        return A_PAPER.copy(), B_PAPER.copy(), AIRSPEED_TRIM_MPS
    lin = model_linearization(model, AIRSPEED_TRIM_MPS, DEFAULT_HEIGHT_M, DEFAULT_PLANET)
    lon = lin.longitudinal
    if lon.states != STATES or lon.inputs != INPUTS:
        raise RunError(f"the {model} linearization has states {lon.states} and inputs "
                       f"{lon.inputs}; the design needs {STATES} and {INPUTS}")
    return (np.array(lon.A, dtype=float), np.array(lon.B, dtype=float),
            lin.operating_point.airspeed_mps)


@functools.lru_cache(maxsize=32)
def full_motion_plant_model(plant: str, airspeed_mps: float, height_m: float,
                            planet: str = DEFAULT_PLANET) -> FullMotionModel:
    """The model of one aircraft on the full motion (:mod:`controllers.full_motion`).

    A nonlinear plant's own: its 12-state finite differences about its trim
    (:func:`xrae_jsbsim.analysis.linearize.full_motion`). The linear plant's:
    model (3), the native aircraft's lateral linearization at the same trim, and
    the kinematic rows in closed form (:func:`controllers.full_motion.full_motion_model`).
    """
    from controllers.full_motion import full_motion_model
    from xrae_jsbsim import states as st
    from xrae_jsbsim.analysis.linearize import full_motion

    if plant != "linear":
        return full_motion(model_linearization(plant, airspeed_mps, height_m, planet))
    op = trim_operating_point(plant, airspeed_mps, height_m, planet)
    lat = model_linearization("native", airspeed_mps, height_m, planet).lateral
    x = op.state
    return full_motion_model(A_PAPER, B_PAPER, lat.A, lat.B, float(x[st.U]), float(x[st.W]),
                             float(x[st.THETA]))


@functools.lru_cache(maxsize=32)
def turn_feedforward(plant: str, airspeed_mps: float, height_m: float,
                     planet: str = DEFAULT_PLANET) -> TurnFeedforward:
    """Steady coordinated turns of ``plant`` at :data:`TURN_FEEDFORWARD_BANKS_DEG`, as
    increments on its wings-level trim (:func:`xrae_jsbsim.analysis.trim.trim_turn`).

    The linear plant flies the native aircraft's turns (model (3) is its
    linearization). Raises :class:`RunError` when a bank has no trim.
    """
    from controllers.law3d import TurnFeedforward
    from xrae_jsbsim import states as st
    from xrae_jsbsim.analysis.trim import trim_turn
    from xrae_jsbsim.errors import TrimError
    from xrae_jsbsim.plants.registry import derivative_model

    source = "native" if plant == "linear" else plant
    level = trim_operating_point(source, airspeed_mps, height_m, planet)
    keys = ("theta", "elev", "thr", "ail", "rud", "u", "v", "w")
    cols: dict[str, list[float]] = {k: [] for k in keys}
    for bank in TURN_FEEDFORWARD_BANKS_DEG:
        try:
            t = (level if bank == 0.0 else
                 trim_turn(derivative_model(source, planet), airspeed_mps, math.radians(bank),
                           height_m))
        except TrimError as exc:
            raise RunError(f"no steady turn of {plant} at {bank:g} deg bank for the slot "
                           f"law's feedforward: {exc}") from None
        cols["theta"].append(t.theta_rad - level.theta_rad)
        cols["elev"].append(t.elevator_rad - level.elevator_rad)
        cols["thr"].append(t.throttle - level.throttle)
        cols["ail"].append(getattr(t, "aileron_rad", 0.0))
        cols["rud"].append(getattr(t, "rudder_rad", 0.0))
        for k, j in (("u", st.U), ("v", st.V), ("w", st.W)):
            cols[k].append(float(t.state[j] - level.state[j]))
    return TurnFeedforward(tuple(math.radians(b) for b in TURN_FEEDFORWARD_BANKS_DEG),
                           *(tuple(cols[k]) for k in keys))
