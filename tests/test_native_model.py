"""Closed-form checks of the native equations of motion."""

from __future__ import annotations

import dataclasses
import math
from types import MappingProxyType

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import load_aircraft
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.native_model import NativeModel
from xrae_jsbsim.plants.native_plant import NativePlant


def _inert(gravity: bool = True, principal: bool = False) -> NativeModel:
    """The X-RAE1 with every aerodynamic coefficient and the thrust set to zero.

    ``principal`` also zeroes Jxz (body axes become principal axes).
    """
    d = load_aircraft()
    aero = dict.fromkeys(d.aero, 0.0)
    return NativeModel(dataclasses.replace(
        d, aero=MappingProxyType(aero), prop_speed_max_rps=0.0,
        planet_gm_m3ps2=d.planet_gm_m3ps2 if gravity else 0.0,
        jxz_kgm2=0.0 if principal else d.jxz_kgm2))


def _plant_from(model: NativeModel, x0: np.ndarray) -> NativePlant:
    op = OperatingPoint(30.0, 300.0, 0.0, 0.0, 0.0, 0.0, "native")
    return NativePlant(op, 1, 100.0, initial_states=x0[None, :], data=model.data)


def test_free_fall_without_aerodynamics() -> None:
    model = _inert()
    x0 = np.zeros(12)
    x0[st.HEIGHT] = 300.0
    x0[st.U] = 10.0
    plant = _plant_from(model, x0)
    plant.step(200)  # 2 s
    x = plant.states()[0]
    g = model.data.gravity_mps2(300.0)
    # RK4 is exact for a quadratic; g varies by 2 dh / R ~ 6e-6 over the 20 m fall
    assert x[st.HEIGHT] == pytest.approx(300.0 - 0.5 * g * 4.0, abs=1e-3)
    assert x[st.W] == pytest.approx(g * 2.0, abs=1e-3)
    assert x[st.U] == pytest.approx(10.0, abs=1e-12)
    assert x[st.NORTH] == pytest.approx(20.0, abs=1e-12)


def test_gravity_in_body_axes_when_pitched_and_rolled() -> None:
    model = _inert()
    x = np.zeros(12)
    x[st.HEIGHT] = 300.0
    x[st.U] = 20.0
    x[st.PHI], x[st.THETA] = 0.3, 0.2
    xdot = model.derivatives(x, np.zeros(4))
    g = model.data.gravity_mps2(300.0)
    np.testing.assert_allclose(
        xdot[[st.U, st.V, st.W]],
        g * np.array([-math.sin(0.2), math.sin(0.3) * math.cos(0.2),
                      math.cos(0.3) * math.cos(0.2)]),
        atol=1e-12)


def test_steady_roll_rate_kinematics() -> None:
    # no aerodynamics, no gravity, principal axes: a pure roll rate stays
    # constant (q = r = 0 makes every inertia-coupling term vanish) and phi
    # grows linearly
    model = _inert(gravity=False, principal=True)
    x0 = np.zeros(12)
    x0[st.HEIGHT] = 300.0
    x0[st.U] = 20.0
    x0[st.P] = 0.5
    plant = _plant_from(model, x0)
    plant.step(100)  # 1 s
    x = plant.states()[0]
    assert x[st.P] == pytest.approx(0.5, abs=1e-12)
    assert x[st.PHI] == pytest.approx(0.5, abs=1e-12)
    assert x[st.THETA] == pytest.approx(0.0, abs=1e-12)


def test_euler_rates_use_r_sin_phi() -> None:
    model = _inert()
    x = np.zeros(12)
    x[st.HEIGHT], x[st.U] = 300.0, 20.0
    x[st.PHI], x[st.THETA] = 0.4, 0.1
    x[st.Q], x[st.R] = 0.2, 0.3
    xdot = model.derivatives(x, np.zeros(4))
    assert xdot[st.THETA] == pytest.approx(0.2 * math.cos(0.4) - 0.3 * math.sin(0.4), abs=1e-14)
    assert xdot[st.PSI] == pytest.approx(
        (0.2 * math.sin(0.4) + 0.3 * math.cos(0.4)) / math.cos(0.1), abs=1e-14)


@pytest.mark.slow
def test_uniform_wind_moves_the_air_not_the_aircraft(native_model: NativeModel,
                                                      native_trim: OperatingPoint) -> None:
    # A steady horizontal wind only changes ground speed: same air-relative
    # state gives the same accelerations.
    x = native_trim.state.copy()
    x[st.U] += 5.0  # ground speed 5 m/s faster with a 5 m/s tailwind (heading north)
    th = native_trim.theta_rad
    wind = np.array([5.0 * math.cos(th), 0.0, -5.0 * math.sin(th)])
    d_wind = native_model.derivatives_with_wind(x, native_trim.controls, wind)
    d_still = native_model.derivatives(native_trim.state, native_trim.controls)
    np.testing.assert_allclose(d_wind[3:], d_still[3:], atol=1e-9)


def test_plant_saturates_and_reports(native_trim: OperatingPoint) -> None:
    plant = NativePlant(native_trim, 2)
    lim = plant.data.elevator_max_rad
    plant.set_controls(np.array([[1.0, 0.0, 0.0, 1.5], [-0.01, 0.0, 0.0, 0.5]]))
    applied = plant.applied_controls()
    assert applied[0, st.ELEVATOR] == lim
    assert applied[0, st.THROTTLE] == 1.0
    assert plant.saturated()[0, st.ELEVATOR]
    assert plant.saturated()[0, st.THROTTLE]
    assert not plant.saturated()[1].any()


def test_w_impulse_is_a_momentum_kick(native_trim: OperatingPoint) -> None:
    plant = NativePlant(native_trim, 3)
    plant.apply_w_impulse(1, 2.0)
    x = plant.states()
    assert x[1, st.W] - native_trim.w_mps == pytest.approx(2.0, abs=1e-15)
    assert x[0, st.W] == native_trim.w_mps


def test_product_of_inertia_couples_roll_into_pitch() -> None:
    # with Jxz != 0 a roll rate alone gives q_dot = -Jxz p^2 / Jy (paper's pitch equation)
    model = _inert(gravity=False)
    x = np.zeros(12)
    x[st.HEIGHT], x[st.U], x[st.P] = 300.0, 20.0, 0.5
    d = model.data
    assert model.derivatives(x, np.zeros(4))[st.Q] == pytest.approx(
        -d.jxz_kgm2 * 0.25 / d.jy_kgm2, rel=1e-12)
