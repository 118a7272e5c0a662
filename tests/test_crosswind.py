"""In a crosswind the wings-level loop holds sideslip, not the velocity over ground: it crabs.

The lateral regulator reads ``OwnMeasurement.lateral_v_mps``: the air-relative
lateral velocity V sin(beta) when the vehicle reports a wind (WIND_COV on the
MAVLink path, the plant's wind on the direct path), else the body v over
ground (still air: the same number, so calm runs are unchanged).

The crosswind here grows from 0 to 3 m/s from the west over 20 s (a 40 s
1-cos gust at every agent, at its peak at the end of the run), so the
aircraft, started wings level with no crab, must turn into it as it grows.
Before this change the loop held the body v over ground at zero: it flew
with 2.0 deg of sideslip, banked 2.3 deg and turned downwind (heading +17.9
deg after 20 s, crab 3.6 deg against the 5.7 deg the wind needs).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.interface import OwnMeasurement
from controllers.lateral import LateralRegulator, LoopTiming
from xrae_jsbsim import states as st
from xrae_jsbsim.frames import air_relative_v_mps, ned_to_body
from xrae_jsbsim.sim.runner import RunResult, run_scenario
from xrae_jsbsim.sim.scenario import scenario_from_dict

CROSSWIND_MPS = 3.0  # east (from the west), at the gust's peak


def _run(plant: str, transport: str = "inprocess") -> RunResult:
    gusts = [{"agent": a, "start_s": 0.0, "duration_s": 40.0,
              "amplitude_ned_mps": [0.0, CROSSWIND_MPS, 0.0]} for a in (1, 2, 3, 4)]
    s = scenario_from_dict({"name": "crosswind", "duration_s": 20.0, "plants": [plant],
                            "transport": {"kind": transport},
                            "disturbances": {"gusts": gusts}})
    return run_scenario(s, plant)


def _crab(r: RunResult) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sideslip, drift (track - heading) and its expected value, (N, T) [rad]."""
    x, wind = r.record.states, r.record.wind_ned_mps
    c_bn = ned_to_body(x[..., st.PHI], x[..., st.THETA], x[..., st.PSI])
    v_air = x[..., st.U:st.W + 1] - np.einsum("ntij,ntj->nti", c_bn, wind)
    beta = np.arctan2(v_air[..., 1], np.hypot(v_air[..., 0], v_air[..., 2]))
    v_ned = np.einsum("ntji,ntj->nti", c_bn, x[..., st.U:st.W + 1])
    psi = x[..., st.PSI]
    drift = np.arctan2(v_ned[..., 1], v_ned[..., 0]) - psi
    w_east, v_a = wind[..., 1], r.airspeed_mps
    expected = np.arctan2(w_east * np.cos(psi), v_a + w_east * np.sin(psi))
    return beta, drift, expected


def _check_crab(r: RunResult) -> None:
    assert r.divergence is None
    assert r.counters["controller_faults"]["total"] == 0
    assert not r.saturated.any()  # no surface or throttle at a limit
    beta, drift, expected = _crab(r)
    end = np.s_[:, -1]
    assert r.record.wind_ned_mps[0, -1, 1] == pytest.approx(CROSSWIND_MPS, rel=1e-9)
    # Measured (native and JSBSim, the defaults: realistic actuators, discrete design):
    # |beta| <= 0.09 deg while the wind grows, 0.002 deg at its peak; drift 5.728 deg
    # against atan2(W cos psi, V + W sin psi) = 5.730 deg; heading -4.9 deg (into the
    # wind); bank 0.01 deg at most (0.004 deg with ideal actuators and the paper's design).
    assert np.abs(np.degrees(beta)).max() < 0.2  # tolerance 0.2 deg while the wind grows
    assert np.abs(np.degrees(beta[end])).max() < 0.02  # 0.02 deg at the peak
    np.testing.assert_allclose(np.degrees(drift[end]), np.degrees(expected[end]),
                               atol=0.02)  # [deg]
    assert np.degrees(expected[end]).min() > 5.5  # the crab is atan(3 / 30) = 5.7 deg
    assert np.degrees(r.record.states[:, -1, st.PSI]).max() < -4.5  # turned into the wind
    assert np.abs(np.degrees(r.record.states[..., st.PHI])).max() < 0.05  # wings level


@pytest.mark.slow
def test_native_aircraft_crab_in_a_growing_crosswind_over_mavlink() -> None:
    _check_crab(_run("native"))


@pytest.mark.slow
@pytest.mark.parametrize(("plant", "transport"), [("jsbsim", "inprocess"),
                                                  ("native", "direct")])
def test_crab_on_jsbsim_and_on_the_direct_path(plant: str, transport: str) -> None:
    _check_crab(_run(plant, transport))


def test_the_regulator_holds_the_air_relative_v_when_it_is_measured() -> None:
    A = np.array([[-0.9, -2.6, -29.9, 9.77], [-4.35, -26.0, 12.3, 0.0],
                  [0.88, -3.39, -1.38, 0.0], [0.0, 1.0, -0.086, 0.0]])
    B = np.array([[2.0, 5.1], [177.0, -2.4], [6.8, -33.6], [0.0, 0.0]])
    reg = LateralRegulator.design(A, B, LoopTiming(40.0, 120.0))
    base = {"u_mps": 30.0, "w_mps": 0.0, "q_rps": 0.0, "theta_rad": 0.0, "height_m": 300.0,
            "airspeed_mps": 30.0, "v_mps": 1.2, "p_rps": 0.01, "r_rps": -0.02, "phi_rad": 0.03}
    ground = reg.control(OwnMeasurement(**base))
    # measured equal to v: the very same command (still air)
    np.testing.assert_array_equal(reg.control(OwnMeasurement(**base, v_air_mps=1.2)), ground)
    # a crosswind's ground v is no error once the air-relative v is known
    crab = reg.control(OwnMeasurement(**base, v_air_mps=0.0))
    np.testing.assert_allclose(crab, reg.control(OwnMeasurement(**{**base, "v_mps": 0.0})),
                               rtol=0.0, atol=0.0)


def test_air_relative_v_is_the_body_y_component_of_the_air_velocity() -> None:
    # heading east (body y points south) in a wind blowing south at 4 m/s: the air
    # moves with the body y axis, so v over ground 1 m/s is -3 m/s through the air
    w = np.array([-4.0, 0.0, 0.0])
    assert air_relative_v_mps(1.0, 0.0, 0.0, math.pi / 2, w) == pytest.approx(1.0 - 4.0,
                                                                               abs=1e-12)
    rng = np.random.default_rng(3)
    ang = rng.uniform(-1.0, 1.0, (50, 3))
    winds = rng.normal(0.0, 5.0, (50, 3))
    got = air_relative_v_mps(np.zeros(50), ang[:, 0], ang[:, 1], ang[:, 2], winds)
    want = -np.einsum("nij,nj->ni", ned_to_body(ang[:, 0], ang[:, 1], ang[:, 2]), winds)[:, 1]
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-12)  # [m/s], rounding
    scalar = [air_relative_v_mps(0.0, *map(float, a), w) for a, w in zip(ang, winds, strict=True)]
    np.testing.assert_allclose(scalar, want, rtol=0.0, atol=1e-12)  # scalars in alike


def test_still_air_leaves_the_laws_as_they_were() -> None:
    # no wind: no WIND_COV, v_air_mps None, every law runs every tick (none faults on it)
    s = scenario_from_dict({"name": "calm", "duration_s": 1.0, "plants": ["native"]})
    r = run_scenario(s, "native")
    assert r.counters["controller_faults"]["total"] == 0
    assert not r.record.wind_ned_mps.any()


def test_vehicle_sends_wind_cov_on_change_and_the_agent_keeps_it() -> None:
    from xrae_jsbsim.mavlink import AGENT_COMPID, ChannelMap, Endpoint
    from xrae_jsbsim.mavlink.agent import AgentController
    from xrae_jsbsim.mavlink.vehicle import Vehicle, VehicleSettings
    from xrae_jsbsim.plants.linear_plant import paper_operating_point
    from xrae_jsbsim.sim.laws import paper_laws

    op = paper_operating_point(height_m=100.0)
    law = paper_laws(op, (-0.349, 0.349))[0]
    channels = ChannelMap.from_limits(law.limits)
    v = Vehicle(1, op.controls, channels, VehicleSettings(50.0), 100.0, 30.0)
    assert v.wind_telemetry(0.0, np.zeros(3), 100.0) is None  # still air: nothing sent
    frame = v.wind_telemetry(0.5, np.array([0.5, 3.0, -0.25]), 100.0)
    assert frame is not None
    assert v.wind_telemetry(0.525, np.array([0.5, 3.0, -0.25]), 100.0) is None  # unchanged
    (msg,) = Endpoint(1, AGENT_COMPID).parse(frame)
    assert msg.get_type() == "WIND_COV" and msg.time_usec == 500_000
    assert (msg.wind_x, msg.wind_y, msg.wind_z, msg.wind_alt) == (0.5, 3.0, -0.25, 100.0)
    agent = AgentController(law, channels)
    agent.receive(frame)
    np.testing.assert_array_equal(agent._wind_ned, [0.5, 3.0, -0.25])
    bad = v.wind_telemetry(0.55, np.array([math.nan, 0.0, 0.0]), 100.0)
    assert bad is not None
    agent.receive(bad)
    assert agent.stats.bad_measurements == 1  # refused, the last good wind kept
    np.testing.assert_array_equal(agent._wind_ned, [0.5, 3.0, -0.25])
