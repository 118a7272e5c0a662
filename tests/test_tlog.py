"""The telemetry log of a run (issue 26 items 3 and 7): every frame, in order, read back by
pymavlink's reader and MAVProxy's mavlogdump.py, its counts equal to the run's counters; the
start-up line and the periodic status of ``xrae-jsbsim run`` on a pipe.

The Fig. 7 scenario (four agents, link 1-2 cut at 9.2 s) is flown on the linear plant for a
few simulated seconds past the cut (``duration_s`` overridden), with the UDP transport and a
plain socket standing where the ground station listens: what that socket receives is an
independent record of what went over the ground link. The counts are those of what the run
handed to the ground link's socket (a wrapper around
:meth:`~xrae_jsbsim.mavlink.ground.UdpGroundLink.deliver` keeps each frame a ``sendto``
took): UDP on loopback may drop datagrams when the listening thread falls behind under load
(measured once: 89 of 1589 dropped; ``SO_RCVBUF`` is capped by ``net.core.rmem_max``), so
what the socket received is checked as an in-order part of it, never by its count.
"""

from __future__ import annotations

import collections
import json
import re
import socket
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from installed_tools import installed_script
from pymavlink import mavutil

from xrae_jsbsim.cli import main
from xrae_jsbsim.commands.run import startup_line
from xrae_jsbsim.mavlink.ground import UdpGroundLink
from xrae_jsbsim.mavlink.protocol import AGENT_COMPID, GCS_COMPID, GCS_SYSID, VEHICLE_COMPID
from xrae_jsbsim.mavlink.tlog import TLOG_STAMP_BYTES, records
from xrae_jsbsim.sim.results import sha256_file
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import load_scenario

pytestmark = [pytest.mark.network]

ROOT = Path(__file__).resolve().parents[1]
FIG7 = ROOT / "scenarios" / "paper_fig7_link_loss.toml"
#: Simulated time of the short runs [s]: the cut at 9.2 s and 0.8 s after it.
DURATION_S = 10.0
#: The rounding of a record's stamp and of SYSTEM_TIME.time_unix_usec: each rounds the same
#: Unix time (origin + t) to a microsecond, the stamp in two parts, so they differ by <= 1 us.
CLOCK_TOL_US = 1
#: A reference step, so that the ground station sends (COMMAND_LONG) and a vehicle answers.
STEP = "references=[{agent = 2, time_s = 1.0, height_step_m = 5.0}]"
#: Bound on waiting for the last datagram after a run ends [s].
RECV_TIMEOUT_S = 0.5


class Listener:
    """A UDP socket where the ground station would listen; keeps every datagram in order."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 23)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(RECV_TIMEOUT_S)
        self.port = int(self.sock.getsockname()[1])
        self.datagrams: list[bytes] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while not self._stop.is_set():
            try:
                self.datagrams.append(self.sock.recvfrom(65535)[0])
            except TimeoutError:
                continue
            except OSError:
                return

    def close(self) -> list[bytes]:
        self._stop.set()
        self._thread.join(timeout=5 * RECV_TIMEOUT_S)
        self.sock.close()
        return self.datagrams


def fig7(port: int, *extra: str):
    return load_scenario(FIG7, [f"duration_s={DURATION_S}", 'transport.kind="udp"',
                                f"transport.gcs_port={port}", STEP, *extra])


def read_with_pymavlink(path: Path) -> list:
    """Every message of ``path`` as pymavlink's log reader returns it, in order."""
    log = mavutil.mavlink_connection(str(path))
    out = []
    while (msg := log.recv_match()) is not None:
        out.append(msg)
    log.close()
    return out


def is_subsequence(part: list[bytes], whole: list[bytes]) -> bool:
    it = iter(whole)
    return all(any(x == y for y in it) for x in part)


def handed_to_the_socket(monkeypatch: pytest.MonkeyPatch) -> list[bytes]:
    """Every frame a :class:`UdpGroundLink` of the run handed to a ``sendto`` that took it,
    in order (the real ``deliver`` runs; the wrapper only keeps what it counted as sent)."""
    handed: list[bytes] = []
    deliver = UdpGroundLink.deliver

    def counted(self: UdpGroundLink, t_s: float, frame: bytes) -> None:
        before = self.stats.sent
        deliver(self, t_s, frame)
        if self.stats.sent > before:
            handed.append(frame)

    monkeypatch.setattr(UdpGroundLink, "deliver", counted)
    return handed


@pytest.fixture(scope="module")
def udp_run(tmp_path_factory):
    """The short Fig. 7 UDP run with its tlog, the frames its ground link sent and what the
    ground station's socket got."""
    listener = Listener()
    with pytest.MonkeyPatch.context() as mp:
        handed = handed_to_the_socket(mp)
        try:
            result = run_scenario(fig7(listener.port), "linear", tlog=True)
        finally:
            datagrams = listener.close()
    path = tmp_path_factory.mktemp("tlog") / "telemetry.tlog"
    path.write_bytes(result.tlog)
    return result, path, handed, datagrams


@pytest.mark.slow
def test_pymavlink_reads_every_frame_in_order(udp_run):
    result, path, _, _ = udp_run
    recs = list(records(result.tlog))
    msgs = read_with_pymavlink(path)
    # Every record, as pymavlink parsed it, is the frame that was recorded, byte for byte.
    assert len(msgs) == len(recs) > 0
    assert [m.get_msgbuf() for m in msgs] == [f for _, f in recs]
    assert sum(TLOG_STAMP_BYTES + len(f) for _, f in recs) == len(result.tlog)
    stamps = [t for t, _ in recs]
    assert stamps == sorted(stamps)  # one clock, never back
    # pymavlink's reader takes the stamp as the message's time: the same microseconds.
    assert all(abs(round(m._timestamp * 1e6) - t) <= CLOCK_TOL_US
               for m, t in zip(msgs, stamps, strict=True))
    # The stamp is the vehicles' clock: SYSTEM_TIME says the time its record says.
    systime = [(m, t) for m, t in zip(msgs, stamps, strict=True) if m.get_type() == "SYSTEM_TIME"]
    assert len(systime) >= 4 * int(DURATION_S)  # 1 Hz from each of four vehicles
    assert all(abs(m.time_unix_usec - t) <= CLOCK_TOL_US for m, t in systime)
    # ... and the run's last tick is DURATION_S after its first.
    assert (stamps[-1] - stamps[0]) * 1e-6 == pytest.approx(DURATION_S, abs=1e-6)


@pytest.mark.slow
def test_counts_per_type_and_system_equal_the_counters(udp_run):
    result, path, handed, datagrams = udp_run
    c = result.counters
    by = collections.Counter((m.get_type(), m.get_srcSystem(), m.get_srcComponent())
                             for m in read_with_pymavlink(path))
    per_source = collections.Counter()
    for (_, sysid, compid), n in by.items():
        per_source[sysid, compid] += n
    links = c["links"]
    for i in result.agent_ids:
        v, a = c["vehicles"][str(i)], c["agents"][str(i)]
        assert per_source[i, VEHICLE_COMPID] == v["frames_sent"] == (
            links[f"vehicle{i}->agent{i}"]["sent"] + links[f"vehicle{i}->gcs"]["sent"])
        assert by["SET_ACTUATOR_CONTROL_TARGET", i, AGENT_COMPID] == a["commands_sent"]
        assert by["ODOMETRY", i, VEHICLE_COMPID] == a["steps"]  # one per tick
        out = [k for k in links if k.startswith(f"agent{i}->agent")]
        assert out  # every agent has a neighbour in the paper's graph
        # A neighbour vector is one frame sent on every neighbour link (one record).
        assert all(links[k]["sent"] == by["DEBUG_FLOAT_ARRAY", i, AGENT_COMPID] for k in out)
        assert per_source[i, AGENT_COMPID] == (links[f"agent{i}->vehicle{i}"]["sent"]
                                               + links[out[0]]["sent"])
    ground = links["gcs->vehicle1"]["sent"]
    assert per_source[GCS_SYSID, GCS_COMPID] == ground == c["reference_commands_sent"] == 1
    assert by["COMMAND_ACK", 2, VEHICLE_COMPID] == 1  # vehicle 2 answers the step
    # The ground link: every frame the network sent to the ground went out on the socket
    # (counted where sendto took it), and each is in the log, in order.
    to_gcs = sum(links[f"vehicle{i}->gcs"]["sent"] for i in result.agent_ids)
    assert c["ground"]["udp0"]["sent"] == to_gcs == len(handed) > 0
    assert c["ground"]["udp0"]["send_errors"] == 0
    assert is_subsequence(handed, [f for _, f in records(result.tlog)])
    # What the listening socket received are those frames, in order (a loaded machine may
    # drop some on loopback: no count of them is asserted, module docstring).
    assert 0 < len(datagrams) <= len(handed) and is_subsequence(datagrams, handed)
    # The link cut at 9.2 s: frames sent to agent 2 and dropped are in the log (as sent).
    cut = links["agent1->agent2"]
    assert cut["dropped_cut"] > 0 and cut["sent"] == by["DEBUG_FLOAT_ARRAY", 1, AGENT_COMPID]


@pytest.mark.slow
def test_cli_run_writes_the_tlog_and_prints_its_lines(tmp_path):
    listener = Listener()
    out = tmp_path / "out"
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "xrae_jsbsim.cli", "run", str(FIG7), "--plant", "linear",
             "--transport", "udp", "--gcs-port", str(listener.port), "--out", str(out),
             "--set", f"duration_s={DURATION_S}", "--status-every", "0.05"],
            capture_output=True, text=True, timeout=300)
    finally:
        listener.close()
    assert proc.returncode == 0, proc.stderr
    # The start-up line, first on stdout (a pipe, not a terminal), before the run's line.
    first = proc.stdout.splitlines()[0]
    assert first == (f"paper_fig7_link_loss on linear: telemetry UDP to 127.0.0.1:"
                     f"{listener.port} (MAVLink 2), vehicles 1-4 (system ids 1, 2, 3, 4, "
                     f"component 1), signing off, tlog {out / 'telemetry.tlog'}")
    # Periodic status on stderr (not a terminal: no progress bar), simulated time growing.
    status = [re.match(r"status: t = ([\d.]+) / ([\d.]+) s, ([\d.]+)x real time, faults: (.*)",
                       line) for line in proc.stderr.splitlines() if line.startswith("status")]
    assert status and all(status), proc.stderr
    times = [float(m[1]) for m in status]
    assert times == sorted(times) and all(float(m[2]) == DURATION_S for m in status)
    # The folder lists the log with its digest; mavlogdump.py reads every frame.
    manifest = json.loads((out / "manifest.json").read_text())
    tlog = out / "telemetry.tlog"
    assert "telemetry.tlog" in manifest["files"]
    assert manifest["sha256"]["telemetry.tlog"] == sha256_file(tlog)
    mavlogdump = installed_script("mavlogdump.py", "pymavlink's tools")
    dump = subprocess.run([sys.executable, mavlogdump, "--format", "json", "--show-source",
                           str(tlog)], capture_output=True, text=True, timeout=120, check=True)
    metas = [json.loads(line)["meta"] for line in dump.stdout.splitlines() if line]
    recs = list(records(tlog.read_bytes()))
    assert len(metas) == len(recs)
    assert [round(m["timestamp"] * 1e6) for m in metas] == pytest.approx(
        [t for t, _ in recs], abs=CLOCK_TOL_US)
    by = collections.Counter((m["type"], m["srcSystem"]) for m in metas)
    # The summary's link counters: a vector from agent i is one record, sent on each of
    # its neighbour links; link 1->2 (cut) is among the links that dropped frames.
    summary = json.loads((out / "summary.json").read_text())
    links = summary["runs"]["linear"]["formation"]["links"]
    degree = collections.Counter(i for e in load_scenario(FIG7).edges for i in e)
    assert links["neighbour"]["sent"] == sum(
        degree[i] * by["DEBUG_FLOAT_ARRAY", i] for i in range(1, 5))
    assert links["with_drops"]["agent1->agent2"]["sent"] == by["DEBUG_FLOAT_ARRAY", 1]


@pytest.mark.slow
def test_tlog_off_writes_no_log(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["run", str(FIG7), "--plant", "linear", "--tlog", "off", "--out", str(out),
                 "--set", "duration_s=9.5"])
    assert code == 0
    files = json.loads((out / "manifest.json").read_text())["files"]
    assert "telemetry.tlog" not in files and not (out / "telemetry.tlog").exists()
    assert "telemetry" not in capsys.readouterr().out  # in-process: no start-up line
    # The scenario key alone does the same, and the runner records nothing then.
    s = load_scenario(FIG7, ["duration_s=9.5", "transport.tlog=false"])
    assert run_scenario(s, "linear", tlog=True).tlog is None


def test_startup_line_names_ports_signing_and_log():
    s = load_scenario(FIG7, ['transport.kind="udp"', "transport.gcs_port=20000",
                             "transport.gcs_port_per_vehicle=true"])
    line = startup_line(s, "native", None, True)
    assert line == ("paper_fig7_link_loss on native: telemetry UDP one port per vehicle: "
                    "vehicle 1 to 127.0.0.1:20001, vehicle 2 to 127.0.0.1:20002, vehicle 3 to "
                    "127.0.0.1:20003, vehicle 4 to 127.0.0.1:20004 (MAVLink 2), vehicles 1-4 "
                    "(system ids 1, 2, 3, 4, component 1), signing on, tlog off")
    assert str(VEHICLE_COMPID) == line.split("component ")[1][0]  # the vehicles' component
    # A signing key file in the scenario is signing too; an in-process run has no line.
    keyed = load_scenario(FIG7, ['transport.kind="udp"', 'transport.signing_key_file="k"'])
    assert "signing on" in startup_line(keyed, "linear", Path("t.tlog"), False)
    assert startup_line(load_scenario(FIG7), "linear", Path("t.tlog"), False) is None


def test_status_every_is_bounded():
    for bad in ("0", "-1", "3601", "nan"):
        with pytest.raises(SystemExit):
            main(["run", str(FIG7), "--status-every", bad])
