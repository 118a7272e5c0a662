"""Plug-in controllers from scenario files: loading, one-line errors, faults in flight."""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.cli import main
from xrae_jsbsim.commands.exit_codes import EXIT_FAULTS
from xrae_jsbsim.sim.laws import ControllerLoadError, load_factory
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import ScenarioError, load_scenario, scenario_from_dict

#: A plug-in module: a trim-holding controller whose step misbehaves as MODE says, agent 2
#: from FROM_S on (``PLUGIN.format(mode=..., from_s=...)``; test_logging.py uses it too).
PLUGIN = '''
import math
import numpy as np
from controllers.interface import ControlCommand, ControlOutput

MODE = "{mode}"
FROM_S = {from_s}

class Hold:
    shared_size = 1
    tracked = frozenset()

    def __init__(self, ctx):
        self.agent_id = ctx.agent_id
        self.neighbours = ctx.neighbours
        self.trim = ctx.trim

    def step(self, tick):
        tr = self.trim
        bad = self.agent_id == 2 and tick.t_s >= FROM_S
        e = tr.elevator0_rad
        shared = np.array([tick.own.height_m])
        if bad and MODE == "nan":
            e = math.nan
        if bad and MODE == "shape":
            shared = np.zeros(3)
        if bad and MODE == "raise":
            raise ZeroDivisionError("division by zero in my law")
        if MODE == "past_limit" and self.agent_id == 2:
            e = 5.0  # far beyond the elevator's travel
        return ControlOutput(ControlCommand(e, tr.throttle0, 0.0, 0.0), shared)

def factory(ctx):
    if MODE == "factory_raises":
        raise ValueError("gain k_h must be positive")
    if MODE == "wrong_type":
        return 42
    return Hold(ctx)
'''


def _write(tmp_path: Path, mode: str, kind: str | None = None, transport: str = "inprocess",
           module: str = "myplug", from_s: float = 1.0, duration_s: float = 2.5) -> Path:
    """Scenario ``plug`` flying the plug-in in ``mode`` (agent 2 misbehaving from ``from_s``)."""
    (tmp_path / f"{module}.py").write_text(PLUGIN.format(mode=mode, from_s=from_s))
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent(f"""
        name = "plug"
        duration_s = {duration_s}
        plants = ["linear"]
        [controller]
        kind = "{kind or module + ':factory'}"
        [transport]
        kind = "{transport}"
    """))
    return path


def _cli(path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    return code, capsys.readouterr().err


@pytest.mark.parametrize(("mode", "kind", "expected"), [
    ("ok", "no_such_module_xyz:factory", "no module named 'no_such_module_xyz'"),
    ("ok", "myplug_a:nothing_here", "has no attribute 'nothing_here'"),
    ("factory_raises", None, "the factory raised for agent 1: ValueError: gain k_h must be"),
    ("wrong_type", None, "the factory returned int, which lacks agent_id"),
])
def test_bad_plugin_is_one_line_and_exit_2(tmp_path, capsys, mode, kind, expected):
    path = _write(tmp_path, mode, kind, module="myplug_a" if kind else f"myplug_{mode}")
    code, err = _cli(path, tmp_path, capsys)
    assert code == 2
    assert expected in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert "controller '" in err  # the message names the controller


def test_module_that_fails_to_import_is_one_line(tmp_path, capsys):
    (tmp_path / "broken_plug.py").write_text("import math\nraise RuntimeError('oops at import')\n")
    path = _write(tmp_path, "ok", "broken_plug:factory", module="unused_plug")
    code, err = _cli(path, tmp_path, capsys)
    assert code == 2 and "Traceback" not in err
    assert "importing 'broken_plug' raised RuntimeError: oops at import" in err


def test_unknown_short_name_is_a_scenario_error_with_a_hint():
    with pytest.raises(ScenarioError, match=r"controller.kind: 'distributd' .*did you mean "
                       r"'distributed'"):
        scenario_from_dict({"name": "x", "duration_s": 1.0,
                            "controller": {"kind": "distributd"}})


def test_unregistered_entry_point_name_is_a_load_error():
    with pytest.raises(ControllerLoadError, match="no installed package registers it"):
        load_factory("surely_not_registered")


def test_params_reach_the_factory_as_a_table():
    s = scenario_from_dict({"name": "x", "duration_s": 1.0, "controller": {
        "kind": "m:f", "params": {"k_h": 0.1, "mode": "fast", "list": [1, 2]}}})
    assert s.controller.params == {"k_h": 0.1, "mode": "fast", "list": [1, 2]}


@pytest.mark.parametrize("transport", ["inprocess", "direct"])
@pytest.mark.parametrize(("mode", "message"), [
    ("nan", "non-finite command"),
    ("shape", "shared vector has shape (3,), expected (1,)"),
    ("raise", "step raised ZeroDivisionError: division by zero in my law"),
])
def test_fault_in_flight_is_counted_and_the_vehicle_holds_trim(tmp_path, mode, message,
                                                                transport):
    path = _write(tmp_path, mode, transport=transport, module=f"flt_{mode}_{transport}")
    r = run_scenario(load_scenario(path))
    faults = r.summary["formation"]["controller_faults"]
    # Agent 2 faults at every tick from 1.0 s to 2.5 s: 61 ticks at 40 Hz.
    assert faults["total"] == 61 and faults["by_agent"] == {"2": 61}
    assert message in faults["last"][0] and faults["last"][0].startswith("agent 2 at t = ")
    assert np.isfinite(r.controls).all()
    trim = np.array([r.operating_point.elevator_rad, 0.0, 0.0, r.operating_point.throttle])
    # The MAVLink vehicle keeps the last good command, then holds trim after its 0.5 s
    # timeout; here the last good command is trim itself. Direct: trim at once.
    np.testing.assert_allclose(r.controls[1, -1], trim, atol=1e-6)  # float32 channels
    if transport == "inprocess":
        assert r.counters["vehicles"]["2"]["failsafe_activations"] == 1


def test_command_past_a_limit_is_clipped_never_applied(tmp_path):
    path = _write(tmp_path, "past_limit", module="flt_limit")
    r = run_scenario(load_scenario(path))
    e_max = float(np.max(r.controls[1, :, st.ELEVATOR]))
    from xrae_jsbsim.sim.laws import aircraft_law_limits

    limit = aircraft_law_limits().elevator_max_rad
    assert e_max <= limit + 1e-7 and math.isclose(e_max, limit, abs_tol=1e-6)
    assert r.counters["agents"]["2"]["commands_clipped"] > 0
    assert r.summary["formation"]["controller_faults"]["total"] == 0


@pytest.mark.slow
def test_faults_are_reported_by_run_without_a_traceback(tmp_path, capsys):
    path = _write(tmp_path, "nan", module="flt_cli")
    code, err = _cli(path, tmp_path, capsys)
    assert code == EXIT_FAULTS and "Traceback" not in err
    assert "controller fault, agent 2 at t = " in err and "non-finite command" in err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["runs"]["linear"]["formation"]["controller_faults"]["total"] == 61


def test_an_entry_point_name_flies_like_a_module_path(tmp_path, monkeypatch):
    """An installed package registering ``xrae_jsbsim.controllers`` (a dist-info on sys.path)."""
    (tmp_path / "ep_plug.py").write_text(PLUGIN.format(mode="ok", from_s=1.0))
    info = tmp_path / "ep_plug-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ep-plug\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[xrae_jsbsim.controllers]\nhold_trim = ep_plug:factory\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    s = scenario_from_dict({"name": "ep", "duration_s": 0.5, "plants": ["linear"],
                            "controller": {"kind": "hold_trim"}})
    r = run_scenario(s)
    # The trim-holding plug-in keeps the linear plant exactly at trim (no disturbance).
    assert np.abs(r.height_m - r.operating_point.height_m).max() < 1e-9
    assert r.summary["formation"]["controller_faults"]["total"] == 0
