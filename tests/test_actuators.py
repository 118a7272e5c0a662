"""Servo and motor dynamics: native (plants/actuators.py) step for step as JSBSim's <actuator>."""

from __future__ import annotations

import math

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import ActuatorData, load_aircraft
from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.actuators import Actuators
from xrae_jsbsim.plants.jsbsim_plant import JSBSimModel, JSBSimPlant
from xrae_jsbsim.plants.native_model import NativeModel
from xrae_jsbsim.plants.native_plant import NativePlant
from xrae_jsbsim.plants.protocol import control_limits

H = 1.0 / 120.0


@pytest.fixture(scope="module")
def trims() -> dict[str, OperatingPoint]:
    return {"native": trim(NativeModel()), "jsbsim": trim(JSBSimModel())}


def test_values_come_from_the_aircraft_file() -> None:
    act = load_aircraft().actuators
    assert act.lags_rps() == (30.0, 30.0, 30.0, 10.0)  # [1/s] [assumed] in xrae1.xml
    assert act.rate_limits()[1] == pytest.approx(math.radians(300.0), rel=1e-9)  # [rad/s]
    assert math.isinf(act.rate_limits()[3])  # the motor has no rate limit


def test_tustin_lag_first_steps_closed_form() -> None:
    data = ActuatorData(30.0, math.inf, 10.0)
    lo, hi = np.full(4, -1.0), np.full(4, 1.0)
    act = Actuators(data, H, np.zeros((1, 4)), lo, hi)
    y1 = act.update(np.full((1, 4), 0.1)).copy()
    ca = H * 30.0 / (2 + H * 30.0)
    cb = (2 - H * 30.0) / (2 + H * 30.0)
    assert y1[0, 0] == pytest.approx(ca * 0.1, abs=1e-15)
    y2 = act.update(np.full((1, 4), 0.1))
    assert y2[0, 0] == pytest.approx(ca * 0.2 + cb * ca * 0.1, abs=1e-15)
    for _ in range(600):
        act.update(np.full((1, 4), 0.1))
    np.testing.assert_allclose(act.positions, 0.1, atol=1e-12)  # DC gain 1


def test_rate_limit_and_clip() -> None:
    data = load_aircraft().actuators
    lo, hi = control_limits(load_aircraft())
    act = Actuators(data, H, np.zeros((1, 4)), lo, hi)
    prev = 0.0
    for _ in range(10):
        pos = act.update(np.array([[0.0, 0.349, 0.0, 0.0]]))[0, 1]
        assert pos - prev <= data.surface_rate_limit_rps * H + 1e-15  # [rad] per step
        prev = pos
    assert prev < 0.349


@pytest.mark.parametrize(("actuators", "physics_hz"),
                         [("ideal", 120.0), ("realistic", 120.0), ("realistic", 240.0)])
def test_native_and_jsbsim_surfaces_agree_step_for_step(trims: dict[str, OperatingPoint],
                                                        actuators: str, physics_hz: float) -> None:
    """An elevator, aileron (rate-limited) and throttle step: the same positions each step.

    At 240 Hz too: JSBSim's FCS filters take the step set before the model is loaded.
    """
    plants = {"native": NativePlant(trims["native"], 1, physics_hz, actuators=actuators),
              "jsbsim": JSBSimPlant(trims["jsbsim"], 1, physics_hz, actuators=actuators)}
    positions: dict[str, list[np.ndarray]] = {p: [] for p in plants}
    for name, plant in plants.items():
        u = trims[name].controls.copy()
        u[st.ELEVATOR] += 0.05
        u[st.AILERON] += 0.3  # 0.3 rad: the 300 deg/s limit acts for the first steps
        u[st.THROTTLE] = 1.0
        plant.set_controls(u[None])
        for _ in range(30):
            plant.step(1)
            positions[name].append(plant.surface_positions()[0])
    nat, js = np.array(positions["native"]), np.array(positions["jsbsim"])
    # Deviations from each plant's trim (trim elevators differ by 1.4e-9 rad).
    nat -= trims["native"].controls
    js -= trims["jsbsim"].controls
    np.testing.assert_allclose(js, nat, atol=1e-8)
    if actuators == "ideal":
        assert nat[0, st.AILERON] == pytest.approx(0.3, abs=1e-12)
    else:
        assert nat[0, st.AILERON] < 0.3
        assert nat[9, st.THROTTLE] < 0.7 * nat[-1, st.THROTTLE]  # motor lag 0.1 s


@pytest.mark.parametrize("plant_cls", [NativePlant, JSBSimPlant])
def test_realistic_trimmed_flight_stays_trimmed(trims: dict[str, OperatingPoint],
                                                plant_cls: type) -> None:
    op = trims[plant_cls.name]
    plant = plant_cls(op, 1, 120.0, actuators="realistic")
    plant.step(240)
    assert plant.airspeeds_mps()[0] == pytest.approx(30.0, abs=1e-3)  # [m/s] after 2 s
    np.testing.assert_allclose(plant.surface_positions()[0], op.controls, atol=1e-9)


@pytest.mark.parametrize("plant_cls", [NativePlant, JSBSimPlant])
def test_impulse_while_servos_move_leaves_them_alone(trims: dict[str, OperatingPoint],
                                                     plant_cls: type) -> None:
    """A kick on w while the servos and the motor move: they go on as without the kick.

    JSBSim used to advance its servos in the impulse's zero-time run_ic() calls
    (0.0087 of a 0.01 rad elevator step), and w-dot then never settled.
    """
    op = trims[plant_cls.name]
    u = op.controls.copy()
    u[st.ELEVATOR] += 0.01
    u[st.THROTTLE] += 0.1
    tracks = []
    for kick in (0.0, 0.8):
        plant = plant_cls(op, 1, 120.0, actuators="realistic")
        plant.set_controls(u[None])
        plant.step(2)  # the servos are on their way
        w0 = plant.states()[0, st.W]
        before = plant.surface_positions()[0]
        plant.apply_w_impulse(0, kick)
        assert plant.states()[0, st.W] - w0 == pytest.approx(kick, abs=1e-9)  # [m/s]
        # Zero time: not a rounding error's worth of servo or motor travel.
        np.testing.assert_array_equal(plant.surface_positions()[0], before)
        track = []
        for _ in range(12):
            plant.step(1)
            track.append(plant.surface_positions()[0])
        tracks.append(np.array(track))
    # The servos follow their command whatever w does: the same path with and without the
    # kick (filter states kept), to rounding (1e-15 rad), and they did move (> 1 mrad).
    np.testing.assert_allclose(tracks[1], tracks[0], rtol=0, atol=1e-15)
    assert tracks[0][-1, st.ELEVATOR] - tracks[0][0, st.ELEVATOR] > 1e-3


def test_unknown_mode_is_an_error(trims: dict[str, OperatingPoint]) -> None:
    with pytest.raises(XraeError, match="choose one of ideal, realistic"):
        NativePlant(trims["native"], 1, 120.0, actuators="fast")


def test_linear_model_with_actuator_states() -> None:
    """(3) with servo and motor lags: the rigid-body poles plus -30 and -10 1/s, same DC gain."""
    from xrae_jsbsim.analysis.actuated import with_actuators
    from xrae_jsbsim.analysis.linearize import linearize

    model = NativeModel()
    lon = linearize(model, trim(model)).longitudinal
    act = with_actuators(lon, load_aircraft().actuators)
    assert act.states == ("u", "w", "q", "theta", "elevator", "throttle")
    assert act.state_units[-2:] == ("rad", "1")
    ev = np.sort_complex(act.eigenvalues())
    expected = np.sort_complex(np.concatenate([lon.eigenvalues(), [-30.0, -10.0]]))
    np.testing.assert_allclose(ev, expected, atol=1e-9)  # block triangular: exact
    dc_rigid = -np.linalg.solve(lon.A, lon.B)
    dc_act = -np.linalg.solve(act.A, act.B)[:4]
    np.testing.assert_allclose(dc_act, dc_rigid, rtol=1e-9, atol=1e-12)  # q row is 0
