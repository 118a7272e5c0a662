"""The layer contracts of pyproject.toml ([tool.importlinter]) hold on this tree.

The layers, top to bottom (docs/architecture.md): cli > commands > campaigns >
sim > analysis | mavlink (independent of each other) > plants > the ground
floor (errors, faults, states, frames, atmosphere, turbulence, operating_point,
aircraft_data, sensing); and controllers imports nothing of xrae_jsbsim. The contract
is exhaustive: a new module of xrae_jsbsim fails here until it is given a
layer.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: The layers the issue asks for, in order (each entry one layer).
EXPECTED_LAYERS = [
    "cli",
    "commands",
    "campaigns",
    "sim",
    "analysis | mavlink",
    "plants",
    "errors : faults : states : frames : atmosphere : turbulence : operating_point"
    " : aircraft_data : sensing : vehicle_limits : formation_frame",
]


def _contracts() -> dict[str, dict[str, object]]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    return {contract["id"]: contract for contract in config["contracts"]}


def test_contracts_declare_the_layers_of_the_house() -> None:
    contracts = _contracts()
    layers = contracts["layers"]
    assert layers["layers"] == EXPECTED_LAYERS
    assert layers["exhaustive"] is True
    independent = contracts["controllers-independent"]
    assert independent["source_modules"] == ["controllers"]
    assert independent["forbidden_modules"] == ["xrae_jsbsim"]


def test_import_linter_contracts_are_kept() -> None:
    # lint-imports finds the packages on sys.path: put this checkout first so the
    # tree under test is the one analysed, whatever the editable install points at.
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    program = (
        "import sys; from importlinter.cli import lint_imports; "
        "sys.exit(lint_imports(config_filename='pyproject.toml', no_cache=True, no_logo=True))"
    )
    done = subprocess.run(
        [sys.executable, "-c", program],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    report = done.stdout + done.stderr
    assert done.returncode == 0, report
    # Every contract was checked, none broken (not a vacuous pass on an empty config).
    assert f"Contracts: {len(_contracts())} kept, 0 broken." in report, report


def test_the_evaluation_layer_never_imports_the_runner() -> None:
    # The summary is built once from the record; the runner <-> summary cycle is gone.
    contract = _contracts()["evaluation-reads-the-record"]
    assert contract["source_modules"] == ["xrae_jsbsim.sim.evaluation"]
    assert "xrae_jsbsim.sim.runner" in contract["forbidden_modules"]
