"""sim.evaluation.stability and the summary's ``formation.sampled_data`` (the loop flown)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers import DiscreteSpec, design_paper_integral, design_realistic, paper_graph
from controllers.margins import loop_margins
from controllers.paper import A_PAPER, B_PAPER
from controllers.sampled import FormationTiming
from xrae_jsbsim import states as st
from xrae_jsbsim.sim.evaluation.stability import flown_loop_margins, plant_command_delay_s
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import scenario_from_dict


def test_command_delay_of_each_plant():
    assert plant_command_delay_s("native", 120.0) == 0.0
    assert plant_command_delay_s("linear", 40.0) == 0.0
    assert plant_command_delay_s("jsbsim", 40.0) == pytest.approx(12.5e-3, abs=1e-15)
    assert plant_command_delay_s("jsbsim", 120.0) == pytest.approx(0.5 / 120.0, abs=1e-15)


@pytest.mark.parametrize(("physics_hz", "stable"), [(120.0, True), (80.0, True), (40.0, False)])
def test_paper_design_on_jsbsim_by_physics_rate(physics_hz, stable):
    # 0.5 physics step of delay against 6.3 ms of margin (integral action, one tick old):
    # 4.2 and 6.25 ms stay inside, 12.5 ms (physics_hz = 40) does not
    d = design_paper_integral(paper_graph())
    m = flown_loop_margins(d, "jsbsim", physics_hz, 40.0, A_PAPER, B_PAPER, [(1, 2)])
    assert m["command_delay_s"] == pytest.approx(0.5 / physics_hz, abs=1e-15)
    assert m["stable"] is stable
    assert (m["spectral_radius"] < 1.0) is stable
    assert 1e3 * m["delay_margin_s"] == pytest.approx(6.3, abs=0.2)


def test_run_summary_gives_the_loop_flown():
    # the paper's loop (pinned: the defaults fly the discrete design on realistic actuators)
    s = scenario_from_dict({"name": "q", "duration_s": 2.0, "transport": {"kind": "direct"},
                            "aircraft": {"actuators": "ideal"}, "controller": {"design": "paper"}})
    r = run_scenario(s, "linear")
    sd = r.summary["formation"]["sampled_data"]
    ref = loop_margins(design_paper_integral(paper_graph()), FormationTiming(40.0))
    assert sd["neighbour_timing"] == "one_tick_old" and sd["command_delay_s"] == 0.0
    assert sd["spectral_radius"] == pytest.approx(ref.spectral_radius, abs=1e-9)
    assert sd["delay_margin_s"] == pytest.approx(ref.delay_margin_s, abs=1e-9)
    assert sd["model"] == "model (3)"
    assert sd["stable"]


@pytest.mark.slow
def test_default_scenario_flies_the_discrete_design_on_the_realistic_aircraft():
    # Defaults (docs/scenarios.md): realistic actuators, the discrete design, R = 50 I, rho = 50.
    # On the linear plant (model (3) with the servo and motor lags) the loop flown is
    # exactly the design's own.
    s = scenario_from_dict({"name": "q", "duration_s": 2.0, "transport": {"kind": "direct"}})
    assert (s.aircraft.actuators, s.controller.design) == ("realistic", "discrete")
    sd = run_scenario(s, "linear").summary["formation"]["sampled_data"]
    design = design_realistic(paper_graph(), DiscreteSpec(40.0, 0.0, (1 / 30, 0.1)),
                              ("height", "airspeed"))
    ref = loop_margins(design, FormationTiming(40.0))
    assert sd["actuator_time_constants_s"] == pytest.approx([1 / 30, 0.1], rel=1e-12)
    assert sd["spectral_radius"] == pytest.approx(ref.spectral_radius, abs=1e-9)  # 0.99221
    assert sd["delay_margin_s"] == pytest.approx(ref.delay_margin_s, abs=1e-9)  # 50.7 ms
    assert sd["stable"]


@pytest.mark.slow
def test_linear_plant_flies_the_scenarios_servo_lag():
    # aircraft.servo_time_constant_s reaches the linear plant as it reaches the design:
    # the loop flown is the design's own, as with the aircraft file's lags
    s = scenario_from_dict({"name": "q", "duration_s": 2.0, "transport": {"kind": "direct"},
                            "aircraft": {"servo_time_constant_s": 0.06},
                            "disturbances": {"impulses": [
                                {"agent": 1, "time_s": 0.5, "delta_w_mps": 1.0}]}})
    r = run_scenario(s, "linear")
    design = design_realistic(paper_graph(), DiscreteSpec(40.0, 0.0, (0.06, 0.1)),
                              ("height", "airspeed"))
    ref = loop_margins(design, FormationTiming(40.0))
    sd = r.summary["formation"]["sampled_data"]
    assert sd["actuator_time_constants_s"] == pytest.approx([0.06, 0.1], rel=1e-12)
    assert sd["spectral_radius"] == pytest.approx(ref.spectral_radius, abs=1e-9)
    # the elevator position lags its command by the scenario's 60 ms, not the file's 33 ms
    from xrae_jsbsim.plants.registry import make_plant
    from xrae_jsbsim.sim.discrete_design import scenario_actuators
    from xrae_jsbsim.sim.runner import operating_point

    op = operating_point(s, "linear")
    plant = make_plant("linear", op, 1, 120.0, actuators="realistic",
                       actuator_data=scenario_actuators(s.aircraft))
    c = op.controls[None, :].copy()
    c[0, st.ELEVATOR] += 0.01  # [rad]
    plant.set_controls(c)
    plant.step(1)
    step = plant.surface_positions()[0, st.ELEVATOR] - op.controls[st.ELEVATOR]
    assert step == pytest.approx(-0.01 * math.expm1(-1.0 / (120.0 * 0.06)), rel=1e-12)


@pytest.mark.parametrize("plant", ["native", "jsbsim"])
def test_default_scenario_keeps_a_delay_margin_of_a_control_tick(plant):
    # A scenario that names nothing: stable, and at least one 25 ms tick of delay margin
    # beyond its own (measured 50.7 ms native, 58.7 ms JSBSim, one-tick-old neighbours).
    s = scenario_from_dict({"name": "q", "duration_s": 2.0, "plants": [plant],
                            "transport": {"kind": "direct"}})
    r = run_scenario(s, plant)
    sd = r.summary["formation"]["sampled_data"]
    assert sd["model"] == f"{plant} linearization"
    assert sd["stable"] and sd["spectral_radius"] < 0.993  # measured 0.99222
    assert sd["delay_margin_s"] >= 1.0 / 40.0 + sd["plant_command_delay_s"]
    # 2 s cannot show stability (issue 23: the growth test's 3 windows of 4 s)
    f = r.summary["formation"]
    assert f["stable"] is None and f["stability_verdict"] == "too short to judge"
    assert f["stability_reasons"][0].startswith("run too short to judge stability: 2 s flown")


def test_run_summary_of_plain_lqr_has_no_neighbour_timing_effect():
    s = scenario_from_dict({"name": "q", "duration_s": 1.0, "controller": {"kind": "lqr"},
                            "transport": {"kind": "direct"}})
    sd = run_scenario(s, "linear").summary["formation"]["sampled_data"]
    # no neighbour term: the two timings give the same margin (within the bisection, 25 ns)
    assert sd["delay_margin_fresh_s"] == pytest.approx(sd["delay_margin_one_tick_old_s"],
                                                       abs=1e-7)
    assert sd["spectral_radius"] < 1.0


def _step_response(plant, op, hz: float, delay_fine: int = 0) -> np.ndarray:
    """Pitch rate [rad/s] at each physics step of 0.5 s after a 0.01 rad elevator step."""
    u = op.controls.copy()
    u[st.ELEVATOR] += 0.01
    plant.step(delay_fine)
    plant.set_controls(u[None])
    out = []
    for _ in range(round(0.5 * hz)):
        plant.step(1)
        out.append(plant.states()[0, st.Q])
    return np.array(out)


def test_jsbsim_takes_a_command_half_a_physics_step_late():
    """The one value (plants.actuators.COMMAND_DELAY_STEPS) against a fit of JSBSim itself."""
    from xrae_jsbsim.analysis.lateral_design import loop_timing
    from xrae_jsbsim.analysis.trim import trim
    from xrae_jsbsim.plants.actuators import COMMAND_DELAY_STEPS
    from xrae_jsbsim.plants.jsbsim_plant import JSBSimModel, JSBSimPlant
    from xrae_jsbsim.plants.native_model import NativeModel
    from xrae_jsbsim.plants.native_plant import NativePlant

    assert COMMAND_DELAY_STEPS["jsbsim"] == 0.5
    assert plant_command_delay_s("jsbsim", 120.0) * 120.0 == loop_timing("jsbsim").delay_steps
    hz, fine = 120.0, 2400.0
    ratio = round(fine / hz)
    op_j, op_n = trim(JSBSimModel()), trim(NativeModel())
    q_j = _step_response(JSBSimPlant(op_j, 1, hz), op_j, hz)
    misfit = {}
    for j in range(0, ratio + 1, 2):  # delays 0 to 1 step in tenths of a step
        q_n = _step_response(NativePlant(op_n, 1, fine), op_n, fine, j)
        idx = np.arange(1, len(q_j) + 1) * ratio - j - 1  # native sample at JSBSim's times
        q_at = np.where(idx >= 0, q_n[np.maximum(idx, 0)], 0.0)  # before the step: trim, q = 0
        misfit[j / ratio] = float(np.sqrt(np.mean((q_j - q_at) ** 2) / np.mean(q_j**2)))
    best = min(misfit, key=misfit.__getitem__)
    # measured: best 0.40 step (misfit 2.4 %), 2.5 % at 0.5, 4.3 % at 1 step
    assert best == pytest.approx(0.4, abs=0.11)
    assert misfit[0.5] - misfit[best] < 0.002 < misfit[1.0] - misfit[0.5]
