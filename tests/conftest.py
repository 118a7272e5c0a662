"""Shared fixtures: the native and JSBSim models and their trims at the paper's condition,
and flights that tests in several files check.

A session fixture is made once per process: under xdist (addopts ``-n auto``) once per
worker. Tests that share an expensive one carry ``@pytest.mark.xdist_group(NAME)`` with
the fixture's group name below, so that ``--dist loadgroup`` runs them on one worker and
the flight is flown once.

And one session-wide check: every ``summary.json`` a run or ``paper`` wrote
under pytest's temporary folders validates against the shipped JSON Schema
(docs/summary.schema.json) and holds no negative integer (every integer of a summary
is a count, an id, a rate or a version: a negative one is a sentinel posing as a
count, and an unknown count is null with its reason); the terminal summary says how
many were checked (under xdist each worker checks its own folders and tells the
controller how many).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import pytest

from xrae_jsbsim.analysis import turbulence_check
from xrae_jsbsim.analysis.trim import trim
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.jsbsim_plant import JSBSimModel
from xrae_jsbsim.plants.native_model import NativeModel


@pytest.fixture(scope="session")
def native_model() -> NativeModel:
    return NativeModel()


@pytest.fixture(scope="session")
def native_trim(native_model: NativeModel) -> OperatingPoint:
    """Trim at 30 m/s, 300 m ISA (the identification condition)."""
    return trim(native_model)


@pytest.fixture(scope="session")
def jsbsim_model() -> JSBSimModel:
    return JSBSimModel()


@pytest.fixture(scope="session")
def jsbsim_trim(jsbsim_model: JSBSimModel) -> OperatingPoint:
    """JSBSim's trim at 30 m/s, 300 m ISA, by the same routine as the native one."""
    return trim(jsbsim_model)


@pytest.fixture(scope="session")
def milspec_light_record() -> turbulence_check.JSBSimTurbulenceRecord:
    """The cross-check's turbulence flight: 128 JSBSim aircraft through milspec "light" at
    150 m, seed 7, 30 s of warm-up and 60 s sampled at 20 Hz (about 40 s of wall time).

    Its tests carry ``@pytest.mark.xdist_group("jsbsim_milspec_light")``.
    """
    return turbulence_check.jsbsim_turbulence_record()


@pytest.fixture(scope="session")
def agent_law_file(tmp_path_factory: pytest.TempPathFactory
                   ) -> Callable[[Path, str, Sequence[str]], Path]:
    """``law_file(scenario, plant, overrides)``: a law file (xrae_jsbsim/sim/design/law_file.py)
    of that design, written once per design key and process from the in-process design.

    The external-agent tests hand it to their ``xrae-jsbsim agent`` processes
    (``--design-file``): each agent builds its law from it instead of importing
    python-control, trimming and designing (1.9 s of CPU per agent, measured). Those tests
    compare the agents' flight with the in-process run bit for bit, so a file that
    differed from the design would fail them.
    """
    from xrae_jsbsim.sim.design import design, design_key
    from xrae_jsbsim.sim.design.law_file import key_text, write_law_file
    from xrae_jsbsim.sim.scenario import load_scenario

    folder = tmp_path_factory.mktemp("law_files")
    written: dict[str, Path] = {}

    def law_file(scenario: Path, plant: str, overrides: Sequence[str] = ()) -> Path:
        loaded = load_scenario(scenario, list(overrides))
        key = key_text(design_key(loaded, plant))
        if key not in written:
            path = folder / f"design{len(written)}.json"
            assert write_law_file(path, design(loaded, plant))
            written[key] = path
        return written[key]

    return law_file


SUMMARY_SCHEMA = Path(__file__).resolve().parents[1] / "docs" / "summary.schema.json"
#: summary.json files validated this session (for the terminal summary).
_VALIDATED: list[Path] = []


def _written_by_a_run(summary: Path) -> bool:
    """A run's or ``paper``'s summary.json: its manifest has the command line and versions.

    The results writer's own tests write placeholder summaries beside a
    manifest without them; those are not run summaries.
    """
    manifest = summary.parent / "manifest.json"
    try:
        data = json.loads(manifest.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(data, dict) and "command_line" in data and "versions" in data


def negative_counts(node: Any, where: str = "summary") -> list[str]:
    """Every negative integer in the JSON ``node``, as ``path = value`` (bools are not ints).

    >>> negative_counts({"a": {"dropped": -1201, "ok": 3, "x": -0.5}, "b": [True, -2]})
    ['summary.a.dropped = -1201', 'summary.b[1] = -2']
    """
    if isinstance(node, dict):
        return [bad for k, v in node.items() for bad in negative_counts(v, f"{where}.{k}")]
    if isinstance(node, list):
        return [bad for i, v in enumerate(node) for bad in negative_counts(v, f"{where}[{i}]")]
    if isinstance(node, int) and not isinstance(node, bool) and node < 0:
        return [f"{where} = {node}"]
    return []


@pytest.fixture(scope="session", autouse=True)
def summaries_validate_against_the_schema(
        request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[None]:
    """After the session: every run's summary.json under the tmp paths fits the schema."""
    yield
    import jsonschema

    validator = jsonschema.Draft202012Validator(
        json.loads(SUMMARY_SCHEMA.read_text(encoding="utf-8")))
    bad = []
    for path in sorted(tmp_path_factory.getbasetemp().rglob("summary.json")):
        if not _written_by_a_run(path):
            continue
        _VALIDATED.append(path)
        data = json.loads(path.read_text(encoding="utf-8"))
        error = jsonschema.exceptions.best_match(validator.iter_errors(data))
        if error is not None:
            bad.append(f"{path}: {error.json_path}: {error.message}")
        bad.extend(f"{path}: a negative count: {line}" for line in negative_counts(data))
    workeroutput = getattr(request.config, "workeroutput", None)
    if workeroutput is not None:  # an xdist worker: the controller writes the count
        workeroutput["summaries_validated"] = len(_VALIDATED)
    if bad:
        pytest.fail("summary.json not valid against docs/summary.schema.json, or with a "
                    "negative count:\n"
                    + "\n".join(bad), pytrace=False)


#: How many summary.json files each xdist worker validated (read by the controller).
_VALIDATED_BY_WORKERS: list[int] = []


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node: Any, error: object) -> None:
    """xdist's controller: a worker finished; keep how many summaries it validated."""
    _VALIDATED_BY_WORKERS.append(int(getattr(node, "workeroutput", {}).get(
        "summaries_validated", 0)))


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    validated = len(_VALIDATED) + sum(_VALIDATED_BY_WORKERS)
    if validated:
        terminalreporter.write_line(f"{validated} summary.json file(s) validated "
                                    "against docs/summary.schema.json")
