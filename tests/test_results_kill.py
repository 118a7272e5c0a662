"""SIGKILL during a run's writing: the folder is always one whole run, the next run cleans up.

A one-second linear run (three variants, so the old folder has files the new
one does not) is first written whole. Then a new run of the same folder (two
variants, 1.5 s) is started in a forked child that SIGKILLs itself at its k-th
file-system step (:data:`xrae_jsbsim.sim.result_folder.FAULT_STEP`), for
every step of the run, from the hidden folder's creation through each file,
the manifest, the flushes, the swap and the removal of the old run; and a few
more children are killed by the parent at random moments. After each kill
the folder must be the complete old run or the complete new one (every file
the manifest lists, nothing else, every SHA-256 equal), and the next run must
succeed and leave nothing beside the folder.

The figures are replaced by small files written through the same writer
(matplotlib would take seconds per run and is not what is tested), and each
simulation is run once and its result reused (runs are deterministic), so a
kill point costs a fork and two folder writes.
"""

from __future__ import annotations

import hashlib
import json
import os
import random
import signal
import time
from pathlib import Path

import pytest

import xrae_jsbsim.commands.run as run_cmd
from xrae_jsbsim.cli import main
from xrae_jsbsim.sim import result_folder as folder

OLD = """name = "k"
duration_s = 1.0
plants = ["linear"]
[variants.a]
"controller.kind" = "distributed"
[variants.b]
"controller.kind" = "distributed_integral"
[variants.c]
"controller.kind" = "lqr"
"""
NEW = OLD.replace("duration_s = 1.0", "duration_s = 1.5").split("[variants.c]")[0]
#: Kills at random moments, on top of one at every file-system step.
RANDOM_KILLS = 6


def _fake_figures(results, path_for):
    names = []
    for r in results:
        name = f"{r.plant}-{r.scenario.variant or 'run'}.png"
        path_for(name).write_bytes(b"\x89PNG fake " + r.scenario.label.encode() * 64)
        names.append(name)
    return names


def whole_run(out: Path) -> float:
    """The run's duration when ``out`` is one complete run; fails the test otherwise."""
    man = json.loads((out / "manifest.json").read_text())
    assert sorted(os.listdir(out)) == man["files"]
    for name, digest in man["sha256"].items():
        assert hashlib.sha256((out / name).read_bytes()).hexdigest() == digest, name
    summary = json.loads((out / "summary.json").read_text())
    durations = {run["duration_s"] for run in summary["runs"].values()}
    assert len(durations) == 1
    return durations.pop()


_SIMULATED: dict[tuple[str, float, str], object] = {}
_REAL_RUN = run_cmd.run_scenario


def _run_once(scenario, plant, **options):
    key = (scenario.label, scenario.duration_s, plant)
    if key not in _SIMULATED:
        _SIMULATED[key] = _REAL_RUN(scenario, plant, **options)
    return _SIMULATED[key]


@pytest.fixture
def setup(tmp_path, monkeypatch):
    monkeypatch.setattr(run_cmd, "write_figures", _fake_figures)
    monkeypatch.setattr(run_cmd, "run_scenario", _run_once)
    monkeypatch.setattr(folder, "FAULT_STEP", None)
    (tmp_path / "old.toml").write_text(OLD)
    (tmp_path / "new.toml").write_text(NEW)
    results = tmp_path / "results"
    results.mkdir()
    out = results / "k"

    def argv(which: str) -> list[str]:
        return ["run", str(tmp_path / f"{which}.toml"), "--out", str(out), "--quiet"]

    return out, argv


def _child(argv: list[str], fault_step: int | None) -> int:
    """Fork a child that runs ``argv`` (killing itself at ``fault_step``); return its pid."""
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        code = 3
        try:
            folder.FAULT_STEP = fault_step
            folder._steps = 0
            code = main(argv)
        finally:
            os._exit(code)
    return pid


def _check_after_kill(out: Path, argv, next_run: str) -> float:
    """The folder is whole; the next run succeeds and leaves no leftovers. Returns the
    duration of the run the kill left."""
    left = whole_run(out)
    assert left in (1.0, 1.5)
    assert main(argv(next_run)) == 0
    assert whole_run(out) == (1.0 if next_run == "old" else 1.5)
    assert os.listdir(out.parent) == ["k"]
    return left


@pytest.mark.slow
def test_sigkill_at_every_step_of_the_writing_leaves_one_whole_run(setup):
    out, argv = setup
    assert main(argv("old")) == 0
    assert whole_run(out) == 1.0
    # 3 CSVs, 3 telemetry logs, 3 Tacview recordings, 3 figures, summary, run.log, manifest
    assert len(os.listdir(out)) == 15
    # count the steps of a new run over the old one, and where the commit starts
    commit_at = []
    real_commit = folder.commit_folder

    def spy(tmp, dst):
        commit_at.append(folder._steps)
        real_commit(tmp, dst)

    folder._steps = 0
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(folder, "commit_folder", spy)
        assert main(argv("new")) == 0
    steps = folder._steps
    # 2 CSVs, 2 telemetry logs, 2 Tacview recordings, 2 figures, summary, run.log,
    # manifest: no stale file of the old run
    assert whole_run(out) == 1.5 and len(os.listdir(out)) == 11
    assert main(argv("old")) == 0
    # 35 steps: 12 writing the hidden folder (its creation, 8 files with run.log and the
    # 2 telemetry logs, 2 torn CSVs, the manifest), 23 inside the commit (9 flushes, the
    # swap, the parent's flush, removing the old run's 12 files)
    assert steps >= 20 and steps - commit_at[0] >= 8, (steps, commit_at)
    seen = []
    for k in range(1, steps + 1):
        pid = _child(argv("new"), k)
        _, status = os.waitpid(pid, 0)
        assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL, (k, status)
        seen.append(_check_after_kill(out, argv, "old"))
    # early kills leave the old run, late ones (after the swap) the new one
    assert seen[0] == 1.0 and seen[-1] == 1.5
    assert seen == sorted(seen)


@pytest.mark.slow
def test_sigkill_at_random_moments_leaves_one_whole_run(setup):
    out, argv = setup
    assert main(argv("old")) == 0
    t0 = time.perf_counter()
    assert main(argv("new")) == 0
    wall = time.perf_counter() - t0
    assert main(argv("old")) == 0
    rng = random.Random(13)
    for _ in range(RANDOM_KILLS):
        pid = _child(argv("new"), None)
        time.sleep(rng.uniform(0.0, 1.2 * wall))
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        _check_after_kill(out, argv, "old")


@pytest.mark.slow
def test_killed_runs_without_exchange_leave_one_whole_run(setup, monkeypatch):
    """The two-rename fallback: a kill between the renames leaves the old run aside, which
    the next run puts back before anything else."""
    out, argv = setup
    monkeypatch.setattr(folder, "RENAMEAT2", None)
    assert main(argv("old")) == 0
    folder._steps = 0
    assert main(argv("new")) == 0
    steps = folder._steps
    assert main(argv("old")) == 0
    for k in range(steps - 10, steps + 1):
        pid = _child(argv("new"), k)
        os.waitpid(pid, 0)
        if not out.exists():  # killed between the two renames: the old run is aside
            (aside,) = [p for p in out.parent.iterdir() if ".old-" in p.name]
            assert whole_run(aside) == 1.0
            folder.clean_leftovers(out)
        _check_after_kill(out, argv, "old")
