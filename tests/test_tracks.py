"""Tracks of a run: timeseries.csv's track columns (positions, roll, yaw, air angles, slots,
slot errors, the frame), the run's events, and the track figures."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from formation_turn import (
    BANK_RAD,
    COURSE0_RAD,
    ERRORS_M,
    OFFSETS_M,
    TURN_RATE_RPS,
    V_MPS,
    short_formation_run,
)

from xrae_jsbsim import states as st
from xrae_jsbsim.sim.evaluation.result import RunResult
from xrae_jsbsim.sim.plots import along_track_m, track_figures, write_figures
from xrae_jsbsim.sim.record import FRAME_COLUMNS
from xrae_jsbsim.sim.results import (
    TIMESERIES_QUANTITIES,
    ResultWriter,
    add_runs,
    timeseries_columns,
    timeseries_table,
)
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import scenario_from_dict
from xrae_jsbsim.sim.tracks import (
    SLOT_QUANTITIES,
    TRACK_QUANTITIES,
    run_events,
    track_columns,
    tracks_of,
)

#: timeseries.csv keeps 9 significant digits: positions of ~2 km to 1e-5 m, angles of
#: ~1 rad to 1e-8 rad.
CSV_POSITION_TOL_M = 1e-5
CSV_ANGLE_TOL_RAD = 1e-8


@pytest.fixture(scope="module")
def turn() -> RunResult:
    return short_formation_run()


@pytest.fixture(scope="module")
def straight() -> RunResult:
    """A paper-like run (no formation frame): 2 s on the linear plant."""
    s = scenario_from_dict({"name": "straight", "duration_s": 2.0, "disturbances": {
        "impulses": [{"agent": 1, "time_s": 0.5, "delta_w_mps": 0.5}]}})
    return run_scenario(s, "linear")


def _csv(tmp_path, result):
    with ResultWriter(tmp_path / "out") as w:
        add_runs(w, [result])
        w.commit()
    path = tmp_path / "out" / "timeseries.csv"
    header = path.read_text().splitlines()[0].split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def test_paper_csv_gains_columns_only(tmp_path, straight):
    header, data = _csv(tmp_path, straight)
    n = len(straight.agent_ids)
    older = ["time_s"] + [f"a{a}.{q}" for a in straight.agent_ids
                          for q, _ in TIMESERIES_QUANTITIES]
    assert header[:len(older)] == older  # every older column where it was
    assert header[len(older):] == [f"a{a}.{q}" for a in straight.agent_ids
                                   for q in TRACK_QUANTITIES]  # then 6 per agent, no slot
    assert len(header) == 1 + n * (len(TIMESERIES_QUANTITIES) + len(TRACK_QUANTITIES))
    table = timeseries_table(straight)
    np.testing.assert_array_equal(table[:, header.index("a2.height_m")],
                                  straight.record.height_m[1])  # the record's, unchanged
    # the paper flies north wings-level: east 0, roll and yaw 0, sideslip 0; north = the
    # record's to the CSV's 9 digits
    for a in straight.agent_ids:
        for q in ("east_m", "roll_rad", "yaw_rad", "sideslip_rad"):
            assert np.abs(data[:, header.index(f"a{a}.{q}")]).max() < CSV_ANGLE_TOL_RAD, q
        k = straight.agent_ids.index(a)
        np.testing.assert_allclose(data[:, header.index(f"a{a}.north_m")],
                                   straight.record.states[k, :, st.NORTH], rtol=2e-9,
                                   atol=CSV_POSITION_TOL_M)
    # alpha of the trimmed linear plant: theta0 = alpha0 = -4.896 deg (PAPER-NOTES 2)
    assert data[0, header.index("a3.alpha_rad")] == pytest.approx(math.radians(-4.896), abs=1e-5)


def test_formation_csv_has_slots_slot_errors_and_the_frame(tmp_path, turn):
    header, data = _csv(tmp_path, turn)
    assert header[-len(FRAME_COLUMNS):] == list(FRAME_COLUMNS)  # once, at the end
    assert header.count("frame_course_rad") == 1
    assert header == timeseries_columns(turn.agent_ids, True)
    for k, a in enumerate(turn.agent_ids):
        for j, q in enumerate(("slot_along_error_m", "slot_cross_error_m",
                               "slot_height_error_m")):
            # the errors the turn was built with, in the frame's axes (record.slot_errors_m)
            np.testing.assert_allclose(data[:, header.index(f"a{a}.{q}")], ERRORS_M[k, j],
                                       rtol=0, atol=CSV_POSITION_TOL_M, err_msg=q)
        np.testing.assert_allclose(data[:, header.index(f"a{a}.roll_rad")], BANK_RAD,
                                   rtol=0, atol=CSV_ANGLE_TOL_RAD)
        np.testing.assert_allclose(data[:, header.index(f"a{a}.yaw_rad")],
                                   COURSE0_RAD + TURN_RATE_RPS * turn.time_s, rtol=0,
                                   atol=CSV_ANGLE_TOL_RAD)
        slot_n = data[:, header.index(f"a{a}.slot_north_m")]
        np.testing.assert_allclose(slot_n, turn.record.slot_m[k, :, 0], rtol=0,
                                   atol=CSV_POSITION_TOL_M)
    np.testing.assert_allclose(data[:, header.index("frame_turn_rate_rps")], TURN_RATE_RPS,
                               rtol=1e-8)


def test_sideslip_is_the_air_relative_velocitys():
    """Flying north at 30 m/s in air moving east at 3 m/s: the air comes from the left,
    beta = atan2(v_air, |u_air, w_air|) = atan2(-3, 30) (positive: air from the right)."""
    from xrae_jsbsim.sim.record import Recorder

    rec = Recorder(1, (False,), (False,), capacity=1)
    x = np.zeros((1, 12))
    x[0, st.U] = 30.0
    rec.add(0.0, x, np.full(1, math.hypot(30.0, 3.0)), np.zeros((1, 4)),
            np.zeros((1, 4), bool), np.array([[100.0, 30.0]]), np.zeros(1, bool),
            np.zeros(1, int), np.zeros(1, int), wind_ned_mps=np.array([[0.0, 3.0, 0.0]]))
    t = tracks_of(rec.record())
    assert t.sideslip_rad[0, 0] == pytest.approx(math.atan2(-3.0, 30.0), abs=1e-15)
    assert t.alpha_rad[0, 0] == pytest.approx(0.0, abs=1e-15)


def test_track_columns_without_and_with_frame():
    assert len(track_columns((1, 2, 3), False)) == 3 * len(TRACK_QUANTITIES)
    assert len(track_columns((1, 2, 3), True)) == (3 * (len(TRACK_QUANTITIES)
                                                        + len(SLOT_QUANTITIES))
                                                   + len(FRAME_COLUMNS))
    assert all(c.rsplit("_", 1)[-1] in ("m", "rad", "rps", "mps")
               for c in track_columns((1,), True))  # every column carries its unit


def test_events_in_time_order_with_a_divergence(turn):
    from xrae_jsbsim.sim.envelope import Divergence

    events = run_events(turn.scenario, 2.0, Divergence(3, 0.75, "alpha 0.93 rad beyond "
                                                                 "+-0.5 rad"))
    assert [(e.time_s, e.agents) for e in events] == [(0.5, (1,)), (0.75, (3,)),
                                                        (1.0, (1, 2)), (1.5, (1, 2))]
    assert run_events(turn.scenario, 0.9)[-1].text == "impulse on agent 1: w +0.5 m/s"


def test_along_track_distance_of_the_turn(turn):
    """The frame flies V t along its arc; a slot a metres ahead is V t + a along."""
    tracks = tracks_of(turn.record)
    assert tracks.frame is not None and tracks.slot_m is not None
    frame_along = along_track_m(tracks, tracks.frame[None, :, 0], tracks.frame[None, :, 1])
    # chords of 0.025 s on a 252 m radius: shorter than the arc by (w dt)^2 / 24 = 3.7e-7
    np.testing.assert_allclose(frame_along[0], V_MPS * turn.time_s, rtol=1e-6, atol=1e-9)
    slot_along = along_track_m(tracks, tracks.slot_m[:, :, 0], tracks.slot_m[:, :, 1])
    np.testing.assert_allclose(slot_along - frame_along,
                               np.broadcast_to(OFFSETS_M[:, :1], slot_along.shape), rtol=0,
                               atol=1e-9)


@pytest.mark.slow  # three figures: 3.7 s on the loaded machine
def test_track_figures_only_with_a_frame(tmp_path, turn, straight):
    names = track_figures(turn, "linear", lambda n: tmp_path / n)
    assert names == ["tracks_top_linear.png", "tracks_side_linear.png",
                     "slot_errors_linear.png"]
    for n in names:
        assert (tmp_path / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert track_figures(straight, "linear", lambda n: tmp_path / n) == []
    # the paper's figures unchanged: write_figures of a run without a frame names only them
    assert write_figures([straight], lambda n: tmp_path / n) == ["linear.png"]


def test_results_folder_holds_the_acmi_file(tmp_path, turn, straight):
    other = dataclasses.replace(straight, plant="native")
    with ResultWriter(tmp_path / "two") as w:
        add_runs(w, [turn, other])
        w.commit()
    names = sorted(p.name for p in (tmp_path / "two").iterdir())
    assert "flight_linear.acmi" in names and "flight_native.acmi" in names
    _csv(tmp_path, turn)
    assert (tmp_path / "out" / "flight.acmi").read_bytes().startswith(
        b"\xef\xbb\xbfFileType=text/acmi/tacview\nFileVersion=2.2\n")


@pytest.mark.slow  # a 2 s run with its design: 3.3 s on the loaded machine
def test_a_formation_flown_in_its_frame_writes_its_tracks(tmp_path):
    """The loop's own slots and frame (sim.frame_setup), not a made-up record: the CSV's
    slot columns are the record's, flight.acmi reads back with pyacmi, the figures exist."""
    from pyacmi import Acmi

    from xrae_jsbsim.sim.acmi import FlatEarth, written_samples

    s = scenario_from_dict({"name": "v", "duration_s": 2.0, "formation": {
        "shape": "v", "spacing_m": 20.0, "heading_deg": 45.0},
        "events": [{"time_s": 1.0, "heading_deg": 90.0}]})
    r = run_scenario(s, "linear")
    rec = r.record
    assert rec.slot_m is not None and rec.frame is not None and rec.slot_errors_m is not None
    header, data = _csv(tmp_path, r)
    for k, a in enumerate(r.agent_ids):
        for j, q in enumerate(SLOT_QUANTITIES):
            truth = rec.slot_m[k, :, j] if j < 3 else rec.slot_errors_m[k, :, j - 3]
            np.testing.assert_allclose(data[:, header.index(f"a{a}.{q}")], truth, rtol=2e-9,
                                       atol=CSV_POSITION_TOL_M, err_msg=q)
    acmi = Acmi()
    acmi.load_acmi(str(tmp_path / "out" / "flight.acmi"))
    assert len(acmi.objects) == 2 * len(r.agent_ids) + 1
    earth = FlatEarth(acmi.reference_latitude, acmi.reference_longitude)
    idx = written_samples(rec.time_s)
    for k, a in enumerate(r.agent_ids):
        obj = acmi.objects[f"{0x20000000 + a:x}"]  # the slot, as the loop flew it
        lat = np.array(list(obj.data["Latitude"].values()))
        lon = np.array(list(obj.data["Longitude"].values()))
        n, e = earth.north_east_m(lat - acmi.reference_latitude,
                                  lon - acmi.reference_longitude)
        assert np.abs(n - rec.slot_m[k, idx, 0]).max() < 0.01  # the 0.01 m
        assert np.abs(e - rec.slot_m[k, idx, 1]).max() < 0.01
    text = (tmp_path / "out" / "flight.acmi").read_text(encoding="utf-8")
    assert "\n#1.0\n0,Event=Bookmark|formation: heading 90 deg\n" in text
    assert write_figures([r], lambda n: tmp_path / n) == [
        "linear.png", "tracks_top_linear.png", "tracks_side_linear.png",
        "slot_errors_linear.png"]


@pytest.mark.parametrize("own_turbulence", [False, True])
def test_air_angles_are_jsbsims_own(own_turbulence):
    """The track's alpha and sideslip, from the recorded state and wind, are JSBSim's own
    ``aero/alpha-rad`` and ``aero/beta-rad`` in a 3D wind, its Tustin turbulence too
    (measured 2.6e-14 / 1.2e-13 rad without, 1.2e-12 / 4.7e-12 rad with)."""
    from xrae_jsbsim.analysis.trim import trim
    from xrae_jsbsim.plants.jsbsim_plant import JSBSimPlant
    from xrae_jsbsim.plants.native_model import NativeModel
    from xrae_jsbsim.sim.record import Recorder

    plant = JSBSimPlant(trim(NativeModel()), 1, 120.0)
    plant.set_wind_ned(np.array([[1.0, 3.0, 0.5]]))
    if own_turbulence:
        plant.set_turbulence("tustin", 7.5, 4, 3)
    rec = Recorder(1, (False,), (False,))
    theirs = []
    for k in range(120):
        plant.step(3)
        rec.add(k / 40, plant.states(), np.full(1, 30.0), np.zeros((1, 4)),
                np.zeros((1, 4), bool), np.array([[300.0, 30.0]]), np.zeros(1, bool),
                np.zeros(1, int), np.zeros(1, int), wind_ned_mps=plant.wind_ned())
        theirs.append((plant.fdms[0]["aero/alpha-rad"], plant.fdms[0]["aero/beta-rad"]))
    tracks = tracks_of(rec.record())
    jsb = np.array(theirs)
    np.testing.assert_allclose(tracks.alpha_rad[0], jsb[:, 0], rtol=0, atol=1e-10)
    np.testing.assert_allclose(tracks.sideslip_rad[0], jsb[:, 1], rtol=0, atol=1e-10)
    assert np.abs(jsb[:, 1]).max() > 0.02  # the crosswind is seen: -0.1 rad at first


def test_a_run_that_recorded_nothing_writes_empty_tracks(tmp_path, turn):
    """A run that ended before its first recorded tick: a header-only CSV's table, an ACMI
    file of its header and bookmarks only, no track figure."""
    from xrae_jsbsim.sim.acmi import run_acmi

    rec = turn.record
    empty = dataclasses.replace(rec, **{
        name: getattr(rec, name)[:, :0] for name in (
            "states", "airspeed_mps", "controls", "saturated", "height_ref_m",
            "airspeed_ref_mps", "failsafe", "neighbours_used", "neighbours_dropped",
            "wind_ned_mps", "slot_m")}, time_s=rec.time_s[:0], frame=rec.frame[:0])
    r = dataclasses.replace(turn, record=empty)
    assert timeseries_table(r).shape == (0, len(timeseries_columns(r.agent_ids, True)))
    text = run_acmi(r)
    assert text.count("\n10000001,") == 0 and text.startswith("\ufeffFileType=")
    assert track_figures(r, "linear", lambda n: tmp_path / n) == []
