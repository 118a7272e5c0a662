"""The loop's command delay (``controller.command_delay_s``): FIFO, closed forms, summary."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.linalg

from controllers.interface import ControlCommand, ControlOutput, References, Tick
from controllers.margins import loop_margins
from controllers.paper import A_PAPER, B_PAPER
from controllers.sampled import FormationTiming
from xrae_jsbsim import states as st
from xrae_jsbsim.plants.linear_plant import LinearPlant, paper_operating_point
from xrae_jsbsim.sim.command_delay import (
    CommandPipe,
    command_delay_steps,
    flown_command_delay_s,
)
from xrae_jsbsim.sim.laws import paper_laws
from xrae_jsbsim.sim.loop import LoopConfig, LoopError, SimulationLoop
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import ScenarioError, scenario_from_dict

CONTROL_HZ = 40.0
#: Pitch-rate feedback of the test law [rad of elevator per rad/s]: damps (3)'s short period.
K_Q = 0.05
KICK_MPS = 2.0


class PitchDamper:
    """elevator = trim + K_Q q, throttle at trim: a law whose delayed response is closed form."""

    neighbours: tuple[int, ...] = ()
    shared_size = 0
    tracked = frozenset({"height", "airspeed"})

    def __init__(self, agent_id: int, elevator0: float, throttle0: float) -> None:
        self.agent_id, self.e0, self.t0 = agent_id, elevator0, throttle0
        self.references = References(0.0, 30.0)

    def step(self, tick: Tick) -> ControlOutput:
        return ControlOutput(ControlCommand(self.e0 + K_Q * tick.own.q_rps, self.t0, 0.0, 0.0),
                             np.zeros(0))


def _damper_run(physics_hz: float, delay_steps: int, path: str = "direct",
                n_ticks: int = 40) -> np.ndarray:
    """Deviations (n_ticks, 4) of u, w, q, theta of one aircraft kicked at t = 0."""
    op = paper_operating_point(height_m=100.0)
    plant = LinearPlant(op, 1, physics_hz)
    law = PitchDamper(1, op.elevator_rad, op.throttle)
    loop = SimulationLoop(plant, [law], LoopConfig(CONTROL_HZ, path=path,
                                                   references=(100.0, 30.0),
                                                   command_delay_steps=delay_steps))
    plant.apply_w_impulse(0, KICK_MPS)
    for _ in range(n_ticks):
        loop.step()
    rec = loop.record()
    cols = [st.U, st.W, st.Q, st.THETA]
    return rec.states[0][:, cols] - op.state[cols]


def _zoh(dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH (Phi, Gamma) of model (3) over ``dt_s`` [s], elevator column."""
    M = np.zeros((5, 5))
    M[:4, :4], M[:4, 4] = A_PAPER, B_PAPER[:, 0]
    E = scipy.linalg.expm(M * dt_s)
    return E[:4, :4], E[:4, 4]


def _hand_delayed(n_ticks: int, delay_s: float) -> np.ndarray:
    """x_k of the damper with commands acting ``delay_s`` (0 <= delay < 2 T) after their state.

    Over [t_k, t_k+1) the elevator deviation is u_{k-2} until t_k + delay - T,
    then u_{k-1} until t_k + delay, then u_k (u_j = K_Q q_j; 0 before the first).
    """
    T = 1.0 / CONTROL_HZ
    x = np.array([0.0, KICK_MPS, 0.0, 0.0])
    xs, us = [], []
    for _k in range(n_ticks):
        xs.append(x.copy())
        us.append(K_Q * x[2])
        cmd = [us[-3] if len(us) >= 3 else 0.0, us[-2] if len(us) >= 2 else 0.0, us[-1]]
        # Pieces of the period: (command, length); each command acts from its arrival.
        edges = [0.0, min(max(delay_s - T, 0.0), T), min(delay_s, T), T]
        for c, (a, b) in zip(cmd, itertools.pairwise(edges), strict=True):
            if b > a:
                Phi, Gam = _zoh(b - a)
                x = Phi @ x + Gam * c
    return np.array(xs)


@pytest.mark.parametrize(("physics_hz", "delay_steps"), [(40.0, 1), (120.0, 3), (120.0, 1),
                                                         (120.0, 5)])
def test_delayed_response_is_the_hand_computed_one(physics_hz, delay_steps):
    got = _damper_run(physics_hz, delay_steps)
    want = _hand_delayed(len(got), delay_steps / physics_hz)
    # Exact ZOH on both sides: agreement to rounding (1e-12 m/s on a 2 m/s kick).
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # ... and the delay matters: against the undelayed loop the response differs by
    # more than 1 mm/s within one second.
    assert np.abs(got - _hand_delayed(len(got), 0.0)).max() > 1e-3


def test_one_tick_delay_acts_from_the_next_tick():
    """25 ms at 40 Hz: the plant applies at tick k+1 the command of tick k, trim before."""
    op = paper_operating_point(height_m=100.0)
    plant = LinearPlant(op, 1, 120.0)
    loop = SimulationLoop(plant, [PitchDamper(1, op.elevator_rad, op.throttle)],
                          LoopConfig(CONTROL_HZ, path="direct", references=(100.0, 30.0),
                                     command_delay_steps=command_delay_steps(0.025, 120.0)))
    plant.apply_w_impulse(0, KICK_MPS)
    loop.run_until(1.0)
    rec = loop.record()
    elevator = rec.controls[0][:, st.ELEVATOR]
    assert elevator[0] == op.elevator_rad  # trim until the first command arrives: exact
    want = op.elevator_rad + K_Q * rec.states[0][:-1, st.Q]
    np.testing.assert_allclose(elevator[1:], want, rtol=0, atol=1e-15)


def test_mavlink_path_flies_the_same_delay():
    direct = _damper_run(120.0, 3, "direct")
    mavlink = _damper_run(120.0, 3, "mavlink")
    # float32 MAVLink fields: w resolves ~2e-7 m/s at 2 m/s; the loop keeps it below 1e-5.
    np.testing.assert_allclose(mavlink, direct, rtol=0, atol=1e-5)


def test_pipe_and_rounding():
    assert command_delay_steps(0.025, 40.0) == 1
    assert command_delay_steps(0.025, 120.0) == 3  # 3.0000000000000004 steps: 3
    assert command_delay_steps(0.004, 120.0) == 0  # 0.48 step rounds to none
    assert command_delay_steps(0.5 / 120.0, 120.0) == 1  # ties go up
    assert flown_command_delay_s(0.010, 120.0) == pytest.approx(1 / 120, abs=1e-15)
    pipe = CommandPipe(3)
    pipe.push(0, np.array([1.0]))
    pipe.push(3, np.array([2.0]))
    assert pipe.pop_due(2) is None and pipe.due_between(3, 3)
    assert pipe.pop_due(10)[0] == 2.0 and len(pipe) == 0  # the newest due wins
    with pytest.raises(LoopError, match="command_delay_steps"):
        SimulationLoop(LinearPlant(paper_operating_point(), 4, 40.0),
                       paper_laws(paper_operating_point(), (-0.35, 0.35)),
                       LoopConfig(CONTROL_HZ, command_delay_steps=-1))


def _linear_scenario(**controller: object) -> dict:
    return {"name": "delay", "duration_s": 2.0, "plants": ["linear"],
            "controller": {"kind": "distributed", **controller},
            "transport": {"kind": "direct"},
            "disturbances": {"impulses": [{"agent": 1, "time_s": 0.5, "delta_w_mps": 1.0}]}}


def test_key_is_checked():
    assert scenario_from_dict(_linear_scenario()).controller.command_delay_s == 0.0
    with pytest.raises(ScenarioError, match=r"controller\.command_delay_s"):
        scenario_from_dict(_linear_scenario(command_delay_s=-0.01))


@pytest.mark.slow
def test_default_is_the_zero_delay_run():
    """Default and an explicit 0: the same records and summary, to the bit."""
    a = run_scenario(scenario_from_dict(_linear_scenario()))
    b = run_scenario(scenario_from_dict(_linear_scenario(command_delay_s=0.0)))
    np.testing.assert_array_equal(a.record.states, b.record.states)
    np.testing.assert_array_equal(a.record.controls, b.record.controls)
    wall = {"wall_time_s", "sim_to_wall_ratio"}
    assert {k: v for k, v in a.summary.items() if k not in wall} == {
        k: v for k, v in b.summary.items() if k not in wall}


def test_summary_margins_are_those_of_the_delay_flown():
    # the paper's loop, pinned (the defaults are the realistic aircraft and the discrete design)
    data = {**_linear_scenario(command_delay_s=0.010, design="paper"),
            "aircraft": {"actuators": "ideal"}}
    res = run_scenario(scenario_from_dict(data))
    sd = res.summary["formation"]["sampled_data"]
    flown = 1.0 / 120.0  # 10 ms rounds to one 120 Hz physics step
    assert sd["loop_command_delay_s"] == pytest.approx(flown, abs=1e-15)
    assert sd["command_delay_s"] == pytest.approx(flown, abs=1e-15)
    from controllers.distributed import design_paper
    from controllers.graph import paper_graph

    m = loop_margins(design_paper(paper_graph()), FormationTiming(40.0, flown, "one_tick_old"),
                     A_PAPER, B_PAPER)
    # The same computation on the same gains: equal to rounding (1e-12).
    assert sd["spectral_radius"] == pytest.approx(m.spectral_radius, abs=1e-12)
    assert sd["stable"] == (m.spectral_radius < 1.0)


def test_discrete_design_is_made_for_the_delay_flown():
    from xrae_jsbsim.sim.command_delay import command_delay
    from xrae_jsbsim.sim.runner import build_controller

    s = scenario_from_dict(_linear_scenario(design="discrete", command_delay_s=0.025))
    c = build_controller(s, "linear")
    assert c.flown.spec.delay_s == pytest.approx(0.025, abs=1e-15)
    # JSBSim adds its own half physics step (sim.evaluation.stability); 120 Hz: 4.17 ms.
    assert command_delay(s, "jsbsim").flown_s == pytest.approx(0.025 + 0.5 / 120.0, abs=1e-15)
    # An explicit design delay wins over the flown one.
    s2 = scenario_from_dict(_linear_scenario(design="discrete", command_delay_s=0.025,
                                             design_delay_s=0.0))
    assert build_controller(s2, "linear").flown.spec.delay_s == 0


@pytest.mark.parametrize("plant", ["native", "jsbsim"])
def test_one_delay_for_every_model_of_the_loop(plant):
    """Wings-level timing, margins and discrete design see the same delay flown."""
    from xrae_jsbsim.sim.command_delay import command_delay
    from xrae_jsbsim.sim.evaluation.stability import plant_command_delay_s
    from xrae_jsbsim.sim.runner import lateral_timing

    s = scenario_from_dict({**_linear_scenario(command_delay_s=0.025), "plants": [plant]})
    timing = lateral_timing(s, plant)
    want = 0.025 + plant_command_delay_s(plant, 120.0)  # JSBSim: + half a 120 Hz step
    assert timing.command_delay_steps == 3
    # sums of a few binary fractions: equal to rounding (1e-15 s)
    assert timing.delay_s == pytest.approx(want, abs=1e-15)
    delay = command_delay(s, plant)
    assert delay.flown_s == pytest.approx(want, abs=1e-15)
    assert (delay.loop_steps, delay.design_s) == (3, delay.flown_s)
    f = timing.formation()
    assert (f.control_hz, f.neighbours) == (40.0, "one_tick_old")
    assert f.delay_s == pytest.approx(want, abs=1e-15)
