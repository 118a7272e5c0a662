"""The paper's claims as a campaign criterion, and the actuator-lag / command-delay campaigns."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from xrae_jsbsim.campaigns.campaign import CampaignError, campaign_from_dict, load_campaign
from xrae_jsbsim.campaigns.recovery import SAMPLED_DATA_STABLE, Criterion
from xrae_jsbsim.campaigns.run import check_overrides, default_task
from xrae_jsbsim.errors import XraeError

CAMPAIGNS = Path(__file__).resolve().parents[1] / "scenarios" / "campaigns"

#: Metrics of a run that meets everything (what the task returns).
GOOD: dict[str, Any] = {"diverged": False, "worst_height_error_m": 1.0, "settled_at_s": 12.0,
                        "claim_ii": True, "claim_iv": True, SAMPLED_DATA_STABLE: True}


def test_claims_criterion_passes_and_names_the_failed_claim() -> None:
    crit = Criterion(claims=("ii", "iv"), sampled_data_stable="${judge == 'model'}",
                     max_height_error_m=10.0)
    assert crit.required_metrics() == ("claim_ii", "claim_iv", SAMPLED_DATA_STABLE)
    assert crit.evaluate(GOOD, {"judge": "model"}) == (True, "recovered")
    ok, why = crit.evaluate({**GOOD, "claim_iv": "False",
                             "claim_iv_measured": "agent 1 |height error| 0.02 m"},
                            {"judge": "flight"})
    assert not ok
    assert why == "claim (iv) not met: agent 1 |height error| 0.02 m"
    # The sampled-data check applies only where the template says so.
    unstable = {**GOOD, SAMPLED_DATA_STABLE: False}
    assert crit.evaluate(unstable, {"judge": "flight"})[0] is True
    assert crit.evaluate(unstable, {"judge": "model"})[1].startswith(
        "sampled-data loop flown not stable")
    # A diverged run never passes, whatever its claims say.
    assert crit.evaluate({**GOOD, "diverged": True}, {"judge": "flight"})[0] is False
    # Without the metric there is no verdict.
    assert crit.evaluate({k: v for k, v in GOOD.items() if k != "claim_ii"},
                         {"judge": "flight"}) == (
        False, "metric claim_ii missing: cannot judge recovery")


@pytest.fixture
def base(tmp_path: Path) -> Path:
    path = tmp_path / "base.toml"
    path.write_text('name = "b"\nduration_s = 10.0\n')
    return path


@pytest.mark.parametrize(("claims", "message"), [
    (["iii"], r"criterion\.claims\[0\]: claim iii compares a nonlinear run with a linear one"),
    (["v"], r"criterion\.claims\[0\]: unknown claim 'v'"),
    (["ii", "ii"], r"criterion\.claims\[1\]: 'ii' is listed twice"),
])
def test_bad_claims_are_one_line_errors(base: Path, claims: list[str], message: str) -> None:
    data = {"campaign": {"scenario": str(base), "name": "t"}, "criterion": {"claims": claims}}
    with pytest.raises(CampaignError, match=message):
        campaign_from_dict(data, source="t.toml")


def test_claims_are_recorded_with_the_metrics(base: Path) -> None:
    data = {"campaign": {"scenario": str(base), "name": "t"},
            "criterion": {"claims": ["ii"], "sampled_data_stable": True},
            "metrics": {"record": ["worst_height_error_m"]}}
    c = campaign_from_dict(data, source="t.toml")
    assert c.record == ("worst_height_error_m", "claim_ii", SAMPLED_DATA_STABLE)
    assert default_task(c).claims == ("ii",)


def test_single_run_claims_refuses_claim_iii() -> None:
    from xrae_jsbsim.sim.evaluation.claims import single_run_claims

    with pytest.raises(XraeError, match="'iii' cannot be judged on one run"):
        single_run_claims(None, ["iii"])  # type: ignore[arg-type]


def test_actuator_lag_campaign_expands_and_validates() -> None:
    c = load_campaign(CAMPAIGNS / "actuator_lag.toml")
    assert c.criterion is not None and c.criterion.claims == ("ii", "iv")
    assert c.search is not None and c.search.key == "aircraft.servo_time_constant_s"
    # plant x design x servo rate x judge = 2 x 2 x 2 x 2 lines, each its own runs.
    points = c.points()
    assert len(points) == 16
    ids = {c.variant({**p, "servo_time_constant_s": 0.01}).id for p in points}
    assert len(ids) == 16
    paper = c.variant({**points[0], "servo_time_constant_s": 0.01}).overrides
    assert paper["controller.design"] == "paper" and paper["controller.R"] == [10.0, 10.0]
    check_overrides(c, default_task(c))  # every line, both bracket ends, on the base scenario


@pytest.mark.slow
def test_claims_of_one_run_of_the_base() -> None:
    """The discrete design meets (ii) and (iv) on the native plant; the paper's does not."""
    c = load_campaign(CAMPAIGNS / "actuator_lag.toml")
    task = default_task(c)
    ours = task({"plant": "native"})
    assert ours["claim_ii"] is True and ours["claim_iv"] is True
    assert ours["summary.formation.max_abs_final_height_error_m"] < 0.01  # [m] claim (ii)
    assert c.criterion.evaluate(ours, {"judge": "flight_and_model"}) == (True, "recovered")
    theirs = task({"plant": "native", "controller.design": "paper",
                   "controller.R": [10.0, 10.0], "controller.rho": 10.0})
    assert theirs["claim_ii"] is False
    assert "NOT stable in flight" in theirs["claim_ii_measured"]
    # The paper's gain with the 33 ms servo: its sampled-data loop is unstable too.
    assert theirs[SAMPLED_DATA_STABLE] is False


def test_command_delay_campaign_flies_every_bisection_point_exactly() -> None:
    from xrae_jsbsim.sim.command_delay import flown_command_delay_s

    c = load_campaign(CAMPAIGNS / "command_delay.toml")
    assert c.search is not None and c.search.key == "controller.command_delay_s"
    points = c.points()
    assert len(points) == 24  # plant x design (3) x actuators x judge
    assert c.fixed["physics_hz"] == 1000
    by = {(p["plant"], p["design"]): c.variant({**p, "command_delay_s": 0.01}).overrides
          for p in points}
    # The fixed discrete design is made for the plant's own delay only (JSBSim: half a step).
    assert by[("jsbsim", "discrete")]["controller.design_delay_s"] == pytest.approx(0.0005)
    assert by[("native", "discrete")]["controller.design_delay_s"] == 0.0
    assert "controller.design_delay_s" not in by[("native", "discrete_for_delay")]
    # Bisection of [0, 128] ms to 1 ms: every midpoint is a whole number of 1 ms steps.
    lo, hi, mids = c.search.low, c.search.high, []
    for _ in range(7):
        mids.append(0.5 * (lo + hi))
        lo = mids[-1]
    assert hi - lo == pytest.approx(c.search.tolerance, abs=1e-12)
    for d in [*mids, 0.001, 0.005, 0.025]:
        assert flown_command_delay_s(d, 1000.0) == pytest.approx(d, abs=1e-12)  # [s]
    check_overrides(c, default_task(c))
