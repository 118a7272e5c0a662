"""Law files (xrae_jsbsim/sim/design/law_file.py): an agent's law built from a file is the
designed one, exactly; a file that fails any check is not used, and says why."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from xrae_jsbsim.commands import agent as agent_cmd
from xrae_jsbsim.sim.design import design, design_key
from xrae_jsbsim.sim.design.law_file import (
    LawFileError,
    key_text,
    law_set,
    read_law_file,
    write_law_file,
)
from xrae_jsbsim.sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
FIG7 = ROOT / "scenarios" / "paper_fig7_link_loss.toml"
#: The discrete design (an internal model of the actuators and the delay) on the native plant.
REALISTIC = ROOT / "scenarios" / "realistic" / "fig7_link_loss_realistic.toml"
CONSENSUS = ROOT / "examples" / "consensus_pi.toml"


def same(a: Any, b: Any, where: str = "law") -> list[str]:
    """Where ``a`` and ``b`` differ: arrays bit for bit (dtype, shape, values), dataclasses
    field by field, numbers as the same double, everything else by type and ``==``
    (tolerance 0)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        ok = (isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.dtype == b.dtype
              and a.shape == b.shape and np.array_equal(a, b))
        return [] if ok else [where]
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        if type(a) is not type(b):
            return [where]
        return [d for f in dataclasses.fields(a)
                for d in same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")]
    if isinstance(a, tuple) and isinstance(b, tuple) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in same(x, y, f"{where}[{i}]")]
    if isinstance(a, (float, np.floating)) or isinstance(b, (float, np.floating)):
        return [] if float(a) == float(b) else [where]  # the same double (a numpy one read
        # back as a Python float computes the same)
    return [] if type(a) is type(b) and a == b else [where]


def arguments(law: Any) -> tuple[Any, ...]:
    """What an AgentLaw is made of (its constructor's arguments, as it keeps them)."""
    return (law.agent_id, law.gains, law.trim, law.limits, law.policy, law.integral,
            law.lateral, law.internal)


@pytest.mark.parametrize(("scenario", "plant"), [(FIG7, "native"), (FIG7, "linear"),
                                                 (REALISTIC, "native")],
                         ids=["fig7-native", "fig7-linear", "discrete-native"])
def test_laws_read_back_are_the_designed_laws_bit_for_bit(tmp_path: Path, scenario: Path,
                                                          plant: str):
    s = load_scenario(scenario)
    made = design(s, plant)
    path = tmp_path / "laws.json"
    assert write_law_file(path, made)
    assert path.stat().st_mode & 0o777 == 0o600  # its owner's only, as the token file
    back = read_law_file(path, design_key(s, plant))
    expected = law_set(made)
    assert expected is not None and len(back.laws) == s.n_agents
    for got, want in zip(back.laws, expected.laws, strict=True):
        assert same(arguments(got), arguments(want)) == []
    assert same(back.limits, expected.limits) == [] and back.references == expected.references
    # What the file covers: the lateral regulator on the native plant, the internal model of
    # the discrete design (None elsewhere).
    assert (back.laws[0].lateral is not None) == (plant == "native")
    assert (back.laws[0].internal is not None) == (scenario == REALISTIC)


def _written(tmp_path: Path, overrides: tuple[str, ...] = ()) -> tuple[Path, Any]:
    s = load_scenario(FIG7, list(overrides))
    path = tmp_path / "laws.json"
    assert write_law_file(path, design(s, "linear"))
    return path, design_key(s, "linear")


def _edit(path: Path, change: Any) -> None:
    doc = json.loads(path.read_text())
    change(doc)
    path.write_text(json.dumps(doc))  # allow_nan: json writes NaN as a bare word


def test_the_design_of_another_override_or_other_code_is_not_used(tmp_path: Path):
    path, key = _written(tmp_path)
    other = design_key(load_scenario(FIG7, ["controller.rho=20.0"]), "linear")
    assert key_text(other) != key_text(key)
    with pytest.raises(LawFileError, match="the design of another scenario, plant or override"):
        read_law_file(path, other)
    # An override the design does not read (the duration) is the same design.
    assert key_text(design_key(load_scenario(FIG7, ["duration_s=12.0"]), "linear")) == \
        key_text(key)
    _edit(path, lambda d: d.update(sources="0" * 64))
    with pytest.raises(LawFileError, match="written by other code"):
        read_law_file(path, key)


@pytest.mark.parametrize(("change", "reason"), [
    (lambda d: d["laws"][0]["gains"]["fields"]["own"]["array"].__setitem__(0, float("nan")),
     "not finite"),
    (lambda d: d["laws"][0]["gains"]["fields"]["own"].update(shape=[4, 4]),
     "does not fit its shape"),
    (lambda d: d["laws"][0].update(trim={"type": "Popen", "fields": {}}), "not among those"),
    (lambda d: d["laws"][1]["gains"]["fields"].update(agent_id=3), "gains are for agent 3"),
    (lambda d: d["laws"].pop(), "laws of agents"),
    (lambda d: d.update(format=99), "not a law file of format 1"),
], ids=["nan", "shape", "class", "other-agent", "missing-agent", "format"])
def test_a_tampered_law_file_is_refused_and_says_why(tmp_path: Path, change: Any, reason: str):
    path, key = _written(tmp_path)
    _edit(path, change)
    with pytest.raises(LawFileError, match=reason):
        read_law_file(path, key)


def test_a_file_others_may_write_or_a_link_is_never_read(tmp_path: Path):
    path, key = _written(tmp_path)
    path.chmod(0o620)  # group-writable
    with pytest.raises(LawFileError, match="writable by others"):
        read_law_file(path, key)
    path.chmod(0o600)
    link = tmp_path / "link.json"
    link.symlink_to(path)
    with pytest.raises(LawFileError, match="not a regular file"):
        read_law_file(link, key)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)  # never blocks on it
    with pytest.raises(LawFileError, match="not a regular file"):
        read_law_file(fifo, key)
    assert read_law_file(path, key).laws  # the file itself, checked, is used


def test_a_plugin_design_writes_no_law_file_and_flies_none(tmp_path: Path):
    plugin = load_scenario(CONSENSUS)
    assert not write_law_file(tmp_path / "laws.json", design(plugin, "linear"))
    assert not (tmp_path / "laws.json").exists()
    # Built-in laws under a plug-in scenario's key are never flown in its place.
    path, _ = _written(tmp_path)
    key = design_key(plugin, "linear")
    _edit(path, lambda d: d.update(key=key_text(key)))
    with pytest.raises(LawFileError, match="a plug-in controller's laws come from its factory"):
        read_law_file(path, key)


def test_the_agent_designs_writes_and_then_reads_its_law_file(tmp_path: Path, capsys: Any):
    s = load_scenario(FIG7)
    path = tmp_path / "laws.json"
    designed, limits, refs = agent_cmd._law(s, "native", 2, path)  # no file: designs, writes
    assert path.is_file() and capsys.readouterr().err == ""
    read, limits_read, refs_read = agent_cmd._law(s, "native", 2, path)  # reads it
    assert same(arguments(read), arguments(designed)) == []
    assert same(limits_read, limits) == [] and refs_read == refs
    # A refused file: one line saying why, the law designed, the file left as it was.
    path.chmod(0o622)
    before = path.read_bytes()
    again, _, _ = agent_cmd._law(s, "native", 2, path)
    err = capsys.readouterr().err
    assert err.startswith("agent 2: design file not used: ") and "writable by others" in err
    assert same(arguments(again), arguments(designed)) == [] and path.read_bytes() == before
