"""ruff and mypy pass on this tree, with the settings of pyproject.toml.

Both are in the ``[test]`` extra (``pip install -e ".[test]"``), so a missing
tool is a failure here, not a skip: a check that silently does not run is the
hole this test closes.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: What ruff checks: the packages, the tests, the benchmarks and the examples.
RUFF_PATHS = ("xrae_jsbsim", "controllers", "tests", "benchmarks", "examples")


def _run(args: list[str], timeout_s: float) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    return subprocess.run(
        [sys.executable, "-m", *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )


def test_ruff_check_is_clean() -> None:
    done = _run(["ruff", "check", *RUFF_PATHS], timeout_s=300)
    assert done.returncode == 0, done.stdout + done.stderr


@pytest.mark.slow
def test_mypy_is_clean() -> None:
    # [tool.mypy] names the packages (xrae_jsbsim, controllers) and the strictness.
    done = _run(["mypy"], timeout_s=900)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Success: no issues found" in done.stdout, done.stdout
