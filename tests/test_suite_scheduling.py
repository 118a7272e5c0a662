"""The suite's own scheduling: ``-n auto --dist loadgroup`` (pyproject.toml addopts).

Tests that share an expensive session fixture (tests/conftest.py) carry an
``xdist_group`` mark so that they run on one worker and the fixture is made
once. pytest-xdist 3.8.0 under pytest 9.2 silently ignored the marks (it
renamed ``item._nodeid``, which pytest 9 no longer reads): every worker then
flies the shared flight again. This test runs a small suite the same way and
checks where its tests ran.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

CONFTEST = '''
import os
import pytest

@pytest.fixture(scope="session")
def made_once():
    with open("made.txt", "a") as f:  # one line each time the fixture is made
        f.write(f"{os.getpid()}\\n")
'''

TEST_A = '''
import time
import pytest

@pytest.mark.xdist_group("shared")
def test_a1(made_once):
    pass

@pytest.mark.xdist_group("shared")
def test_a2(made_once):
    pass

def test_a3():
    time.sleep(0.3)

def test_a4():
    time.sleep(0.3)
'''

TEST_B = '''
import time
import pytest

@pytest.mark.xdist_group("shared")
def test_b1(made_once):
    pass

def test_b2():
    time.sleep(0.3)
'''


@pytest.mark.slow
def test_grouped_tests_run_on_one_worker_and_share_their_session_fixture(tmp_path: Path):
    (tmp_path / "pytest.ini").write_text("[pytest]\n")  # not this project's addopts
    (tmp_path / "conftest.py").write_text(CONFTEST)
    (tmp_path / "test_a.py").write_text(TEST_A)
    (tmp_path / "test_b.py").write_text(TEST_B)
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-n", "2", "--dist", "loadgroup", "-v",
         "-p", "no:cacheprovider"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300, check=False)
    out = run.stdout
    assert "6 passed" in out, out + run.stderr
    worker = {name: gw for gw, name in re.findall(r"\[(gw\d)\] .*?PASSED \S+?::(test_\w+)", out)}
    assert len(worker) == 6, out
    assert worker["test_a1"] == worker["test_a2"] == worker["test_b1"], worker
    assert len((tmp_path / "made.txt").read_text().splitlines()) == 1  # made once
