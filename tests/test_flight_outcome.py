"""What the flight did: untracked steps, divergence as an outcome, stable from the flight.

Issue 12 (a step the law cannot track is reported untracked), issue 13 item 2
(a diverged run is an outcome, exit 3 for ``run``, a row for campaigns) and
issue 16 (``stable`` needs the flight as well as the design).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.campaigns.task import ScenarioTask
from xrae_jsbsim.cli import main
from xrae_jsbsim.mavlink.network import agent, vehicle
from xrae_jsbsim.plants.linear_plant import LinearPlant, paper_operating_point
from xrae_jsbsim.sim import runner
from xrae_jsbsim.sim.envelope import ALPHA_MAX_RAD
from xrae_jsbsim.sim.evaluation.claims import evaluate_claims
from xrae_jsbsim.sim.evaluation.metrics import (
    SATURATION_FRACTION_MAX,
    SETTLED_WINDOW_S,
    flight_checks,
)
from xrae_jsbsim.sim.laws import paper_laws
from xrae_jsbsim.sim.loop import LoopConfig, LoopError, SimulationLoop
from xrae_jsbsim.sim.record import RunRecord
from xrae_jsbsim.sim.results import write_json
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import load_scenario, scenario_from_dict

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
FIG7 = SCENARIOS / "paper_fig7_link_loss.toml"


def _quick(**extra):
    return scenario_from_dict({"name": "q", "duration_s": 4.0, **extra})


# ----------------------------------------------------------- untracked steps
def test_height_step_without_integral_action_is_untracked_not_an_error():
    s = _quick(controller={"kind": "distributed"},
               references=[{"agent": 1, "time_s": 1.0, "height_step_m": 5.0}])
    r = run_scenario(s, "linear")
    a1 = r.summary["agents"]["1"]
    # An untracked height has no error: null (since schema 1), never a number nor a missing key.
    assert a1["height_tracked"] is False and a1["final_height_error_m"] is None
    assert a1["overshoot_m"] is None
    assert r.summary["formation"]["max_abs_final_height_error_m"] is None
    assert r.summary["untracked_reference_steps"] == [
        "agent 1: height step of +5 m at 1 s not tracked (the law has no height integrator)"]
    # The law held its trim height all along: that is what the record says.
    np.testing.assert_array_equal(r.height_ref_m, r.operating_point.height_m)


@pytest.mark.slow
def test_tracked_height_step_is_held_by_the_law_from_its_tick():
    s = _quick(references=[{"agent": 2, "time_s": 1.0, "height_step_m": 2.0}])
    r = run_scenario(s, "linear")
    k = int(np.searchsorted(r.time_s, 1.0))
    h0 = r.operating_point.height_m
    assert r.height_ref_m[1, k - 1] == h0 and r.height_ref_m[1, k] == h0 + 2.0
    assert r.summary["agents"]["2"]["height_tracked"] is True
    assert "final_height_error_m" in r.summary["agents"]["2"]


# ---------------------------------------------------------------- divergence
def test_impulse_of_60_mps_on_native_is_a_clean_divergence():
    s = _quick(disturbances={"impulses": [{"agent": 2, "time_s": 1.0, "delta_w_mps": 60.0}]})
    r = run_scenario(s, "native")
    assert r.divergence is not None and r.divergence.agent_id == 2
    # Found at the impulse's own tick: w = 57 m/s at u = 30 m/s puts alpha at 1.1 rad.
    assert r.divergence.t_s == pytest.approx(1.0, abs=1e-9)
    assert r.summary["outcome"].startswith("diverged: alpha")
    assert r.summary["agents"]["2"]["outcome"].endswith("at t=1.000 s")
    assert r.summary["agents"]["1"]["outcome"] == "stopped: agent 2 diverged at t=1.000 s"
    assert r.time_s[-1] == pytest.approx(1.0, abs=1e-9)  # the run ended there
    assert abs(np.arctan2(r.w_mps[1, -1], r.u_mps[1, -1])) > ALPHA_MAX_RAD
    f = r.summary["formation"]
    assert f["stable"] is False and f["stable_design"] is True
    assert "a state left the flight envelope" in f["flight_checks"]["reasons"]


def test_non_finite_state_ends_the_loop_and_is_recorded():
    op = paper_operating_point(height_m=100.0)
    plant = LinearPlant(op, 4, 120.0)
    loop = SimulationLoop(plant, paper_laws(op, (-0.349, 0.349)), LoopConfig(40.0))
    loop.run_until(0.5)
    plant.apply_w_impulse(2, float("nan"))
    assert loop.step() is False
    with pytest.raises(LoopError, match="the run is over"):
        loop.step()  # time no longer advances: never a silent endless loop
    assert loop.divergence is not None and loop.divergence.agent_id == 3
    assert loop.divergence.outcome == "diverged: non-finite state (w) at t=0.500 s"
    rec = loop.record()
    assert rec.time_s.size == 21 and np.isnan(rec.w_mps[2, -1])


def test_an_aircraft_the_plant_holds_on_the_terrain_ends_the_run():
    op = paper_operating_point(height_m=100.0)

    class Crashing(LinearPlant):
        def crashed(self):
            hit = np.zeros(self.n_aircraft, bool)
            hit[3] = self._steps >= 3 * 40  # agent 4 "hits" at 1 s (3 physics steps a tick)
            return hit

    loop = SimulationLoop(Crashing(op, 4, 120.0, terrain_height_m=12.0),
                          paper_laws(op, (-0.349, 0.349)), LoopConfig(40.0))
    loop.run_until(2.0)
    assert loop.divergence is not None and loop.divergence.agent_id == 4
    assert loop.divergence.outcome == "diverged: flew into the terrain (12 m) at t=1.000 s"


@pytest.mark.slow
def test_run_command_exits_3_on_divergence_with_one_line(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["run", str(FIG7), "--plant", "native", "--out", str(out), "--quiet",
                 "--set", "disturbances.impulses.0.delta_w_mps=60.0"])
    assert code == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "agent 1 diverged: alpha" in err[0]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"]["native"]["outcome"].startswith("diverged: alpha")


@pytest.mark.slow
def test_campaign_task_records_a_diverged_run_as_a_row(tmp_path):
    task = ScenarioTask(str(FIG7), ("summary.formation.stable",))
    row = task({"plant": "native", "disturbances.impulses.0.delta_w_mps": 80.0,
                "duration_s": 12.0})
    assert row["outcome"].startswith("diverged: alpha") and row["diverged"] is True
    assert row["summary.formation.stable"] is False
    write_json(tmp_path / "row.json", row)  # JSON-clean
    assert json.loads((tmp_path / "row.json").read_text())["diverged"] is True


# ------------------------------------------------------- stable from flight
@pytest.mark.slow
def test_vehicle_in_failsafe_is_not_stable_and_fails_the_claim(monkeypatch):
    build = runner._build_network

    def with_lost_commands(scenario):
        net = build(scenario)
        net.cut_link(agent(2), vehicle(2), at_s=12.0, restore_s=13.0)
        return net

    monkeypatch.setattr(runner, "_build_network", with_lost_commands)
    r = run_scenario(load_scenario(FIG7), "linear")
    a2 = r.summary["agents"]["2"]
    # Commands lost 12.0-13.0 s; the 0.5 s timeout trips at 12.5 s (first tick after
    # 12.475 s + 0.5 s), commands resume at 13.0 s: 20 ticks of 25 ms = 0.5 s.
    assert a2["failsafe_activations"] == 1
    assert a2["failsafe_time_s"] == pytest.approx(0.5, abs=1e-9)
    f = r.summary["formation"]
    assert f["flight_checks"]["vehicles_in_failsafe"] == [2]
    assert f["stable"] is False and f["stable_design"] is True
    (claim,) = evaluate_claims([("link_loss", r)])
    assert claim.claim == "iv" and claim.holds is False
    assert "NOT stable in flight" in claim.measured


@pytest.mark.slow
def test_paper_runs_are_stable_from_the_flight_too():
    for plant in ("linear", "native"):
        f = run_scenario(load_scenario(FIG7), plant).summary["formation"]
        checks = f["flight_checks"]
        assert f["stable"] and checks["ok"] and checks["settling_expected"]
        assert checks["max_saturation_fraction"] == 0.0 and checks["vehicles_in_failsafe"] == []


@pytest.mark.slow
def test_fig7_on_jsbsim_at_40_hz_physics_is_not_stable(monkeypatch):
    """Issue 16: JSBSim's inputs act a tick late at physics_hz = 40; the loop sits at limits.

    The JSBSim plant refuses 40 Hz with its default AB3 integrators (unstable below
    50 Hz); JSBSim's own integrators fly it, as the issue's run did.
    """
    from xrae_jsbsim.plants.jsbsim_plant import JSBSIM_DEFAULT_INTEGRATORS, JSBSimPlant

    def jsbsim_own_integrators(scenario, plant, op, frame=None):
        return JSBSimPlant(op, scenario.n_agents, float(scenario.physics_hz),
                           runner._initial_states(scenario, op, frame),
                           integrators=JSBSIM_DEFAULT_INTEGRATORS)

    monkeypatch.setattr(runner, "_build_plant", jsbsim_own_integrators)
    r = run_scenario(load_scenario(FIG7, ["physics_hz=40"]), "jsbsim")
    f = r.summary["formation"]
    assert f["stable_design"] is True and f["stable"] is False
    # Measured: elevator/throttle at a limit 82 % of the run (25.5 of 30 s) with JSBSim's
    # own integrators (96 %, 29.2 s, with the AB3 ones before they were refused at 40 Hz).
    assert f["flight_checks"]["max_saturation_fraction"] > SATURATION_FRACTION_MAX
    # issue 23: the elevator cycles between its limits, a limit cycle named with its
    # frequency, not "saturation-limited" (kept for a loop held at a limit, not cycling)
    assert f["settled"] is False and f["saturation_limited"] is False
    assert f["limit_cycles"] and all(c["frequency_hz"] > 0.0 for c in f["limit_cycles"])
    assert f["stability_verdict"] == "unstable"  # the certificate is unstable too
    # No disturbance acts at the end, and a control is still at a limit: a limit cycle.
    assert any(x.startswith("limit cycle") for x in f["flight_checks"]["reasons"])
    assert f["flight_checks"]["final_window_saturation_fraction"] > 0.0
    assert f["flight_checks"]["linear_loop_stable"] is False  # the certificate agrees
    (claim,) = evaluate_claims([("link_loss", r)])
    assert claim.holds is False


# --------------------------------------- saturation is not instability (issue 18)
def _record(saturated: np.ndarray, dt_s: float = 0.025) -> RunRecord:
    """A record of N agents whose elevator is at a limit where ``saturated`` (N, T) is set."""
    n, t = saturated.shape
    sat = np.zeros((n, t, 4), bool)
    sat[:, :, st.ELEVATOR] = saturated
    zeros, ints = np.zeros((n, t)), np.zeros((n, t), int)
    return RunRecord(np.arange(t) * dt_s, np.zeros((n, t, 12)), zeros + 30.0,
                     np.zeros((n, t, 4)), sat, zeros, zeros + 30.0, np.zeros((n, t), bool),
                     ints, ints, (True,) * n, (True,) * n, np.zeros((n, t, 3)))


def _saturated(t: int, ranges: list[tuple[int, int]]) -> np.ndarray:
    out = np.zeros((1, t), bool)
    for a, b in ranges:
        out[0, a:b] = True
    return out


def test_saturation_in_a_transient_that_settles_is_stable_but_saturation_limited():
    # 30 % of a 20 s run at a limit during a transient, then settled: bounded and convergent
    rec = _record(_saturated(800, [(40, 280)]))
    c = flight_checks(rec, diverged=False, settled=True, settling_expected=True,
                      linear_loop_stable=True)
    assert c["ok"] and c["reasons"] == []
    assert c["saturation_limited"] and c["max_saturation_fraction"] == pytest.approx(0.3, abs=1e-12)
    assert c["final_window_saturation_fraction"] == 0.0


def test_a_control_at_a_limit_at_the_end_with_nothing_acting_is_a_limit_cycle():
    # bang-bang every other 5 ticks to the end: never settles, at a limit in the final window
    sat = _saturated(800, [(k, k + 5) for k in range(0, 800, 10)])
    c = flight_checks(_record(sat), diverged=False, settled=False, settling_expected=True)
    assert not c["ok"]
    # final 2 s = 81 samples (t >= 17.975 s), 40 or 41 of them at a limit (tolerance 1 sample)
    window = 1 + round(SETTLED_WINDOW_S / 0.025)
    assert c["final_window_saturation_fraction"] == pytest.approx(0.5, abs=1.0 / window)
    assert c["reasons"][0].startswith("limit cycle: elevator/throttle at a limit")
    # not settled without any control at a limit: a slow law, not an unstable one
    # (issue 23: "not settled" and "unstable" are different words); settled says it
    c = flight_checks(_record(_saturated(800, [])), False, False, True)
    assert c["ok"] and c["reasons"] == [] and c["settled"] is False


@pytest.mark.parametrize(("certificate", "ok"), [(True, True), (None, True), (False, False)])
def test_saturation_under_excitation_is_judged_with_the_flown_loops_certificate(certificate,
                                                                                ok):
    # turbulence or sensor noise: no settling expected; 40 % of the run at a limit
    sat = _saturated(800, [(k, k + 4) for k in range(0, 800, 10)])
    c = flight_checks(_record(sat), diverged=False, settled=False, settling_expected=False,
                      linear_loop_stable=certificate)
    assert c["saturation_limited"] and c["ok"] is ok
    assert (c["reasons"] == []) is ok
    # the same loop not pinned at a limit is stable whatever its certificate says
    light = _saturated(800, [(0, 40)])
    assert flight_checks(_record(light), False, False, False, certificate)["ok"]


def test_a_diverged_run_is_never_stable_whatever_the_saturation():
    c = flight_checks(_record(_saturated(10, [])), diverged=True, settled=True,
                      settling_expected=False, linear_loop_stable=True)
    assert not c["ok"] and c["reasons"] == ["a state left the flight envelope"]


@pytest.mark.slow
def test_severe_turbulence_saturates_the_throttle_but_the_formation_is_stable():
    """MIL-F-8785C severe Dryden gusts exceed the throttle's authority; the loop stays bounded."""
    pins = ['transport.kind="direct"', 'controller.design="paper"', 'aircraft.actuators="ideal"',
            "duration_s=20.0"]
    turbulence = ['disturbances.turbulence.model="dryden"',
                  'disturbances.turbulence.severity="severe"', "disturbances.turbulence.seed=1"]
    r = run_scenario(load_scenario(FIG7, pins + turbulence), "native")
    f = r.summary["formation"]
    checks = f["flight_checks"]
    assert r.divergence is None and f["stable"] is True and f["stable_flight"] is True
    assert checks["reasons"] == [] and checks["settling_expected"] is False
    # Measured 71 % of the run with elevator or throttle at a limit: saturation-limited.
    assert f["saturation_limited"] is True and checks["max_saturation_fraction"] > 0.5
    assert checks["linear_loop_stable"] is True
    sat = r.record.saturated
    assert sat[:, :, st.THROTTLE].mean() > sat[:, :, st.ELEVATOR].mean()  # gusts on u
    # The same formation in calm air settles with no control at a limit: the
    # saturation is the gusts', not the loop's.
    calm = run_scenario(load_scenario(FIG7, pins), "native").summary["formation"]
    assert calm["stable"] and calm["settled"]
    assert calm["flight_checks"]["max_saturation_fraction"] == 0.0
