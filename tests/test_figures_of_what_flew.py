"""Figures only of what flew (issue 23 item 4): plug-in and external-agent runs carry no
figure of the named design unless the controller supplies its closed loop; counts are
counts or null; settling times only of a response; "not settled" is not "unstable"."""

from __future__ import annotations

import dataclasses
import json
import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from controllers.interface import ClosedLoop, ControllerFaultError, closed_loop_of
from xrae_jsbsim.cli import main
from xrae_jsbsim.sim.design.service import (
    EXTERNAL_AGENTS_REASON,
    PLUGIN_NO_CERTIFICATE_REASON,
    PLUGIN_NO_CLOSED_LOOP_REASON,
)
from xrae_jsbsim.sim.evaluation.metrics import SETTLING_MIN_EXCURSION_M, settling_time_s
from xrae_jsbsim.sim.evaluation.summary import NEIGHBOURS_UNREPORTED_REASON
from xrae_jsbsim.sim.runner import build_controller, run_scenario
from xrae_jsbsim.sim.scenario import load_scenario, scenario_from_dict

#: A pitch PD plug-in (elevator on q and theta, throttle at trim); ``closed_loop`` only
#: when CERTIFIED, from the context's model: every agent's A + B_e [0, 0, k_q, k_theta].
PD_PLUGIN = '''
import numpy as np
from controllers.interface import ClosedLoop, ControlCommand, ControlOutput

CERTIFIED = {certified}

class PitchPD:
    shared_size = 1
    tracked = frozenset()

    def __init__(self, ctx):
        self.agent_id, self.neighbours, self.trim = ctx.agent_id, ctx.neighbours, ctx.trim
        self.k_q, self.k_theta = float(ctx.params["k_q"]), float(ctx.params["k_theta"])
        self.A, self.B, self.n = ctx.model.A, ctx.model.B, ctx.graph.n_agents

    def step(self, tick):
        tr = self.trim
        e = (tr.elevator0_rad + self.k_q * tick.own.q_rps
             + self.k_theta * (tick.own.theta_rad - tr.theta0_rad))
        return ControlOutput(ControlCommand(e, tr.throttle0, 0.0, 0.0),
                             np.array([tick.own.height_m]))

    if CERTIFIED:
        def closed_loop(self, lost_links):
            own = self.A + np.outer(self.B[:, 0], [0.0, 0.0, self.k_q, self.k_theta])
            return ClosedLoop(np.kron(np.eye(self.n), own))

def factory(ctx):
    return PitchPD(ctx)
'''


def _pd_scenario(tmp_path: Path, certified: bool, module: str, duration_s: float = 4.0,
                 k: float = 0.5) -> Path:
    """A linear-plant run of the PD plug-in, an impulse on agent 1's w at 1 s."""
    (tmp_path / f"{module}.py").write_text(PD_PLUGIN.format(certified=certified))
    path = tmp_path / f"{module}.toml"
    path.write_text(textwrap.dedent(f"""
        name = "{module}"
        duration_s = {duration_s}
        plants = ["linear"]
        [controller]
        kind = "{module}:factory"
        [controller.params]
        k_q = {k}
        k_theta = {k}
        [[disturbances.impulses]]
        agent = 1
        time_s = 1.0
        delta_w_mps = 0.5
    """))
    return path


def _pd_abscissa(k: float, path: Path) -> float:
    """The PD loop's abscissa [1/s] computed here from the design model the plug-in gets."""
    model = build_controller(load_scenario(path), "linear").designed.model
    A, B = model.A, model.B
    return float(np.max(np.linalg.eigvals(A + np.outer(B[:, 0], [0, 0, k, k])).real))


def test_a_plugin_pd_law_carries_no_figure_of_the_named_lqr_design(tmp_path):
    path = _pd_scenario(tmp_path, certified=False, module="pd_plain")
    f = run_scenario(load_scenario(path)).summary["formation"]
    # The same scenario with the built-in design has figures: they are not null by accident.
    builtin = run_scenario(load_scenario(path, ['controller.kind="distributed_integral"']))
    b = builtin.summary["formation"]
    assert b["spectral_abscissa"] is not None and b["sampled_data"] is not None
    assert b["null_reasons"] == {}
    for name in ("spectral_abscissa", "spectral_abscissa_before_faults",
                 "spectral_abscissa_after_faults", "stable_design", "sampled_data", "stable"):
        assert f[name] is None, name
    assert f["null_reasons"] == {"spectral_abscissa": PLUGIN_NO_CLOSED_LOOP_REASON,
                                 "stable_design": PLUGIN_NO_CLOSED_LOOP_REASON,
                                 "sampled_data": PLUGIN_NO_CERTIFICATE_REASON}
    assert f["stable_flight"] is True  # the flight itself gave no reason against


def test_a_plugin_that_supplies_its_closed_loop_gets_its_own_abscissa(tmp_path):
    # 12 s: the growth test's three windows (issue 23: a shorter run is "too short to judge")
    path = _pd_scenario(tmp_path, certified=True, module="pd_cert", duration_s=12.0)
    f = run_scenario(load_scenario(path)).summary["formation"]
    expected = _pd_abscissa(0.5, path)
    # eigvals of the same matrix (kron of 4 copies of one block): equal to rounding, 1e-9
    assert f["spectral_abscissa"] == pytest.approx(expected, abs=1e-9)
    assert expected < 0.0 and f["stable_design"] is True and f["stable"] is True
    assert f["sampled_data"] is None
    assert f["null_reasons"] == {"sampled_data": PLUGIN_NO_CERTIFICATE_REASON}


def test_external_agents_get_no_figure_of_the_scenarios_design():
    s = scenario_from_dict({"name": "ext", "duration_s": 1.0, "plants": ["native"],
                            "controller": {"kind": "distributed_integral", "lateral": True}})
    own = build_controller(s, "native")
    assert math.isfinite(own.spectral_abscissa([])) and own.lateral is not None
    external = dataclasses.replace(own, external_agents=True)
    assert math.isnan(external.spectral_abscissa([])) and external.sampled_data([]) is None
    assert external.lateral is None
    assert external.figure_reasons == dict.fromkeys(
        ("spectral_abscissa", "stable_design", "sampled_data", "lateral"),
        EXTERNAL_AGENTS_REASON)


class _Raises:
    def closed_loop(self, lost_links):
        raise ValueError("no model of mine")


def test_closed_loop_is_checked():
    assert closed_loop_of(object(), ()) is None  # the method is optional
    with pytest.raises(ControllerFaultError, match="closed_loop raised ValueError"):
        closed_loop_of(_Raises(), ())
    with pytest.raises(ControllerFaultError, match="finite square matrix"):
        ClosedLoop(np.ones((2, 3)))
    with pytest.raises(ControllerFaultError, match="dt_s must be > 0"):
        ClosedLoop(np.eye(2), dt_s=0.0)
    # Discrete: radius 0.9 at 0.025 s -> ln(0.9) * 40 = -4.2144 1/s (exact to rounding)
    assert ClosedLoop(np.diag([0.9, -0.5]), dt_s=0.025).spectral_abscissa_rps == \
        pytest.approx(40.0 * math.log(0.9), rel=1e-12)


def test_settling_time_only_of_a_response_over_the_threshold():
    t = np.linspace(0.0, 10.0, 4001)
    # just under / over 1 mm of excursion about the final value (1 % either side)
    assert settling_time_s(t, 0.99 * SETTLING_MIN_EXCURSION_M * np.exp(-t), 0.0) is None
    over = settling_time_s(t, 1.01 * SETTLING_MIN_EXCURSION_M * np.exp(-t), 0.0)
    # last time e^-t - e^-10 leaves 2 % of its peak 1 - e^-10: t = -ln(0.02 + 0.98 e^-10)
    # = 3.9098 s, found on the 2.5 ms grid (tolerance: one step)
    exact = -math.log(0.02 + 0.98 * math.exp(-10.0))
    assert over == pytest.approx(exact, abs=2.5e-3)


def test_a_tiny_deviation_has_null_settling_and_no_count_is_negative(tmp_path, capsys):
    path = _pd_scenario(tmp_path, certified=False, module="pd_cli", duration_s=3.0)
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 0
    run = json.loads((tmp_path / "out" / "summary.json").read_text())["runs"]["linear"]
    agents = run["agents"]
    # Agent 1 took the impulse (its height moved by decimetres): a settling time.
    assert agents["1"]["peak_height_deviation_m"] > 100 * SETTLING_MIN_EXCURSION_M
    assert agents["1"]["settling_time_2pct_s"] is not None
    for a in ("2", "3", "4"):  # uncoupled and undisturbed: they move < 1e-5 m
        assert agents[a]["peak_height_deviation_m"] < 1e-2 * SETTLING_MIN_EXCURSION_M
        assert agents[a]["settling_time_2pct_s"] is None
        assert "settling_time_2pct_s" in agents[a]["null_reasons"]
    for a, agent in agents.items():  # a plug-in does not report its neighbour use
        assert agent["neighbour_vectors_dropped"] is None, a
        assert agent["null_reasons"]["neighbour_vectors_dropped"] == \
            NEIGHBOURS_UNREPORTED_REASON
    # conftest's session check refuses any negative integer in this summary.json too;
    # the time series has nan where the plug-in reports no neighbour use, never -1
    csv = (tmp_path / "out").rglob("timeseries.csv")
    path_csv = next(csv)
    header = path_csv.read_text().splitlines()[0].split(",")
    table = np.loadtxt(path_csv, delimiter=",", skiprows=1)
    for name in ("a1.neighbours_used", "a2.neighbours_dropped"):
        assert np.isnan(table[:, header.index(name)]).all(), name


def test_a_slow_stable_plugin_is_stable_not_settled(tmp_path, capsys):
    # k_q = k_theta = 0.02: abscissa -0.061 1/s (a 16 s time constant): at 12 s agent 1's
    # height still moves at 0.15 m/s, every control inside its limits.
    path = _pd_scenario(tmp_path, certified=True, module="pd_slow", duration_s=12.0,
                        k=0.02)
    code = main(["run", str(path), "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out
    f = json.loads((tmp_path / "out" / "summary.json").read_text())["runs"]["linear"][
        "formation"]
    assert code == 0
    assert -0.1 < f["spectral_abscissa"] < 0.0 and f["stable_design"] is True
    assert f["settled"] is False and f["max_final_height_rate_mps"] > 0.05
    assert f["flight_checks"]["settling_expected"] is True
    assert f["stable"] is True and f["flight_checks"]["reasons"] == []
    assert "stable, not settled" in out and "NOT stable" not in out
