"""The JSBSim plant on JSBSim's rotating WGS84 Earth (``aircraft.planet = "wgs84"``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.jsbsim_plant import JSBSimModel, JSBSimPlant
from xrae_jsbsim.plants.registry import derivative_model, make_plant
from xrae_jsbsim.sim.runner import operating_point
from xrae_jsbsim.sim.scenario import scenario_from_dict


@pytest.fixture(scope="module")
def wgs84() -> JSBSimModel:
    return JSBSimModel(planet="wgs84")


@pytest.fixture(scope="module")
def trims(wgs84: JSBSimModel) -> dict[str, OperatingPoint]:
    return {"test_sphere": trim(JSBSimModel()), "wgs84": trim(wgs84)}


def test_wgs84_gravity_and_state_mapping(wgs84: JSBSimModel,
                                         trims: dict[str, OperatingPoint]) -> None:
    x = trims["wgs84"].state.copy()
    x[st.NORTH], x[st.EAST], x[st.PSI] = 1234.0, -567.0, 0.7
    ac = wgs84.aircraft
    ac.write_ic(x)
    ac.settle_ic()
    # north/east through geodetic latitude and the local radii of curvature: 1e-8 m
    assert np.max(np.abs(ac.read_state() - x)) < 1e-8
    # WGS84 gravitation at the equator, 300 m (with J2), not the test planet's 9.80665
    assert wgs84.fdm["accelerations/gravity-ft_sec2"] * 0.3048 == pytest.approx(9.8133, abs=1e-3)


def test_the_rotating_earth_moves_the_trim(trims: dict[str, OperatingPoint]) -> None:
    sphere, earth = trims["test_sphere"], trims["wgs84"]
    assert earth.residual < 1e-9
    # centrifugal relief at the equator (omega^2 R = 0.034 m/s^2) minus J2's extra
    # gravitation: less lift needed, so a lower alpha and a little less drag
    assert math.degrees(earth.alpha_rad - sphere.alpha_rad) == pytest.approx(-0.0126, abs=5e-4)
    assert math.degrees(earth.elevator_rad - sphere.elevator_rad) == pytest.approx(0.0117,
                                                                                 abs=5e-4)
    assert earth.throttle - sphere.throttle == pytest.approx(-0.00081, abs=5e-5)


@pytest.mark.parametrize(("planet", "start", "height_span_m"),
                         [("wgs84", "wgs84", 0.01), ("wgs84", "test_sphere", 0.6)])
def test_open_loop_on_wgs84(trims: dict[str, OperatingPoint], planet: str, start: str,
                            height_span_m: float) -> None:
    """60 s without control: its own trim holds; the test sphere's trim drifts."""
    plant = JSBSimPlant(trims[start], 1, 120.0, planet=planet)
    heights = []
    for _ in range(60 * 40):
        plant.step(3)
        heights.append(plant.states()[0, st.HEIGHT])
    span = max(heights) - min(heights)
    assert span < height_span_m  # measured 0.004 m and 0.54 m
    if start != planet:
        assert span > 0.3


def test_planet_choice_is_checked() -> None:
    op = trim(JSBSimModel())
    with pytest.raises(XraeError, match="needs the jsbsim plant"):
        make_plant("native", op, 1, 120.0, planet="wgs84")
    with pytest.raises(XraeError, match="needs the jsbsim plant"):
        derivative_model("native", "wgs84")
    with pytest.raises(XraeError, match="unknown planet 'mars'"):
        derivative_model("jsbsim", "mars")


def test_the_scenario_key_reaches_the_trim(trims: dict[str, OperatingPoint]) -> None:
    s = scenario_from_dict({"name": "p", "duration_s": 1.0, "plants": ["jsbsim"],
                            "aircraft": {"planet": "wgs84"}})
    assert s.aircraft.planet == "wgs84" and s.aircraft.terrain_height_m == 0.0
    assert operating_point(s, "jsbsim").alpha_rad == pytest.approx(trims["wgs84"].alpha_rad,
                                                                   abs=1e-12)
