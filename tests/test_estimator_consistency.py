"""The onboard estimates' consistency in a run's summary, and the paper's claims under sensing.

Issue 18's must-show: with sensors and estimator on, the estimate's errors stay
inside its reported covariance (NEES over a run against its chi-square
interval), the paper's scenarios still run, and the claims table says which
claims hold.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import chi2

from xrae_jsbsim.cli import main
from xrae_jsbsim.sensing import N_ERR
from xrae_jsbsim.sim.evaluation.claims import (
    AIRSPEED_ERROR_MAX_MPS,
    HEIGHT_ERROR_MAX_M,
    NRMS_MAX,
    SPREAD_MIN_M,
)
from xrae_jsbsim.sim.evaluation.metrics import (
    SETTLED_RATE_MPS,
    integrated_autocorrelation,
    nees_consistency,
    nees_ensemble_consistency,
)
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import load_scenario

FIG7 = Path(__file__).resolve().parents[1] / "scenarios" / "paper_fig7_link_loss.toml"


def test_integrated_autocorrelation_of_an_ar1_series():
    # AR(1) x_k = a x_{k-1} + e_k: tau = (1 + a) / (1 - a) = 9 for a = 0.8 (10 % tolerance:
    # the estimate's own scatter over 200 000 samples is about 2 %)
    rng = np.random.default_rng(3)
    e = rng.standard_normal(200_000)
    x = np.empty_like(e)
    x[0] = e[0]
    for k in range(1, e.size):
        x[k] = 0.8 * x[k - 1] + e[k]
    assert integrated_autocorrelation(x) == pytest.approx(9.0, rel=0.10)


def test_nees_of_a_consistent_and_an_optimistic_filter():
    rng = np.random.default_rng(4)
    white = rng.chisquare(N_ERR, size=(4, 1000))  # what a consistent filter gives
    out = nees_consistency(white, N_ERR)
    f = out["formation"]
    k = 4000
    assert f["samples"] == k and f["dof"] == N_ERR * k
    assert f["interval"] == pytest.approx([chi2.ppf(0.025, N_ERR * k) / k,
                                           chi2.ppf(0.975, N_ERR * k) / k], rel=1e-12)
    assert f["mean_nees"] == pytest.approx(white.mean(), rel=1e-12)
    assert f["consistent"] and f["consistent_effective"] and not f["optimistic"]
    # white samples: effective samples within 10 % of the count
    assert f["effective_samples"] == pytest.approx(k, rel=0.10)
    assert f["fraction_above_95"] == pytest.approx(0.05, abs=0.01)  # binomial sd 0.0034
    # errors 1.5 x larger than the covariance says: NEES 2.25 x, outside on the high side
    over = nees_consistency(2.25 * white, N_ERR)
    assert over["formation"]["optimistic"] and not over["formation"]["consistent_effective"]
    assert all(a["optimistic"] for a in over["agents"].values())
    assert nees_consistency(np.zeros((4, 0)), N_ERR) is None


def test_ensemble_nees_of_a_consistent_and_an_optimistic_filter():
    # 20 runs x 2000 independent times of a consistent filter: the average over the runs is
    # chi2(300) / 20 at each time, inside its 95 % interval at 0.95 of the times (binomial
    # sd 0.005 over 2000 times: tolerance 0.02), and the time average (15; sd of the mean of
    # 40 000 chi2(15) samples 0.027: tolerance 0.5 %, about 3 sd)
    rng = np.random.default_rng(5)
    white = rng.chisquare(N_ERR, size=(20, 2000))
    out = nees_ensemble_consistency(white, N_ERR)
    assert out["runs"] == 20 and out["times"] == 2000 and out["dof"] == 300
    assert out["interval"] == pytest.approx([chi2.ppf(0.025, 300) / 20, chi2.ppf(0.975, 300) / 20],
                                            rel=1e-12)
    assert out["fraction_inside"] == pytest.approx(0.95, abs=0.02)
    assert out["fraction_above"] == pytest.approx(0.025, abs=0.015)
    assert out["time_average"] == pytest.approx(15.0, rel=5e-3) and out["time_average_inside"]
    np.testing.assert_allclose(out["ensemble_average"], white.mean(axis=0), rtol=1e-12)
    # errors 1.2 x larger than the covariance says (NEES 1.44 x): above the interval nearly always
    over = nees_ensemble_consistency(1.44 * white, N_ERR)
    assert over["fraction_above"] > 0.99 and not over["time_average_inside"]
    # 0.8 x (NEES 0.64 x): below it nearly always
    under = nees_ensemble_consistency(0.64 * white, N_ERR)
    assert under["fraction_below"] > 0.99 and not under["time_average_inside"]


@pytest.mark.slow
def test_realistic_sensing_run_reports_its_nees_and_an_ideal_run_none():
    pins = ['transport.kind="direct"', 'controller.design="paper"', 'aircraft.actuators="ideal"',
            "duration_s=15.0"]
    r = run_scenario(load_scenario(FIG7, [*pins, 'sensing.model="realistic"']), "linear")
    nees = r.counters["estimator_nees"]
    # one sample a tick but the first (it only primes the IMU): 15 s at 40 Hz
    assert nees.shape == (4, 600)
    est = r.summary["formation"]["estimator_consistency"]
    assert est["error_states"] == N_ERR and set(est["agents"]) == {"1", "2", "3", "4"}
    f = est["formation"]
    assert f["mean_nees"] == pytest.approx(nees.mean(), rel=1e-12)
    lo, hi = f["effective_interval"]
    assert lo == pytest.approx(chi2.ppf(0.025, f["effective_dof"]) / f["effective_samples"],
                               rel=1e-12)
    assert lo < N_ERR < hi
    # Measured (seed 0): formation mean 0.8-0.9 of 15, under 5 % of the samples above
    # chi2(15)'s 95 % point: the errors stay inside the reported covariance, on the
    # conservative side (module docs, docs/campaigns.md).
    assert not f["optimistic"] and f["fraction_above_95"] < 0.05
    assert 0.6 * N_ERR < f["mean_nees"] < hi
    # the valid test within a run: the 4 agents' average NEES at each time against
    # chi2(60) / 4 (10.12-20.82); its time average is the formation's mean (measured: 13.02,
    # inside at 93 % of the times)
    a = est["across_agents"]
    assert a["runs"] == 4 and a["dof"] == 4 * N_ERR and a["times"] == 600
    assert a["interval"] == pytest.approx([chi2.ppf(0.025, 60) / 4, chi2.ppf(0.975, 60) / 4],
                                          rel=1e-12)
    assert a["time_average"] == pytest.approx(f["mean_nees"], rel=1e-12)
    assert a["time_average_inside"]
    assert r.summary["environment"]["sensing"] == "realistic"
    ideal = run_scenario(load_scenario(FIG7, pins), "linear")
    assert "estimator_nees" not in ideal.counters
    assert ideal.summary["formation"]["estimator_consistency"] is None


def _claim_holds_from_summaries(c: dict, runs: dict) -> bool:
    """Claim ``c`` recomputed from the run summaries of ``paper``'s summary.json."""
    plant = c["plant"]

    def f(scenario: str, variant: str, p: str = plant) -> dict:
        return runs[f"{scenario}/{variant}/{p}"]["formation"]

    exp = "paper_fig3_4_linear" if plant == "linear" else "paper_fig5_6_nonlinear"
    if c["claim"] == "i":
        g = f(exp, "without_integral")
        return bool(g["stable"] and g["max_final_height_rate_mps"] < SETTLED_RATE_MPS
                    and g["final_height_spread_m"] >= SPREAD_MIN_M)
    if c["claim"] == "ii":
        g = f(exp, "with_integral")
        return bool(g["stable"] and g["max_abs_final_height_error_m"] < HEIGHT_ERROR_MAX_M
                    and g["max_abs_final_airspeed_error_mps"] <= AIRSPEED_ERROR_MAX_MPS)
    if c["claim"] == "iii":
        read = [f(e, v, p) for v in ("without_integral", "with_integral")
                for e, p in ((exp, plant), ("paper_fig3_4_linear", "linear"))]
        return (all(g["stable"] and not g["saturation_limited"] for g in read)
                and max(c["values"].values()) <= NRMS_MAX)
    g = f("paper_fig7_link_loss", "-")
    a1 = runs[f"paper_fig7_link_loss/-/{plant}"]["agents"]["1"]
    return bool(g["stable"] and g["settled"] and g["spectral_abscissa_after_faults"] < 0
                and abs(a1["final_height_error_m"]) < HEIGHT_ERROR_MAX_M
                and abs(a1["final_airspeed_error_mps"]) <= AIRSPEED_ERROR_MAX_MPS)


@pytest.mark.slow
def test_paper_under_realistic_sensing_prints_which_claims_hold(tmp_path, capsys):
    out = tmp_path / "paper"
    # 15 s of each run, not 30: past every event of the paper's scenarios (the height
    # steps at 10 s, the link loss at 9.2 s) and the growth test's 12 s; the table,
    # the NEES and the verdicts are what is checked here, not the settled values
    code = main(["paper", "--out", str(out), "--plants", "linear,native",
                 "--set", "sensing.model=realistic", "--set", "duration_s=15.0",
                 "--jobs", "1"])
    text = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    claims, runs = summary["claims"], summary["runs"]
    assert code == (0 if summary["all_claims_hold"] else 1)
    lines = [line for line in text.splitlines() if line.startswith("(")]
    assert len(lines) == len(claims) == 7  # (i), (ii), (iv) on both plants, (iii) on native
    for line, c in zip(lines, claims, strict=True):
        # the table, the summary and the runs' own figures agree; a failing claim shows
        assert line.startswith(f"({c['claim']})") and f" {c['plant']} " in line
        assert (" holds " in line) is c["holds"] and (" FAILS " in line) is (not c["holds"])
        assert c["holds"] is _claim_holds_from_summaries(c, runs), c
    assert all(r["environment"]["sensing"] == "realistic" for r in runs.values())
    for name, r in runs.items():
        f = r["formation"]
        assert r["outcome"] == "completed", name  # the paper's scenarios still run
        e = f["estimator_consistency"]["formation"]
        a = f["estimator_consistency"]["across_agents"]
        assert a["time_average_inside"], name  # errors inside the reported covariance
        assert f"estimator: {name}: mean NEES {e['mean_nees']:.2f}" in text
        if f["saturation_limited"]:
            assert f"saturation-limited: {name}:" in text
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["overrides"] == ["sensing.model=realistic", "duration_s=15.0"]
    # Measured: the paper's gains on the EKF's noisy estimates hold the elevator at a
    # limit 54-62 % of every run: no claim holds (docs/campaigns.md).
    assert not any(c["holds"] for c in claims)
