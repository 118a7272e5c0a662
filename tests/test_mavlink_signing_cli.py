"""Signing from the user's side: the CLI flags, the scenario key, MAVProxy's key derivation."""

from __future__ import annotations

import hashlib
import json
import sys

import pytest

from xrae_jsbsim.cli import main
from xrae_jsbsim.mavlink.signing import SigningError, key_from_file, key_from_passphrase
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import load_scenario

SHORT_RUN = """name = "short"
duration_s = 1.0
plants = ["linear"]
[disturbances]
impulses = [{agent = 1, time_s = 0.2, delta_w_mps = 0.5}]
"""


@pytest.fixture
def scenario_file(tmp_path):
    f = tmp_path / "short.toml"
    f.write_text(SHORT_RUN)
    return f


def test_key_is_the_one_mavproxy_derives():
    pytest.importorskip("MAVProxy")
    from MAVProxy.modules.mavproxy_signing import SigningModule

    # MAVProxy's own code, called without a running MAVProxy (it needs no state).
    mavproxy_key = SigningModule.passphrase_to_key(None, "xrae-formation")
    assert key_from_passphrase("xrae-formation") == mavproxy_key
    assert mavproxy_key == hashlib.sha256(b"xrae-formation").digest()


@pytest.mark.parametrize("bad", ["", "two words", "caf\u00e9"])
def test_passphrases_mavproxy_cannot_type_are_refused(bad):
    with pytest.raises(SigningError, match="passphrase"):
        key_from_passphrase(bad)


def test_key_file_first_line(tmp_path):
    f = tmp_path / "key.txt"
    f.write_text("xrae-formation\nanything else\n")
    assert key_from_file(f) == key_from_passphrase("xrae-formation")
    with pytest.raises(SigningError, match="cannot read"):
        key_from_file(tmp_path / "missing.txt")


@pytest.mark.slow
def test_scenario_key_file_signs_every_endpoint(tmp_path, scenario_file):
    (tmp_path / "key.txt").write_text("xrae-formation\n")
    s = load_scenario(scenario_file, ['transport.signing_key_file="key.txt"'])
    r = run_scenario(s, "linear")
    c = r.counters["vehicles"]["1"]
    # 1 s at 40 Hz: 41 ticks, one signed command from the agent each; none refused.
    assert c["signing_good"] == 41
    assert c["commands_accepted"] == 41
    assert r.counters["rejected"]["total"] == 0
    plain = run_scenario(load_scenario(scenario_file), "linear")
    assert plain.counters["vehicles"]["1"]["signing_good"] == 0
    # Signing changes no number of the flight.
    assert (r.height_m == plain.height_m).all()


@pytest.mark.slow
def test_cli_passphrase_is_not_written_anywhere(tmp_path, scenario_file, monkeypatch):
    out = tmp_path / "out"
    argv = ["run", str(scenario_file), "--quiet", "--out", str(out),
            "--signing-passphrase", "s3cret-words"]
    monkeypatch.setattr(sys, "argv", ["xrae-jsbsim", *argv])
    assert main(argv) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert "--signing-passphrase" in manifest["command_line"]
    for p in out.iterdir():
        assert "s3cret-words" not in p.read_text(errors="replace"), p.name


def test_cli_bad_key_file_is_one_line_exit_2(tmp_path, scenario_file, capsys):
    argv = ["run", str(scenario_file), "--quiet", "--out", str(tmp_path / "out"),
            "--signing-key-file", str(tmp_path / "none.txt")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "cannot read the signing key file" in err
    assert len(err.splitlines()) == 1
