"""``xrae-jsbsim design``: JSON report, text report, one-line errors with exit code 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from controllers import certify, design_paper, design_paper_integral, paper_graph, spectral_abscissa
from controllers.paper import A_PAPER
from xrae_jsbsim.cli import main

REQUIRED = {
    "K",
    "K12",
    "P",
    "P_a12",
    "spectral_abscissa",
    "spectral_abscissa_link_1_2_lost",
    "cost_ratio_to_centralized",
}


def run_json(capsys, *args: str) -> dict:
    assert main(["design", "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.slow
def test_json_report_for_the_paper(capsys):
    report = run_json(capsys)
    assert report.keys() >= REQUIRED
    design = design_paper(paper_graph())
    cert = certify(design)
    assert report["K"] == design.K.tolist()  # exact: same computation
    assert report["P_a12"] == design.P_a12.tolist()
    assert report["spectral_abscissa"] == pytest.approx(-0.346228, abs=1e-6)
    assert report["spectral_abscissa_link_1_2_lost"] == pytest.approx(
        spectral_abscissa(design, [(1, 2)]), abs=1e-12
    )
    assert report["cost_ratio_to_centralized"] == pytest.approx(cert.cost_ratio, rel=1e-12)
    assert report["cost_ratio_to_centralized"] >= 1.0
    assert report["identity_relative_error"] < 1e-8
    assert (report["a"], report["b"], report["n_min"]) == (2.0, 1.0, 3)


def test_json_report_with_integral_action(capsys):
    report = run_json(capsys, "--integral")
    design = design_paper_integral(paper_graph())
    assert report["states"] == ["u", "w", "q", "theta", "h", "z_h", "z_V"]
    assert report["integral"]["K_I"] == design.K_I.tolist()
    assert report["spectral_abscissa"] == pytest.approx(-0.470642, abs=1e-6)
    assert report["spectral_abscissa_link_1_2_lost"] == pytest.approx(-0.472977, abs=1e-6)


@pytest.mark.slow
def test_height_only_integral_and_other_graphs(capsys):
    report = run_json(capsys, "--integral", "--outputs", "height", "--graph", "ring:6")
    assert report["integral"]["outputs"] == ["height"]
    assert report["graph"]["d_max"] == 2
    assert report["spectral_abscissa"] < 0.0
    grid = run_json(capsys, "--graph", "grid:3x3")
    assert (grid["a"], grid["n_min"]) == (4.0, 5)  # a defaults to b d_max
    assert grid["spectral_abscissa_link_1_2_lost"] < 0.0


def test_design_on_the_native_linearization(capsys):
    report = run_json(capsys, "--model", "native")
    assert report["model"] == "native"
    # the native plant is built to reproduce (3) within max(0.5 %, 0.002) per entry
    np.testing.assert_allclose(report["A"], A_PAPER, rtol=5e-3, atol=2e-3)
    paper = design_paper(paper_graph())
    np.testing.assert_allclose(report["K"], paper.K, rtol=0.05, atol=1e-3)
    assert report["spectral_abscissa"] == pytest.approx(spectral_abscissa(paper), abs=1e-2)
    assert report["identity_relative_error"] < 1e-8


def test_link_1_2_absent_gives_null(capsys):
    report = run_json(capsys, "--graph", "rgg:5:0.01:1")  # radius too small: no links
    assert report["spectral_abscissa_link_1_2_lost"] is None


def test_text_report(capsys):
    assert main(["design"]) == 0
    out = capsys.readouterr().out
    assert "local law: u_i = -(K - a K12) x_i - b K12 sum_{j in N(i)} x_j" in out
    assert "spectral abscissa: -0.346228 1/s" in out
    assert "spectral abscissa, link 1-2 lost: -0.347182 1/s" in out
    assert "cost ratio to centralized LQR: 1.000115" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--graph", "tree:4"], "valid forms: paper, ring:N"),
        (["--graph", "ring:6", "--a", "1"], "a - b d_max = 1 - 1 * 2 = -1 < 0"),
        (["--b", "-1"], "b = -1 < 0"),
        (["--integral", "--outputs", "height,altitude"], "integral outputs must be distinct"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(capsys, args, message):
    assert main(["design", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("xrae-jsbsim design: ")
    assert message in err


#: PAPER-NOTES.md section 7 at 40 Hz [ms]: (fresh, one tick old); tolerance 0.2 ms.
PAPER_MARGINS_MS = {False: (9.7, 6.8), True: (9.1, 6.3)}


@pytest.mark.parametrize("integral", [False, True])
def test_json_delay_margins_of_the_paper_design(capsys, integral):
    args = ["--margins-on", "paper,native", *(["--integral"] if integral else [])]
    sampled = run_json(capsys, *args)["sampled_data"]
    assert sampled["control_hz"] == 40.0 and sampled["command_delay_s"] == 0.0
    fresh, old = PAPER_MARGINS_MS[integral]
    for model in ("paper", "native"):  # same gains on (3) and on the native linearization
        m = sampled[model]
        assert m["neighbour_timing"] == "one_tick_old"
        assert 1e3 * m["delay_margin_fresh_s"] == pytest.approx(fresh, abs=0.2)
        assert 1e3 * m["delay_margin_one_tick_old_s"] == pytest.approx(old, abs=0.2)
        assert m["spectral_radius"] < 1.0 and m["spectral_radius_fresh"] < 1.0
        assert m["lost_links"] == [[1, 2]]
    assert "jsbsim" not in sampled


def test_json_spectral_radius_with_a_delay_beyond_the_margin(capsys):
    sampled = run_json(capsys, "--margins-on", "paper", "--delay-ms", "8.3")["sampled_data"]
    m = sampled["paper"]
    assert m["command_delay_s"] == pytest.approx(8.3e-3, abs=1e-15)
    assert m["spectral_radius"] > 1.0 and not m["stable"]  # beyond 6.8 ms, one tick old
    assert m["spectral_radius_fresh"] < 1.0 and m["stable_fresh"]  # inside 9.7 ms, fresh


def test_text_report_gives_the_margins(capsys):
    assert main(["design", "--margins-on", "paper"]) == 0
    out = capsys.readouterr().out
    assert "delay margin 6.76 ms (one tick old), 9.69 ms (fresh)" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [(["--margins-on", "wind"], "unknown model"), (["--actuator-lag-ms", "a,b"], "E,T"),
     (["--delay-ms", "-1"], ">= 0")],
)
def test_bad_sampled_data_arguments_exit_2(capsys, args, message):
    assert main(["design", *args]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.slow
def test_json_discrete_design_for_the_realistic_loop(capsys):
    report = run_json(capsys, "--design", "discrete", "--integral", "--delay-ms", "25",
                      "--actuator-lag-ms", "40", "--margins-on", "paper")
    disc = report["discrete"]
    assert report["design"] == "discrete"
    assert disc["delay_s"] == pytest.approx(0.025, abs=1e-15)
    assert disc["actuator_time_constants_s"] == pytest.approx([0.04, 0.04], abs=1e-15)
    assert disc["internal_states"] == ["elevator_actuator", "throttle_actuator",
                                       "elevator_sent_1", "throttle_sent_1"]
    # certificates in discrete time (measured 2e-12, 3e-12, 7e-15, 1.0007)
    assert report["identity_relative_error"] < 1e-10
    assert disc["gain_identity_relative_error"] < 1e-10
    assert disc["eigenvalue_match_error"] < 1e-10
    assert 1.0 <= report["cost_ratio_to_centralized"] < 1.005
    assert disc["spectral_radius"] < 1.0 and disc["spectral_radius_link_1_2_lost"] < 1.0
    m = report["sampled_data"]["paper"]
    assert m["stable"] and m["design_delay_s"] == pytest.approx(0.025, abs=1e-15)
    assert m["delay_margin_one_tick_old_s"] >= 0.05  # one tick beyond the tick designed for
