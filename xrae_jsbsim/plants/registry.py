"""Choose a plant by name: "native", "jsbsim" or "linear".

One place maps the names users type (CLI ``--plant``, scenario ``plant``)
to the classes, so trim, linearize and the runner never import a plant
directly. JSBSim is imported only when asked for.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from xrae_jsbsim.aircraft_data import PLANETS, ActuatorData, AircraftData, load_aircraft
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.protocol import DerivativeModel, Plant
from xrae_jsbsim.plants.validity import DEFAULT_TERRAIN_HEIGHT_M

__all__ = ["NONLINEAR_PLANTS", "PLANT_NAMES", "derivative_model", "make_plant"]

#: Every plant name, in the order the CLI and the paper's claims list them (model (3) first).
PLANT_NAMES: tuple[str, ...] = ("linear", "native", "jsbsim")
#: Plants that can be trimmed and linearized (the linear one is a linearization).
NONLINEAR_PLANTS: tuple[str, ...] = ("native", "jsbsim")


def _unknown(name: str, valid: tuple[str, ...]) -> XraeError:
    return XraeError(f"unknown plant {name!r}; choose one of {', '.join(valid)}")


def _check_planet(name: str, planet: str) -> None:
    if planet not in PLANETS:
        raise XraeError(f"unknown planet {planet!r}; choose one of {', '.join(PLANETS)}")
    if planet != "test_sphere" and name != "jsbsim":
        raise XraeError(f"planet {planet!r} needs the jsbsim plant: the {name} plant flies a "
                        "flat Earth with the test planet's gravity (planet = \"test_sphere\")")


def _with_actuators(actuator_data: ActuatorData | None) -> AircraftData | None:
    """The aircraft file's data with ``actuator_data`` in place of its own (None: unchanged)."""
    if actuator_data is None:
        return None
    return replace(load_aircraft(), actuators=actuator_data)


def derivative_model(name: str, planet: str = "test_sphere") -> DerivativeModel:
    """The single-aircraft derivative model of a nonlinear plant, for trim and linearize.

    ``planet`` (:data:`~xrae_jsbsim.aircraft_data.PLANETS`) other than the
    test sphere needs the JSBSim plant.
    """
    _check_planet(name, planet)
    if name == "native":
        from xrae_jsbsim.plants.native_model import NativeModel

        return NativeModel()
    if name == "jsbsim":
        from xrae_jsbsim.plants.jsbsim_plant import JSBSimModel

        return JSBSimModel(planet=planet)
    raise _unknown(name, NONLINEAR_PLANTS)


def make_plant(
    name: str,
    operating_point: OperatingPoint,
    n_aircraft: int,
    physics_hz: float,
    initial_states: np.ndarray | None = None,
    actuators: str = "ideal",
    planet: str = "test_sphere",
    terrain_height_m: float = DEFAULT_TERRAIN_HEIGHT_M,
    actuator_data: ActuatorData | None = None,
    linear_lateral: tuple[np.ndarray, np.ndarray] | None = None,
) -> Plant:
    """Build N aircraft of plant ``name`` starting at ``operating_point``.

    ``initial_states`` (N, 12) are full states; default every aircraft at trim.
    For "linear", the model is (3) about ``operating_point``, with the
    aircraft's servo and motor lags in front of it when ``actuators`` is
    "realistic" (no rate limits: a linear model). ``planet``
    other than the test sphere needs the JSBSim plant. Every plant has flat
    terrain at ``terrain_height_m``: an aircraft that reaches it has crashed.
    ``actuator_data``: the servo and motor dynamics the plants fly with
    ``actuators="realistic"`` (the linear plant: the lags only); default the
    aircraft file's. ``linear_lateral``: the linear plant's lateral model
    (A_lat, B_lat) for a formation in three dimensions (its lateral motion,
    heading and position: :mod:`xrae_jsbsim.plants.linear_lateral`); ignored
    by the nonlinear plants.
    """
    _check_planet(name, planet)
    if name == "native":
        from xrae_jsbsim.plants.native_plant import NativePlant

        return NativePlant(operating_point, n_aircraft, physics_hz, initial_states,
                           data=_with_actuators(actuator_data),
                           actuators=actuators, terrain_height_m=terrain_height_m)
    if name == "jsbsim":
        from xrae_jsbsim.plants.jsbsim_plant import JSBSimPlant

        return JSBSimPlant(operating_point, n_aircraft, physics_hz, initial_states,
                           data=_with_actuators(actuator_data),
                           actuators=actuators, planet=planet,
                           terrain_height_m=terrain_height_m)
    if name == "linear":
        from xrae_jsbsim.plants.linear_plant import LinearPlant

        return LinearPlant(operating_point, n_aircraft, physics_hz,
                           initial_states=initial_states, actuators=actuators,
                           actuator_data=actuator_data, terrain_height_m=terrain_height_m,
                           lateral_model=linear_lateral)
    raise _unknown(name, PLANT_NAMES)
