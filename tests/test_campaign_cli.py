"""``xrae-jsbsim campaign``: bad input, a real small campaign, a hard kill and a killed worker."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from xrae_jsbsim.cli import main

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "scenarios" / "campaigns" / "base_impulse.toml"


def write_campaign(path: Path, sizes: list[float], duration_s: float = 8.0) -> Path:
    """A linear-plant campaign over impulse sizes, with a figure and a criterion."""
    path.write_text(f"""
[campaign]
name = "small"
scenario = "{BASE}"

[sweep]
set = {{ plant = "linear", duration_s = {duration_s} }}

[[sweep.axis]]
key = "disturbances.impulses.0.delta_w_mps"
values = {sizes!r}

[criterion]
recover_within_s = 2.5
after_s = 5.0

[report]
question = "does it recover?"

[[report.figure]]
kind = "curve"
x = "delta_w_mps"
metric = "worst_height_error_m"
""")
    return path


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_bad_campaign_file_is_one_line_and_exit_2(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(f'[campaign]\nscenario = "{BASE}"\n[sweep]\nmod = "grid"\n')
    assert main(["campaign", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err == (f"xrae-jsbsim campaign: {bad}: sweep.mod: unknown key "
                   "(did you mean 'mode'?)\n")
    assert not (tmp_path / "o").exists()  # nothing started


def test_override_the_scenario_rejects_stops_before_any_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(f"""
[campaign]
scenario = "{BASE}"
[[sweep.axis]]
key = "disturbances.impulses.0.delta_w_mpz"
values = [1.0, 2.0]
""")
    assert main(["campaign", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"xrae-jsbsim campaign: {bad}: sweep: variant {{'delta_w_mpz': 1.0}}: ")
    assert err.rstrip().endswith("disturbances.impulses[0].delta_w_mpz: unknown key "
                                 "(did you mean 'delta_w_mps'?)")
    assert err.count("\n") == 1  # one line, no traceback
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_cli_runs_a_small_real_campaign_and_resumes(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    camp = write_campaign(tmp_path / "small.toml", [0.5, 3.0, 12.0])
    out = tmp_path / "out"
    assert main(["campaign", str(camp), "--workers", "1", "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "small: 3 variants (3 run now, 0 already done, 0 failed)" in printed
    table = {float(r["delta_w_mps"]): r for r in rows(out / "results.csv")}
    assert set(table) == {0.5, 3.0, 12.0}
    # A larger impulse gives a larger worst height error (the linear plant is linear
    # until the controls saturate), and the criterion is applied to each row.
    errors = [float(table[s]["worst_height_error_m"]) for s in (0.5, 3.0, 12.0)]
    assert errors == sorted(errors)
    assert errors[0] > 0.0
    assert all(r["recovered"] in ("True", "False") for r in table.values())
    assert (out / "report.md").read_text().count("![") == 1
    assert (out / "small_1_curve.png").stat().st_size > 10_000
    assert main(["campaign", str(camp), "--workers", "1", "--out", str(out), "--quiet"]) == 0
    assert "(0 run now, 3 already done, 0 failed)" in capsys.readouterr().out


@pytest.mark.slow
def test_hard_killed_campaign_resumes_without_redoing_finished_rows(tmp_path: Path) -> None:
    """SIGKILL the whole campaign (CLI and its workers) after k rows, run it again."""
    n = 8  # k rows before the kill, as many to do after it
    sizes = [0.25 * (i + 1) for i in range(n)]
    camp = write_campaign(tmp_path / "small.toml", sizes, duration_s=6.0)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "xrae_jsbsim.cli", "campaign", str(camp), "--workers", "1",
           "--out", str(out), "--quiet", "--no-report"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    table = out / "results.csv"
    k = 4
    try:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and proc.poll() is None:
            if table.exists() and table.read_text().count("\n") >= k + 1:  # header + k rows
                break
            time.sleep(0.05)
        assert proc.poll() is None, "campaign ended before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)  # the CLI, its scheduler and its worker process
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    before = rows(table)
    assert len(before) >= k
    done_before = {r["variant_id"] for r in before}
    result = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300,
                            check=True)
    assert (f"{n} variants ({n - len(done_before)} run now, {len(done_before)} already done"
            in result.stdout)
    after = rows(table)
    ids = [r["variant_id"] for r in after]
    assert len(ids) == len(set(ids)) == n  # nothing done twice, nothing missing
    assert [r for r in after if r["variant_id"] in done_before] == before  # kept as written


def die_once(overrides: dict[str, Any]) -> dict[str, Any]:
    """Kill the worker process on the first attempt of the variant with size 2."""
    marker = Path(overrides["marker"])
    if overrides["size"] == 2 and not marker.exists():
        marker.write_text("killed once")
        os._exit(1)
    time.sleep(0.2)
    return {"settled_at_s": 5.0, "worst_height_error_m": float(overrides["size"])}


@pytest.mark.slow
def test_killed_worker_loses_no_completed_row(tmp_path: Path) -> None:
    import cloudpickle

    from xrae_jsbsim.campaigns.campaign import campaign_from_dict
    from xrae_jsbsim.campaigns.run import open_client, run_campaign

    c = campaign_from_dict({
        "campaign": {"scenario": str(BASE), "name": "kill"},
        "sweep": {"set": {"marker": str(tmp_path / "marker")},
                  "axis": [{"key": "size", "values": [0, 1, 2, 3, 4, 5]}]},
        "criterion": {},
    })
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        with open_client(workers=2) as client:
            out = run_campaign(c, tmp_path / "out", client, task=die_once)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert (tmp_path / "marker").exists()  # a worker did die
    assert len(out.rows) == 6
    # Dask ran the killed variant again on a live worker; every row is complete.
    assert all(r["status"] == "ok" for r in out.rows)
    assert sorted(r["worst_height_error_m"] for r in out.rows) == [0, 1, 2, 3, 4, 5]


def test_unknown_plant_is_refused_before_any_run(tmp_path: Path) -> None:
    from xrae_jsbsim.campaigns.campaign import CampaignError, campaign_from_dict
    from xrae_jsbsim.campaigns.run import check_overrides, default_task

    c = campaign_from_dict({"campaign": {"scenario": str(BASE)},
                            "sweep": {"axis": [{"key": "plant", "values": ["native", "nativ"]}]}},
                           source="c.toml")
    with pytest.raises(CampaignError, match=r"c\.toml: sweep: variant \{'plant': 'nativ'\}: .*"
                                            r"plant: unknown plant 'nativ'"):
        check_overrides(c, default_task(c))
