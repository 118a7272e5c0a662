"""A campaign's ``summary.*`` metrics are checked against the run summary's schema at load.

A misspelled path is one line naming the closest valid path, exit 2, before
any run (campaigns/metric_paths.py), not a KeyError on a worker later.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from xrae_jsbsim.campaigns.metric_paths import MetricPathError, check_metric_paths
from xrae_jsbsim.cli import main
from xrae_jsbsim.sim.evaluation.summary_types import SCHEMA_VERSION

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "scenarios" / "campaigns" / "base_impulse.toml"


def test_every_shipped_campaign_records_valid_summary_paths() -> None:
    files = sorted((ROOT / "scenarios" / "campaigns").glob("*.toml"))
    paths = [m for f in files for m in tomllib.loads(f.read_text()).get("metrics", {})
             .get("record", []) if m.startswith("summary.")]
    assert len(paths) >= 10  # the campaigns record summary paths: the check is not vacuous
    check_metric_paths(paths)
    with pytest.raises(MetricPathError):
        check_metric_paths(["summary.agents.*.overshot_m"])


def test_a_campaign_with_a_misspelled_metric_path_exits_2_at_load(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(f"""
[campaign]
scenario = "{BASE}"
[[sweep.axis]]
key = "disturbances.impulses.0.delta_w_mps"
values = [1.0, 2.0]
[metrics]
record = ["worst_height_error_m", "summary.formation.stabel"]
""")
    assert main(["campaign", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err == (f"xrae-jsbsim campaign: {bad}: metrics.record: summary.formation.stabel: "
                   f"no such entry in the run summary (schema {SCHEMA_VERSION}; did you mean "
                   "'summary.formation.stable'?)\n")
    assert not (tmp_path / "o").exists()  # nothing ran
