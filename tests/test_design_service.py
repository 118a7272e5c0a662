"""The design service (``xrae_jsbsim.sim.design``): one trim, linearization and design per key."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from xrae_jsbsim.analysis.lateral_design import design as design_lateral
from xrae_jsbsim.analysis.linearize import linearize
from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.plants.jsbsim_plant import JSBSimModel
from xrae_jsbsim.sim.design import design, design_key, paper_condition_model
from xrae_jsbsim.sim.runner import build_controller, lateral_timing, run_scenario
from xrae_jsbsim.sim.scenario import Scenario, scenario_from_dict


def _scenario(plant: str = "native", **tables: object) -> Scenario:
    """A 0.1 s direct run on ``plant``; ``tables``: top-level keys or tables to set."""
    data: dict[str, object] = {"name": "design_service", "duration_s": 0.1, "plants": [plant],
                               "transport": {"kind": "direct"}}
    data.update(tables)
    return scenario_from_dict(data)


def test_wgs84_designs_are_linearized_on_the_wgs84_model() -> None:
    """Under planet wgs84 the lateral loop is designed on the WGS84 model, not the sphere's."""
    s = _scenario("jsbsim", aircraft={"planet": "wgs84"})
    op = trim(JSBSimModel(planet="wgs84"))
    earth = linearize(JSBSimModel(planet="wgs84"), op)
    sphere = linearize(JSBSimModel(), op)
    # The models differ in dv/dphi = g cos(theta): the rotating Earth's effective
    # gravity at the equator (9.813 gravitation - 0.034 centrifugal) is 0.027 m/s^2
    # below the test sphere's 9.80665 (measured -0.02719); every other entry of
    # A within 1e-10.
    d_lat = earth.lateral.A - sphere.lateral.A
    assert d_lat[0, 3] == pytest.approx(-0.0272, abs=5e-4)
    assert np.abs(np.delete(d_lat.ravel(), 3)).max() < 1e-10
    made = design(s, "jsbsim")
    assert made.operating_point == op
    # same model, same trim, same finite differences: equal to the last digit
    np.testing.assert_allclose(made.lateral_model.A, earth.lateral.A, rtol=0, atol=1e-12)
    np.testing.assert_allclose(made.plant_model.A, earth.longitudinal.A, rtol=0, atol=1e-12)
    # What the run flies and reports: the wings-level gain of the WGS84 model.
    # The sphere's differs by 1.5e-4 (measured), the WGS84 one is the same computation.
    timing = lateral_timing(s, "jsbsim")
    want, wrong = (design_lateral(m.lateral, timing).K for m in (earth, sphere))
    flown = np.array(run_scenario(s, "jsbsim").summary["lateral"]["K"])
    assert np.abs(want - wrong).max() > 1e-5
    np.testing.assert_allclose(flown, want, rtol=0, atol=1e-9)


def test_one_design_per_key() -> None:
    """What the design does not read shares one design; what it reads makes a new one."""
    s = _scenario()
    same = _scenario(duration_s=0.2,
                     disturbances={"impulses": [{"agent": 1, "time_s": 0.05, "delta_w_mps": 1.0}]},
                     comms={"cuts": [{"link": [1, 2], "at_s": 0.05}]})
    assert design(same, "native") is design(s, "native")
    base = design_key(s, "native")
    changes: list[dict[str, object]] = [
        {"aircraft": {"actuators": "ideal"}}, {"aircraft": {"servo_time_constant_s": 0.05}},
        {"aircraft": {"motor_time_constant_s": 0.2}}, {"aircraft": {"airspeed_mps": 28.0}},
        {"aircraft": {"height_m": 200.0}}, {"control_hz": 20}, {"physics_hz": 240},
        {"controller": {"command_delay_s": 0.025}}, {"controller": {"design_delay_s": 0.01}},
        {"controller": {"design": "paper"}}, {"controller": {"R": [20.0, 20.0]}},
        {"controller": {"kind": "distributed"}}, {"controller": {"lateral": False}},
        {"formation": {"graph": "ring:4"}},
    ]
    for change in changes:
        assert design_key(_scenario(**change), "native") != base, change
    jsbsim = design_key(_scenario("jsbsim"), "jsbsim")
    assert jsbsim != design_key(_scenario("jsbsim", aircraft={"planet": "wgs84"}), "jsbsim")
    assert jsbsim != dataclasses.replace(base, plant="jsbsim")


def test_laws_are_fresh_for_every_run() -> None:
    """The design is shared; the laws, which hold state, are built anew."""
    s = _scenario("linear")
    first, second = build_controller(s, "linear"), build_controller(s, "linear")
    assert first.designed is second.designed
    assert all(a is not b for a, b in zip(first.laws, second.laws, strict=True))
    assert [law.gains for law in first.laws] == list(first.designed.gains)


def test_the_delay_is_read_from_one_bookkeeping() -> None:
    """Pipe, wings-level timing, discrete design and certificates take one delay."""
    s = _scenario("jsbsim", controller={"command_delay_s": 0.025})
    made = design(s, "jsbsim")
    delay = made.delay
    # 0.025 s at 120 Hz: 3 whole steps; JSBSim's own half step on top (binary fractions)
    assert (delay.loop_steps, delay.plant_steps) == (3, 0.5)
    assert delay.flown_s == pytest.approx(0.025 + 0.5 / 120.0, abs=1e-15)
    assert made.timing.command_delay_steps == delay.loop_steps
    assert made.timing.delay_s == delay.flown_s
    assert made.flown.spec.delay_s == delay.design_s == delay.flown_s
    sd = made.sampled_data([])
    assert sd is not None
    assert (sd["command_delay_s"], sd["loop_command_delay_s"], sd["plant_command_delay_s"]) \
        == (delay.flown_s, delay.loop_s, delay.plant_s)
    pinned = design(_scenario("jsbsim", controller={"command_delay_s": 0.025,
                                                    "design_delay_s": 0.01}), "jsbsim")
    assert pinned.flown.spec.delay_s == 0.01 and pinned.delay.flown_s == delay.flown_s


def test_the_design_command_and_a_run_share_one_linearization() -> None:
    """``design --model native`` designs on the very matrices a run at 30 m/s, 300 m uses."""
    A, B, airspeed_mps = paper_condition_model("native")
    made = design(_scenario(controller={"design_model": "plant"}), "native")
    assert airspeed_mps == made.operating_point.airspeed_mps == 30.0
    assert np.array_equal(A, made.model.A) and np.array_equal(B, made.model.B)
    assert np.array_equal(A, made.plant_model.A)


def test_the_actuated_model_is_the_plant_with_its_lags() -> None:
    """Realistic: one lag state per input, 1 / tau on the diagonal; ideal: the plant itself."""
    made = design(_scenario("linear"), "linear")
    tau_e, tau_t = made.key.actuator_time_constants_s
    assert (tau_e, tau_t) == pytest.approx((1 / 30, 0.1), rel=1e-12)  # the aircraft file's
    act = made.actuated_plant_model
    assert act.states == ("u", "w", "q", "theta", "elevator", "throttle")
    assert np.array_equal(act.A[:4, :4], made.plant_model.A)
    assert np.array_equal(act.A[:4, 4:], made.plant_model.B)  # positions drive the airframe
    assert np.diag(act.A)[4:] == pytest.approx((-1 / tau_e, -1 / tau_t), rel=1e-12)
    assert np.array_equal(act.B[:4], np.zeros((4, 2)))
    ideal = design(_scenario("linear", aircraft={"actuators": "ideal"}), "linear")
    assert ideal.actuated_plant_model.states == ideal.plant_model.states
    assert np.array_equal(ideal.actuated_plant_model.A, ideal.plant_model.A)
