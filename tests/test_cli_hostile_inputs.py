"""The last tracebacks and hangs of the command line (issue 24, item 7): one line each.

Each case runs as the user meets it, in a subprocess where the case needs a
process of its own (a file size limit, a vanished reader of stdout, a FIFO
that would block), with its exit code and exactly one line on stderr:

- ``--tick-timeout inf`` (an OverflowError in ``select``) and ``1e6`` (a
  stopped agent held the run 3 x 1e6 s): refused, exit 2; the bound;
- ``--signing-key-file /dev/zero`` (an unbounded read) and a FIFO (a blocking
  open): refused before they are read, exit 2;
- a file size limit (EFBIG) or a full disk (ENOSPC) while the results are
  written: exit 2, the previous results whole (SHA-256 unchanged);
- stdout closed by its reader (``run ... | true``): the results written, the
  run's own exit code, no traceback.
"""

from __future__ import annotations

import errno
import hashlib
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from xrae_jsbsim.cli import main
from xrae_jsbsim.commands.run import MAX_TICK_TIMEOUT_S
from xrae_jsbsim.mavlink.signing import MAX_KEY_FILE_BYTES, SigningError, key_from_file

SHORT_RUN = """name = "short"
duration_s = 1.0
plants = ["linear"]
[disturbances]
impulses = [{agent = 1, time_s = 0.2, delta_w_mps = 0.5}]
"""
#: Wall-time bound of one subprocess here [s]: imports and a 1 s linear run take ~7 s
#: on the loaded 2-core machine; a hang would take for ever.
PROCESS_TIMEOUT_S = 120.0
#: The short run's own line on stderr: 1 s cannot be judged (exit 0, not a failure).
TOO_SHORT = "stability not judged: run too short to judge stability"


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    path = tmp_path / "short.toml"
    path.write_text(SHORT_RUN)
    return path


def xrae(*args: str, fsize_limit: int | None = None,
         **kw: object) -> subprocess.CompletedProcess[str]:
    """``xrae-jsbsim ARGS`` in a new interpreter, under a file size limit [bytes] if given
    (SIGXFSZ is ignored by Python, so a write past it fails with EFBIG)."""
    code = "import sys\n"
    if fsize_limit is not None:
        code += ("import resource\n"
                 f"resource.setrlimit(resource.RLIMIT_FSIZE, ({fsize_limit}, {fsize_limit}))\n")
    code += "from xrae_jsbsim.cli import main\nsys.exit(main(sys.argv[1:]))\n"
    options: dict[str, object] = {"capture_output": True, **kw}
    return subprocess.run([sys.executable, "-c", code, *args], text=True,
                          timeout=PROCESS_TIMEOUT_S, check=False, **options)


def digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


# ------------------------------------------------------------------ --tick-timeout


@pytest.mark.parametrize(("value", "why"), [
    ("inf", "not a finite number: 'inf'"),
    ("nan", "not a finite number: 'nan'"),
    ("1e6", f"1e+06 is outside (0, {MAX_TICK_TIMEOUT_S:g}]"),
    ("0", f"0 is outside (0, {MAX_TICK_TIMEOUT_S:g}]"),
])
def test_tick_timeout_beyond_its_bound_is_one_line_exit_2(value: str, why: str,
                                                            scenario: Path) -> None:
    r = xrae("run", str(scenario), "--agents", "external", "--tick-timeout", value)
    assert r.returncode == 2
    assert r.stderr == f"xrae-jsbsim run: error: argument --tick-timeout: {why} (see --help)\n"


def test_connect_timeout_inf_is_refused(scenario: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as done:
        main(["run", str(scenario), "--agents", "external", "--connect-timeout", "inf"])
    assert done.value.code == 2
    assert capsys.readouterr().err.count("\n") == 1


@pytest.mark.network
def test_a_stopped_agent_holds_a_tick_at_most_the_tick_timeout_for_3_ticks() -> None:
    """The bound: each tick waits at most --tick-timeout for a silent agent; after 3 such
    ticks it is lost and not waited for again (3 x 10 s at the largest --tick-timeout)."""
    import socket

    from xrae_jsbsim.mavlink.network import Network
    from xrae_jsbsim.mavlink.protocol import mavlink2
    from xrae_jsbsim.sim.external import ExternalAgent, ExternalSettings, References

    timeout_s = 0.2
    net = Network(2, [(1, 2)], with_gcs=True)
    for link in net.links():
        link.sink = lambda t, f: None
    port = ExternalAgent(1, net, ExternalSettings(port_base=0, tick_timeout_s=timeout_s),
                         [("XRAE_AGENT_ID", 1.0)], References(300.0, 30.0),
                         frozenset({"height"}), None)
    agent = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    agent.bind(("127.0.0.1", 0))
    try:
        me = mavlink2.MAVLink(None, srcSystem=1, srcComponent=191)
        auth = mavlink2.MAVLink_auth_key_message(port.token.encode("ascii"))  # its token
        agent.sendto(bytes(auth.pack(me)), ("127.0.0.1", port.port))
        time.sleep(0.2)
        port._drain(-1, 0.0)
        assert port.present  # identified, then stopped: it never sends a command
        start = time.monotonic()
        for _ in range(3):
            port.step()
        held_s = time.monotonic() - start
        start = time.monotonic()
        for _ in range(40):  # one more simulated second at 40 Hz
            port.step()
        after_s = time.monotonic() - start
    finally:
        port.close()
        agent.close()
    assert not port.present
    # 3 ticks of 0.2 s each; the upper margin is scheduling on a loaded machine.
    assert 3 * timeout_s <= held_s < 3 * timeout_s + 1.0
    assert after_s < 0.5  # not waited for again (40 ticks of no wait)


# ------------------------------------------------------------------ --signing-key-file


def test_key_file_is_a_small_regular_file(tmp_path: Path) -> None:
    big = tmp_path / "big.txt"
    big.write_bytes(b"a" * (MAX_KEY_FILE_BYTES + 1))
    with pytest.raises(SigningError, match=rf"larger than {MAX_KEY_FILE_BYTES} bytes"):
        key_from_file(big)
    exact = tmp_path / "exact.txt"
    exact.write_bytes(b"xrae\n" + b"#" * (MAX_KEY_FILE_BYTES - 5))  # 4096 bytes: accepted
    assert len(key_from_file(exact)) == 32
    for special in (Path("/dev/zero"), tmp_path):
        with pytest.raises(SigningError, match=r"not a regular file"):
            key_from_file(special)
    fifo = tmp_path / "key.fifo"
    os.mkfifo(fifo)
    start = time.monotonic()
    with pytest.raises(SigningError, match=r"not a regular file"):
        key_from_file(fifo)  # no writer: opening it for reading would block for ever
    assert time.monotonic() - start < 1.0


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["/dev/zero", "fifo"])
def test_cli_special_key_files_are_one_line_exit_2(kind: str, scenario: Path,
                                                    tmp_path: Path) -> None:
    path = Path(kind) if kind.startswith("/") else tmp_path / "key.fifo"
    if kind == "fifo":
        os.mkfifo(path)
    r = xrae("run", str(scenario), "--quiet", "--out", str(tmp_path / "out"),
             "--signing-key-file", str(path))
    assert r.returncode == 2
    assert r.stderr == (f"xrae-jsbsim run: {path}: cannot read the signing key file (not a "
                        "regular file: a FIFO, device or directory); write the passphrase on "
                        "the first line of a regular file\n")
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ writing the results


@pytest.mark.slow
def test_file_size_limit_while_writing_keeps_the_previous_results(scenario: Path,
                                                                   tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = xrae("run", str(scenario), "--quiet", "--out", str(out))
    assert first.returncode == 0
    before = digests(out)
    # The 1 s run's timeseries.csv is ~21 kB: a 20 kB limit stops it in the middle.
    r = xrae("run", str(scenario), "--quiet", "--out", str(out), "--set", "duration_s=2.0",
             fsize_limit=20_000)
    assert r.returncode == 2
    assert r.stderr.splitlines()[-1] == (
        f"xrae-jsbsim run: {out}: cannot write the results (File too large); the previous "
        f"results in {out} are kept whole: free space (or raise the file size limit) and "
        "run again")
    assert "Traceback" not in r.stderr
    assert digests(out) == before  # the previous run, byte for byte
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".out.")] == []


@pytest.mark.slow
def test_full_disk_while_writing_is_one_line_exit_2(
        scenario: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    import numpy as np

    def full(*_: object, **__: object) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(np, "savetxt", full)  # what a full disk does to timeseries.csv
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[-1] == (f"xrae-jsbsim run: {out}: cannot write the results (No space left on "
                       f"device); nothing was written to {out}: free space (or raise the file "
                       "size limit) and run again")
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".out.")] == []


def test_campaign_store_under_a_file_size_limit_keeps_its_whole_rows(tmp_path: Path) -> None:
    table = tmp_path / "results.csv"
    code = f"""
import resource, sys
from xrae_jsbsim.campaigns.store import ResultStore, StoreError
resource.setrlimit(resource.RLIMIT_FSIZE, (1000, 1000))
store = ResultStore({str(table)!r}, ["variant_id", "status", "x"])
try:
    for i in range(1000):
        store.append({{"variant_id": f"id{{i}}", "status": "ok", "x": 0.1 * i}})
except StoreError as exc:
    print(len(store.rows)); print(exc, file=sys.stderr)
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=PROCESS_TIMEOUT_S, check=False)
    kept = int(r.stdout)
    assert r.stderr == (f"{table}: cannot write a row (File too large); the {kept} row(s) "
                        "before it are kept whole: free space and run the campaign again to "
                        "resume\n")
    lines = table.read_bytes().split(b"\n")
    assert lines[-1] == b""  # no torn row: the file ends with a whole one
    assert len(lines) - 2 == kept  # header + kept rows
    assert table.stat().st_size <= 1000


# ------------------------------------------------------------------ a vanished reader


@pytest.mark.slow
@pytest.mark.parametrize("stderr_too", [False, True])
def test_stdout_closed_by_its_reader_still_writes_the_results(stderr_too: bool, scenario: Path,
                                                               tmp_path: Path) -> None:
    """``xrae-jsbsim run ... | true`` (and ``2>&1 | true``): the reader is gone before the
    first line is printed."""
    out = tmp_path / "out"
    read, write = os.pipe()
    os.close(read)  # the reader exits at once, as `true` does
    try:
        r = xrae("run", str(scenario), "--out", str(out), stdout=write, capture_output=False,
                 stderr=write if stderr_too else subprocess.PIPE)
    finally:
        os.close(write)
    assert r.returncode == 0  # the run's own code (it completed; too short to judge)
    if not stderr_too:
        assert r.stderr.splitlines() == [f"short: linear -: {TOO_SHORT}: 1 s flown, 12 s "
                                         "needed (the growth test's 3 windows of 4 s)"]
    assert sorted(p.name for p in out.iterdir()) == [
        "flight.acmi", "linear.png", "manifest.json", "run.log", "summary.json",
        "telemetry.tlog", "timeseries.csv"]


@pytest.mark.slow
def test_closed_stdout_still_writes_the_results(scenario: Path, tmp_path: Path) -> None:
    """``xrae-jsbsim run ... >&-``: no descriptor 1 at all."""
    out = tmp_path / "out"
    r = xrae("run", str(scenario), "--out", str(out), stdout=None, capture_output=False,
             stderr=subprocess.PIPE, preexec_fn=lambda: os.close(1))
    assert r.returncode == 0
    assert "Traceback" not in r.stderr and len(r.stderr.splitlines()) == 1
    assert (out / "summary.json").stat().st_size > 1000
