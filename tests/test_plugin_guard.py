"""Hostile plug-ins contained (issue 24, item 5): tests/hostile/hostile_plugin.py, every mode.

Each mode of the issue's "Plug-ins break out" either completes with its results
and the fault counted by kind (exit 4, EXIT_FAULTS), or is one line and exit 2
at design time (EXIT_BAD_INPUT); never a traceback, never a hang past the
deadline. The runs fly the linear plant for 1.5 s (40 Hz: the misbehaving agent 2
from 0.5 s on faults at 41 ticks, 0.5 .. 1.5 s inclusive). Hangs, spins and
imports run as subprocesses bounded by their timeout (a thread cannot be killed:
an in-process hang would stay; pytest-timeout is not installed).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from controllers.interface import (
    ControlCommand,
    ControllerFaultError,
    ControlOutput,
    check_output,
    plain_output,
)
from xrae_jsbsim.cli import main
from xrae_jsbsim.commands.exit_codes import EXIT_BAD_INPUT, EXIT_FAULTS, EXIT_INTERRUPTED
from xrae_jsbsim.faults import (
    CONTROLLER_BASE_EXCEPTION,
    CONTROLLER_FAULT,
    CONTROLLER_FAULT_KINDS,
    CONTROLLER_HUNG,
    CONTROLLER_TIMEOUT,
)
from xrae_jsbsim.sim.laws import aircraft_law_limits
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import load_scenario

HOSTILE = Path(__file__).resolve().parent / "hostile"
#: Ticks at which agent 2 misbehaves: t = 0.5 .. 1.5 s at 40 Hz, both ends included.
BAD_TICKS = 41
#: Deadlines the scenarios set [s]: short where a mode hangs, so that a hang costs the test
#: little, but not so short that an honest step misses it on a loaded machine (0.2 s did
#: once, load average ~10 on 2 cores); long where nothing should time out.
STEP_TIMEOUT_S = 1.0
DESIGN_TIMEOUT_S = 2.0
HONEST_TIMEOUT_S = 30.0
HANGS = ("step_hang", "step_spin", "factory_hang")
#: Wall time a subprocess may take beyond its deadline: start-up of Python, numpy,
#: pymavlink, the design and the figures on a loaded 2-core machine [s].
SUBPROCESS_SLACK_S = 90.0


def _scenario(tmp_path: Path, mode: str, transport: str = "inprocess",
              extra: str = "", hang_import: bool = False) -> Path:
    """A 1.5 s linear run of the hostile plug-in in ``mode`` (agent 2 from 0.5 s), agent 1
    kicked at 0.1 s (so that the heights differ and a changed vector changes the flight)."""
    path = tmp_path / f"{mode}_{transport}.toml"
    step_s = STEP_TIMEOUT_S if mode in HANGS else HONEST_TIMEOUT_S
    design_s = DESIGN_TIMEOUT_S if mode in HANGS or hang_import else HONEST_TIMEOUT_S
    path.write_text(textwrap.dedent(f"""
        name = "hostile"
        duration_s = 1.5
        plants = ["linear"]
        [controller]
        kind = "hostile_plugin:factory"
        step_timeout_s = {step_s}
        design_timeout_s = {design_s}
        [controller.params]
        mode = "{mode}"
        {extra}
        [transport]
        kind = "{transport}"
        [[disturbances.impulses]]
        agent = 1
        time_s = 0.1
        delta_w_mps = 2.0
    """))
    return path


@pytest.fixture
def hostile_on_path(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(HOSTILE))


def _cli(path: Path, out: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(["run", str(path), "--out", str(out), "--quiet"])
    return code, capsys.readouterr().err


def _summary_faults(out: Path) -> dict:
    summary = json.loads((out / "summary.json").read_text())
    return summary["runs"]["linear"]["formation"]["controller_faults"]


# -- run time: counted faults, by kind ---------------------------------------------------

@pytest.mark.parametrize("transport", ["inprocess", "direct"])
@pytest.mark.parametrize(("mode", "by_kind", "message"), [
    # the OverflowError traceback in mavlink/agent.py: refused before packing
    ("huge_shared", {CONTROLLER_FAULT: BAD_TICKS}, "1e+39 is beyond float32's range"),
    ("step_system_exit", {CONTROLLER_BASE_EXCEPTION: BAD_TICKS}, "step raised SystemExit: 3"),
    ("step_keyboard_interrupt", {CONTROLLER_BASE_EXCEPTION: BAD_TICKS},
     "step raised KeyboardInterrupt (a BaseException of the plug-in"),
    ("step_base_exception", {CONTROLLER_BASE_EXCEPTION: BAD_TICKS},
     "step raised HostileError: a BaseException of my own"),
    ("bad_str", {CONTROLLER_FAULT: BAD_TICKS}, "_BadStrError whose str() raised"),
    # one deadline missed at 0.5 s, then every tick at once while the step still runs
    ("step_hang", {CONTROLLER_TIMEOUT: 1, CONTROLLER_HUNG: BAD_TICKS - 1},
     "not called: its step of t = 0.500 s is still running"),
])
def test_a_misbehaving_step_is_a_fault_of_its_kind(tmp_path, hostile_on_path, mode, by_kind,
                                                   message, transport):
    start = time.monotonic()
    r = run_scenario(load_scenario(_scenario(tmp_path, mode, transport)))
    wall_s = time.monotonic() - start
    faults = r.summary["formation"]["controller_faults"]
    assert faults["by_kind"] == by_kind and faults["by_agent"] == {"2": BAD_TICKS}
    assert faults["total"] == BAD_TICKS
    assert message in faults["last"][0] and faults["last"][0].startswith("agent 2 at t = 1.500")
    assert np.isfinite(r.controls).all() and np.isfinite(r.height_m).all()
    trim = np.array([r.operating_point.elevator_rad, 0.0, 0.0, r.operating_point.throttle])
    # direct: trim at once; MAVLink: the vehicle's failsafe, trim 0.5 s after the last good
    # command (float32 channels: 1e-6)
    np.testing.assert_allclose(r.controls[1, -1], trim, atol=1e-6)
    if transport == "inprocess":
        assert r.counters["vehicles"]["2"]["failsafe_activations"] == 1
    # a hang waits once for its deadline, never again (1 s + the run itself, ~0.3 s)
    assert wall_s < 30.0


@pytest.mark.parametrize("transport", ["inprocess", "direct"])
@pytest.mark.parametrize("mode", ["write_neighbours", "nan_after_check", "ctx_params"])
def test_what_a_plugin_changes_is_its_own(tmp_path, hostile_on_path, mode, transport):
    """Agent 2 writes into its neighbours' vectors, samples and mapping; returns numbers
    that turn NaN once read; agent 1's factory rewrites ctx.params (gain 1e6, a step that
    raises SystemExit), ctx.model.A and ctx.options: every aircraft flies bit-identically
    to the honest run, with no fault (0 tolerance: nothing of it may leak)."""
    honest = run_scenario(load_scenario(_scenario(tmp_path, "ok", transport)))
    r = run_scenario(load_scenario(_scenario(tmp_path, mode, transport)))
    assert np.ptp(honest.height_m) > 1.0  # the kick moves the formation: a leak would show
    np.testing.assert_array_equal(r.height_m, honest.height_m)
    np.testing.assert_array_equal(r.controls, honest.controls)
    assert r.summary["formation"]["controller_faults"]["total"] == 0


# -- design time: one line, exit 2 ------------------------------------------------------

@pytest.mark.parametrize(("mode", "message"), [
    ("factory_system_exit", "the factory raised for agent 2: SystemExit: 3"),
    ("factory_keyboard_interrupt", "the factory raised for agent 2: KeyboardInterrupt"),
    ("factory_base_exception", "the factory raised for agent 2: HostileError"),
    ("neighbours_none", "neighbours must be a tuple of agent ids, got NoneType None"),
    ("tracked_none", "tracked must be a set of 'height' and 'airspeed', got NoneType None"),
    ("agent_id_array", "agent_id must be an integer, got ndarray array([2, 2])"),
])
def test_a_misbehaving_factory_is_one_line_and_exit_2(tmp_path, hostile_on_path, capsys, mode,
                                                      message):
    code, err = _cli(_scenario(tmp_path, mode), tmp_path / "out", capsys)
    assert code == EXIT_BAD_INPUT and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert "controller 'hostile_plugin:factory'" in err
    assert not (tmp_path / "out").exists()  # nothing ran


@pytest.mark.slow
@pytest.mark.parametrize(("mode", "kind"), [
    ("huge_shared", CONTROLLER_FAULT),  # the OverflowError traceback
    ("step_system_exit", CONTROLLER_BASE_EXCEPTION),  # was exit 0, no results
    ("step_keyboard_interrupt", CONTROLLER_BASE_EXCEPTION),  # was read as the user's Ctrl-C
    ("step_base_exception", CONTROLLER_BASE_EXCEPTION),  # was a traceback
    ("bad_str", CONTROLLER_FAULT),
])
def test_a_faulting_run_completes_with_results_and_exit_4(tmp_path, hostile_on_path, capsys,
                                                          mode, kind):
    """The command end to end: results written, the fault counted by kind in summary.json
    and run.log, exit 4 (EXIT_FAULTS), one warning, no traceback."""
    out = tmp_path / "out"
    code, err = _cli(_scenario(tmp_path, mode), out, capsys)
    assert code == EXIT_FAULTS and "Traceback" not in err, err
    assert _summary_faults(out)["by_kind"] == {kind: BAD_TICKS}
    assert f"{kind} agent 2: {BAD_TICKS} occurrences" in (out / "run.log").read_text()
    assert (out / "timeseries.csv").is_file() and (out / "manifest.json").is_file()
    assert "warning: hostile on linear: controller fault, agent 2 at t = 0.500 s" in err


# -- subprocesses: hangs, spins, imports, the user's Ctrl-C ------------------------------

def _run_cli(path: Path, out: Path, deadline_s: float, import_mode: str = "",
             ) -> tuple[int, str, float]:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(HOSTILE), *filter(None, [os.environ.get("PYTHONPATH")])]),
        XRAE_HOSTILE_IMPORT=import_mode)
    start = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "xrae_jsbsim.cli", "run", str(path), "--out",
                           str(out), "--quiet"], capture_output=True, text=True, env=env,
                          timeout=deadline_s + SUBPROCESS_SLACK_S, check=False)
    return done.returncode, done.stderr, time.monotonic() - start


@pytest.mark.slow
def test_a_step_that_spins_forever_completes_with_results(tmp_path):
    """A busy loop holds the GIL in 5 ms slices: the run goes on, slower, and completes
    (a subprocess: the spinning thread stays until its process ends). A step that
    sleeps forever: test_a_misbehaving_step_is_a_fault_of_its_kind[step_hang]."""
    out = tmp_path / "out"
    code, err, _ = _run_cli(_scenario(tmp_path, "step_spin"), out, STEP_TIMEOUT_S)
    assert code == EXIT_FAULTS and "Traceback" not in err, err
    faults = _summary_faults(out)
    assert faults["by_kind"] == {CONTROLLER_TIMEOUT: 1, CONTROLLER_HUNG: BAD_TICKS - 1}
    assert faults["by_agent"] == {"2": BAD_TICKS}
    assert "step did not return within controller.step_timeout_s = 1 s" in err


@pytest.mark.parametrize(("import_mode", "message"), [
    ("system_exit", "importing 'hostile_plugin' raised SystemExit: 0"),
    ("keyboard_interrupt", "importing 'hostile_plugin' raised KeyboardInterrupt"),
])
def test_an_import_that_exits_is_one_line_and_exit_2(tmp_path, hostile_on_path, monkeypatch,
                                                     capsys, import_mode, message):
    monkeypatch.setenv("XRAE_HOSTILE_IMPORT", import_mode)
    monkeypatch.delitem(sys.modules, "hostile_plugin", raising=False)
    code, err = _cli(_scenario(tmp_path, "ok"), tmp_path / "out", capsys)
    assert code == EXIT_BAD_INPUT and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert "hostile_plugin" not in sys.modules  # a failed import leaves nothing behind


@pytest.mark.slow
@pytest.mark.parametrize(("import_mode", "mode", "message"), [
    ("hang", "ok", "importing 'hostile_plugin' did not return within 2 s"),
    ("", "factory_hang", "the factory for agent 2 did not return within 2 s"),
])
def test_an_import_or_factory_that_hangs_is_one_line_and_exit_2(tmp_path, import_mode, mode,
                                                                message):
    code, err, _ = _run_cli(_scenario(tmp_path, mode, hang_import=import_mode == "hang"),
                            tmp_path / "out", DESIGN_TIMEOUT_S, import_mode)
    assert code == EXIT_BAD_INPUT and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_the_users_ctrl_c_is_still_exit_130(tmp_path):
    """SIGINT to the run while the plug-in's steps run in their workers: the user's signal
    reaches the main thread (waiting on a lock a signal interrupts), exit 130."""
    marker = tmp_path / "flying"
    path = _scenario(tmp_path, "sigint_wait", extra=f'marker = "{marker}"\nfrom_s = 0.0')
    path.write_text(path.read_text().replace("duration_s = 1.5", "duration_s = 600.0"))
    env = dict(os.environ, PYTHONPATH=str(HOSTILE))
    proc = subprocess.Popen([sys.executable, "-m", "xrae_jsbsim.cli", "run", str(path),
                             "--out", str(tmp_path / "out"), "--quiet", "--allow-large-runs"],
                            stderr=subprocess.PIPE, text=True, env=env)
    try:
        for _ in range(1200):  # up to 120 s for start-up and design, in 0.1 s steps
            if marker.exists() or proc.poll() is not None:
                break
            time.sleep(0.1)
        assert marker.exists(), "the run never reached the plug-in's steps"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        if proc.stderr is not None:  # a timed-out communicate leaves the pipe open
            proc.stderr.close()
    assert proc.returncode == EXIT_INTERRUPTED, err


# -- the interface's checks, directly ----------------------------------------------------

def test_plain_output_refuses_beyond_float32_and_freezes_what_it_checked():
    limits = aircraft_law_limits()
    f32_max = float(np.finfo(np.float32).max)
    cmd = ControlCommand(0.0, 0.5, 0.0, 0.0)
    # the largest float32 passes, the next float64 above it does not (exact bounds)
    _, ok, _ = check_output(ControlOutput(cmd, np.array([f32_max, -f32_max])), 2, limits)
    assert ok.tolist() == [f32_max, -f32_max] and not ok.flags.writeable
    with pytest.raises(ControllerFaultError, match="beyond float32's range"):
        check_output(ControlOutput(cmd, np.array([np.nextafter(f32_max, np.inf)])), 1, limits)
    e = np.array(0.01)  # a 0-d array the plug-in keeps and changes afterwards
    kept = ControlCommand(e, 0.5, 0.0, 0.0)  # type: ignore[arg-type]
    plain = plain_output(ControlOutput(kept, np.array([1.0])), 1)
    e[...] = np.nan
    assert type(plain.command.elevator_rad) is float and plain.command.elevator_rad == 0.01


def test_a_closed_loop_that_never_returns_is_waited_for_once():
    """closed_loop is asked once per link state: a hung one costs one deadline, then none."""
    import threading

    from controllers.interface import ControllerHungError, ControllerTimeoutError
    from xrae_jsbsim.sim.plugin_guard import GuardedControl

    class Hangs:
        agent_id, neighbours, shared_size, tracked = 1, (2,), 1, frozenset()

        def step(self, tick):  # pragma: no cover - never flown here
            raise AssertionError

        def closed_loop(self, lost_links):
            threading.Event().wait()

    guard = GuardedControl(Hangs(), "hangs:factory", 1.0, 0.2)
    start = time.monotonic()
    with pytest.raises(ControllerTimeoutError, match=r"closed_loop did not return within 0\.2 s"):
        guard.closed_loop(())
    first_s = time.monotonic() - start
    with pytest.raises(ControllerHungError, match="closed_loop did not return"):
        guard.closed_loop(((1, 2),))
    # the deadline, plus a thread's start on a loaded machine (1 s of slack); then at once
    assert 0.2 <= first_s < 1.2 and time.monotonic() - start - first_s < 0.1


def test_the_default_deadlines_are_the_scenarios():
    from xrae_jsbsim.sim.laws import DESIGN_TIMEOUT_S as DESIGN_DEFAULT_S
    from xrae_jsbsim.sim.laws import STEP_TIMEOUT_S as STEP_DEFAULT_S
    from xrae_jsbsim.sim.scenario.spec import ControllerSpec

    spec = ControllerSpec()
    assert (spec.step_timeout_s, spec.design_timeout_s) == (STEP_DEFAULT_S, DESIGN_DEFAULT_S)


def test_every_fault_kind_is_a_controller_fault_kind():
    from controllers import interface as itf

    kinds = {c.kind for c in (itf.ControllerFaultError, itf.ControllerTimeoutError,
                              itf.ControllerHungError, itf.ControllerEscapeError)}
    assert kinds == set(CONTROLLER_FAULT_KINDS)
