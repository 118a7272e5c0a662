"""flight.acmi read back by a parser of the format from PyPI (pyacmi): every object, its
times and positions equal to the run's; bookmarks at the events; hostile text escaped."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from formation_turn import OFFSETS_M, short_formation_run
from pyacmi import Acmi

from xrae_jsbsim.mavlink.messages import Geodesy
from xrae_jsbsim.mavlink.vehicle import VehicleSettings
from xrae_jsbsim.sim.acmi import (
    AIRCRAFT_ID_BASE,
    FRAME_OBJECT_ID,
    MAX_RATE_HZ,
    ORIGIN_LAT_DEG,
    ORIGIN_LON_DEG,
    SLOT_ID_BASE,
    AcmiObjects,
    FlatEarth,
    acmi_text,
    escape_text,
    run_acmi,
    written_samples,
)
from xrae_jsbsim.sim.evaluation.result import RunResult
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import scenario_from_dict
from xrae_jsbsim.sim.tracks import record_events, run_events, tracks_of

#: Positions read back within 0.01 m (the issue's figure); the file's 1e-10 deg gives
#: 1.1e-5 m north and 1.6e-5 m east at 47.4 deg, altitude 4 decimals 5e-5 m.
POSITION_TOL_M = 0.01
#: Attitude is written with 4 decimals [deg]: within 5e-5 deg; AOA, AOS and TAS with 3
#: [deg, m/s]: within 5e-4.
ANGLE_TOL_DEG = 5e-5
AIR_ANGLE_TOL_DEG = 5e-4
TAS_TOL_MPS = 5e-4


@pytest.fixture(scope="module")
def turn() -> RunResult:
    return short_formation_run()


def _read(tmp_path: Path, text: str) -> Acmi:
    path = tmp_path / "flight.acmi"
    path.write_text(text, encoding="utf-8")
    acmi = Acmi()
    acmi.load_acmi(str(path))
    return acmi


def _series(obj, field: str) -> tuple[np.ndarray, np.ndarray]:
    data = obj.data[field]
    return np.array(list(data.keys())), np.array(list(data.values()), dtype=float)


def test_every_object_its_times_and_positions_equal_the_runs(tmp_path, turn, capsys):
    acmi = _read(tmp_path, run_acmi(turn))
    tracks = tracks_of(turn.record)
    idx = written_samples(tracks.time_s)
    times = tracks.time_s[idx]
    earth = FlatEarth(acmi.reference_latitude, acmi.reference_longitude)
    assert (acmi.reference_latitude, acmi.reference_longitude) == (ORIGIN_LAT_DEG,
                                                                  ORIGIN_LON_DEG)
    assert acmi.file_type == "text/acmi/tacview" and acmi.file_version == 2.2
    ids = turn.agent_ids
    expected = ({f"{AIRCRAFT_ID_BASE + a:x}" for a in ids} | {f"{SLOT_ID_BASE + a:x}" for a in ids}
                | {f"{FRAME_OBJECT_ID:x}"})
    assert set(acmi.objects) == expected  # 4 aircraft, 4 slots, the frame's reference point
    assert tracks.slot_m is not None and tracks.frame is not None
    worst = 0.0
    for k, agent in enumerate(ids):
        for oid, north, east, height in (
                (AIRCRAFT_ID_BASE + agent, tracks.north_m[k], tracks.east_m[k],
                 tracks.height_m[k]),
                (SLOT_ID_BASE + agent, tracks.slot_m[k, :, 0], tracks.slot_m[k, :, 1],
                 tracks.slot_m[k, :, 2])):
            obj = acmi.objects[f"{oid:x}"]
            t_lat, lat = _series(obj, "Latitude")
            t_lon, lon = _series(obj, "Longitude")
            t_alt, alt = _series(obj, "Altitude")
            np.testing.assert_array_equal(t_lat, times)  # every written sample, exactly
            np.testing.assert_array_equal(t_lon, times)
            np.testing.assert_array_equal(t_alt, times)
            n, e = earth.north_east_m(lat - acmi.reference_latitude,
                                      lon - acmi.reference_longitude)
            err = max(np.abs(n - north[idx]).max(), np.abs(e - east[idx]).max())
            assert err < POSITION_TOL_M, (oid, err)
            assert np.abs(alt - height[idx]).max() <= 5e-5 + 1e-9  # 4 decimals
            worst = max(worst, err)
    frame = acmi.objects[f"{FRAME_OBJECT_ID:x}"]
    _, lat = _series(frame, "Latitude")
    n, _ = earth.north_east_m(lat - acmi.reference_latitude, 0.0 * lat)
    assert np.abs(n - tracks.frame[idx, 0]).max() < POSITION_TOL_M
    assert worst < 2e-5  # what the 10 decimals give horizontally (measured 5.5e-6 m)
    assert "Unknown Object property" not in capsys.readouterr().out  # every property known


def test_attitude_airspeed_and_names(tmp_path, turn):
    acmi = _read(tmp_path, run_acmi(turn))
    tracks = tracks_of(turn.record)
    idx = written_samples(tracks.time_s)
    for k, agent in enumerate(turn.agent_ids):
        obj = acmi.objects[f"{AIRCRAFT_ID_BASE + agent:x}"]
        for field, truth, tol in (
                ("Roll", tracks.roll_rad[k], ANGLE_TOL_DEG),
                ("Pitch", tracks.pitch_rad[k], ANGLE_TOL_DEG),
                ("Yaw", tracks.yaw_rad[k], ANGLE_TOL_DEG),
                ("AOA", tracks.alpha_rad[k], AIR_ANGLE_TOL_DEG),
                ("AOS", tracks.sideslip_rad[k], AIR_ANGLE_TOL_DEG)):
            _, value = _series(obj, field)
            np.testing.assert_allclose(value, np.degrees(truth[idx]), rtol=0, atol=tol,
                                       err_msg=field)
        _, tas = _series(obj, "TAS")
        np.testing.assert_allclose(tas, tracks.airspeed_mps[k, idx], rtol=0, atol=TAS_TOL_MPS)
        assert obj.get_value("Slot") == k  # agent 1 leads: slot 0
        assert obj.get_value("Group") == "turn"
        assert obj.get_value("CallSign") == f"agent {agent}"
        assert obj.get_value("Name") == "X-RAE1" and obj.tags == "Air+FixedWing"
        assert obj.get_value("Color") in ("Blue", "Red", "Green", "Orange")


def test_bookmarks_at_the_events(turn):
    text = run_acmi(turn)
    events = sorted(run_events(turn.scenario, float(turn.time_s[-1]))
                    + record_events(turn.record, turn.agent_ids), key=lambda e: e.time_s)
    # the scenario's, and what the record shows: agents 1 and 2 drop each other's vector
    # 0.25 s after the cut and have it again 0.025 s (a tick) after the restore
    assert [(e.time_s, e.text) for e in events] == [
        (0.5, "impulse on agent 1: w +0.5 m/s"), (1.0, "link 1-2 lost"),
        (1.25, "agent 1 drops 1 neighbour vector(s)"),
        (1.25, "agent 2 drops 1 neighbour vector(s)"), (1.5, "link 1-2 restored"),
        (1.525, "agent 1 has every neighbour again"),
        (1.525, "agent 2 has every neighbour again")]
    now, marks = None, []
    for line in text.splitlines():
        if line.startswith("#"):
            now = float(line[1:])
        elif line.startswith("0,Event=Bookmark|"):
            marks.append((now, line.split("|")[-1], line.split("|")[1:-1]))
    assert [(t, m) for t, m, _ in marks] == [(e.time_s, e.text) for e in events]
    a1, a2 = f"{AIRCRAFT_ID_BASE + 1:x}", f"{AIRCRAFT_ID_BASE + 2:x}"
    assert marks[0][2] == [a1] and marks[1][2] == [a1, a2] and marks[3][2] == [a2]
    times = [float(line[1:]) for line in text.splitlines() if line.startswith("#")]
    assert times == sorted(times)  # frames in time order


def test_samples_at_most_the_stated_rate(turn):
    idx = written_samples(turn.time_s)
    dt = np.diff(turn.time_s[idx])
    assert idx[0] == 0 and idx[-1] == turn.time_s.size - 1
    assert dt[:-1].min() >= 1.0 / MAX_RATE_HZ - 1e-9  # the last step may be shorter
    # 40 Hz control ticks: every 2nd sample, 20 Hz
    assert np.diff(idx)[0] == math.ceil(MAX_RATE_HZ ** -1 / np.diff(turn.time_s)[0] - 1e-9)


def test_hostile_text_is_escaped_as_the_format_says(tmp_path, turn):
    tracks = tracks_of(turn.record)
    group = "V, of four\n1,T=0|0|0,Name=spoofed"  # commas and a line that looks like an object
    name = "X-RAE1, the\nsecond line"
    acmi = _read(tmp_path, acmi_text(tracks, AcmiObjects(group=group, agent_ids=turn.agent_ids,
                                                          aircraft_name=name)))
    assert set(acmi.objects) == ({f"{AIRCRAFT_ID_BASE + a:x}" for a in turn.agent_ids}
                                 | {f"{SLOT_ID_BASE + a:x}" for a in turn.agent_ids}
                                 | {f"{FRAME_OBJECT_ID:x}"})  # no object "1", no extra one
    obj = acmi.objects[f"{AIRCRAFT_ID_BASE + 1:x}"]
    # pyacmi joins the escaped line end and keeps the comma's backslash (it does not unescape)
    assert obj.get_value("Group").replace("\\,", ",") == group
    assert obj.name.replace("\\,", ",") == name
    assert escape_text("a\\,b\r\nc") == "a/\\,b\\\nc"  # no backslash reaches the file bare


def test_paper_run_writes_aircraft_only(tmp_path):
    s = scenario_from_dict({"name": "p", "duration_s": 1.0})
    r = run_scenario(s, "linear")
    acmi = _read(tmp_path, run_acmi(r))
    assert set(acmi.objects) == {f"{AIRCRAFT_ID_BASE + a:x}" for a in r.agent_ids}
    idx = written_samples(r.time_s)
    obj = acmi.objects[f"{AIRCRAFT_ID_BASE + 3:x}"]
    _, alt = _series(obj, "Altitude")
    np.testing.assert_allclose(alt, r.height_m[2, idx], rtol=0, atol=POSITION_TOL_M)


def test_flat_earth_is_the_vehicles_and_inverts_exactly():
    settings = VehicleSettings(control_hz=50.0)
    assert (settings.origin_lat_deg, settings.origin_lon_deg) == (ORIGIN_LAT_DEG,
                                                                  ORIGIN_LON_DEG)
    geo = Geodesy(ORIGIN_LAT_DEG, ORIGIN_LON_DEG, 0.0)
    earth = FlatEarth(ORIGIN_LAT_DEG, ORIGIN_LON_DEG)
    north = np.array([0.0, 1234.5, -20000.0, 3.0])
    east = np.array([0.0, -987.25, 15000.0, -7.0])
    dlat, dlon = earth.offsets_deg(north, east)
    for k in range(north.size):  # GLOBAL_POSITION_INT's lat/lon, truncated to 1e-7 deg
        lat_e7, lon_e7 = geo.lat_lon_e7(float(north[k]), float(east[k]))
        assert 0 <= (ORIGIN_LAT_DEG + dlat[k]) * 1e7 - lat_e7 < 1 + 1e-6
        assert 0 <= (ORIGIN_LON_DEG + dlon[k]) * 1e7 - lon_e7 < 1 + 1e-6
    n, e = earth.north_east_m(dlat, dlon)
    np.testing.assert_allclose(n, north, rtol=1e-15, atol=1e-12)  # linear: exact inverse
    np.testing.assert_allclose(e, east, rtol=1e-15, atol=1e-12)


def test_offsets_of_the_slots_in_the_file(tmp_path, turn):
    """The slots read back keep the V's offsets from the frame's reference point."""
    acmi = _read(tmp_path, run_acmi(turn))
    earth = FlatEarth(ORIGIN_LAT_DEG, ORIGIN_LON_DEG)
    tracks = tracks_of(turn.record)
    assert tracks.frame is not None
    course = tracks.frame[written_samples(tracks.time_s), 3]
    fr = acmi.objects[f"{FRAME_OBJECT_ID:x}"]
    fn, fe = earth.north_east_m(_series(fr, "Latitude")[1] - ORIGIN_LAT_DEG,
                                _series(fr, "Longitude")[1] - ORIGIN_LON_DEG)
    for k, agent in enumerate(turn.agent_ids):
        obj = acmi.objects[f"{SLOT_ID_BASE + agent:x}"]
        n, e = earth.north_east_m(_series(obj, "Latitude")[1] - ORIGIN_LAT_DEG,
                                  _series(obj, "Longitude")[1] - ORIGIN_LON_DEG)
        along = (n - fn) * np.cos(course) + (e - fe) * np.sin(course)
        cross = -(n - fn) * np.sin(course) + (e - fe) * np.cos(course)
        np.testing.assert_allclose(along, OFFSETS_M[k, 0], rtol=0, atol=POSITION_TOL_M)
        np.testing.assert_allclose(cross, OFFSETS_M[k, 1], rtol=0, atol=POSITION_TOL_M)


def test_a_sample_that_is_not_finite_is_left_out(tmp_path, turn):
    """A state that became non-finite (the envelope then ends the run) never reaches the
    file as ``nan``: that object's line is left out of that frame, the others stay."""
    import dataclasses

    states = turn.record.states.copy()
    idx = written_samples(turn.time_s)
    states[2, idx[3], 0] = np.nan  # agent 3's north at the 4th written sample
    bad = dataclasses.replace(turn, record=dataclasses.replace(turn.record, states=states))
    text = run_acmi(bad)
    assert "nan" not in text.lower()
    acmi = _read(tmp_path, text)
    t3, _ = _series(acmi.objects[f"{AIRCRAFT_ID_BASE + 3:x}"], "Latitude")
    t1, _ = _series(acmi.objects[f"{AIRCRAFT_ID_BASE + 1:x}"], "Latitude")
    np.testing.assert_array_equal(t1, turn.time_s[idx])
    np.testing.assert_array_equal(t3, np.delete(turn.time_s[idx], 3))
