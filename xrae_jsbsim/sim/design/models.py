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
    from xrae_jsbsim.analysis.linearize import Linearization

__all__ = [
    "DEFAULT_PLANET",
    "RunError",
    "longitudinal_model",
    "model_linearization",
    "paper_condition_model",
    "trim_operating_point",
]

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
