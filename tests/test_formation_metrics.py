"""Formation metrics in a moving frame (issue 27 item 7), on records made here in closed form.

Each record is built so that the figure has a closed form: aircraft exactly in
their slots of a rigidly turning frame (turn rate g tan(phi) / V, airspeeds
omega r), an exponential return to the slot after an event, two aircraft
that pass at a known distance. The tolerance of each check is beside it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.atmosphere import G0_MPS2
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.sim.evaluation.formation_metrics import (
    control_rms,
    min_separation,
    plant_difference,
    recoveries,
    slot_error_figures,
    steady_turns,
    time_at_limits_s,
)
from xrae_jsbsim.sim.evaluation.formation_summary import (
    bank_limit_rad,
    formation_events,
    slot_summary,
)
from xrae_jsbsim.sim.evaluation.result import RunOutput
from xrae_jsbsim.sim.record import FRAME_COLUMNS, RunRecord
from xrae_jsbsim.sim.scenario import scenario_from_dict

V_MPS = 30.0
BANK_RAD = math.radians(20.0)
OMEGA_RPS = G0_MPS2 * math.tan(BANK_RAD) / V_MPS  # 0.1191 rad/s = 6.82 deg/s
#: Slots (along, cross, up) of a V of four, 20 m spacing [m].
SLOTS_M = np.array([[0.0, 0.0, 0.0], [-20.0, -20.0, 0.0], [-20.0, 20.0, 0.0],
                    [-40.0, -40.0, 0.0]])


def _turning_frame(t: np.ndarray, t_in: float, t_out: float, ramp_s: float) -> np.ndarray:
    """A frame flying north at V, rolling into a right turn at ``t_in`` over ``ramp_s``
    (turn rate linear in time), holding OMEGA, rolling out from ``t_out``; (T, 6)."""
    w = OMEGA_RPS * np.clip(np.minimum((t - t_in) / ramp_s, (t_out - t) / ramp_s), 0.0, 1.0)
    dt = np.diff(t, prepend=t[0])
    course = np.cumsum(w * dt)  # rectangle rule: the record is what the metrics read
    # Position: integrate the velocity along the course with the same rule.
    north = np.cumsum(V_MPS * np.cos(course) * dt)
    east = np.cumsum(V_MPS * np.sin(course) * dt)
    return np.stack([north, east, np.full_like(t, 300.0), course, w,
                     np.full_like(t, V_MPS)], axis=1)


def _slots(frame: np.ndarray) -> np.ndarray:
    """Slot positions (N, T, 3) of SLOTS_M in ``frame``."""
    c, s = np.cos(frame[:, 3]), np.sin(frame[:, 3])
    north = frame[:, 0] + SLOTS_M[:, :1] * c - SLOTS_M[:, 1:2] * s
    east = frame[:, 1] + SLOTS_M[:, :1] * s + SLOTS_M[:, 1:2] * c
    return np.stack([north, east, frame[:, 2] + SLOTS_M[:, 2:3]], axis=-1)


def _record(t: np.ndarray, frame: np.ndarray, slot_m: np.ndarray, positions: np.ndarray,
            airspeed: np.ndarray, controls: np.ndarray | None = None) -> RunRecord:
    n, k = slot_m.shape[0], t.size
    states = np.zeros((n, k, st.N_STATES))
    states[:, :, [st.NORTH, st.EAST, st.HEIGHT]] = positions
    return RunRecord(
        time_s=t, states=states, airspeed_mps=airspeed,
        controls=np.zeros((n, k, 4)) if controls is None else controls,
        saturated=np.zeros((n, k, 4), bool), height_ref_m=np.full((n, k), 300.0),
        airspeed_ref_mps=np.full((n, k), V_MPS), failsafe=np.zeros((n, k), bool),
        neighbours_used=np.zeros((n, k), int), neighbours_dropped=np.zeros((n, k), int),
        height_tracked=(True,) * n, airspeed_tracked=(True,) * n,
        wind_ned_mps=np.zeros((n, k, 3)), slot_m=slot_m, frame=frame)


def test_the_frame_columns_are_those_the_metrics_read() -> None:
    # turn_figures reads the turn rate and the airspeed by index (4, 5).
    assert FRAME_COLUMNS[4] == "frame_turn_rate_rps" and FRAME_COLUMNS[5] == "frame_airspeed_mps"


def test_slot_errors_rms_and_peak_in_closed_form() -> None:
    # One aircraft 3 m ahead and 4 m right of its slot for half the run, on it otherwise.
    t = np.arange(0.0, 10.0, 0.5)
    e = np.zeros((1, t.size, 3))
    e[0, t >= 5.0] = [3.0, 4.0, 0.0]
    f = slot_error_figures(e, t)
    assert f["peak_3d_m"] == 5.0 and f["peak_3d_t_s"] == 5.0  # exact: 3-4-5
    assert f["rms_3d_m"] == pytest.approx(5.0 / math.sqrt(2.0), rel=1e-12)  # float rounding
    assert f["rms_along_m"] == pytest.approx(3.0 / math.sqrt(2.0), rel=1e-12)
    assert f["peak_height_m"] == 0.0


def test_a_rigid_turn_flown_exactly_meets_its_turn_rate_and_speed_ratio() -> None:
    # Every aircraft in its slot of a rigidly turning frame: 13.2 s for 90 deg at 20 deg bank.
    t = np.arange(0.0, 40.0, 0.025)  # 40 Hz
    frame = _turning_frame(t, 5.0, 5.0 + 2.0 + math.pi / 2 / OMEGA_RPS, 2.0)
    slots = _slots(frame)
    # Airspeed = omega * radius in the steady part (calm air), V elsewhere.
    radius = np.hypot(V_MPS / OMEGA_RPS - SLOTS_M[:, 1], SLOTS_M[:, 0])
    steady = np.abs(frame[:, 4]) >= 0.999 * OMEGA_RPS
    airspeed = np.where(steady, OMEGA_RPS * radius[:, None], V_MPS)
    rec = _record(t, frame, slots, slots, airspeed)
    parts = steady_turns(t, frame[:, 4])
    assert len(parts) == 1
    i, j = parts[0]
    # The plateau of a linear roll-in of 2 s: from 2 s after the roll-in starts, one sample.
    assert t[i] == pytest.approx(7.0, abs=0.025) and t[j] == pytest.approx(
        7.0 + math.pi / 2 / OMEGA_RPS - 2.0, abs=0.025)
    scenario = scenario_from_dict({"name": "turn", "duration_s": 40.0, "formation": {
        "shape": "v", "spacing_m": 20.0, "bank_limit_deg": 20.0}})
    op = OperatingPoint(V_MPS, 300.0, 0.0, 0.0, 0.5, 0.0, "native")
    out = RunOutput(scenario, "native", "direct", rec, op, counters={})
    summary = slot_summary(out, 0.025)
    assert summary is not None and summary.errors.peak_3d_m < 1e-9  # on the slots exactly
    (turn,) = summary.turns
    assert turn.frame_turn_rate_rps == pytest.approx(OMEGA_RPS, rel=1e-12)
    assert turn.expected_turn_rate_rps == pytest.approx(OMEGA_RPS, rel=1e-12)
    assert turn.bank_limit_rad == pytest.approx(BANK_RAD, rel=1e-15)
    # Outer aircraft: slot 4 (40 m left, turning right); inner: slot 3 (20 m right).
    assert (turn.outer_agent, turn.inner_agent) == (4, 3)
    assert turn.radius_ratio == pytest.approx(radius[3] / radius[2], rel=1e-9)
    assert turn.airspeed_ratio_error_fraction < 1e-12  # airspeeds omega r: exact
    # The ground-track course of each aircraft turns at the frame's rate: the course of the
    # central difference of a circular arc sampled uniformly is the tangent's, so the error
    # is the rectangle rule's (1e-4 at 40 Hz: |measured / expected - 1| < 1e-3).
    for rate in turn.measured_turn_rate_rps.values():
        assert rate == pytest.approx(OMEGA_RPS, rel=1e-3)
    assert turn.max_abs_turn_rate_error_fraction < 1e-3
    assert abs(turn.mean_turn_rate_error_fraction) < 1e-3
    # A turn whose rate a command caps below the bank limit's has no g tan(phi) / V.
    capped = scenario_from_dict({"name": "turn", "duration_s": 40.0, "formation": {
        "shape": "v", "spacing_m": 20.0}, "events": [
            {"time_s": 5.0, "heading_deg": 90.0, "turn_rate_dps": 5.0}]})
    assert bank_limit_rad(capped, 4.0) == pytest.approx(BANK_RAD, rel=1e-15)
    assert bank_limit_rad(capped, 6.0) is None


def test_turn_rate_against_g_tan_phi_over_v_with_a_bank_limit() -> None:
    from xrae_jsbsim.sim.evaluation.formation_metrics import turn_figures

    t = np.arange(0.0, 30.0, 0.025)
    frame = _turning_frame(t, 2.0, 20.0, 1.0)
    slots = _slots(frame)
    rec_states = np.zeros((4, t.size, st.N_STATES))
    rec_states[:, :, [st.NORTH, st.EAST, st.HEIGHT]] = slots
    (part,) = steady_turns(t, frame[:, 4])
    exact = turn_figures(rec_states, np.full((4, t.size), V_MPS), slots, frame, t, part,
                         BANK_RAD)
    assert exact["expected_turn_rate_rps"] == pytest.approx(OMEGA_RPS, rel=1e-12)
    assert abs(exact["frame_turn_rate_error_fraction"]) < 1e-12
    assert exact["max_abs_turn_rate_error_fraction"] < 1e-3  # rectangle rule, as above
    # A bank limit of 21 deg asks 5.5 % more rate than 20 deg gives: tan 21 / tan 20 - 1.
    off = turn_figures(rec_states, np.full((4, t.size), V_MPS), slots, frame, t, part,
                       math.radians(21.0))
    slower = 1.0 - math.tan(BANK_RAD) / math.tan(math.radians(21.0))  # 0.0519
    assert off["max_abs_turn_rate_error_fraction"] == pytest.approx(slower, abs=1e-3)
    assert off["mean_turn_rate_error_fraction"] == pytest.approx(-slower, abs=1e-3)


def test_recovery_of_an_exponential_return_to_the_slot() -> None:
    # e(t) = A exp(-(t - te) / tau) after te: back within d at te + tau ln(A / d).
    tau, amp, te, d = 2.0, 4.0, 5.0, 1.0
    t = np.arange(0.0, 30.0, 0.001)
    e = np.where(t >= te, amp * np.exp(-(t - te) / tau), 0.0)[None, :]
    (r,) = recoveries(t, np.vstack([e, 0.5 * e]), [(te, "impulse on agent 1")], d)
    assert r["recovery_s"] == pytest.approx(tau * math.log(amp / d), abs=1e-3)  # one sample
    assert r["peak_error_m"] == pytest.approx(amp, rel=1e-12)
    # An event that finds the formation outside and a second event before it is back:
    # the first's recovery runs on through the second's.
    (r1, r2) = recoveries(t, e, [(te, "a"), (te + 1.0, "b")], d)
    assert r1["recovery_s"] == pytest.approx(tau * math.log(amp / d), abs=1e-3)
    assert r2["recovery_s"] == pytest.approx(tau * math.log(amp / d) - 1.0, abs=1e-3)
    # Never back: None, not a number.
    (never,) = recoveries(t, np.full((1, t.size), 2.0), [(te, "a")], d)
    assert never["recovery_s"] is None and never["recovered_at_s"] is None


def test_minimum_separation_of_two_aircraft_passing_at_a_known_distance() -> None:
    # Aircraft 2 flies east past aircraft 1 (fixed at the origin) 12 m to the north.
    t = np.linspace(-5.0, 5.0, 1001)
    s = np.zeros((3, t.size, st.N_STATES))
    s[1, :, st.NORTH] = 12.0
    s[1, :, st.EAST] = 10.0 * t
    s[2, :, st.NORTH] = -100.0
    out = min_separation(s, t)
    assert out == {"distance_m": pytest.approx(12.0, abs=1e-12), "t_s": pytest.approx(0.0,
                   abs=1e-12), "agents": (1, 2)}
    # The k-d tree path (a large formation) finds the same pair and distance.
    from xrae_jsbsim.sim.evaluation import formation_metrics as fm

    big = fm._PAIRWISE_MAX
    try:
        fm._PAIRWISE_MAX = 0
        assert min_separation(s, t) == out
    finally:
        fm._PAIRWISE_MAX = big


def test_control_effort_and_time_at_limits() -> None:
    # Aileron a square wave of +-0.1 rad about trim 0: RMS 0.1 rad; throttle 0.1 above trim.
    t = np.arange(0.0, 4.0, 0.25)
    u = np.zeros((1, t.size, 4))
    u[0, :, st.AILERON] = 0.1 * np.where(np.arange(t.size) % 2, 1.0, -1.0)
    u[0, :, st.THROTTLE] = 0.6
    trim = np.array([0.0, 0.0, 0.0, 0.5])
    assert control_rms(u, trim)[0] == pytest.approx([0.0, 0.1, 0.0, 0.1], rel=1e-12)
    sat = np.zeros((1, t.size, 4), bool)
    sat[0, 3:7, st.RUDDER] = True
    sat[0, 5:9, st.ELEVATOR] = True  # overlaps: 3..8 is 6 samples
    assert time_at_limits_s(sat, 0.25)[0] == pytest.approx(1.5, abs=1e-12)


def test_plant_difference_is_the_rms_over_the_reference_peak() -> None:
    a = np.zeros((2, 5, 3))
    a[0, :, 1] = [0.0, 1.0, 3.0, 1.0, 0.0]
    b = a.copy()
    b[1, 2, 2] = 0.3  # one sample of 10 differs by 0.3 m
    d = plant_difference(a, b)
    assert d["peak_m"] == 3.0
    assert d["rms_difference_m"] == pytest.approx(0.3 / math.sqrt(10.0), rel=1e-12)
    assert d["fraction_of_peak"] == pytest.approx(0.1 / math.sqrt(10.0), rel=1e-12)
    assert plant_difference(np.zeros((1, 3, 3)), a[:1, :3])["fraction_of_peak"] is None


def test_the_events_recoveries_are_measured_from() -> None:
    s = scenario_from_dict({
        "name": "ev", "duration_s": 20.0,
        "disturbances": {"impulses": [{"agent": 2, "time_s": 3.0, "delta_w_mps": 1.0}],
                         "gusts": [{"agent": 1, "start_s": 5.0, "duration_s": 2.0,
                                    "amplitude_ned_mps": [0.0, 3.0, 0.0]}]},
        "comms": {"cuts": [{"link": [1, 2], "at_s": 8.0, "restore_s": 12.0}]},
        "formation": {"shape": "echelon_left"},
        "events": [{"time_s": 10.0, "heading_deg": 90.0, "bank_limit_deg": 25.0},
                   {"time_s": 15.0, "shape": "line_abreast", "spacing_m": 25.0}]})
    assert formation_events(s) == [
        (3.0, "impulse on agent 2"), (5.0, "gust on agent 1"), (8.0, "link 1-2 lost"),
        (10.0, "command: heading 90 deg, bank limit 25 deg"), (12.0, "link 1-2 restored"),
        (15.0, "command: spacing 25 m, shape line_abreast")]


def test_a_run_without_a_formation_frame_has_no_slots_block() -> None:
    t = np.arange(0.0, 1.0, 0.5)
    rec = _record(t, np.zeros((t.size, 6)), np.zeros((1, t.size, 3)), np.zeros((1, t.size, 3)),
                  np.full((1, t.size), V_MPS))
    import dataclasses

    bare = dataclasses.replace(rec, slot_m=None, frame=None)
    scenario = scenario_from_dict({"name": "h", "duration_s": 1.0})
    op = OperatingPoint(V_MPS, 300.0, 0.0, 0.0, 0.5, 0.0, "native")
    assert slot_summary(RunOutput(scenario, "native", "direct", bare, op, counters={}),
                        0.5) is None
