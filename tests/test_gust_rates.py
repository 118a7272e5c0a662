"""Angular gusts (p_g, q_g, r_g) act on both nonlinear plants' damping terms.

The native kernel subtracts them from the body rates in its aerodynamics; the
aircraft file's damping terms read ``velocities/*-aero-rad_sec`` minus
``xrae1/gust/*-rad_sec``. The two are independent implementations (numba and
JSBSim XML) of one model, so their derivatives with gusts must agree as
closely as without.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import load_aircraft
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.jsbsim_aircraft import JSBSimAircraft
from xrae_jsbsim.plants.jsbsim_plant import JSBSimPlant
from xrae_jsbsim.plants.native_model import NativeModel
from xrae_jsbsim.plants.native_plant import NativePlant
from xrae_jsbsim.sim.environment import Environment
from xrae_jsbsim.sim.scenario import scenario_from_dict
from xrae_jsbsim.turbulence import SEVERITIES

GUSTS_RPS = np.array([0.05, -0.03, 0.02])  # p_g, q_g, r_g body axes [rad/s]


def _off_trim(op: OperatingPoint) -> np.ndarray:
    x = op.state.copy()
    x[[st.U, st.V, st.W]] += [1.0, 0.6, -0.4]
    x[[st.P, st.Q, st.R]] = [0.04, -0.02, 0.03]
    x[[st.PHI, st.PSI]] = [0.15, 0.5]
    return x


def _jsbsim_rates(x: np.ndarray, u: np.ndarray, gusts: np.ndarray) -> np.ndarray:
    ac = JSBSimAircraft(load_aircraft())
    ac.write_ic(x)
    ac.write_controls(u, force=True)
    ac.write_gust_rates(gusts.tolist())
    ac.settle_ic()
    return ac.read_rates()


def test_gust_rates_move_jsbsim_and_native_alike(jsbsim_trim: OperatingPoint) -> None:
    x, u = _off_trim(jsbsim_trim), jsbsim_trim.controls
    native = NativeModel()
    calm = native.derivatives(x, u)
    want = native.derivatives_with_wind(x, u, np.zeros(3), GUSTS_RPS)
    got = _jsbsim_rates(x, u, GUSTS_RPS)
    # As without gusts (test_jsbsim_plant): JSBSim's unit conversions, 1e-6
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)
    effect = want - calm
    np.testing.assert_allclose(got - _jsbsim_rates(x, u, np.zeros(3)), effect,
                               rtol=1e-5, atol=1e-7)
    # Air turning nose-up (q_g > 0) drags the aircraft along through Cm_q < 0;
    # here q_g < 0: q-dot falls. The rate effects are no rounding: > 0.01 rad/s^2.
    assert effect[st.Q] < -0.01
    assert abs(effect[st.P]) > 0.01 and abs(effect[st.R]) > 0.01
    # Kinematics use the inertial rates: the Euler-angle rates do not move.
    np.testing.assert_array_equal(effect[st.PHI:], 0.0)


def test_gust_rate_equals_the_opposite_rate_in_the_damping_terms(
        native_trim: OperatingPoint) -> None:
    # Closed form: a pitch gust q_g changes the pitching moment by
    # -Cm_q c/(2V) q_g qbar S c (plus Cm_wdot's share through w-dot), as a pitch
    # rate of -q_g would in the aerodynamics alone: at q = 0, the q-dot change
    # equals the one of q = -q_g minus that rate's inertial couplings (none at
    # p = r = 0) and its kinematic w-dot term (q u), which the gust has not.
    x, u = native_trim.state.copy(), native_trim.controls
    model = NativeModel()
    q_g = 0.02
    with_gust = model.derivatives_with_wind(x, u, np.zeros(3), np.array([0.0, q_g, 0.0]))
    x_rate = x.copy()
    x_rate[st.Q] = -q_g
    with_rate = model.derivatives(x_rate, u)
    base = model.derivatives(x, u)
    # w-dot: the gust has CL_q's share only; the rate also has q u
    kin = -q_g * x[st.U]
    assert with_gust[st.W] - base[st.W] == pytest.approx(
        with_rate[st.W] - base[st.W] - kin, rel=1e-9, abs=1e-12)
    assert with_gust[st.U] - base[st.U] == pytest.approx(
        with_rate[st.U] - base[st.U] - q_g * x[st.W], rel=1e-9, abs=1e-12)


def test_zero_gust_rates_leave_both_plants_bit_identical(native_trim: OperatingPoint) -> None:
    controls = np.tile(native_trim.controls + np.array([0.02, 0.01, 0.0, 0.0]), (2, 1))
    for make in (lambda: NativePlant(native_trim, 2, 120.0),
                 lambda: JSBSimPlant(native_trim, 2, 120.0)):
        plain, zeroed = make(), make()
        zeroed.set_gust_rates_b(np.zeros((2, 3)))
        for plant in (plain, zeroed):
            plant.set_controls(controls)
            plant.step(60)
        np.testing.assert_array_equal(plain.states(), zeroed.states())


def test_jsbsims_own_turbulence_rates_still_act(native_trim: OperatingPoint) -> None:
    plant = JSBSimPlant(native_trim, 1, 120.0)
    plant.set_turbulence("milspec", *SEVERITIES["moderate"], 4)
    plant.step(240)
    fdm = plant.fdms[0]
    for a in "pqr":
        air = fdm[f"xrae1/aero/{a}-air-rad_sec"]
        assert air == fdm[f"velocities/{a}-aero-rad_sec"]  # ours are zero
        # the engine's turbulence rates are in: p-aero differs from p by > 1e-4 rad/s
        assert abs(air - fdm[f"velocities/{a}-rad_sec"]) > 1e-4, a


def test_environment_turns_the_track_axis_gusts_into_body_axes(
        native_trim: OperatingPoint) -> None:
    s = scenario_from_dict({"name": "g", "duration_s": 5.0, "disturbances": {
        "turbulence": {"model": "dryden", "severity": "moderate", "seed": 1}}})
    theta = 0.1  # pitch only, heading along the track (north): a rotation about y
    x = np.tile(native_trim.state, (s.n_agents, 1))
    x[:, st.EAST] = 30.0 * np.arange(s.n_agents)
    x[:, [st.PHI, st.THETA, st.PSI]] = [0.0, theta, 0.0]
    plant = NativePlant(native_trim, s.n_agents, 120.0, initial_states=x)
    env = Environment(s, x)
    env.apply(0.0, plant)
    p_t, q_t, r_t = env.angular_rps.T
    c, sn = math.cos(theta), math.sin(theta)
    want = np.column_stack([c * p_t - sn * r_t, q_t, sn * p_t + c * r_t])
    np.testing.assert_allclose(env.gust_rates_b_rps, want, rtol=0.0, atol=1e-15)  # rounding
    np.testing.assert_array_equal(plant._gust_rates, env.gust_rates_b_rps)
    assert np.abs(env.gust_rates_b_rps).max() > 1e-3  # moderate turbulence: gusts present
