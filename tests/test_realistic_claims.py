"""Issue 16's must-show: the paper's experiments on the realistic aircraft with one tick of delay.

scenarios/realistic/ fly the aircraft file's servos and motor and
``controller.command_delay_s = 0.025`` (one 40 Hz tick). The discrete design is
made for that loop: its certificates hold in discrete time, its delay margin is
more than a tick beyond the delay flown, and it meets claims (i), (ii), (iv) on
both nonlinear plants; the paper's design fails them (``paper --realistic``).
"""

from __future__ import annotations

import json

import pytest

from controllers.discrete import certify_discrete
from controllers.margins import loop_margins
from controllers.sampled import FormationTiming
from xrae_jsbsim.cli import main
from xrae_jsbsim.sim.evaluation.claims import REALISTIC_SCENARIOS, scenarios_dir
from xrae_jsbsim.sim.runner import build_controller
from xrae_jsbsim.sim.scenario import expand_variants, load_scenario

TICK_S = 0.025
#: The plant's own command delay on top of the loop's (sim.evaluation.stability): JSBSim
#: half a step.
PLANT_DELAY_S = {"native": 0.0, "jsbsim": 0.5 / 120.0}


def _discrete_variants() -> list:
    out = []
    for name in REALISTIC_SCENARIOS.values():
        out += [v for v in expand_variants(load_scenario(scenarios_dir() / name))
                if v.controller.design == "discrete"]
    return out


def test_realistic_scenarios_fly_one_tick_of_delay():
    for name in REALISTIC_SCENARIOS.values():
        for v in expand_variants(load_scenario(scenarios_dir() / name)):
            assert v.controller.command_delay_s == TICK_S and v.control_hz == 40
            assert v.aircraft.actuators == "realistic"
            assert set(v.plants) == {"native", "jsbsim"}


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["native", "jsbsim"])
def test_discrete_certificates_at_the_delay_flown(plant):
    seen = set()
    for v in _discrete_variants():
        if v.controller.kind in seen:  # Fig. 7 flies the integral design of Figs. 5-6
            continue
        seen.add(v.controller.kind)
        design = build_controller(v, plant).flown
        assert design.spec.delay_s == pytest.approx(TICK_S + PLANT_DELAY_S[plant], abs=1e-15)
        assert design.spec.actuator_time_constants_s == pytest.approx((1 / 30, 0.1), rel=1e-12)
        c = certify_discrete(design)
        # identities of P and K (DARE accuracy; measured 1e-12 to 1e-11)
        assert c.identity_relative_error < 1e-10 and c.gain_identity_relative_error < 1e-10
        # union over eig(M) of the agent blocks = the dense formation spectrum: measured
        # 1e-14 on native; on JSBSim (29.2 ms: two commands in flight, a Jordan chain at
        # z = 0) the eigenvalues at 0 come out to sqrt(eps) ~ 1e-8 (measured 1.9e-8)
        assert c.eigenvalue_match_error < 1e-6
        assert c.stable and c.spectral_radius < 0.995  # measured 0.9917 / 0.9922
        # cost against the centralized discrete LQR (measured 1.0001 / 1.0007)
        assert 1.0 <= c.cost_ratio < 1.005
        m = loop_margins(design, FormationTiming(40.0, design.spec.delay_s, "one_tick_old"),
                         actuator_time_constants_s=design.spec.actuator_time_constants_s,
                         lost_links=[(1, 2)])
        # more than one tick beyond the delay flown (measured >= 113.7 ms with integral
        # action, > 125 ms without), with the graph whole and after the loss of link 1-2
        assert m.stable and m.min_stable_delay_s == 0.0
        assert m.delay_margin_s >= design.spec.delay_s + TICK_S
        assert m.delay_margin_after_faults_s >= design.spec.delay_s + TICK_S
    assert seen == {"distributed", "distributed_integral"}


@pytest.mark.slow
def test_paper_realistic_claims_by_design(tmp_path, capsys):
    out = tmp_path / "realistic"
    code = main(["paper", "--realistic", "--plants", "native,jsbsim", "--out", str(out),
                 "--jobs", "2"])
    assert code == 1  # the paper's design fails on the realistic aircraft
    summary = json.loads((out / "summary.json").read_text())
    claims = {(c["design"], c["claim"], c["plant"]): c for c in summary["claims"]}
    assert set(claims) == {(d, k, p) for d in ("paper", "discrete") for k in ("i", "ii", "iv")
                           for p in ("native", "jsbsim")}
    for (design, _, _), c in claims.items():
        assert c["holds"] == (design == "discrete"), c["measured"]
    runs = summary["runs"]
    for key, r in runs.items():
        sd = r["formation"]["sampled_data"]
        plant = key.rsplit("/", 1)[1]
        assert sd["command_delay_s"] == pytest.approx(TICK_S + PLANT_DELAY_S[plant], abs=1e-12)
        if "/paper" in key:  # measured 1.30-1.33: unstable in the loop it flies
            assert sd["spectral_radius"] > 1.2 and not r["formation"]["stable"]
        else:  # measured 0.9917-0.9922, no control at a limit
            assert sd["spectral_radius"] < 0.995 and r["formation"]["saturation_time_s"] == 0.0
    # (ii): demands to 1 mm (measured 0.41 mm) on both plants
    for plant in ("native", "jsbsim"):
        ii = claims[("discrete", "ii", plant)]["values"]
        assert ii["max_abs_final_height_error_m"] < 1e-3
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("(")]
    assert len(lines) == 12 and sum(" discrete holds " in line for line in lines) == 6
