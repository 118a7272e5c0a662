"""Scenario overrides of the actuators (aircraft.servo_time_constant_s, motor_time_constant_s,
servo_rate_limit_rps): checked, flown alike by native and JSBSim, and in every design."""

from __future__ import annotations

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import ActuatorData, load_aircraft
from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.errors import AircraftDataError, XraeError
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.jsbsim_plant import JSBSimModel
from xrae_jsbsim.plants.native_model import NativeModel
from xrae_jsbsim.plants.registry import make_plant
from xrae_jsbsim.sim.discrete_design import actuator_time_constants_s, scenario_actuators
from xrae_jsbsim.sim.runner import lateral_timing, run_scenario
from xrae_jsbsim.sim.scenario import scenario_from_dict


def _scenario(aircraft: dict, **top: object):
    return scenario_from_dict({"name": "lag", "duration_s": 1.0,
                               "aircraft": {"actuators": "realistic", **aircraft}, **top})


@pytest.mark.parametrize(("key", "value", "problem"), [
    ("servo_time_constant_s", 0.0, "must be greater than 0"),
    ("servo_time_constant_s", -0.01, "must be greater than 0"),
    ("motor_time_constant_s", 1.5, "must be at most 1"),
    ("servo_rate_limit_rps", 0.0, "must be greater than 0"),
    ("servo_time_constant_s", "fast", "expected a number"),
])
def test_out_of_range_is_one_line_error(key: str, value: object, problem: str) -> None:
    with pytest.raises(XraeError, match=rf"aircraft\.{key}") as err:
        _scenario({key: value})
    assert problem in str(err.value)
    assert "\n" not in str(err.value)


def test_override_needs_realistic_actuators() -> None:
    with pytest.raises(XraeError, match=r"aircraft\.servo_time_constant_s: applies to "
                                        r"realistic actuators only") as err:
        scenario_from_dict({"name": "lag", "duration_s": 1.0,
                            "aircraft": {"actuators": "ideal",
                                         "servo_time_constant_s": 0.05}})
    assert "\n" not in str(err.value)
    # the default actuators are realistic: the override alone is accepted
    s = scenario_from_dict({"name": "lag", "duration_s": 1.0,
                            "aircraft": {"servo_time_constant_s": 0.05}})
    assert scenario_actuators(s.aircraft).surface_lag_rps == pytest.approx(20.0, rel=1e-12)


def test_overrides_replace_the_files_values() -> None:
    s = _scenario({"servo_time_constant_s": 0.05, "servo_rate_limit_rps": 2.0})
    act = scenario_actuators(s.aircraft)
    assert act.surface_lag_rps == pytest.approx(20.0, rel=1e-12)  # 1 / 0.05 s
    assert act.surface_rate_limit_rps == 2.0
    assert act.motor_lag_rps == load_aircraft().actuators.motor_lag_rps  # kept: 10 1/s
    assert actuator_time_constants_s(s.aircraft) == pytest.approx((0.05, 0.1), rel=1e-12)
    # The wings-level loop's servos too.
    assert lateral_timing(s, "native").servo_lag_rps == pytest.approx((20.0, 20.0))
    # Omitted: the file's.
    assert scenario_actuators(_scenario({}).aircraft) == load_aircraft().actuators


def test_replaced_refuses_a_non_positive_time_constant() -> None:
    with pytest.raises(AircraftDataError, match="motor time constant"):
        ActuatorData(30.0, 5.0, 10.0).replaced(motor_time_constant_s=0.0)


@pytest.fixture(scope="module")
def trims() -> dict[str, OperatingPoint]:
    return {"native": trim(NativeModel()), "jsbsim": trim(JSBSimModel())}


@pytest.mark.parametrize("physics_hz", [120.0, 80.0])
def test_native_and_jsbsim_agree_with_a_changed_lag(trims: dict[str, OperatingPoint],
                                                    physics_hz: float) -> None:
    """Servo 80 ms, rate limit 0.5 rad/s, motor 250 ms: the same positions every step."""
    act = load_aircraft().actuators.replaced(0.08, 0.25, 0.5)
    positions: dict[str, np.ndarray] = {}
    for name, op in trims.items():
        plant = make_plant(name, op, 1, physics_hz, actuators="realistic", actuator_data=act)
        u = op.controls.copy()
        u[st.ELEVATOR] += 0.05
        u[st.AILERON] += 0.3  # rate-limited for the first steps
        u[st.THROTTLE] = 1.0
        plant.set_controls(u[None])
        rows = []
        for _ in range(40):
            plant.step(1)
            rows.append(plant.surface_positions()[0] - op.controls)
        positions[name] = np.array(rows)
    nat, js = positions["native"], positions["jsbsim"]
    np.testing.assert_allclose(js, nat, atol=1e-8)  # [rad, 1] as the file's lags agree
    h = 1.0 / physics_hz
    w = 1.0 / 0.08
    ca = h * w / (2.0 + h * w)  # first Tustin step of w / (s + w) (plants/actuators.py)
    assert nat[0, st.ELEVATOR] == pytest.approx(ca * 0.05, rel=1e-9)
    assert nat[0, st.AILERON] == pytest.approx(0.5 * h, rel=1e-9)  # at the 0.5 rad/s limit
    wm = 1.0 / 0.25
    cam = h * wm / (2.0 + h * wm)
    assert nat[0, st.THROTTLE] == pytest.approx(cam * (1.0 - trims["native"].throttle),
                                                rel=1e-9)


def _sampled_data(servo_s: float, design: str) -> dict:
    weights = {"R": [50.0, 50.0], "rho": 50.0} if design == "discrete" else {}
    s = _scenario({"servo_time_constant_s": servo_s}, plants=["native"],
                  controller={"design": design, **weights}, transport={"kind": "direct"})
    return run_scenario(s, "native").summary["formation"]["sampled_data"]


@pytest.mark.slow
@pytest.mark.parametrize("design", ["paper", "discrete"])
def test_summary_margins_follow_the_lag(design: str) -> None:
    """A slower servo leaves less room for delay: the delay margin falls as the lag grows."""
    fast, slow = _sampled_data(0.005, design), _sampled_data(0.03, design)
    assert fast["actuator_time_constants_s"] == pytest.approx([0.005, 0.1], rel=1e-12)
    assert slow["actuator_time_constants_s"] == pytest.approx([0.03, 0.1], rel=1e-12)
    if design == "paper":
        # The paper's gain (poles at 30-50 rad/s) is not designed for any lag: more lag, a
        # larger spectral radius and no more margin than with the fast servo.
        assert slow["spectral_radius"] > fast["spectral_radius"]
        assert slow["delay_margin_s"] < fast["delay_margin_s"]
    else:
        # The discrete design is redesigned for each lag (its actuator model holds it): the
        # summary certifies the loop with that lag, and the design stays stable in it.
        assert fast["spectral_radius"] < 1.0 and slow["spectral_radius"] < 1.0
        assert slow["delay_margin_s"] != pytest.approx(fast["delay_margin_s"], rel=1e-3)
