"""Results: CSV layout and round trip, one whole folder per run, manifest hashes, the run folder."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pytest

from xrae_jsbsim.cli import main
from xrae_jsbsim.sim import result_folder as folder
from xrae_jsbsim.sim.results import (
    TIMESERIES_QUANTITIES,
    ResultsError,
    ResultWriter,
    manifest,
    timeseries_columns,
    timeseries_table,
    write_json,
)
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import scenario_from_dict

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


@pytest.fixture(scope="module")
def short_run():
    s = scenario_from_dict({"name": "short", "duration_s": 2.0, "disturbances": {
        "impulses": [{"agent": 1, "time_s": 0.5, "delta_w_mps": 0.5}]}})
    return run_scenario(s, "linear")


def test_header_names_agent_quantity_and_unit():
    cols = timeseries_columns((1, 2))
    # the 18 older columns per agent keep their places; the 6 track columns per agent
    # (positions, roll, yaw, air angles: sim.tracks) come after all of them
    assert cols[0] == "time_s" and len(cols) == 1 + 2 * 18 + 2 * 6
    assert cols[1:4] == ["a1.height_m", "a1.airspeed_mps", "a1.u_mps"]
    assert "a2.throttle_frac" in cols and "a2.height_ref_m" in cols
    assert cols[13:16] == ["a1.failsafe_flag", "a1.neighbours_used", "a1.neighbours_dropped"]
    assert cols[16:19] == ["a1.wind_north_mps", "a1.wind_east_mps", "a1.wind_down_mps"]
    assert cols[1 + 2 * 18:1 + 2 * 18 + 2] == ["a1.north_m", "a1.east_m"]
    assert all("_" in c for c in cols)  # every column carries a unit


def test_csv_round_trip(tmp_path, short_run):
    with ResultWriter(tmp_path) as w:
        w.csv("timeseries.csv", timeseries_columns(short_run.agent_ids),
              timeseries_table(short_run))
        w.commit()
    path = tmp_path / "timeseries.csv"
    header = path.read_text().splitlines()[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert data.shape == (short_run.time_s.size, len(header))
    # 9 significant digits: heights of ~300 m to 1e-6 m.
    np.testing.assert_allclose(data[:, header.index("a1.height_m")], short_run.height_m[0],
                               rtol=0, atol=1e-6)
    np.testing.assert_allclose(data[:, header.index("a3.elevator_rad")],
                               short_run.controls[2, :, 0], rtol=1e-8, atol=1e-12)
    # The record's columns, exactly: no failsafe; agent 1 (neighbours 2, 3) used both
    # vectors from the second tick (none has arrived at t = 0) and dropped none.
    assert not data[:, header.index("a1.failsafe_flag")].any()
    np.testing.assert_array_equal(data[1:, header.index("a1.neighbours_used")], 2)
    np.testing.assert_array_equal(data[1:, header.index("a1.neighbours_dropped")], 0)
    assert data[0, header.index("a1.neighbours_dropped")] == 2


def test_table_is_the_record_column_by_column(short_run):
    table = timeseries_table(short_run)
    rec = short_run.record
    cols = timeseries_columns(short_run.agent_ids)
    assert table.shape[1] == len(cols) and len(TIMESERIES_QUANTITIES) == 18
    np.testing.assert_array_equal(table[:, 0], rec.time_s)
    np.testing.assert_array_equal(table[:, cols.index("a2.height_m")], rec.height_m[1])
    np.testing.assert_array_equal(table[:, cols.index("a2.height_ref_m")], rec.height_ref_m[1])


def _listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def _write_run(out: Path, files: dict[str, object]) -> None:
    with ResultWriter(out) as w:
        for name, data in files.items():
            w.json(name, data)
        w.json("manifest.json", {"what": "test"})
        w.commit()


def test_failed_run_leaves_nothing(tmp_path):
    out = tmp_path / "out"

    def fail_midway():
        with ResultWriter(out) as w:
            w.json("summary.json", {"x": 1})
            raise RuntimeError("simulation blew up")

    with pytest.raises(RuntimeError):
        fail_midway()
    assert _listing(tmp_path) == []  # no folder, no hidden partial one


def test_failed_rerun_keeps_the_old_run_whole(tmp_path):
    out = tmp_path / "out"
    _write_run(out, {"summary.json": {"run": 1}, "a.json": {}})
    before = {n: (out / n).read_bytes() for n in _listing(out)}

    def fail_midway():
        with ResultWriter(out) as w:
            w.json("summary.json", {"run": 2})
            raise RuntimeError("plotting failed")

    with pytest.raises(RuntimeError):
        fail_midway()
    assert {n: (out / n).read_bytes() for n in _listing(out)} == before
    assert _listing(tmp_path) == ["out"]


def test_manifest_lists_every_file_with_its_hash(tmp_path):
    out = tmp_path / "out"
    _write_run(out, {"summary.json": {"ok": True}, "a.json": [1, 2]})
    man = json.loads((out / "manifest.json").read_text())
    assert man["what"] == "test"
    assert man["files"] == _listing(out) == ["a.json", "manifest.json", "run.log",
                                             "summary.json"]
    assert man["sha256"] == {n: hashlib.sha256((out / n).read_bytes()).hexdigest()
                             for n in ("a.json", "run.log", "summary.json")}


def test_rerun_with_fewer_files_leaves_no_stale_file(tmp_path):
    out = tmp_path / "out"
    _write_run(out, {"summary.json": {}, "timeseries_native.csv": [], "timeseries_jsbsim.csv": []})
    _write_run(out, {"summary.json": {}, "timeseries.csv": []})
    assert _listing(out) == ["manifest.json", "run.log", "summary.json", "timeseries.csv"]
    assert _listing(tmp_path) == ["out"]


@pytest.mark.parametrize("exchange", [True, False], ids=["renameat2", "two-renames"])
def test_commit_replaces_the_folder_in_one_step(tmp_path, monkeypatch, exchange):
    """The old folder is swapped out whole (inode changes) by one exchange or two renames."""
    if not exchange:
        monkeypatch.setattr(folder, "RENAMEAT2", None)
    elif folder.RENAMEAT2 is None:
        pytest.skip("no renameat2 on this system")
    renames = []
    real = folder.os.rename
    monkeypatch.setattr(folder.os, "rename", lambda a, b: (renames.append(b), real(a, b)))
    out = tmp_path / "out"
    _write_run(out, {"summary.json": {"run": 1}})
    old_inode = out.stat().st_ino
    renames.clear()
    _write_run(out, {"summary.json": {"run": 2}})
    assert out.stat().st_ino != old_inode
    assert json.loads((out / "summary.json").read_text()) == {"run": 2}
    assert len(renames) == (0 if exchange else 2)
    assert _listing(tmp_path) == ["out"]


def test_kill_between_the_two_renames_is_repaired_by_the_next_run(tmp_path, monkeypatch):
    out = tmp_path / "out"
    _write_run(out, {"summary.json": {"run": 1}})
    old = {n: (out / n).read_bytes() for n in _listing(out)}
    aside = tmp_path / ".out.old-999999999-x"  # a pid that cannot be running
    os.rename(out, aside)  # what a kill after the first fallback rename leaves
    assert folder.clean_leftovers(out) == []
    assert {n: (out / n).read_bytes() for n in _listing(out)} == old
    assert _listing(tmp_path) == ["out"]


def test_leftovers_of_dead_writers_are_removed_live_ones_kept(tmp_path):
    out = tmp_path / "out"
    _write_run(out, {"summary.json": {}})
    dead = tmp_path / ".out.partial-999999999-abc"
    live = tmp_path / f".out.partial-{os.getppid()}-abc"
    other = tmp_path / ".other.partial-999999999-abc"
    for p in (dead, live, other):
        p.mkdir()
        (p / "timeseries.csv").write_text("x\n")
    (out / ".partial-legacy").mkdir()  # left inside by the writer of earlier versions
    _write_run(out, {"summary.json": {"run": 2}})
    assert not dead.exists() and live.exists() and other.exists()
    assert _listing(out) == ["manifest.json", "run.log", "summary.json"]


@pytest.mark.parametrize("content", [
    {"notes.txt": "mine"},
    {"manifest.json": '{"files": ["manifest.json"]}', "results.csv": "a,b\n"},
    {"manifest.json": "not json"},
])
def test_a_folder_that_is_not_a_run_is_never_replaced(tmp_path, content):
    out = tmp_path / "out"
    out.mkdir()
    for name, text in content.items():
        (out / name).write_text(text)
    with pytest.raises(ResultsError, match="choose another --out"):
        ResultWriter(out)
    assert sorted(content) == _listing(out)
    assert _listing(tmp_path) == ["out"]


def test_run_into_a_campaign_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "campaign"
    out.mkdir()
    (out / "results.csv").write_text("variant_id,status\n")
    (out / "manifest.json").write_text('{"campaign": "x"}')
    code = main(["run", str(SCENARIOS / "paper_fig7_link_loss.toml"), "--plant", "linear",
                 "--out", str(out), "--set", "duration_s=10.0", "--quiet"])
    assert code == 2
    assert (out / "results.csv").read_text() == "variant_id,status\n"
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "choose another --out" in err[0]


def test_json_writes_non_finite_as_null(tmp_path):
    write_json(tmp_path / "x.json", {"a": float("nan"), "b": np.float64(2.5), "c": np.arange(2)})
    assert json.loads((tmp_path / "x.json").read_text()) == {"a": None, "b": 2.5, "c": [0, 1]}


def test_manifest_hashes_the_scenario_file(tmp_path):
    path = SCENARIOS / "paper_fig7_link_loss.toml"
    m = manifest([path], {"seed": 0}, ["xrae-jsbsim", "run", str(path)])
    assert m["scenario_files"][0]["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert m["versions"]["numpy"] == np.__version__
    assert m["command_line"] == ["xrae-jsbsim", "run", str(path)]


@pytest.mark.slow
def test_run_command_writes_every_file(tmp_path, capsys):
    out = tmp_path / "fig7"
    code = main(["run", str(SCENARIOS / "paper_fig7_link_loss.toml"), "--plant", "linear",
                 "--out", str(out), "--set", "duration_s=12.0", "--quiet"])
    assert code == 0
    assert capsys.readouterr().out == ""  # --quiet
    names = sorted(p.name for p in out.iterdir())
    assert names == ["flight.acmi", "linear.png", "link_loss_agent1_linear.png",
                     "manifest.json", "run.log", "summary.json", "telemetry.tlog",
                     "timeseries.csv"]
    summary = json.loads((out / "summary.json").read_text())
    run = summary["runs"]["linear"]
    assert run["formation"]["lost_links"] == [[1, 2]]
    assert run["duration_s"] == 12.0
    man = json.loads((out / "manifest.json").read_text())
    assert man["overrides"] == ["duration_s=12.0"]
    assert man["seeds"]["seed"] == 0
    assert sorted(man["files"]) == names
    assert (out / "linear.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_run_that_fails_leaves_no_summary(tmp_path, monkeypatch):
    import xrae_jsbsim.commands.run as run_cmd

    def boom(*args, **kwargs):
        raise RuntimeError("plotting failed")

    monkeypatch.setattr(run_cmd, "write_figures", boom)
    out = tmp_path / "out"
    with pytest.raises(RuntimeError):
        main(["run", str(SCENARIOS / "paper_fig7_link_loss.toml"), "--plant", "linear",
              "--out", str(out), "--set", "duration_s=10.0", "--quiet"])
    assert not out.exists() and _listing(tmp_path) == []


def _fake_figures(results, path_for):
    path_for("fig.png").write_bytes(b"\x89PNG fake")
    return ["fig.png"]


@pytest.mark.slow
def test_runs_are_byte_for_byte_deterministic(tmp_path, monkeypatch):
    """Two runs of one scenario: identical CSV bytes and summaries but for the wall time."""
    import xrae_jsbsim.commands.run as run_cmd

    monkeypatch.setattr(run_cmd, "write_figures", _fake_figures)
    outs = [tmp_path / "one", tmp_path / "two"]
    for out in outs:
        assert main(["run", str(SCENARIOS / "paper_fig7_link_loss.toml"), "--plant", "linear",
                     "--out", str(out), "--set", "duration_s=10.0", "--quiet"]) == 0
    one, two = ({n: (o / n).read_bytes() for n in _listing(o)} for o in outs)
    assert one["timeseries.csv"] == two["timeseries.csv"]
    assert one["flight.acmi"] == two["flight.acmi"]  # a fixed ReferenceTime: reproducible
    man = [json.loads(d["manifest.json"]) for d in (one, two)]
    assert man[0]["sha256"]["timeseries.csv"] == man[1]["sha256"]["timeseries.csv"]

    def timeless(summary: bytes) -> dict:
        doc = json.loads(summary)
        for run in doc["runs"].values():
            run.pop("wall_time_s"), run.pop("sim_to_wall_ratio")
        return doc

    assert timeless(one["summary.json"]) == timeless(two["summary.json"])


def test_ctrl_c_exits_130_and_leaves_the_old_run(tmp_path, monkeypatch, capsys):
    import xrae_jsbsim.commands.run as run_cmd

    out = tmp_path / "out"
    _write_run(out, {"summary.json": {"run": 1}})
    before = {n: (out / n).read_bytes() for n in _listing(out)}

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(run_cmd, "run_scenario", interrupted)
    assert main(["run", str(SCENARIOS / "paper_fig7_link_loss.toml"), "--out", str(out),
                 "--quiet"]) == 130
    assert capsys.readouterr().err.strip() == "xrae-jsbsim: interrupted"
    assert {n: (out / n).read_bytes() for n in _listing(out)} == before
    assert _listing(tmp_path) == ["out"]
