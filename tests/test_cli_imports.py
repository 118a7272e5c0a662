"""The command line answers at once: what --version, --help and a bad file's error import.

Time is noisy on a shared machine, so these tests measure imports, not
seconds: a fresh interpreter runs the command and reports which of the heavy
libraries (pymavlink, scipy, python-control, matplotlib) it loaded. Measured
by hand (best of 5, console script, 2 shared cores): ``--version`` 0.09 s,
``--help`` 0.07 s, a bad scenario's one-line error 0.29-0.31 s; main before
the change: 4.1 s and 5.3 s under the same load (2.3-2.5 s on an idle machine).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from xrae_jsbsim.cli import COMMANDS, build_parser

#: Libraries a command that only parses, answers or refuses must not load (the issue's
#: four, and numba: its compiler, llvmlite, costs more than the four together).
HEAVY = ("pymavlink", "scipy", "control", "matplotlib", "numba")

_PROBE = """
import json, sys
argv = json.loads(sys.argv[1])
code = None
if argv is None:
    import xrae_jsbsim.sim.scenario
else:
    from xrae_jsbsim.cli import main
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
heavy = sorted(m for m in json.loads(sys.argv[2]) if m in sys.modules)
print(json.dumps({"code": code, "heavy": heavy}))
"""


def _probe(argv: list[str] | None, cwd: Path) -> dict[str, object]:
    """Exit code and heavy modules loaded by ``argv`` (None: import the scenario layer)."""
    done = subprocess.run([sys.executable, "-c", _PROBE, json.dumps(argv), json.dumps(HEAVY)],
                          capture_output=True, text=True, timeout=120, cwd=cwd, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_importing_the_scenario_layer_loads_no_heavy_library(tmp_path):
    assert _probe(None, tmp_path) == {"code": None, "heavy": []}


@pytest.mark.parametrize("argv", [["--version"], ["--help"], ["run", "--help"]])
def test_version_and_help_load_no_heavy_library(tmp_path, argv):
    assert _probe(argv, tmp_path) == {"code": 0, "heavy": []}


@pytest.mark.parametrize("text", [
    'name = "bad"\nduration_s = 10.0\nduraton = 3\n',  # an unknown key
    'name = "bad"\nduration_s = 10.0\n[transport]\nkind = "tcp"\n',  # a bad choice
    'name = "bad"\nduration_s = 10.0\nphysics_hz = 100\n',  # a check across keys
    'name = "bad"\nduration_s = 10.0\n[[references]]\nagent = 1\ntime_s = -1.0\n',
])
def test_a_bad_scenarios_error_loads_no_heavy_library(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert _probe(["run", str(path)], tmp_path) == {"code": 2, "heavy": []}


def test_the_listed_summaries_are_the_ones_each_subcommand_registers():
    sub = build_parser()._subparsers._group_actions[0]  # type: ignore[union-attr]
    registered = {a.dest: a.help for a in sub._choices_actions}
    assert registered == COMMANDS


def test_a_parser_of_one_command_lists_the_others_by_their_summary(capsys):
    parser = build_parser(("trim",))
    with pytest.raises(SystemExit):
        parser.parse_args(["--help"])
    out = capsys.readouterr().out
    for name, summary in COMMANDS.items():
        assert name in out and summary.split()[0] in out
