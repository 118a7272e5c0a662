"""Claims a scenario declares (``[[claims]]``), judged in its summary; a failed one exits 1.

The judge's rules in closed form (the worst entry of a ``*``, a null figure
never passes), the paths checked against the summary's schema when a file is
loaded, and one short linear run whose claims hold and fail as their figures say.
"""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest

from xrae_jsbsim.cli import main
from xrae_jsbsim.commands.exit_codes import EXIT_BAD_INPUT, EXIT_CHECK_FAILED, EXIT_OK
from xrae_jsbsim.sim.evaluation.scenario_claims import check_claims, claim_value, judge
from xrae_jsbsim.sim.scenario import ClaimSpec, ScenarioError, scenario_from_dict

SUMMARY = {"slots": {"recoveries": [{"recovery_s": 4.0}, {"recovery_s": 9.5}],
                     "min_separation": {"distance_m": 14.0},
                     "agents": {"1": {"x": 1.0}, "2": {"x": None}}},
           "formation": {"stable": True, "cost": None}}


@pytest.mark.parametrize(("path", "worst", "expected"), [
    ("slots.recoveries.*.recovery_s", max, (9.5, "")),
    ("slots.recoveries.*.recovery_s", min, (4.0, "")),
    ("slots.recoveries.0.recovery_s", max, (4.0, "")),
    ("slots.min_separation.distance_m", min, (14.0, "")),
    ("formation.stable", max, (1.0, "")),
    ("formation.cost", max, (None, "formation.cost is null")),
    ("slots.agents.*.x", max, (None, "slots.agents.* entry 1 is null")),
    ("slots.recoveries.7.recovery_s", max, (None, "slots.recoveries.7 is absent")),
])
def test_the_value_a_claim_reads(path, worst, expected):
    assert claim_value(SUMMARY, path, worst) == expected


def test_a_claim_holds_or_not_as_its_comparison_says_and_a_null_never_holds():
    below = ClaimSpec("back within 10 s", "slots.recoveries.*.recovery_s", "<=", 10.0, "issue")
    r = judge(below, SUMMARY, "native", "")
    assert (r.value, r.holds) == (9.5, True)  # the worst recovery, 9.5 s <= 10 s
    assert r.measured == "slots.recoveries.*.recovery_s = 9.5 (needs <= 10): holds"
    strict = ClaimSpec("back within 9 s", "slots.recoveries.*.recovery_s", "<", 9.0)
    assert not judge(strict, SUMMARY, "native", "").holds
    apart = ClaimSpec("10 m apart", "slots.min_separation.distance_m", ">=", 10.0)
    assert judge(apart, SUMMARY, "native", "").holds
    null = judge(ClaimSpec("cheap", "formation.cost", "<", 1e9), SUMMARY, "native", "")
    assert (null.value, null.holds) == (None, False)
    assert "formation.cost is null" in null.measured and "NOT met" in null.measured


def test_a_claims_path_is_checked_against_the_summary_schema():
    ok = scenario_from_dict({"name": "c", "duration_s": 1.0, "plants": ["native", "jsbsim"],
                             "claims": [
                                 {"name": "a", "metric": "slots.errors.peak_3d_m",
                                  "compare": "<", "threshold": 3.0},
                                 {"name": "b", "metric": "plants.fraction_of_peak",
                                  "compare": "<=", "threshold": 0.05}]})
    check_claims(ok)
    bad = scenario_from_dict({"name": "c", "duration_s": 1.0, "claims": [
        {"name": "a", "metric": "slots.errors.peak_3d", "compare": "<", "threshold": 3.0}]})
    with pytest.raises(ScenarioError, match=r"^<dict>: claims\[0\]\.metric: summary\.slots\."
                       r"errors\.peak_3d: no such entry in the run summary .*did you mean "
                       r"'summary\.slots\.errors\.peak_3d_m'"):
        check_claims(bad)
    plants = scenario_from_dict({"name": "c", "duration_s": 1.0, "plants": ["native", "jsbsim"],
                                 "claims": [{"name": "a", "metric": "plants.fraction",
                                             "compare": "<", "threshold": 0.05}]})
    with pytest.raises(ScenarioError, match=r"claims\[0\]\.metric: plants\.fraction: no such "
                       r"figure of a plants comparison \(choose plants\.rms_difference_m"):
        check_claims(plants)


@pytest.mark.parametrize(("claim", "message"), [
    ({"compare": "=<"}, r"claims\[0\]\.compare: '=<' is not one of <, <=, >, >="),
    ({"plants": ["natve"]}, r"claims\[0\]\.plants\[0\]: unknown plant 'natve' \(did you mean "
                            r"'native'"),
    ({"metric": "plants.fraction_of_peak"}, r"claims\[0\]\.metric: plants\.fraction_of_peak "
                                            r"compares two plants' runs"),
    ({"treshold": 1.0}, r"claims\[0\]\.treshold: unknown key \(did you mean 'threshold'"),
])
def test_a_bad_claim_is_one_line_naming_its_key(claim, message):
    base = {"name": "x", "metric": "formation.cost", "compare": "<", "threshold": 1.0}
    with pytest.raises(ScenarioError, match=message):
        scenario_from_dict({"name": "c", "duration_s": 1.0, "claims": [{**base, **claim}]})


def _scenario(tmp_path: Path, claims: str) -> Path:
    path = tmp_path / "claims.toml"
    path.write_text(textwrap.dedent("""
        name = "claims"
        duration_s = 3.0
        plants = ["linear"]
        [transport]
        kind = "direct"
        [[disturbances.impulses]]
        agent = 1
        time_s = 1.0
        delta_w_mps = 1.0
    """) + textwrap.dedent(claims))
    return path


@pytest.mark.slow
def test_run_judges_the_claims_in_its_summary_and_exits_1_when_one_fails(tmp_path, capsys):
    """A 3 s linear run with an impulse of 1 m/s on agent 1's w at 1 s (direct path)."""
    path = _scenario(tmp_path, """
        [[claims]]
        name = "agent 1 moved"
        metric = "agents.1.peak_height_deviation_m"
        compare = ">"
        threshold = 0.0
        why = "the impulse moves it"
        [[claims]]
        name = "nobody moved a micrometre"
        metric = "agents.*.peak_height_deviation_m"
        compare = "<"
        threshold = 1e-6
    """)
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == EXIT_CHECK_FAILED, err
    doc = json.loads((out / "summary.json").read_text())
    run = doc["runs"]["linear"]
    peak = run["agents"]["1"]["peak_height_deviation_m"]
    assert peak > 1e-3  # a 1 m/s kick moves the height by centimetres at least
    judged = doc["claims"]["judged"]
    assert [(c["name"], c["holds"]) for c in judged] == [("agent 1 moved", True),
                                                         ("nobody moved a micrometre", False)]
    assert judged[0]["value"] == peak and judged[0]["why"] == "the impulse moves it"
    # The worst agent is agent 1: the value of the * claim is its peak.
    assert judged[1]["value"] == max(a["peak_height_deviation_m"] for a in run["agents"].values())
    assert doc["claims"]["all_hold"] is False and run["claims"]["judged"] == judged
    assert run["slots"] is None and doc["plants"] == []  # the paper's heights: no frame
    assert ("claims: linear -: claim not met: nobody moved a micrometre: "
            "agents.*.peak_height_deviation_m = ") in err
    assert f"NOT met: exit {EXIT_CHECK_FAILED}" in err
    # The same run with only the claim that holds: 0.
    path = _scenario(tmp_path, """
        [[claims]]
        name = "agent 1 moved"
        metric = "agents.1.peak_height_deviation_m"
        compare = ">"
        threshold = 0.0
    """)
    assert main(["run", str(path), "--out", str(tmp_path / "ok")]) == EXIT_OK
    printed = capsys.readouterr()
    assert "claim not met" not in printed.err
    assert "claims: 1 of 1 hold\n  holds    linear  -          agent 1 moved: " in printed.out
    # A misspelt path: one line, exit 2, nothing ran.
    code = main(["run", str(path), "--out", str(tmp_path / "bad"), "--quiet",
                 "--set", 'claims.0.metric="agents.1.peak_height_deviation"'])
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT and err.count("\n") == 1
    assert "claims[0].metric: summary.agents.1.peak_height_deviation: no such entry" in err
    assert not (tmp_path / "bad").exists()


def _run(plant: str, errors, claims=None):
    """What judge_folder reads of a run: plant, variant, slot errors, its own claims."""
    from types import SimpleNamespace

    return SimpleNamespace(plant=plant, scenario=SimpleNamespace(variant=""),
                           record=SimpleNamespace(slot_errors_m=errors),
                           run_summary=SimpleNamespace(claims=claims))


def test_a_plants_claim_compares_the_runs_of_two_plants_and_says_when_it_cannot():
    import numpy as np

    from xrae_jsbsim.sim.evaluation.scenario_claims import judge_folder

    s = scenario_from_dict({"name": "c", "duration_s": 1.0, "plants": ["native", "jsbsim"],
                            "claims": [{"name": "plants agree", "metric": "plants.fraction_of_peak",
                                        "compare": "<=", "threshold": 0.05, "why": "5 %"}]})
    native = np.zeros((2, 4, 3))
    native[0, :, 1] = [0.0, 2.0, 2.0, 0.0]  # peak 2 m
    jsbsim = native.copy()
    jsbsim[0, 1, 1] += 0.8  # one sample of 8 off by 0.8 m: RMS 0.8 / sqrt(8) = 0.283 m
    claims, plants = judge_folder(s, [_run("native", native), _run("jsbsim", jsbsim)])
    (c,) = claims.judged
    assert plants[0].fraction_of_peak == pytest.approx(0.8 / np.sqrt(8.0) / 2.0, rel=1e-12)
    assert (c.plant, c.value, c.holds) == ("native/jsbsim", plants[0].fraction_of_peak, False)
    assert not claims.all_hold and claims.not_judged == ()
    # Only native flown (run --plant native): not judged, said, and no failure.
    claims, plants = judge_folder(s, [_run("native", native)])
    assert claims.judged == () and claims.all_hold and plants == ()
    assert claims.not_judged == ("plants agree: needs the runs of native and jsbsim with a "
                                 "formation frame (flown: native)",)
