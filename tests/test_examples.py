"""examples/: the consensus PI plug-in through `run` and a 2-worker campaign."""

from __future__ import annotations

import csv
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from controllers.graph import paper_graph
from controllers.integral import trim_pitch_from_model
from controllers.paper import A_PAPER, B_PAPER
from xrae_jsbsim.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _consensus_pi_abscissa(laplacian_eigenvalue: float) -> float:
    """Slowest pole [1/s] of the consensus PI law (default gains) on model (3).

    For a graph Laplacian eigenvalue lambda the consensus term adds
    k_c lambda to the height gain; states (u, w, q, theta, h, z_h, z_V).
    """
    spec = importlib.util.spec_from_file_location("consensus_pi", EXAMPLES / "consensus_pi.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    g = module.DEFAULT_GAINS
    th0, v0 = trim_pitch_from_model(A_PAPER), 30.0
    h_row = np.array([np.sin(th0), -np.cos(th0), 0.0, v0])
    v_row = np.array([np.cos(th0), np.sin(th0), 0.0, 0.0])
    M = np.zeros((7, 7))
    M[:4, :4] = A_PAPER
    M[4, :4] = h_row
    M[5, 4] = 1.0
    M[6, :4] = v_row
    K = np.zeros((2, 7))
    K[0, 2], K[0, 3] = g["k_q"], g["k_theta"]
    K[0, 4], K[0, 5] = g["k_h"] + g["k_c"] * laplacian_eigenvalue, g["k_zh"]
    K[1, :4], K[1, 6] = -g["k_V"] * v_row, -g["k_zV"]
    M[:4, :] += B_PAPER @ K
    return float(np.linalg.eigvals(M).real.max())


def test_consensus_pi_is_stable_on_model_3_as_its_docstring_says():
    assert _consensus_pi_abscissa(0.0) == pytest.approx(-0.379, abs=1e-3)
    for lam in np.linalg.eigvalsh(paper_graph().laplacian()):  # 0, 2, 2, 4
        assert _consensus_pi_abscissa(float(lam)) < -0.2
    assert _consensus_pi_abscissa(6.0) < -0.17


def test_the_examples_closed_loop_is_the_consensus_loop_on_every_laplacian_mode():
    """closed_loop's formation matrix against the per-mode loop above (block-diagonal in
    the Laplacian's eigenvectors): the same slowest pole to rounding (1e-9 1/s)."""
    from xrae_jsbsim.sim.runner import build_controller
    from xrae_jsbsim.sim.scenario import load_scenario

    c = build_controller(load_scenario(EXAMPLES / "consensus_pi.toml"), "linear")
    for lost in ([], [(1, 2)]):
        modes = np.linalg.eigvalsh(paper_graph().remove_links(lost).laplacian())
        expected = max(_consensus_pi_abscissa(float(lam)) for lam in modes)
        assert c.spectral_abscissa(lost) == pytest.approx(expected, abs=1e-9)
    assert "spectral_abscissa" not in c.figure_reasons


@pytest.mark.slow
def test_the_example_plugin_flies_through_run(tmp_path: Path) -> None:
    out = tmp_path / "cpi"
    assert main(["run", str(EXAMPLES / "consensus_pi.toml"), "--out", str(out), "--quiet"]) == 0
    runs = json.loads((out / "summary.json").read_text())["runs"]
    assert set(runs) == {"native", "linear"}
    for summary in runs.values():
        f = summary["formation"]
        # Height demands of +3, +1, -1, -2 m from 5 s met to 1 cm at 60 s (measured
        # 1.5e-5 m native, 1.2e-5 m linear), through the loss of link 1-2 at 20 s.
        assert f["max_abs_final_height_error_m"] < 0.01
        assert f["max_abs_final_airspeed_error_mps"] < 0.01
        assert f["settled"] and f["controller_faults"]["total"] == 0
        # The example supplies its closed loop (closed_loop): its own abscissa, not null;
        # after the cut of link 1-2 the slowest Laplacian mode is 0.586: -0.221 1/s.
        assert f["spectral_abscissa_after_faults"] == pytest.approx(-0.2212, abs=1e-4)
        assert f["stable_design"] is True and f["stable"] is True
        assert f["sampled_data"] is None and "sampled_data" in f["null_reasons"]
        assert f["links"]["with_drops"]["agent1->agent2"]["dropped_cut"] == 40 * 40 + 1


@pytest.mark.slow
def test_the_example_plugin_runs_in_a_two_worker_campaign(tmp_path: Path) -> None:
    out = tmp_path / "camp"
    assert main(["campaign", str(EXAMPLES / "consensus_pi_campaign.toml"), "--workers", "2",
                 "--out", str(out), "--quiet", "--no-report"]) == 0
    with (out / "results.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and {r["status"] for r in rows} == {"ok"}
    assert {r["recovered"] for r in rows} == {"True"}
    for r in rows:  # final error after the +3 m demand and the impulse: under 1 cm
        assert abs(float(r["final_height_error_m"])) < 0.01
