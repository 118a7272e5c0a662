"""Ground contact ends a flight as crashed; the aerodynamic model's range of validity."""

from __future__ import annotations

import math

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import load_aircraft
from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.jsbsim_plant import JSBSimPlant
from xrae_jsbsim.plants.native_model import NativeModel
from xrae_jsbsim.plants.native_plant import NativePlant
from xrae_jsbsim.plants.validity import aero_angles_rad, outside_validity

PLANTS = [NativePlant, JSBSimPlant]
TERRAIN_M = 280.0


@pytest.fixture(scope="module")
def op() -> OperatingPoint:
    return trim(NativeModel())


def _glide(plant_cls: type, op: OperatingPoint) -> tuple[object, float, float, list[float]]:
    """Aircraft 0 glides with the motor off, aircraft 1 holds trim; 60 s at most."""
    plant = plant_cls(op, 2, 120.0, terrain_height_m=TERRAIN_M)
    u = np.tile(op.controls, (2, 1))
    u[0, st.THROTTLE] = 0.0
    plant.set_controls(u)
    lowest, t_contact, held = math.inf, math.nan, []
    for _ in range(60 * 40):
        plant.step(3)
        x = plant.states()
        lowest = min(lowest, float(x[:, st.HEIGHT].min()))
        if plant.crashed()[0]:
            if math.isnan(t_contact):
                t_contact = plant.time_s
            held.append(float(x[0, st.NORTH]))
    return plant, lowest, t_contact, held


@pytest.mark.parametrize("plant_cls", PLANTS)
def test_a_glide_ends_on_the_ground_as_crashed(plant_cls: type, op: OperatingPoint) -> None:
    plant, lowest, t_contact, held = _glide(plant_cls, op)
    assert plant.crashed().tolist() == [True, False]
    assert lowest >= TERRAIN_M  # never underground (the issue saw -49 m)
    assert plant.states()[0, st.HEIGHT] == TERRAIN_M
    # 20 m lost in the motor-off phugoid dive: contact after 12.2 s, and it stays put
    assert t_contact == pytest.approx(12.2, abs=0.1)
    assert max(held) - min(held) == 0.0
    assert plant.states()[1, st.HEIGHT] == pytest.approx(300.0, abs=0.05)  # the other flies on


def test_both_plants_touch_down_on_the_same_physics_step(op: OperatingPoint) -> None:
    _, _, t_native, _ = _glide(NativePlant, op)
    _, _, t_jsbsim, _ = _glide(JSBSimPlant, op)
    assert abs(t_native - t_jsbsim) <= 1.0 / 40.0  # within a control tick (3 physics steps)


@pytest.mark.parametrize("plant_cls", PLANTS)
def test_a_start_below_the_terrain_is_refused(plant_cls: type, op: OperatingPoint) -> None:
    with pytest.raises(XraeError, match="at or below the terrain"):
        plant_cls(op, 1, 120.0, terrain_height_m=301.0)


def test_validity_range_of_the_model() -> None:
    data = load_aircraft()
    assert math.degrees(data.alpha_valid_rad[0]) == pytest.approx(-25.0, abs=1e-5)
    assert math.degrees(data.alpha_valid_rad[1]) == pytest.approx(30.0, abs=1e-5)
    x = np.zeros((4, st.N_STATES))
    for row, (alpha_deg, beta_deg) in zip(x, [(-4.9, 0.0), (35.0, 0.0), (0.0, 25.0), (-26.0, 0.0)],
                                          strict=True):
        a, b = math.radians(alpha_deg), math.radians(beta_deg)
        row[st.U:st.W + 1] = 30.0 * np.array([math.cos(a) * math.cos(b), math.sin(b),
                                              math.sin(a) * math.cos(b)])
    angles = aero_angles_rad(x, np.zeros(3))
    assert np.degrees(angles[:, 0]) == pytest.approx([-4.9, 35.0, 0.0, -26.0], abs=1e-9)
    assert np.degrees(angles[:, 1]) == pytest.approx([0.0, 0.0, 25.0, 0.0], abs=1e-9)
    assert outside_validity(angles, data).tolist() == [False, True, True, True]


@pytest.mark.parametrize("plant_cls", PLANTS)
def test_plants_report_leaving_the_range_of_validity(plant_cls: type, op: OperatingPoint) -> None:
    plant = plant_cls(op, 2, 120.0)
    assert plant.outside_validity().tolist() == [False, False]
    # a 20 m/s downdraught (sinking air) on aircraft 1 takes it to alpha -38.6 deg
    plant.set_wind_ned(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 20.0]]))
    assert plant.outside_validity().tolist() == [False, True]
    assert math.degrees(plant.aero_angles_rad()[1, 0]) == pytest.approx(-38.6, abs=0.5)
