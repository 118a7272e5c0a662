"""Exit codes a script can use (issue 23, item 5): the README's table, faults, --allow-faults."""

from __future__ import annotations

import dataclasses
import json
import re
import textwrap
from pathlib import Path

import pytest

from xrae_jsbsim.cli import main
from xrae_jsbsim.commands import run as run_cmd
from xrae_jsbsim.commands.exit_codes import (
    EXIT_BAD_INPUT,
    EXIT_CHECK_FAILED,
    EXIT_CODES,
    EXIT_DIVERGED,
    EXIT_FAULTS,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_UNSTABLE,
)
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import load_scenario, scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]

#: A plug-in whose every agent holds trim, then raises in every step from 5 s on
#: (as the issue's 800-fault run, flown 7 s): a ZeroDivisionError, or the law's own
#: refusal, :class:`controllers.errors.LawError` (which used to count as no fault).
PLUGIN = '''
import numpy as np
from controllers.errors import LawError
from controllers.interface import ControlCommand, ControlOutput

class Hold:
    shared_size = 1
    tracked = frozenset()

    def __init__(self, ctx):
        self.agent_id = ctx.agent_id
        self.neighbours = ctx.neighbours
        self.trim = ctx.trim

    def step(self, tick):
        if tick.t_s >= 5.0:
            if "{mode}" == "law_error":
                raise LawError("time went back in my law")
            raise ZeroDivisionError("division by zero in my law")
        tr = self.trim
        return ControlOutput(ControlCommand(tr.elevator0_rad, tr.throttle0, 0.0, 0.0),
                             np.array([tick.own.height_m]))

def factory(ctx):
    return Hold(ctx)
'''

MESSAGES = {"raise": "step raised ZeroDivisionError: division by zero in my law",
            "law_error": "step raised LawError: time went back in my law"}


def _scenario(tmp_path: Path, mode: str) -> Path:
    module = f"every_agent_{mode}"
    (tmp_path / f"{module}.py").write_text(PLUGIN.format(mode=mode))
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent(f"""
        name = "faulty"
        duration_s = 7.0
        plants = ["linear"]
        [controller]
        kind = "{module}:factory"
    """))
    return path


def test_the_readme_table_is_the_table_of_the_code():
    text = (ROOT / "README.md").read_text()
    section = text.split("\n## Exit codes\n", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| (\d+) \| ([^|]+) \| ([^|]+) \|$", section, re.MULTILINE)
    assert {int(c): f"{name.strip()}; {what.strip()}" for c, name, what in rows} == EXIT_CODES
    assert [int(c) for c, _, _ in rows] == list(EXIT_CODES)  # the same order
    assert (EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_FAULTS,
            EXIT_UNSTABLE, EXIT_INTERRUPTED) == (0, 1, 2, 3, 4, 5, 130)
    assert len(set(EXIT_CODES)) == len(EXIT_CODES) == 7  # distinct codes


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["raise", "law_error"])
def test_a_run_whose_every_agent_faults_exits_with_the_fault_code(tmp_path, capsys,
                                                                  monkeypatch, mode):
    """Every agent faults at every tick from 5 s to 7 s (4 x 81 ticks at 40 Hz, the MAVLink
    agent's time being its ODOMETRY stamp) and every vehicle goes to failsafe 0.5 s later."""
    monkeypatch.syspath_prepend(str(tmp_path))
    path, out = _scenario(tmp_path, mode), tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == EXIT_FAULTS, err
    summary = json.loads((out / "summary.json").read_text())
    formation = summary["runs"]["linear"]["formation"]
    faults = formation["controller_faults"]
    # A LawError counts as a controller fault like any other (it used to count as none).
    assert faults["by_agent"] == {str(i): 81 for i in (1, 2, 3, 4)}
    assert faults["total"] == 4 * 81
    assert formation["flight_checks"]["vehicles_in_failsafe"] == [1, 2, 3, 4]
    # The console names the first fault of each agent (t = 5.0xx s), then why the code is 4.
    first = re.findall(r"controller fault, agent 1 at t = (\d+\.\d+) s: (.*) \(81 in all",
                       err)
    assert len(first) == 1 and 5.0 <= float(first[0][0]) < 5.1 and first[0][1] == MESSAGES[mode]
    assert ("faulty: linear -: completed with 324 controller fault(s); vehicle(s) "
            "[1, 2, 3, 4] in failsafe") in err
    assert f"exit {EXIT_FAULTS}; --allow-faults expects them" in err
    # run.log has the first of agent 1 with its traceback down to the plug-in's line.
    log = (out / "run.log").read_text()
    entry = log.split("controller_fault agent 1: 81 occurrences\n", 1)[1].splitlines()
    assert entry[0] == f"  first at t = {first[0][0]} s: {MESSAGES[mode]}"
    assert entry[1] == "    Traceback (most recent call last):"
    tb = entry[1:entry.index(next(x for x in entry if x.startswith("  last ")))]
    assert any(f"every_agent_{mode}.py" in line for line in tb)
    # --allow-faults: the same run, expected to fault, exits 0 and still says so.
    code = main(["run", str(path), "--out", str(tmp_path / "allowed"), "--quiet",
                 "--allow-faults"])
    err = capsys.readouterr().err
    assert code == EXIT_OK
    assert "completed with 324 controller fault(s)" in err and "(allowed: --allow-faults)" in err


@pytest.mark.slow
def test_a_clean_paper_scenario_exits_0(tmp_path, capsys):
    """Figs. 3-4 on the linear plant, both laws, 12 s (its impulses and steps included)."""
    code = main(["run", str(ROOT / "scenarios" / "paper_fig3_4_linear.toml"), "--out",
                 str(tmp_path / "out"), "--quiet", "--set", "duration_s=12.0"])
    assert code == EXIT_OK, capsys.readouterr().err
    assert capsys.readouterr().err == ""


def test_a_completed_run_judged_not_stable_exits_with_the_unstable_code(tmp_path, capsys):
    """Fig. 7's intact loop at 16/2400 s = 6.67 ms of command delay (its margin is 6.3 ms),
    calm and without the impulse, 12 s on the linear plant: nothing moves, so nothing grows,
    but its certificate (spectral radius 1.0105) says unstable: never exit 0."""
    code = main(["run", str(ROOT / "scenarios" / "paper_fig7_link_loss.toml"), "--plant",
                 "linear", "--transport", "direct", "--out", str(tmp_path / "out"), "--quiet",
                 "--set", "physics_hz=2400", "--set", f"controller.command_delay_s={16 / 2400!r}",
                 "--set", "comms.cuts=[]", "--set", "disturbances.impulses=[]",
                 "--set", "duration_s=12.0"])
    err = capsys.readouterr().err
    assert code == EXIT_UNSTABLE, err
    assert "not stable (unstable by the model): certificate unstable for 0-12 s" in err
    assert f"exit {EXIT_UNSTABLE}" in err


def test_refused_hostile_frames_are_faults_and_late_ones_are_not():
    """:func:`run.fault_reasons` on a clean run's summary with refusals put in: frames a
    delaying link makes late (stale, out of order) are no fault; unsigned frames are."""
    r = run_scenario(scenario_from_dict({"name": "clean", "duration_s": 1.0,
                                         "plants": ["linear"]}))
    assert run_cmd.fault_reasons(r) == []
    rejected = dict.fromkeys(r.run_summary.formation.mavlink_rejected or {}, 0)

    def with_rejected(**kinds: int) -> object:
        f = dataclasses.replace(r.run_summary.formation,
                                mavlink_rejected={**rejected, **kinds,
                                                  "total": sum(kinds.values())})
        return dataclasses.replace(r, run_summary=dataclasses.replace(r.run_summary,
                                                                      formation=f))

    late = with_rejected(stale=5, out_of_order=2)
    assert run_cmd.fault_reasons(late) == []
    hostile = with_rejected(stale=5, unsigned=3, replay=1)
    assert run_cmd.fault_reasons(hostile) == ["4 refused frame(s) (unsigned 3, replay 1)"]
    assert run_cmd.exit_code("paper", [late]) == EXIT_OK
    assert run_cmd.exit_code("paper", [late, hostile]) == EXIT_FAULTS
    assert run_cmd.exit_code("paper", [late, hostile], allow_faults=True) == EXIT_OK


def test_a_law_error_on_the_direct_path_is_a_controller_fault(tmp_path, monkeypatch):
    """Without MAVLink (no vehicles, no failsafe) the law's refusal counts the same."""
    monkeypatch.syspath_prepend(str(tmp_path))
    path = _scenario(tmp_path, "law_error")
    r = run_scenario(load_scenario(path, values={"transport.kind": "direct"}))
    faults = r.run_summary.formation.controller_faults
    assert faults.by_agent == {str(i): 81 for i in (1, 2, 3, 4)}  # 5.000 .. 7.000 s at 40 Hz
    assert faults.last[0] == f"agent 1 at t = 7.000 s: {MESSAGES['law_error']}"
    assert run_cmd.fault_reasons(r) == ["324 controller fault(s)"]
