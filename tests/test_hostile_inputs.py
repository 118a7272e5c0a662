"""Hostile inputs: every case exit 2, one line naming the file and key, refused before any work.

The corpus: the scenario-file cases below (a valid one-second linear
scenario with one thing wrong, written as TOML), the raw files of
tests/hostile/ (garbage bytes, other encodings, NUL bytes), ``--set``
values against the valid scenario, and whole command lines. Each case runs
in-process through :func:`xrae_jsbsim.cli.main` from a working folder deep
inside ``tmp_path`` without ``--out`` (so a name that is a path would write
outside ``results/``), with the simulation and the design replaced by a
function that fails the test: a case must be refused before any work
starts. Afterwards nothing may have been written anywhere under
``tmp_path``. (As separate processes each case costs mostly the CLI's
import; that was measured by hand, there is no benchmark of it.)
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

import xrae_jsbsim.commands.design as design_cmd
import xrae_jsbsim.commands.run as run_cmd
from xrae_jsbsim.cli import main
from xrae_jsbsim.sim.scenario import MAX_EVENTS, load_scenario

HOSTILE = Path(__file__).resolve().parent / "hostile"
BASE: dict[str, Any] = {"name": "h", "duration_s": 1.0, "plants": ["linear"]}
DELETE = object()


def toml_value(v: Any) -> str:
    """A value as TOML (inline tables; enough for the corpus)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else
                                            "-inf" if v == -math.inf else repr(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def toml_text(patch: dict[str, Any]) -> str:
    data = {**BASE, **patch}
    return "".join(f"{json.dumps(k)} = {toml_value(v)}\n" for k, v in data.items()
                   if v is not DELETE)


def _imp(**kw: Any) -> dict[str, Any]:
    return {"disturbances": {"impulses": [{"agent": 1, "time_s": 0.5, "delta_w_mps": 1.0, **kw}]}}


def _gust(**kw: Any) -> dict[str, Any]:
    g = {"agent": 1, "start_s": 0.1, "duration_s": 0.5, "amplitude_ned_mps": [0.0, 0.0, 1.0]}
    return {"disturbances": {"gusts": [{**g, **kw}]}}


def _ref(**kw: Any) -> dict[str, Any]:
    return {"references": [{"agent": 1, "time_s": 0.5, **kw}]}


def _cut(**kw: Any) -> dict[str, Any]:
    return {"comms": {"cuts": [{"link": [1, 2], "at_s": 0.5, **kw}]}}


def _ctl(**kw: Any) -> dict[str, Any]:
    return {"controller": kw}


def _tr(**kw: Any) -> dict[str, Any]:
    return {"transport": kw}


def _deep(levels: int) -> str:
    return "x = " + "[" * levels + "]" * levels + "\n"


# (id, TOML patch of BASE or raw text, key path the one line must name (None: the whole file))
FILE_CASES: list[tuple[str, dict[str, Any] | str, str | None]] = [
    # names: never a path, never empty, plain characters
    ("name-nul", {"name": "a\x00b"}, "name"),
    ("name-parent-path", {"name": "../../../../elsewhere"}, "name"),
    ("name-absolute", {"name": "/tmp/elsewhere"}, "name"),
    ("name-empty", {"name": ""}, "name"),
    ("name-dot", {"name": "."}, "name"),
    ("name-dotdot", {"name": ".."}, "name"),
    ("name-hidden", {"name": ".hidden"}, "name"),
    ("name-space", {"name": "my run"}, "name"),
    ("name-newline", {"name": "a\nb"}, "name"),
    ("name-backslash", {"name": "a\\b"}, "name"),
    ("name-slash", {"name": "a/b"}, "name"),
    ("name-too-long", {"name": "a" * 65}, "name"),
    ("name-unicode", {"name": "caf\u00e9"}, "name"),
    ("name-integer", {"name": 3}, "name"),
    ("name-array", {"name": ["a"]}, "name"),
    ("variant-name-path", {"variants": {"../x": {"controller.kind": "lqr"}}}, "variants"),
    ("variant-name-empty", {"variants": {"": {"controller.kind": "lqr"}}}, "variants"),
    ("variant-field-path", {"variant": "../x"}, "variant"),
    ("aircraft-name-path", {"aircraft": {"name": "../../etc"}}, "aircraft.name"),
    ("aircraft-name-nul", {"aircraft": {"name": "x\x00"}}, "aircraft.name"),
    ("aircraft-missing", {"aircraft": {"name": "c172"}}, "aircraft.name"),
    # durations and rates
    ("duration-1e9", {"duration_s": 1e9}, "duration_s"),
    ("duration-1e300", {"duration_s": 1e300}, "duration_s"),
    ("duration-inf", {"duration_s": math.inf}, "duration_s"),
    ("duration-nan", {"duration_s": math.nan}, "duration_s"),
    ("duration-negative", {"duration_s": -1.0}, "duration_s"),
    ("duration-zero", {"duration_s": 0}, "duration_s"),
    ("duration-string", {"duration_s": "10"}, "duration_s"),
    ("duration-bool", {"duration_s": True}, "duration_s"),
    ("duration-huge-int", {"duration_s": 10**30}, "duration_s"),
    ("duration-missing", {"duration_s": DELETE}, "duration_s"),
    ("physics-4e7-float", {"physics_hz": 4e7}, "physics_hz"),
    ("physics-4e7-int", {"physics_hz": 40_000_000}, "physics_hz"),
    ("physics-zero", {"physics_hz": 0}, "physics_hz"),
    ("physics-negative", {"physics_hz": -120}, "physics_hz"),
    ("physics-not-multiple", {"physics_hz": 100}, "physics_hz"),
    ("control-5000", {"physics_hz": 10000, "control_hz": 5000}, "control_hz"),
    ("control-zero", {"control_hz": 0}, "control_hz"),
    ("record-not-divisor", {"record_hz": 7}, "record_hz"),
    ("record-huge", {"record_hz": 100_000}, "record_hz"),
    ("realtime-1e-9", _tr(realtime_factor=1e-9), "transport.realtime_factor"),
    ("realtime-1e9", _tr(realtime_factor=1e9), "transport.realtime_factor"),
    ("realtime-negative", _tr(realtime_factor=-1.0), "transport.realtime_factor"),
    ("realtime-string", _tr(realtime_factor="fast"), "transport.realtime_factor"),
    ("realtime-paced-days", {"duration_s": 2000.0, **_tr(realtime_factor=0.01)},
     "transport.realtime_factor"),
    # the work estimated up front
    ("work-agent-steps", {"duration_s": 1e5, "physics_hz": 10000}, "duration_s"),
    ("work-1e6-s", {"duration_s": 1e6}, "duration_s"),
    ("work-samples", {"duration_s": 20000.0, "physics_hz": 40}, "duration_s"),
    ("work-2000-agents-direct", {"formation": {"graph": "ring:2000"}, **_tr(kind="direct")},
     "formation.graph"),
    ("allow-large-not-bool", {"allow_large_runs": "yes"}, "allow_large_runs"),
    # formations
    ("ring-256-inprocess", {"formation": {"graph": "ring:256"}}, "transport.kind"),
    ("ring-256-udp", {"formation": {"graph": "ring:256"}, **_tr(kind="udp")}, "transport.kind"),
    ("ring-255-gcs-id", {"formation": {"graph": "ring:255"}}, "transport.kind"),
    ("grid-16x16-mavlink", {"formation": {"graph": "grid:16x16"}}, "transport.kind"),
    ("complete-5000", {"formation": {"graph": "complete:5000"}}, "formation.graph"),
    ("ring-20000", {"formation": {"graph": "ring:20000"}, **_tr(kind="direct")},
     "formation.graph"),
    ("grid-1000x1000", {"formation": {"graph": "grid:1000x1000"}}, "formation.graph"),
    ("ring-14-digits", {"formation": {"graph": "ring:99999999999999"}}, "formation.graph"),
    ("ring-underscores", {"formation": {"graph": "ring:1_000_000_000"}}, "formation.graph"),
    ("grid-plus-signs", {"formation": {"graph": "grid:+100000x+100000"}}, "formation.graph"),
    ("ring-5000-digits", {"formation": {"graph": "ring:" + "9" * 5000}}, "formation.graph"),
    ("rgg-20000", {"formation": {"graph": "rgg:20000:0.1:1"}}, "formation.graph"),
    ("graph-garbage", {"formation": {"graph": "\x01\x02"}}, "formation.graph"),
    ("graph-not-string", {"formation": {"graph": 4}}, "formation.graph"),
    ("agents-100000", {"formation": {"agents": 100_000}}, "formation.agents"),
    ("agents-mismatch", {"formation": {"agents": 5}}, "formation.agents"),
    ("edge-id-1e9", {"formation": {"edges": [[1, 10**9]]}}, "formation.edges[0]"),
    ("edge-self-loop", {"formation": {"edges": [[1, 1]]}}, "formation.edges[0]"),
    ("edge-zero", {"formation": {"edges": [[0, 1]]}}, "formation.edges[0]"),
    ("edge-three-ids", {"formation": {"edges": [[1, 2, 3]]}}, "formation.edges[0]"),
    ("edges-string", {"formation": {"edges": "1-2"}}, "formation.edges"),
    ("edges-disconnected", {"formation": {"edges": [[1, 2], [3, 4]]}}, "formation.edges"),
    ("spacing-negative", {"formation": {"spacing_m": -1.0}}, "formation.spacing_m"),
    ("offset-1e9", {"formation": {"offsets": [{"agent": 1, "north_m": 1e9}]}},
     "formation.offsets[0].north_m"),
    ("offset-agent-9", {"formation": {"offsets": [{"agent": 9}]}},
     "formation.offsets[0].agent"),
    ("formation-not-table", {"formation": "paper"}, "formation"),
    # references against the vehicles' ranges
    ("height-step-5000", _ref(height_step_m=5000.0), "references[0].height_step_m"),
    ("height-step-below-floor", _ref(height_step_m=-295.0), "references[0].height_step_m"),
    ("height-step-nan", _ref(height_step_m=math.nan), "references[0].height_step_m"),
    ("height-step-string", _ref(height_step_m="high"), "references[0].height_step_m"),
    ("airspeed-step-20", _ref(airspeed_step_mps=20.0), "references[0].airspeed_step_mps"),
    ("airspeed-step-minus-15", _ref(airspeed_step_mps=-15.0),
     "references[0].airspeed_step_mps"),
    ("reference-after-end", _ref(time_s=2.0, height_step_m=1.0), "references[0].time_s"),
    ("reference-agent-0", {"references": [{"agent": 0, "time_s": 0.5}]}, "references[0].agent"),
    ("reference-untracked", {**_ref(airspeed_step_mps=1.0),
                             **_ctl(tracked_outputs=["height"])},
     "references[0].airspeed_step_mps"),
    # disturbances
    ("impulse-500", _imp(delta_w_mps=500.0), "disturbances.impulses[0].delta_w_mps"),
    ("impulse-minus-1e9", _imp(delta_w_mps=-1e9), "disturbances.impulses[0].delta_w_mps"),
    ("impulse-agent-0", _imp(agent=0), "disturbances.impulses[0].agent"),
    ("impulse-agent-5", _imp(agent=5), "disturbances.impulses[0].agent"),
    ("impulse-agent-negative", _imp(agent=-1), "disturbances.impulses[0].agent"),
    ("impulse-time-1e9", _imp(time_s=1e9), "disturbances.impulses[0].time_s"),
    ("impulse-after-end", _imp(time_s=2.0), "disturbances.impulses[0].time_s"),
    ("impulse-extra-key", _imp(size=1), "disturbances.impulses[0].size"),
    ("impulses-not-array", {"disturbances": {"impulses": 3}}, "disturbances.impulses"),
    ("impulse-missing-agent", {"disturbances": {"impulses": [{"time_s": 0.5,
                                                              "delta_w_mps": 1.0}]}},
     "disturbances.impulses[0].agent"),
    ("impulses-too-many", {"disturbances": {"impulses": [
        {"agent": 1, "time_s": 0.5, "delta_w_mps": 0.1}] * (MAX_EVENTS + 1)}},
     "disturbances.impulses"),
    ("gust-1e6", _gust(amplitude_ned_mps=[0.0, 0.0, 1e6]),
     "disturbances.gusts[0].amplitude_ned_mps[2]"),
    ("gust-two-components", _gust(amplitude_ned_mps=[0.0, 1.0]),
     "disturbances.gusts[0].amplitude_ned_mps"),
    ("gust-zero-length", _gust(duration_s=0.0), "disturbances.gusts[0].duration_s"),
    ("gust-after-end", _gust(start_s=5.0), "disturbances.gusts[0].start_s"),
    ("turbulence-1e6", {"disturbances": {"turbulence": {"sigma_mps": 1e6}}},
     "disturbances.turbulence.sigma_mps"),
    ("turbulence-seed-negative", {"disturbances": {"turbulence": {"seed": -1}}},
     "disturbances.turbulence.seed"),
    ("seed-2-64", {"seed": 2**64}, "seed"),
    ("seed-float", {"seed": 1.5}, "seed"),
    # communication faults
    ("cut-not-a-link", _cut(link=[1, 4]), "comms.cuts[0].link"),
    ("cut-restore-before", _cut(restore_s=0.2), "comms.cuts[0].restore_s"),
    ("cut-direction", _cut(direction="sideways"), "comms.cuts[0].direction"),
    ("cut-after-end", _cut(at_s=3.0), "comms.cuts[0].at_s"),
    ("loss-2", {"comms": {"impairments": [{"loss_probability": 2.0}]}},
     "comms.impairments[0].loss_probability"),
    ("latency-1e9", {"comms": {"impairments": [{"latency_s": 1e9}]}},
     "comms.impairments[0].latency_s"),
    ("jitter-negative", {"comms": {"impairments": [{"jitter_s": -1.0}]}},
     "comms.impairments[0].jitter_s"),
    ("comms-seed-huge", {"comms": {"seed": 10**40}}, "comms.seed"),
    # controller
    ("controller-pid", _ctl(kind="pid"), "controller.kind"),
    ("controller-a-small", _ctl(a=1.0), "controller.a"),
    ("controller-R-zero", _ctl(R=[0.0, 10.0]), "controller.R"),
    ("controller-R-short", _ctl(R=[1.0]), "controller.R"),
    ("controller-Q-half", _ctl(Q_ii=[1.0, 1.0, 1.0, 1.0]), "controller.Q_ii"),
    ("controller-track-pitch", _ctl(tracked_outputs=["pitch"]),
     "controller.tracked_outputs[0]"),
    ("controller-track-none", _ctl(tracked_outputs=[]), "controller.tracked_outputs"),
    ("controller-hold", _ctl(neighbour_policy="hold_then_drop", hold_s=0.1),
     "controller.hold_s"),
    ("controller-gamma-zero", _ctl(gamma=0.0), "controller.gamma"),
    ("controller-not-table", {"controller": [1, 2]}, "controller"),
    # plants and aircraft
    ("plants-empty", {"plants": []}, "plants"),
    ("plants-typo", {"plants": ["nativ"]}, "plants[0]"),
    ("plants-twice", {"plants": ["linear", "linear"]}, "plants[1]"),
    ("plants-string", {"plants": "linear"}, "plants"),
    ("airspeed-zero", {"aircraft": {"airspeed_mps": 0.0}}, "aircraft.airspeed_mps"),
    ("airspeed-1e4", {"aircraft": {"airspeed_mps": 1e4}}, "aircraft.airspeed_mps"),
    ("height-negative", {"aircraft": {"height_m": -5.0}}, "aircraft.height_m"),
    ("height-1e7", {"aircraft": {"height_m": 1e7}}, "aircraft.height_m"),
    # transport
    ("transport-tcp", _tr(kind="tcp"), "transport.kind"),
    ("gcs-port-70000", _tr(gcs_port=70000), "transport.gcs_port"),
    ("gcs-port-zero", _tr(gcs_port=0), "transport.gcs_port"),
    # unknown keys and wrong shapes
    ("unknown-top-key", {"duraton_s": 3}, "duraton_s"),
    ("unknown-nested-key", _ctl(kindd="lqr"), "controller.kindd"),
    ("unknown-section", {"foo": {"bar": 1}}, "foo"),
    ("key-with-newline", {"a\nb": 1}, "'a\\nb'"),
    ("key-with-nul", {"a\x00b": 1}, "'a\\x00b'"),
    ("description-number", {"description": 5}, "description"),
    ("variants-not-table", {"variants": 3}, "variants"),
    ("variant-body-not-table", {"variants": {"v": 3}}, "variants.v"),
    ("variant-unknown-key", {"variants": {"v": {"controller.kinds": "lqr"}}},
     "variants.v -> controller.kinds"),
    ("variant-height-5000", {**_ref(height_step_m=1.0),
                             "variants": {"v": {"references.0.height_step_m": 5000.0}}},
     "variants.v -> references[0].height_step_m"),
    ("variant-deep-path", {"variants": {"v": {".".join(["a"] * 40): 1}}}, "variants.v"),
    # raw text: nesting and syntax
    ("deep-tables-3000", toml_text({}) + "[" + ".".join(["a"] * 3000) + "]\nx = 1\n", "a.a.a"),
    ("deep-arrays-3000", toml_text({}) + _deep(3000), None),
    ("deep-inline-3000", toml_text({}) + "x = " + "{a = " * 3000 + "1" + "}" * 3000 + "\n",
     None),
    ("deep-arrays-17", toml_text({}) + _deep(17), "x[0]"),
    ("deep-mixed-20", toml_text({}) + "x = " + "[{a = " * 10 + "1" + "}]" * 10 + "\n", "x[0]"),
    ("toml-double-equals", "duration_s = = 1\n", None),
    ("toml-duplicate-key", toml_text({}) + 'name = "again"\n', None),
    ("toml-unterminated", 'name = "x\n', None),
    ("toml-bare-words", "this is not toml\n", None),
    ("toml-control-char", 'name = "a\x07b"\n', None),
    ("file-too-large", toml_text({}) + "# " + "x" * (1 << 20) + "\n", None),
]

#: Raw files of tests/hostile/ and the key path their line names (None: the whole file).
RAW_FILES: list[tuple[str, str | None]] = [
    ("garbage_bytes.toml", None), ("latin1.toml", None), ("utf16.toml", None),
    ("nul_byte.toml", None), ("empty.toml", "duration_s"), ("bad name.toml", "name"),
    ("elf_header.toml", None), ("crlf_garbage.toml", None),
]

#: ``--set`` values against the valid BASE file, and the key path of the line.
SET_CASES: list[tuple[str, str]] = [
    ("duration_s=1e9", "duration_s"),
    ("duration_s=1e300", "duration_s"),
    ("duration_s=nan", "duration_s"),
    ("duration_s=1e400", "duration_s"),
    ("physics_hz=40000000", "physics_hz"),
    ("physics_hz=4e7", "physics_hz"),
    ('name="../../../../elsewhere"', "name"),
    ('name=""', "name"),
    ('name="a\\u0000b"', "name"),
    ("name=a/b", "name"),
    ("formation.graph=ring:256", "transport.kind"),
    ("formation.graph=complete:5000", "formation.graph"),
    ("references=[{agent=1, time_s=0.5, height_step_m=5000.0}]",
     "references[0].height_step_m"),
    ("transport.realtime_factor=1e-9", "transport.realtime_factor"),
    ("controller.kind=[1, 2]", "controller.kind"),
    ("plants=native", "plants"),
    ("seed=-1", "seed"),
    ("unknown=1", "unknown"),
    ("x=" + "[" * 3000, "x"),
    ("x=" + "[" * 3000 + "]" * 3000, "x"),
    (".".join(["a"] * 20) + "=1", "a.a.a"),
    ("noequals", ""),
    ("=3", ""),
    ("a..b=1", "a..b"),
    ("duration_s.x=1", "duration_s.x"),
    ("references.5.time_s=1", "references"),
    ("disturbances.impulses.5.time_s=1", "disturbances.impulses"),
]

#: Whole command lines ({base} is the valid file, {dir} a folder that is not a run's).
COMMAND_CASES: list[tuple[str, list[str], str]] = [
    ("run-missing-file", ["run", "{tmp}/absent.toml"], "no such scenario file"),
    ("run-folder-as-file", ["run", "{tmp}"], "cannot read the file"),
    ("run-plant-bogus", ["run", "{base}", "--plant", "bogus"], "--plant"),
    ("run-realtime-1e-9", ["run", "{base}", "--realtime", "1e-9"], "--realtime"),
    ("run-realtime-nan", ["run", "{base}", "--realtime", "nan"], "--realtime"),
    ("run-realtime-1e9", ["run", "{base}", "--realtime", "1e9"], "--realtime"),
    ("run-realtime-negative", ["run", "{base}", "--realtime=-1"], "--realtime"),
    ("run-gcs-port-70000", ["run", "{base}", "--gcs-port", "70000"], "transport.gcs_port"),
    ("run-gcs-port-text", ["run", "{base}", "--gcs-port", "abc"], "--gcs-port"),
    ("run-transport-tcp", ["run", "{base}", "--transport", "tcp"], "--transport"),
    ("run-out-not-a-run", ["run", "{base}", "--out", "{dir}"], "choose another --out"),
    ("run-out-is-a-file", ["run", "{base}", "--out", "{base}"], "not a folder"),
    ("design-complete-5000", ["design", "--graph", "complete:5000"], "complete:5000"),
    ("design-ring-256", ["design", "--graph", "ring:256"], "--allow-large-runs"),
    ("design-grid-1000x1000", ["design", "--graph", "grid:1000x1000"], "grid:1000x1000"),
    ("design-rgg-5000", ["design", "--graph", "rgg:5000:0.5:1"], "rgg:5000"),
    ("design-a-1e300", ["design", "--a", "1e300"], "--a"),
    ("design-b-nan", ["design", "--b", "nan"], "--b"),
    ("trim-airspeed-1e300", ["trim", "--airspeed", "1e300"], "--airspeed"),
    ("trim-airspeed-negative", ["trim", "--airspeed=-5"], "--airspeed"),
    ("linearize-altitude-1e9", ["linearize", "--altitude", "1e9"], "--altitude"),
    ("crosscheck-physics-4e7", ["crosscheck", "--physics-hz", "4e7"], "--physics-hz"),
    ("crosscheck-duration-1e9", ["crosscheck", "--duration", "1e9"], "--duration"),
    ("paper-jobs-zero", ["paper", "--jobs", "0"], "--jobs"),
    ("paper-plants-bogus", ["paper", "--plants", "bogus"], "--plants"),
    ("campaign-workers-huge", ["campaign", "{base}", "--workers", "100000"], "--workers"),
    ("campaign-missing-file", ["campaign", "{tmp}/absent.toml"], "absent.toml"),
    ("no-command", [], "COMMAND"),
    ("unknown-command", ["fly"], "fly"),
    ("unknown-option", ["run", "{base}", "--fast"], "--fast"),
]


def _fail_if_called(*args: Any, **kwargs: Any) -> Any:
    raise AssertionError("a hostile input reached the simulation or the design")


@pytest.fixture
def arena(tmp_path, monkeypatch):
    """A working folder four levels deep in tmp_path; simulation and design forbidden."""
    work = tmp_path / "a" / "b" / "c" / "d" / "work"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    monkeypatch.setattr(run_cmd, "run_scenario", _fail_if_called)
    monkeypatch.setattr(design_cmd, "design_report", _fail_if_called)
    base = tmp_path / "base.toml"
    base.write_text(toml_text({}))
    folder = tmp_path / "not_a_run"
    folder.mkdir()
    (folder / "notes.txt").write_text("mine\n")
    return tmp_path


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else b"<dir>")
            for p in sorted(root.rglob("*"))}


def _refused(root: Path, argv: list[str], capsys) -> str:
    """Run ``argv``; check exit 2, one line, nothing written; return the line."""
    before = _tree(root)
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2, captured.err
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err and captured.out == ""
    assert _tree(root) == before  # nothing written anywhere, inside or outside results/
    return lines[0]


def test_base_of_the_corpus_is_valid(tmp_path):
    path = tmp_path / "base.toml"
    path.write_text(toml_text({}))
    s = load_scenario(path)
    assert (s.name, s.duration_s, s.plants, s.n_agents) == ("h", 1.0, ("linear",), 4)


def test_corpus_is_large():
    n = len(FILE_CASES) + len(RAW_FILES) + len(SET_CASES) + len(COMMAND_CASES)
    assert n >= 200
    ids = [c[0] for c in FILE_CASES] + [c[0] for c in COMMAND_CASES]
    assert len(ids) == len(set(ids))


@pytest.mark.parametrize(("content", "key"), [c[1:] for c in FILE_CASES],
                         ids=[c[0] for c in FILE_CASES])
def test_hostile_scenario_file(arena, capsys, content, key):
    path = arena / "hostile.toml"
    path.write_text(content if isinstance(content, str) else toml_text(content))
    line = _refused(arena, ["run", str(path), "--quiet"], capsys)
    assert line.startswith(f"{path}: " if key is None else f"{path}: {key}"), line


@pytest.mark.parametrize(("name", "key"), RAW_FILES, ids=[c[0] for c in RAW_FILES])
def test_hostile_raw_file(arena, capsys, name, key):
    path = arena / name
    path.write_bytes((HOSTILE / name).read_bytes())
    line = _refused(arena, ["run", str(path), "--quiet"], capsys)
    assert line.startswith(f"{path}: " if key is None else f"{path}: {key}"), line


@pytest.mark.parametrize(("value", "key"), SET_CASES, ids=[c[0][:40] for c in SET_CASES])
def test_hostile_set_value(arena, capsys, value, key):
    base = arena / "base.toml"
    line = _refused(arena, ["run", str(base), "--quiet", "--set", value], capsys)
    source = line.startswith(f"{base}: ") or line.startswith("--set ")
    assert source and key in line, line


@pytest.mark.parametrize(("argv", "fragment"), [c[1:] for c in COMMAND_CASES],
                         ids=[c[0] for c in COMMAND_CASES])
def test_hostile_command_line(arena, capsys, argv, fragment):
    subst = {"{base}": str(arena / "base.toml"), "{dir}": str(arena / "not_a_run"),
             "{tmp}": str(arena)}
    args = list(argv)
    for k, v in subst.items():
        args = [a.replace(k, v) for a in args]
    line = _refused(arena, args, capsys)
    assert fragment in line, line
