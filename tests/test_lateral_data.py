"""The lateral-directional set of aircraft/xrae1/xrae1.xml is physically consistent.

Conventions of the file: aileron positive rolls right, rudder positive yaws
the nose left; body axes x forward, y right, z down. A fin above (z < 0) and
behind (x < 0) the CG pushed to +y by positive rudder gives a yawing moment
N = x Y < 0 (nose left) and a rolling moment L = -z Y > 0 (right wing down).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from xrae_jsbsim.aircraft_data import AircraftData, load_aircraft
from xrae_jsbsim.analysis.linearize import Linearization, linearize
from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.plants.native_model import NativeModel


@pytest.fixture(scope="module")
def data() -> AircraftData:
    return load_aircraft()


@pytest.fixture(scope="module")
def lin() -> Linearization:
    model = NativeModel()
    return linearize(model, trim(model))


def test_aileron_rolls_right_with_adverse_yaw(data: AircraftData) -> None:
    a = data.aero
    assert a["Cl_da"] > 0  # positive aileron rolls right
    assert a["Cn_da"] < 0  # adverse: the nose yaws away from the roll


def test_aileron_roll_authority_well_above_the_rudders(data: AircraftData) -> None:
    a = data.aero
    assert abs(a["Cl_da"]) >= 10 * abs(a["Cl_dr"])  # here 0.17 / 0.0024 = 71


def test_rudder_signs_fit_a_fin_above_and_behind_the_cg(data: AircraftData) -> None:
    a = data.aero
    assert a["CY_dr"] > 0  # fin lift to +y
    assert a["Cn_dr"] < 0  # behind the CG: nose left
    assert a["Cl_dr"] > 0  # above the CG: rolls right
    tail_arm_m = -a["Cn_dr"] / a["CY_dr"] * data.span_m
    fin_height_m = a["Cl_dr"] / a["CY_dr"] * data.span_m
    assert 0.5 < tail_arm_m < 2.0  # [m] 1.05 m: a plausible tail arm for a 2.9 m span
    assert 0.0 < fin_height_m < 0.5  # [m] 0.04 m above the CG


def test_static_lateral_directional_stability(data: AircraftData) -> None:
    a = data.aero
    assert a["CY_beta"] < 0  # side force opposes sideslip
    assert a["Cn_beta"] > 0  # weathercock stable
    assert a["Cl_beta"] < 0  # dihedral effect
    assert a["Cl_p"] < 0 and a["Cn_r"] < 0  # roll and yaw damping


def test_modes_of_the_set(lin: Linearization) -> None:
    """Roll, Dutch roll and spiral at 30 m/s, 300 m (the numbers of docs/aircraft.md)."""
    ev = lin.lateral.eigenvalues()
    roll = ev[0]
    assert roll.imag == 0 and roll.real == pytest.approx(-25.57, abs=0.02)  # [1/s]
    dutch = ev[np.abs(ev.imag) > 0.5]
    assert dutch[0].real == pytest.approx(-1.339, abs=0.005)  # [1/s] (the trim drag sets Y_v)
    assert abs(dutch[0].imag) == pytest.approx(6.868, abs=0.005)  # [rad/s]
    spiral = ev[-1]
    assert spiral.real == pytest.approx(0.0123, abs=0.0005)  # [1/s], time to double 56 s
    assert math.log(2) / spiral.real > 20.0  # [s]


def test_rudder_doublet_banks_less_than_the_aileron(lin: Linearization) -> None:
    """Roll acceleration per radian: aileron (B[p, aileron]) >> rudder (B[p, rudder])."""
    B = lin.lateral.B
    assert abs(B[1, 0]) > 20 * abs(B[1, 1])
    assert B[0, 1] > 0  # rudder side force to +y (v row)
