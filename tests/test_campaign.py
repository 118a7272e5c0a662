"""Campaign files, sweep expansion, variant ids and the recovery criterion (no Dask here)."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from xrae_jsbsim.campaigns.campaign import (
    Campaign,
    CampaignError,
    campaign_from_dict,
    load_campaign,
)
from xrae_jsbsim.campaigns.recovery import Criterion, longest_run_s, recovery_metrics, settled_at_s
from xrae_jsbsim.campaigns.sweep import (
    Axis,
    ExpressionError,
    evaluate_expression,
    random_points,
    toml_literal,
    variant_id,
)

CAMPAIGNS = Path(__file__).resolve().parents[1] / "scenarios" / "campaigns"


@pytest.fixture
def base(tmp_path: Path) -> Path:
    path = tmp_path / "base.toml"
    path.write_text('name = "b"\nduration_s = 10.0\n')
    return path


def doc(base: Path, **sections: Any) -> dict[str, Any]:
    data: dict[str, Any] = {"campaign": {"scenario": str(base), "name": "t"}}
    data.update(sections)
    return data


def test_grid_expands_to_the_product_in_order(base: Path) -> None:
    c = campaign_from_dict(doc(base, sweep={"axis": [
        {"key": "plant", "values": ["linear", "native"]},
        {"key": "comms.seed", "name": "seed", "start": 0, "stop": 2, "step": 1},
    ]}))
    points = [(v.params["plant"], v.params["seed"]) for v in c.variants()]
    assert points == [("linear", 0.0), ("linear", 1.0), ("linear", 2.0),
                      ("native", 0.0), ("native", 1.0), ("native", 2.0)]
    assert c.variants()[4].overrides == {"plant": "native", "comms.seed": 1.0}
    assert c.variants()[4].plant == "native"


def test_step_range_includes_stop_despite_rounding(base: Path) -> None:
    c = campaign_from_dict(doc(base, sweep={"axis": [
        {"name": "latency_s", "start": 0.0, "stop": 0.3, "step": 0.1}]}))
    assert c.axes[0].values == (0.0, 0.1, 0.2, 0.3)  # exact decimal text, 4 values
    c2 = campaign_from_dict(doc(base, sweep={"axis": [
        {"name": "p", "start": 0.0, "stop": 1.0, "num": 5}]}))
    assert c2.axes[0].values == (0.0, 0.25, 0.5, 0.75, 1.0)


def test_random_sampling_is_seeded_and_in_range(base: Path) -> None:
    data = doc(base, sweep={"mode": "random", "samples": 50, "seed": 3, "axis": [
        {"name": "loss", "key": "comms.loss", "low": 0.0, "high": 0.5},
        {"name": "lat_s", "low": 0.001, "high": 1.0, "log": True},
        {"key": "plant", "values": ["linear", "native"]},
    ]})
    a = campaign_from_dict(data).variants()
    b = campaign_from_dict(data).variants()
    assert [v.id for v in a] == [v.id for v in b]  # same seed, same variants
    assert len({v.id for v in a}) == 50
    assert all(0.0 <= v.params["loss"] <= 0.5 for v in a)
    assert all(0.001 <= v.params["lat_s"] <= 1.0 for v in a)
    assert {v.params["plant"] for v in a} == {"linear", "native"}
    other = list(random_points((Axis("x", None, (), 0.0, 1.0),), 5, seed=4))
    assert other != list(random_points((Axis("x", None, (), 0.0, 1.0),), 5, seed=3))


def test_derived_templates_build_structured_overrides(base: Path) -> None:
    c = campaign_from_dict(doc(base, sweep={
        "set": {"duration_s": 40.0},
        "axis": [{"name": "fail_s", "values": [6.0]}, {"name": "gap_s", "values": [1.5]}],
        "derived": [
            {"key": "comms.cuts", "value": [{"link": [1, 2], "at_s": "${fail_s}"}]},
            {"key": "disturbances.impulses.1.time_s", "value": "${fail_s + gap_s}"},
            {"key": "name", "value": "run-${gap_s * 2}"},
        ]}))
    (v,) = c.variants()
    assert v.overrides == {"duration_s": 40.0, "comms.cuts": [{"link": [1, 2], "at_s": 6.0}],
                           "disturbances.impulses.1.time_s": 7.5, "name": "run-3.0"}
    # Every override string is valid TOML that reads back to the same value.
    for text in v.override_strings():
        key, _, value = text.partition("=")
        assert tomllib.loads(f"v = {value}")["v"] == v.overrides[key]


def test_variant_id_depends_only_on_the_overrides() -> None:
    a = variant_id({"x.y": 1.0, "plant": "native"})
    assert a == variant_id({"plant": "native", "x.y": 1.0})
    assert a != variant_id({"plant": "native", "x.y": 1.0000001})
    assert variant_id({"k": 2}) != variant_id({"k": 2.0})  # int and float are different TOML
    assert len(a) == 16


def test_expressions_are_arithmetic_only() -> None:
    assert evaluate_expression("max(a, b) - 2 ** 2 / 4", {"a": 3, "b": 5}) == 4.0
    with pytest.raises(ExpressionError, match="unknown parameter 'c'"):
        evaluate_expression("c + 1", {"a": 1})
    with pytest.raises(ExpressionError, match="only arithmetic"):
        evaluate_expression("__import__('os')", {})


def test_toml_literal_round_trips() -> None:
    value = {"a": [1, 2.5, True, "x\"y"], "b c": {"d": -0.0}}
    assert tomllib.loads(f"v = {toml_literal(value)}")["v"] == value


@pytest.mark.parametrize(
    ("sections", "message"),
    [
        ({"sweep": {"axis": [{"key": "plant", "valeus": [1]}]}},
         r"t\.toml: sweep\.axis\[0\]\.valeus: unknown key \(did you mean 'values'\?\)"),
        ({"sweep": {"axis": [{"name": "x", "start": 1.0, "stop": 0.0, "step": 0.1}]}},
         r"sweep\.axis\[0\]\.stop: must be >= start"),
        ({"sweep": {"axis": [{"name": "x", "start": 0.0, "stop": 1.0, "step": -1.0}]}},
         r"sweep\.axis\[0\]\.step: must be greater than 0, got -1"),
        ({"sweep": {"axis": [{"name": "x", "low": 0.0, "high": 1.0}]}},
         r"sweep\.axis\[0\]\.low: low/high sample a range: only with sweep\.mode = \"random\""),
        ({"sweep": {"mode": "grd"}}, r"sweep\.mode: unknown mode 'grd' \(did you mean 'grid'\?\)"),
        ({"serach": {}}, r"<top>|serach: unknown key \(did you mean 'search'\?\)"),
        ({"search": {"variable": "v", "low": 0.0, "high": 1.0, "tolerance": 0.1}},
         r"criterion: a search bisects on the recovery criterion"),
        ({"search": {"variable": "v", "low": 0.0, "high": 1.0, "tolerance": 0.1,
                     "find": "largest"}, "criterion": {}},
         r"search\.find: must be one of .* \(did you mean 'largest_passing'\?\)"),
        ({"criterion": {"height_tolerance_m": -1}},
         r"criterion\.height_tolerance_m: must be greater than 0, got -1"),
        ({"criterion": {"recover_within_s": "10"}},
         r"criterion\.recover_within_s: expected a number, got string '10'"),
        ({"sweep": {"axis": [{"name": "a", "values": [1]}],
                    "derived": [{"key": "k", "value": "${b + 1}"}]}},
         r"sweep: unknown parameter 'b' in 'b \+ 1' \(parameters: a\)"),
        ({"report": {"figure": [{"kind": "heatmap", "x": "a", "metric": "m"}]},
          "sweep": {"axis": [{"name": "a", "values": [1]}]}},
         r"report\.figure\[0\]\.y: a heatmap needs y"),
        ({"report": {"summarize_by": ["plnt"]},
          "sweep": {"axis": [{"key": "plant", "values": ["linear"]}]}},
         r"report\.summarize_by: unknown parameter 'plnt' \(did you mean 'plant'\?\)"),
    ],
)
def test_errors_name_file_key_and_fix(base: Path, sections: dict[str, Any], message: str
                                      ) -> None:
    with pytest.raises(CampaignError, match=message):
        campaign_from_dict(doc(base, **sections), source="t.toml")


def test_missing_scenario_and_bad_toml(tmp_path: Path) -> None:
    bad = tmp_path / "c.toml"
    bad.write_text('[campaign]\nscenario = "nowhere.toml"\n')
    with pytest.raises(CampaignError, match=r"c\.toml: campaign\.scenario: scenario file .* "
                                            r"not found"):
        load_campaign(bad)
    bad.write_text("[campaign\n")
    with pytest.raises(CampaignError, match=r"c\.toml: not valid TOML"):
        load_campaign(bad)


@pytest.mark.parametrize("name", ["impulse_margin", "link_recovery", "loss_latency_map"])
def test_shipped_campaigns_load(name: str) -> None:
    c: Campaign = load_campaign(CAMPAIGNS / f"{name}.toml")
    assert c.name == name
    assert c.criterion is not None
    assert c.report.question
    assert c.report.figures
    assert len(c.points()) >= 6  # each campaign has something to compare


# ------------------------------------------------------------------ recovery criterion


def test_settling_of_an_exponential_decay_matches_the_closed_form() -> None:
    # e(t) = A exp(-t / tau) leaves a band of tol for good at t* = tau ln(A / tol).
    tau, amp, tol = 2.0, 3.0, 0.1
    t = np.linspace(0.0, 20.0, 20001)  # dt = 1 ms
    err = amp * np.exp(-t / tau)
    expected = tau * math.log(amp / tol)  # 6.802 s
    assert settled_at_s(t, err, tol) == pytest.approx(expected, abs=1e-3)  # one sample
    # A second agent that never leaves the band changes nothing; NaN is "outside".
    both = np.vstack([err, np.zeros_like(t)])
    assert settled_at_s(t, both, tol) == pytest.approx(expected, abs=1e-3)
    assert settled_at_s(t, np.append(err[:-1], np.nan), tol) == math.inf


def test_longest_saturation_stretch() -> None:
    t = np.arange(0.0, 10.0, 0.1)
    flags = np.zeros((2, t.size), bool)
    flags[0, 10:15] = True  # 0.5 s
    flags[1, 40:72] = True  # 3.2 s
    flags[1, 80:90] = True  # 1.0 s
    assert longest_run_s(t, flags) == pytest.approx(3.2, abs=1e-9)


def test_recovery_metrics_and_criterion_on_a_known_trajectory() -> None:
    t = np.linspace(0.0, 30.0, 3001)
    err = np.where(t < 5.0, 0.0, 4.0 * np.exp(-(t - 5.0) / 1.5))  # impulse at 5 s
    m = recovery_metrics(t, err[None, :], None, 0.1, 100.0)
    assert m["worst_height_error_m"] == pytest.approx(4.0)
    assert m["settled_at_s"] == pytest.approx(5.0 + 1.5 * math.log(40.0), abs=0.01)  # 10.53 s
    assert m["diverged"] is False
    crit = Criterion(height_tolerance_m=0.1, recover_within_s=6.0, after_s="${t0}",
                     max_height_error_m=5.0)
    assert crit.evaluate(m, {"t0": 5.0}) == (True, "recovered")
    ok, why = crit.evaluate(m, {"t0": 4.0})
    assert not ok
    assert "6.54 s after 4 s > 6 s" in why  # first sample inside: 10.54 s
    assert Criterion(max_height_error_m=3.9).evaluate(m, {})[1].startswith(
        "height error reached 4 m > 3.9 m")
    assert Criterion(max_saturation_s=1.0).evaluate({**m, "max_saturation_s": 1.5}, {})[0] is False
    assert Criterion().evaluate({**m, "diverged": True}, {})[0] is False
    assert Criterion().evaluate({}, {})[1] == "metric settled_at_s missing: cannot judge recovery"


def test_final_reference_judges_settling_not_the_offset() -> None:
    # Without integral action an agent settles 2 m off its demand: "final" passes it.
    t = np.linspace(0.0, 30.0, 3001)
    err = 2.0 * (1.0 - np.exp(-t / 1.0))
    demand = recovery_metrics(t, err[None, :], None, 0.1, 100.0, "demand")
    final = recovery_metrics(t, err[None, :], None, 0.1, 100.0, "final")
    assert demand["settled_at_s"] == math.inf
    assert final["settled_at_s"] == pytest.approx(math.log(20.0), abs=0.01)  # 3.0 s


def test_metrics_from_a_run_result() -> None:
    """The task's glue to the runner: series, saturation of elevator/throttle, summary paths."""
    from types import SimpleNamespace

    from xrae_jsbsim.campaigns.task import lookup_summary, metrics_from_result

    t = np.linspace(0.0, 10.0, 1001)  # dt = 0.01 s
    ref = np.full((2, t.size), 300.0)
    height = ref + np.vstack([np.where(t < 2.0, 0.0, 1.0 * np.exp(-(t - 2.0))), 0.0 * t])
    saturated = np.zeros((2, t.size, 4), bool)
    saturated[1, 100:150, 3] = True   # throttle 0.5 s: counts
    saturated[0, 100:400, 1] = True   # aileron 3 s: not a longitudinal control
    summary = {"agents": {"1": {"overshoot_m": None}, "2": {"overshoot_m": 0.3}},
               "formation": {"spectral_abscissa": -0.4, "lost_links": [[1, 2]]}}
    result = SimpleNamespace(time_s=t, height_m=height, height_ref_m=ref, saturated=saturated,
                             summary=summary, outcome="completed", divergence=None)
    m = metrics_from_result(result, ("summary.formation.spectral_abscissa",
                                     "summary.agents.*.overshoot_m"), 0.1, 100.0)
    assert m["worst_height_error_m"] == pytest.approx(1.0)
    assert m["settled_at_s"] == pytest.approx(2.0 + math.log(10.0), abs=0.01)  # 4.30 s
    assert m["max_saturation_s"] == pytest.approx(0.5, abs=1e-9)
    assert m["summary.formation.spectral_abscissa"] == -0.4
    assert m["summary.agents.*.overshoot_m"] == 0.3  # the worst agent, None skipped
    assert m["outcome"] == "completed"
    with pytest.raises(KeyError, match=r"summary has no 'formation\.cost'"):
        lookup_summary(summary, "formation.cost")
