"""Scenario loader: shipped files, every error as FILE: key.path: problem, overrides, fuzz."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as hs

from xrae_jsbsim.cli import main
from xrae_jsbsim.sim.scenario import (
    Scenario,
    ScenarioError,
    apply_overrides,
    expand_variants,
    load_scenario,
    scenario_from_dict,
)

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
SHIPPED = sorted(p for p in SCENARIOS.glob("*.toml"))

BASE = {
    "name": "t",
    "duration_s": 10.0,
    "disturbances": {"impulses": [{"agent": 1, "time_s": 1.0, "delta_w_mps": 1.0}]},
    "references": [{"agent": 2, "time_s": 2.0, "height_step_m": 1.0}],
    "comms": {"cuts": [{"link": [1, 2], "at_s": 3.0}]},
}


def test_shipped_scenarios_exist():
    names = {p.stem for p in SHIPPED}
    assert {"paper_fig3_4_linear", "paper_fig5_6_nonlinear", "paper_fig7_link_loss",
            "gust_field", "grid_100_native"} <= names


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_scenario_loads(path):
    s = load_scenario(path)
    assert s.name == path.stem
    assert s.physics_hz % s.control_hz == 0
    assert s.graph().is_connected
    for v in expand_variants(s):
        assert isinstance(v, Scenario)


def test_paper_variants_are_without_and_with_integral_action():
    s = load_scenario(SCENARIOS / "paper_fig3_4_linear.toml")
    kinds = {v.variant: v.controller.kind for v in expand_variants(s)}
    assert kinds == {"without_integral": "distributed", "with_integral": "distributed_integral"}
    assert s.controller.a == 2.0 and s.controller.R == (10.0, 10.0)
    assert s.n_agents == 4 and s.edges == ((1, 2), (1, 3), (2, 4), (3, 4))


def test_the_papers_runs_pin_ideal_actuators_and_the_paper_design():
    from xrae_jsbsim.plants.registry import PLANT_NAMES
    from xrae_jsbsim.sim.evaluation.claims import paper_runs

    runs = paper_runs(SCENARIOS, PLANT_NAMES)
    assert len(runs) == 9
    for _, s, _ in runs:
        # said in the file, not left to the defaults (which are the realistic aircraft)
        assert (s.raw["aircraft"]["actuators"], s.raw["controller"]["design"]) == (
            "ideal", "paper")
        c = s.controller
        assert (s.aircraft.actuators, c.design, c.R, c.rho) == (
            "ideal", "paper", (10.0, 10.0), 10.0)


def test_figs_5_6_repeat_figs_3_4_with_identical_parameters():
    lin = load_scenario(SCENARIOS / "paper_fig3_4_linear.toml")
    nl = load_scenario(SCENARIOS / "paper_fig5_6_nonlinear.toml")
    strip = ("name", "description", "plants")
    assert {k: v for k, v in lin.raw.items() if k not in strip} == {
        k: v for k, v in nl.raw.items() if k not in strip}
    assert lin.plants == ("linear",) and nl.plants == ("native", "jsbsim")


def test_fig7_cuts_link_1_2_after_the_impulse():
    s = load_scenario(SCENARIOS / "paper_fig7_link_loss.toml")
    (imp,) = s.disturbances.impulses
    (cut,) = s.comms.cuts
    assert (imp.agent, imp.time_s) == (1, 9.0)
    assert (cut.link, cut.at_s, cut.direction, cut.restore_s) == ((1, 2), 9.2, "both", math.inf)


def test_grid_scenario_has_at_least_100_agents_on_native():
    s = load_scenario(SCENARIOS / "grid_100_native.toml")
    assert s.n_agents >= 100 and s.plants == ("native",)
    assert s.graph().d_max == 4


def test_defaults_are_the_realistic_aircraft_and_the_discrete_design():
    s = scenario_from_dict({"name": "d", "duration_s": 1.0})
    c = s.controller
    assert (c.kind, c.b, c.gamma, c.tracked_outputs) == (
        "distributed_integral", 1.0, 1.0, ("height", "airspeed"))
    assert (s.aircraft.airspeed_mps, s.transport.kind) == (30.0, "inprocess")
    # issue 16 item 3: the realistic aircraft, flown with the discrete design and its weights
    assert (s.aircraft.actuators, c.design, c.R, c.rho) == (
        "realistic", "discrete", (50.0, 50.0), 50.0)


@pytest.mark.parametrize(("controller", "expected"), [
    ({"design": "paper"}, ("paper", (10.0, 10.0), 10.0)),       # Section V's weights
    ({"kind": "distributed"}, ("discrete", (50.0, 50.0), 50.0)),
    ({"kind": "lqr"}, ("paper", (10.0, 10.0), 10.0)),           # no discrete design for lqr
    ({"design": "paper", "rho": 3.0}, ("paper", (10.0, 10.0), 3.0)),
    ({"R": [7.0, 8.0]}, ("discrete", (7.0, 8.0), 50.0)),
])
def test_omitted_weights_are_the_designs(controller, expected):
    c = scenario_from_dict({"name": "d", "duration_s": 1.0, "controller": controller}).controller
    assert (c.design, c.R, c.rho) == expected


def test_a_variant_that_changes_the_design_takes_that_designs_weights():
    s = scenario_from_dict({"name": "d", "duration_s": 1.0, "variants": {
        "paper": {"controller.design": "paper"}, "discrete": {"controller.design": "discrete"}}})
    got = {v.variant: (v.controller.R, v.controller.rho) for v in expand_variants(s)}
    assert got == {"paper": ((10.0, 10.0), 10.0), "discrete": ((50.0, 50.0), 50.0)}


def _with(path: str, value):
    data = copy.deepcopy(BASE)
    return apply_overrides(data, [f"{path}={value}"])


@pytest.mark.parametrize(
    ("data", "key_path", "fragment"),
    [
        ({**BASE, "duraton_s": 3}, "duraton_s", "did you mean 'duration_s'"),
        (_with("controller.Qii", "[1,2,3,4]"), "controller.Qii", "did you mean 'Q_ii'"),
        (_with("duration_s", '"long"'), "duration_s", "expected a number, got string"),
        (_with("duration_s", "-5.0"), "duration_s", "greater than 0"),
        (_with("disturbances.gusts", '[{agent=1, start_s=1.0, duration_s=-2.0, '
               'amplitude_ned_mps=[0,0,1]}]'), "disturbances.gusts[0].duration_s",
         "greater than 0"),
        (_with("disturbances.impulses.0.time_s", "-1.0"), "disturbances.impulses[0].time_s",
         "negative"),
        (_with("physics_hz", "100"), "physics_hz", "not a multiple of control_hz"),
        (_with("aircraft.name", '"c999"'), "aircraft.name", "no JSBSim aircraft 'c999'"),
        (_with("plants", '["nativ"]'), "plants[0]", "did you mean 'native'"),
        (_with("plants", '["linear", "linear"]'), "plants[1]", "listed twice"),
        (_with("controller.kind", '"distributed_integrel"'), "controller.kind",
         "did you mean 'distributed_integral'"),
        (_with("formation", "{agents = 4, edges = [[1, 2], [2, 3]]}"), "formation.edges",
         "agents [4] are missing from the graph"),
        (_with("formation", "{edges = [[1, 2], [3, 4]]}"), "formation.edges", "disconnected"),
        (_with("formation.graph", '"grid:3y3"'), "formation.graph", "valid forms"),
        (_with("disturbances.impulses.0.agent", "7"), "disturbances.impulses[0].agent",
         "agent 7 is not in the formation"),
        (_with("references.0.time_s", "20.0"), "references[0].time_s", "after the end"),
        (_with("comms.cuts.0.link", "[1, 4]"), "comms.cuts[0].link", "not a link"),
        (_with("controller.a", "1.0"), "controller.a", "a - b d_max >= 0"),
        (_with("controller.R", "[10.0]"), "controller.R", "expected 2 values"),
        (_with("transport.kind", '"tcp"'), "transport.kind", "not one of"),
        (_with("formation.agents", "true"), "formation.agents", "expected an integer"),
    ],
)
def test_every_error_names_file_key_and_problem(data, key_path, fragment):
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data, source="f.toml")
    assert info.value.key_path == key_path
    assert str(info.value).startswith(f"f.toml: {key_path}: ")
    assert fragment in str(info.value)


def test_overrides_index_arrays_parse_toml_and_fall_back_to_strings():
    data = apply_overrides(BASE, ["disturbances.impulses.0.delta_w_mps=2.5",
                                  "controller.kind=distributed", "plants=['native']",
                                  "formation.graph=ring:5"])
    assert data["disturbances"]["impulses"][0]["delta_w_mps"] == 2.5
    assert data["controller"]["kind"] == "distributed"
    assert data["plants"] == ["native"]
    assert BASE["disturbances"]["impulses"][0]["delta_w_mps"] == 1.0  # input untouched
    assert scenario_from_dict(data).n_agents == 5


@pytest.mark.parametrize("override", ["noequals", "=3", "references.5.time_s=1",
                                      "duration_s.x=1", "a..b=1"])
def test_malformed_override_is_a_scenario_error(override):
    with pytest.raises(ScenarioError, match="--set"):
        apply_overrides(BASE, [override])


def test_load_scenario_applies_overrides_and_names_the_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('duration_s = 5.0\n[controller]\nkind = "lqr"\n')
    s = load_scenario(path, ["controller.kind=distributed", "duration_s=7"])
    assert (s.name, s.duration_s, s.controller.kind, s.source) == (
        "s", 7.0, "distributed", str(path))
    with pytest.raises(ScenarioError, match=r"s\.toml: controller\.kinds: unknown key"):
        load_scenario(path, ["controller.kinds=lqr"])


def test_toml_syntax_error_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("duration_s = = 3\n")
    with pytest.raises(ScenarioError, match=r"bad\.toml: not valid TOML"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "absent.toml")


def test_bad_variant_names_the_variant():
    data = {**BASE, "variants": {"v1": {"controller.kind": "pid"}}}
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data, "f.toml")
    assert info.value.key_path == "variants.v1 -> controller.kind"


def test_cli_reports_bad_input_as_one_line_with_exit_code_2(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text("duration_s = 5.0\n[formation]\nedges = [[1, 2], [3, 4]]\n")
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"{path}: formation.edges: the communication graph is disconnected: "
                   "link its components"]
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------- fuzz
_keys = hs.sampled_from([
    "name", "duration_s", "physics_hz", "control_hz", "plants", "formation", "graph", "edges",
    "agents", "controller", "kind", "a", "b", "Q_ii", "R", "disturbances", "impulses",
    "agent", "time_s", "delta_w_mps", "gusts", "comms", "cuts", "link", "at_s", "references",
    "height_step_m", "transport", "variants", "aircraft", "offsets", "turbulence", "x",
])
_scalars = hs.one_of(
    hs.integers(-5, 200), hs.floats(allow_nan=True, allow_infinity=True), hs.booleans(),
    hs.sampled_from(["paper", "grid:2x2", "ring:3", "linear", "native", "jsbsim", "lqr",
                     "distributed", "inprocess", "", "grid:9999x9999", "rgg:5:0.1:1"]),
    hs.text(max_size=8),
)
_values = hs.recursive(
    _scalars,
    lambda inner: hs.one_of(hs.lists(inner, max_size=4),
                            hs.dictionaries(_keys, inner, max_size=4)),
    max_leaves=12,
)


def _check_outcome(data):
    """A Scenario, or a ScenarioError the validator anticipated (not its catch-all)."""
    outcome: Scenario | ScenarioError
    try:
        outcome = scenario_from_dict(data)
    except ScenarioError as exc:
        outcome = exc
    if isinstance(outcome, ScenarioError):
        assert str(outcome).startswith("<dict>: ")
        assert "invalid scenario (" not in str(outcome), str(outcome)
    else:
        assert outcome.duration_s > 0 and outcome.physics_hz % outcome.control_hz == 0


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(hs.dictionaries(_keys, _values, max_size=6))
def test_fuzz_random_tables_raise_only_scenario_errors(data):
    _check_outcome(data)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(hs.lists(hs.tuples(
    hs.sampled_from(["duration_s", "physics_hz", "control_hz", "plants", "formation.graph",
                     "formation.edges", "formation.agents", "controller.kind", "controller.a",
                     "controller.Q_ii", "controller.tracked_outputs",
                     "disturbances.impulses.0.agent", "disturbances.impulses.0.time_s",
                     "comms.cuts.0.link", "comms.cuts.0.restore_s", "references.0.agent",
                     "references.0.height_step_m", "transport.kind", "record_hz",
                     "variants.v.controller.kind", "aircraft.name", "formation.offsets"]),
    _values), max_size=3))
@pytest.mark.slow
def test_fuzz_mutated_valid_scenario_raises_only_scenario_errors(edits):
    data = copy.deepcopy(BASE)
    for path, value in edits:
        node = data
        parts = path.split(".")
        try:
            for p in parts[:-1]:
                node = node[int(p)] if isinstance(node, list) else node.setdefault(p, {})
            if isinstance(node, dict):
                node[parts[-1]] = value
        except (IndexError, ValueError, TypeError, KeyError, AttributeError):
            continue
    _check_outcome(data)


def _key_paths(cls, prefix=""):
    import dataclasses
    import typing

    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.name in ("source", "raw", "variants", "variant", "expanded"):
            continue
        tp = hints[f.name]
        args = typing.get_args(tp)
        if dataclasses.is_dataclass(tp):
            yield from _key_paths(tp, f"{prefix}{f.name}.")
        elif args and args[-1] is Ellipsis and dataclasses.is_dataclass(args[0]):
            yield from _key_paths(args[0], f"{prefix}{f.name}[].")
        else:
            yield prefix + f.name


def test_docs_list_every_key():
    text = (Path(__file__).resolve().parents[1] / "docs" / "scenarios.md").read_text()
    missing = [k for k in _key_paths(Scenario) if f"| `{k}` |" not in text]
    assert missing == []


def test_two_offsets_for_one_agent_are_a_bad_input_with_exit_code_2(tmp_path, capsys):
    """They used to be added silently (issue 23): now one line naming the key and the agent."""
    path = tmp_path / "s.toml"
    path.write_text("duration_s = 5.0\nplants = [\"linear\"]\n"
                    "[[formation.offsets]]\nagent = 2\nheight_m = 10.0\n"
                    "[[formation.offsets]]\nagent = 3\nheight_m = -5.0\n"
                    "[[formation.offsets]]\nagent = 2\nnorth_m = 20.0\n")
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"{path}: formation.offsets[2].agent: agent 2 already has an offset "
                   "(formation.offsets[0]): give each agent one offset, with all its components"]
    assert not (tmp_path / "out").exists()
    # one offset per agent is fine
    path.write_text("duration_s = 5.0\nplants = [\"linear\"]\n"
                    "[[formation.offsets]]\nagent = 2\nheight_m = 10.0\nnorth_m = 20.0\n"
                    "[[formation.offsets]]\nagent = 3\nheight_m = -5.0\n")
    (off2, off3) = load_scenario(path).formation.offsets
    assert (off2.agent, off2.height_m, off2.north_m, off3.agent) == (2, 10.0, 20.0, 3)
