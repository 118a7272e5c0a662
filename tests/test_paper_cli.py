"""``xrae-jsbsim paper``: the claims table, figures, exit codes (JSBSim run marked slow).

The paper on all three plants is run once (:func:`paper_all_plants`) for the tests of
its linear and native claims and of its JSBSim ones: a run of ``--plants
linear,native`` flies the same six runs of those two plants again
(``--plants`` only selects; the selection itself, seven claim lines, is checked by
``tests/test_estimator_consistency.py`` and a single plant by
:func:`test_a_failing_claim_exits_1`).
"""

from __future__ import annotations

import contextlib
import io
import json
import shutil
from pathlib import Path

import pytest

from xrae_jsbsim.cli import main

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
PNG = b"\x89PNG\r\n\x1a\n"


def _claim_lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith("(")]


#: The xdist group of the tests that read :func:`paper_all_plants` (one worker runs it once).
PAPER_ALL_PLANTS = "paper_cli_all_plants"


@pytest.fixture(scope="module")
def paper_all_plants(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, str, Path]:
    """``xrae-jsbsim paper`` on every plant: its exit code, what it printed, its folder."""
    out = tmp_path_factory.mktemp("paper_all_plants") / "paper"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(["paper", "--out", str(out)])
    return code, printed.getvalue(), out


@pytest.mark.slow
@pytest.mark.xdist_group(PAPER_ALL_PLANTS)
def test_paper_on_linear_and_native_every_claim_holds(paper_all_plants):
    code, text, out = paper_all_plants
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    lines = _claim_lines(text)
    assert len(lines) == len(summary["claims"])
    # (i), (ii), (iv) on both plants and (iii) on native: 7 claims, each holding.
    ours = [(line, c) for line, c in zip(lines, summary["claims"], strict=True)
            if c["plant"] in ("linear", "native")]
    assert len(ours) == 7
    for line, c in ours:
        assert line.startswith(f"({c['claim']})") and f" {c['plant']} " in line
        assert " holds " in line and c["holds"] is True
    assert summary["all_claims_hold"] is True
    claims = {(c["claim"], c["plant"]): c for c in summary["claims"]}
    assert claims[("ii", "native")]["values"]["max_abs_final_height_error_m"] < 0.01
    assert claims[("iii", "native")]["values"]["height_nrms_without_integral"] <= 0.10
    assert claims[("iv", "linear")]["values"]["frames_cut"] == 1666
    for name in ("fig3_height_linear.png", "fig4_airspeed_linear.png",
                 "fig5_height_native.png", "fig6_airspeed_native.png",
                 "fig7_link_loss_native.png", "nonlinear_vs_linear_with_integral.png"):
        assert (out / name).read_bytes()[:8] == PNG, name
    manifest = json.loads((out / "manifest.json").read_text())
    assert len(manifest["scenario_files"]) == 3
    assert all(len(f["sha256"]) == 64 for f in manifest["scenario_files"])


@pytest.mark.slow
def test_a_failing_claim_exits_1(tmp_path, capsys):
    folder = tmp_path / "scenarios"
    shutil.copytree(SCENARIOS, folder, ignore=shutil.ignore_patterns("campaigns"))
    for name in ("paper_fig3_4_linear.toml", "paper_fig5_6_nonlinear.toml"):
        path = folder / name
        # Stop 2 s after the height demands: integral action cannot have converged.
        path.write_text(path.read_text().replace("duration_s = 30.0", "duration_s = 12.0"))
    code = main(["paper", "--out", str(tmp_path / "out"), "--plants", "linear",
                 "--scenarios", str(folder), "--jobs", "1"])
    assert code == 1
    lines = _claim_lines(capsys.readouterr().out)
    failing = [line for line in lines if " FAILS " in line]
    assert any(line.startswith("(ii)  linear") for line in failing)


def test_unknown_plant_is_bad_input(tmp_path, capsys):
    assert main(["paper", "--out", str(tmp_path), "--plants", "linear,xplane"]) == 2
    assert "xplane" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.xdist_group(PAPER_ALL_PLANTS)
def test_paper_on_all_three_plants(paper_all_plants):
    code, text, out = paper_all_plants
    assert code == 0
    lines = _claim_lines(text)
    # 3 plants x (i), (ii), (iv) + (iii) on native and JSBSim.
    assert len(lines) == 11
    assert all(" holds " in line for line in lines)
    summary = json.loads((out / "summary.json").read_text())
    nrms = next(c["values"] for c in summary["claims"] if c["claim"] == "iii" and
            c["plant"] == "jsbsim")
    assert max(nrms.values()) <= 0.10  # measured 5.2 % / 0.06 %
    assert (out / "fig5_height_jsbsim.png").read_bytes()[:8] == PNG
    # every run's tracks for Tacview (sim.acmi), one file each, listed in the manifest
    acmi = sorted(p.name for p in out.glob("flight_*.acmi"))
    assert len(acmi) == len(summary["runs"]) == 9
    assert "flight_paper_fig7_link_loss-base-jsbsim.acmi" in acmi
    assert set(acmi) <= set(json.loads((out / "manifest.json").read_text())["files"])
    assert all((out / n).read_bytes().startswith(b"\xef\xbb\xbfFileType=text/acmi/tacview\n")
               for n in acmi)
