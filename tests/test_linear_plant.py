"""Closed-form checks of the linear longitudinal plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from controllers.paper import A_PAPER, B_PAPER
from xrae_jsbsim import states as st
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.plants.linear_plant import LinearPlant, LinearPlantError, paper_operating_point
from xrae_jsbsim.plants.protocol import DerivativeModel, Plant

HZ = 100.0


@pytest.fixture
def op():
    return paper_operating_point(height_m=100.0)


def test_implements_both_protocols(op):
    plant = LinearPlant(op, 2, HZ)
    assert isinstance(plant, Plant)
    assert isinstance(plant, DerivativeModel)


def test_trim_stays_trimmed(op):
    plant = LinearPlant(op, 3, HZ)
    plant.step(1000)
    x = plant.states()
    # Exact zero dynamics at trim: only north moves, at V0 cos(alpha0)^2 + ... = V0.
    np.testing.assert_allclose(x[:, st.HEIGHT], 100.0, atol=1e-9)  # [m]
    np.testing.assert_allclose(x[:, [st.U, st.W]], [[op.u_mps, op.w_mps]] * 3, atol=1e-12)
    np.testing.assert_allclose(x[:, st.NORTH], 30.0 * 10.0, rtol=1e-12)  # V0 t [m]
    np.testing.assert_allclose(plant.airspeeds_mps(), 30.0, atol=1e-12)  # [m/s]
    assert plant.time_s == pytest.approx(10.0, abs=1e-12)


def test_free_response_is_matrix_exponential(op):
    x0 = np.array([0.5, -1.0, 0.02, 0.01])
    init = np.tile(op.state, (1, 1))
    init[0, [st.U, st.W, st.Q, st.THETA]] += x0
    plant = LinearPlant(op, 1, HZ, initial_states=init)
    plant.step(250)
    x = plant.states()[0]
    want = scipy.linalg.expm(A_PAPER * 2.5) @ x0
    got = x[[st.U, st.W, st.Q, st.THETA]] - op.state[[st.U, st.W, st.Q, st.THETA]]
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


def test_height_integrates_linear_h_dot_row(op):
    """Height equals the integral of sin(th0) u - cos(th0) w + V0 theta along expm."""
    x0 = np.array([0.0, 1.0, 0.0, 0.0])
    init = op.state[None, :].copy()
    init[0, st.W] += 1.0
    plant = LinearPlant(op, 1, HZ, initial_states=init)
    plant.step(200)
    th0 = op.theta_rad
    c = np.array([np.sin(th0), -np.cos(th0), 0.0, 30.0])
    # Closed form: h(T) = c^T A^-1 (expm(A T) - I) x0 (A is invertible).
    want = c @ np.linalg.solve(A_PAPER, (scipy.linalg.expm(A_PAPER * 2.0) - np.eye(4)) @ x0)
    assert plant.states()[0, st.HEIGHT] - 100.0 == pytest.approx(want, rel=1e-9)


def test_step_input_response_closed_form(op):
    plant = LinearPlant(op, 2, HZ)
    controls = np.tile(op.controls, (2, 1))
    controls[1, st.ELEVATOR] += 0.01  # [rad]
    plant.set_controls(controls)
    plant.step(100)
    du = np.array([0.01, 0.0])
    # x(T) = A^-1 (expm(A T) - I) B du
    want = np.linalg.solve(A_PAPER, (scipy.linalg.expm(A_PAPER) - np.eye(4)) @ B_PAPER @ du)
    got = plant.states()[1, [st.U, st.W, st.Q, st.THETA]] - op.state[[st.U, st.W, st.Q, st.THETA]]
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(plant.states()[0, st.W], op.w_mps, atol=1e-12)  # untouched


def test_saturation_at_limits(op):
    plant = LinearPlant(op, 2, HZ, elevator_limits_rad=(-0.2, 0.3))
    plant.set_controls(np.array([[1.0, 0.0, 0.0, 1.5], [-1.0, 0.0, 0.0, np.nan]]))
    np.testing.assert_array_equal(plant.applied_controls()[:, st.ELEVATOR], [0.3, -0.2])
    # The plant core's one rule: a NaN command counts as 0 (throttle closed, at its limit).
    np.testing.assert_array_equal(plant.applied_controls()[:, st.THROTTLE], [1.0, 0.0])
    sat = plant.saturated()
    assert sat[0, st.ELEVATOR]
    assert sat[1, st.ELEVATOR]
    assert sat[0, st.THROTTLE]
    assert sat[1, st.THROTTLE]  # NaN became 0, the throttle's lower limit


def test_w_impulse_equals_initial_deviation(op):
    a = LinearPlant(op, 1, HZ)
    a.apply_w_impulse(0, 2.0)
    init = op.state[None, :].copy()
    init[0, st.W] += 2.0
    b = LinearPlant(op, 1, HZ, initial_states=init)
    a.step(50)
    b.step(50)
    np.testing.assert_allclose(a.states(), b.states(), atol=1e-12)


def test_vertical_wind_acts_through_w_column(op):
    """A sinking air mass is, for the aerodynamics, an upward w deviation of the same size."""
    plant = LinearPlant(op, 1, HZ)
    wind = np.array([[0.0, 0.0, 1.0]])  # 1 m/s sinking air [m/s]
    plant.set_wind_ned(wind)
    plant.step(1)
    c0, s0 = np.cos(op.theta_rad), np.sin(op.theta_rad)
    v = np.array([-s0 * 1.0, c0 * 1.0])  # body (u, w) of the wind
    # First step: x(dt) = A^-1 (expm(A dt) - I) (-A[:, :2] v) for x(0) = 0.
    dt = 1.0 / HZ
    want = np.linalg.solve(A_PAPER, (scipy.linalg.expm(A_PAPER * dt) - np.eye(4))
                           @ (-A_PAPER[:, :2] @ v))
    got = plant.states()[0, [st.U, st.W, st.Q, st.THETA]] - op.state[[st.U, st.W, st.Q, st.THETA]]
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-14)
    # Airspeed sees the air-relative velocity: sqrt((U0 - uw)^2 + (W0 - ww)^2) at t = 0+.
    fresh = LinearPlant(op, 1, HZ)
    fresh.set_wind_ned(wind)
    want_v = np.hypot(op.u_mps - v[0], op.w_mps - v[1])
    assert fresh.airspeeds_mps()[0] == pytest.approx(want_v, abs=1e-12)


def test_derivatives_match_model(op):
    plant = LinearPlant(op, 1, HZ)
    x = op.state.copy()
    x[st.W] += 0.5
    c = op.controls.copy()
    c[st.THROTTLE] += 0.1
    d = plant.derivatives(x, c)
    want = A_PAPER @ [0.0, 0.5, 0.0, 0.0] + B_PAPER @ [0.0, 0.1]
    np.testing.assert_allclose(d[[st.U, st.W, st.Q, st.THETA]], want, atol=1e-12)
    assert d[st.HEIGHT] == pytest.approx(-np.cos(op.theta_rad) * 0.5, abs=1e-12)  # [m/s]
    assert d[st.NORTH] == pytest.approx(30.0 + np.sin(op.theta_rad) * 0.5, abs=1e-12)


def test_bad_model_is_a_typed_error(op):
    with pytest.raises(LinearPlantError, match="must be"):
        LinearPlant(op, 1, HZ, state_names=("w", "u", "q", "theta"))
    with pytest.raises(LinearPlantError, match="4x4"):
        LinearPlant(op, 1, HZ, A=np.eye(3))


def test_realistic_actuators_are_model_3_with_the_aircraft_lags(op):
    """The servo and motor lags of analysis.actuated in front of (3), exact under ZOH."""
    from xrae_jsbsim.aircraft_data import ActuatorData, load_aircraft
    from xrae_jsbsim.analysis.actuated import with_actuators
    from xrae_jsbsim.analysis.linearize import LinearModel

    data: ActuatorData = load_aircraft().actuators
    plant = LinearPlant(op, 1, HZ, actuators="realistic")
    controls = np.tile(op.controls, (1, 1))
    controls[0, st.ELEVATOR] += 0.01  # [rad]
    controls[0, st.THROTTLE] += 0.05
    plant.set_controls(controls)
    plant.step(1)
    # one step of the lags: 1 - exp(-w h) of the command, closed form (1e-12)
    pos = plant.surface_positions()[0] - op.controls
    assert pos[st.ELEVATOR] == pytest.approx(0.01 * -np.expm1(-data.surface_lag_rps / HZ),
                                             rel=1e-12)
    assert pos[st.THROTTLE] == pytest.approx(0.05 * -np.expm1(-data.motor_lag_rps / HZ),
                                             rel=1e-12)
    np.testing.assert_array_equal(plant.applied_controls(), controls)  # the commands
    plant.step(99)
    # after 1 s: the step response of (3) with its actuator states (expm, 1e-9)
    m = with_actuators(LinearModel(A_PAPER, B_PAPER, ("u", "w", "q", "theta"),
                                   ("elevator", "throttle")), data)
    n = m.A.shape[0]
    big = np.zeros((n + 2, n + 2))
    big[:n, :n], big[:n, n:] = m.A, m.B
    want = (scipy.linalg.expm(big)[:n, n:] @ np.array([0.01, 0.05]))[:4]
    got = plant.states()[0, [st.U, st.W, st.Q, st.THETA]] - op.state[[st.U, st.W, st.Q, st.THETA]]
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    ideal = LinearPlant(op, 1, HZ)
    ideal.set_controls(controls)
    ideal.step(100)
    assert not np.allclose(ideal.states(), plant.states(), atol=1e-3)  # the lags matter


def test_realistic_actuators_rest_at_trim(op):
    plant = LinearPlant(op, 2, HZ, actuators="realistic")
    plant.step(500)
    np.testing.assert_allclose(plant.states()[:, st.HEIGHT], 100.0, atol=1e-9)  # [m]
    np.testing.assert_allclose(plant.surface_positions(), np.tile(op.controls, (2, 1)),
                               atol=1e-15)
    with pytest.raises(XraeError, match="unknown actuators"):
        LinearPlant(op, 1, HZ, actuators="sluggish")


def _lateral_plant(psi_rad: float = 0.0, **kw):
    from xrae_jsbsim.sim.design.models import model_linearization

    lin = model_linearization("native", 30.0, 300.0)
    op = paper_operating_point()
    x0 = np.tile(op.state, (2, 1))
    x0[:, st.PSI] = psi_rad
    return LinearPlant(op, 2, 100.0, initial_states=x0,
                       lateral_model=(lin.lateral.A, lin.lateral.B), **kw)


def test_lateral_model_at_trim_flies_its_heading_by_the_kinematics():
    """With a lateral model (issue 27) a trimmed aircraft heading east flies east at its
    ground speed u0 cos(theta0) + w0 sin(theta0) = 30 m/s (1e-9 m after 1 s: exact
    kinematics at rest), lateral states at zero, the longitudinal ones as without it."""
    plant = _lateral_plant(math.pi / 2)
    plain = LinearPlant(paper_operating_point(), 2, 100.0)
    plant.step(100)
    plain.step(100)
    x, y = plant.states(), plain.states()
    assert x[:, st.EAST] == pytest.approx(30.0, abs=1e-9)
    assert np.abs(x[:, st.NORTH]).max() < 1e-9
    assert np.abs(x[:, [st.V, st.P, st.R, st.PHI]]).max() < 1e-12
    lon = [st.U, st.W, st.Q, st.THETA, st.HEIGHT]
    np.testing.assert_array_equal(x[:, lon], y[:, lon])


def test_lateral_model_turns_on_aileron():
    """A right aileron deviation rolls the aircraft right and turns it right: phi, psi and
    east all grow positive (signs of xrae_jsbsim.states)."""
    plant = _lateral_plant()
    c = np.tile(plant.operating_point.controls, (2, 1))
    c[:, st.AILERON] += 0.02
    plant.set_controls(c)
    plant.step(200)
    x = plant.states()
    assert (x[:, st.PHI] > 0.0).all() and (x[:, st.PSI] > 0.0).all()
    assert (x[:, st.EAST] > 0.0).all()
    assert plant.surface_positions()[0, st.AILERON] == pytest.approx(0.02, abs=1e-15)
