"""A stock MAVProxy (from PyPI) as the ground station over UDP on loopback.

Each test starts MAVProxy on an ephemeral port, flies four vehicles at 4x
real time and types MAVProxy console commands, as a user would.
"""

from __future__ import annotations

import math
import os
import queue
import re
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable

import pytest
from installed_tools import installed_script

from xrae_jsbsim.mavlink import UdpGroundLink
from xrae_jsbsim.mavlink.signing import key_from_passphrase
from xrae_jsbsim.plants.linear_plant import LinearPlant, paper_operating_point
from xrae_jsbsim.sim.laws import paper_laws
from xrae_jsbsim.sim.loop import LoopConfig, SimulationLoop

pytestmark = [pytest.mark.network, pytest.mark.slow]

LIMITS_RAD = (-0.349, 0.349)
WAIT_S = 10.0  # longest wall time one expected answer may take
REALTIME_FACTOR = 4.0  # simulated seconds per wall second (HEARTBEAT at 4 Hz wall)
PASSPHRASE = "xrae-formation"
# ftp: MAVProxy's default set has it, and its parameter download tries MAVFTP first.
MODULES = "cmdlong,ftp,link,param,signing,wp,fence,rally"


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def reader(stream, lines: queue.Queue) -> None:
    for line in iter(stream.readline, ""):
        lines.put(line.rstrip("\n"))


class Session:
    """MAVProxy's console and the simulation loop, stepped while waiting."""

    def __init__(self, proc: subprocess.Popen, lines: queue.Queue, loop: SimulationLoop):
        self.proc, self.lines, self.loop = proc, lines, loop
        self.seen: list[str] = []
        self.detected_at = math.nan  # wall time all four vehicles were detected [s]

    def type(self, command: str) -> None:
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def wait(self, done: Callable[[str], bool], timeout_s: float = WAIT_S) -> str | None:
        """Step the loop until a console line satisfies ``done``; that line, or None."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.loop.step()
            while not self.lines.empty():
                line = self.lines.get()
                self.seen.append(line)
                if done(line):
                    return line
        return None

    def run_for(self, wall_s: float) -> None:
        self.wait(lambda _line: False, wall_s)

    def log(self) -> str:
        return "\n".join(self.seen[-30:])


@pytest.fixture
def session(tmp_path, request):
    """A MAVProxy session; ``request.param`` = (vehicles' key, MAVProxy's passphrase)."""
    exe = installed_script("mavproxy.py", "MAVProxy")
    vehicle_key, mavproxy_passphrase = getattr(request, "param", (None, None))
    port = free_udp_port()
    env = {**os.environ, "HOME": str(tmp_path), "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, exe, f"--master=udpin:127.0.0.1:{port}", "--no-state",
         f"--default-modules={MODULES}", "--source-system=255"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, cwd=tmp_path, env=env,
    )
    lines: queue.Queue = queue.Queue()
    thread = threading.Thread(target=reader, args=(proc.stdout, lines), daemon=True)
    thread.start()
    op = paper_operating_point(height_m=100.0)
    plant = LinearPlant(op, 4, 100.0, elevator_limits_rad=LIMITS_RAD)
    udp = UdpGroundLink(gcs_port=port)
    loop = SimulationLoop(plant, paper_laws(op, LIMITS_RAD),
                          LoopConfig(50.0, gcs_telemetry=True, realtime_factor=REALTIME_FACTOR,
                                     signing_key=vehicle_key),
                          ground=[udp])
    s = Session(proc, lines, loop)
    if mavproxy_passphrase is not None:
        s.type(f"signing key {mavproxy_passphrase}")
    try:
        assert s.wait(lambda line: "Detected vehicle 4:1" in line), s.log()
        s.detected_at = time.monotonic()
        yield s
    finally:
        loop.close()
        proc.stdin.close()  # EOF on its console: MAVProxy shuts down by itself
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()  # only the process this fixture started
            proc.wait(timeout=5)
        thread.join(timeout=5)
        proc.stdout.close()


def link_report(s: Session) -> tuple[int, int, float]:
    """(packets, lost, loss %) of MAVProxy's ``link`` command."""
    s.type("link")
    line = s.wait(lambda line: "% loss" in line)
    assert line is not None, s.log()
    m = re.search(r"\((\d+) packets, .*?, (\d+) lost, ([\d.]+)% loss", line)
    assert m is not None, line
    return int(m[1]), int(m[2]), float(m[3])


def test_lossless_run_shows_no_loss(session):
    # One sequence number per link: the ground station sees 0, 1, 2, ... of each vehicle
    # (a counter shared with the onboard link showed 98.8 % loss).
    session.run_for(2.0)
    packets, lost, loss_pct = link_report(session)
    assert packets > 500  # 4 vehicles x ~27 frames per simulated second, 8 s simulated
    assert (lost, loss_pct) == (0, 0.0)


def test_mavproxy_commands_one_vehicle(session):
    session.type("vehicle 3")
    session.type("long DO_CHANGE_ALTITUDE 120 0")
    assert session.wait(lambda line: "DO_CHANGE_ALTITUDE: ACCEPTED" in line), session.log()
    session.run_for(0.5)
    loop = session.loop
    assert [law.references[0] for law in loop.laws] == [100.0, 100.0, 120.0, 100.0]
    counters = loop.counters()["vehicles"]
    assert [counters[i]["command_long_accepted"] for i in "1234"] == [0, 0, 1, 0]
    assert counters["1"]["wrong_target"] >= 1  # vehicle 1 saw the command and filtered it
    assert loop.counters()["ground"]["udp0"]["received"] >= 1


def test_param_set_of_a_writable_parameter_takes_effect(session):
    assert session.wait(lambda line: "Received 12 parameters" in line), session.log()
    # MAVProxy targets the first vehicle whose HEARTBEAT it read; name it, so that the
    # write goes to vehicle 1 however the four first datagrams were ordered
    session.type("vehicle 1")
    session.type("param set XRAE_FS_TOUT 0.8")
    session.run_for(1.0)
    session.type("param show XRAE_FS_TOUT")
    line = session.wait(lambda line: line.rstrip().endswith(tuple("0123456789"))
                        and "XRAE_FS_TOUT" in line)
    assert line is not None, session.log()
    assert float(line.split()[-1]) == pytest.approx(0.8, abs=1e-6)  # float32 on the wire
    # The watchdog of vehicle 1 (MAVProxy's target) uses it; the others keep 0.5 s.
    timeouts = [v.watchdog.settings.timeout_s for v in session.loop.path.vehicles]
    assert timeouts == [pytest.approx(0.8, abs=1e-6), 0.5, 0.5, 0.5]
    assert "invalid returned value" not in "\n".join(session.seen)
    # A read-only parameter answers with its unchanged value.
    session.type("param set XRAE_CTRL_HZ 10")
    session.run_for(1.0)
    assert session.loop.path.vehicles[0].params.get("XRAE_CTRL_HZ").value == 50.0
    assert session.loop.path.vehicles[0].stats.param_set_refused == 1


def test_mode_is_named_and_parameters_come_at_once(session):
    # HEARTBEAT in PX4's mode layout with MAV_AUTOPILOT_PX4: pymavlink names the mode
    # (it showed Mode(393216) with MAV_AUTOPILOT_GENERIC).
    assert session.wait(lambda line: "Received 12 parameters" in line), session.log()
    waited_s = time.monotonic() - session.detected_at
    text = "\n".join(session.seen)
    # MAVProxy announces it (after its prompt, which names it too: "OFFBOARD> Mode OFFBOARD").
    assert any(line.endswith("Mode OFFBOARD") for line in session.seen), session.log()
    assert "Mode(" not in text
    assert "GPS lock at 100 meters" in text  # GPS_RAW_INT's 3D fix at the run's 100 m
    # MAVFTP is answered with a Nak (UnknownCommand): MAVProxy falls back to PARAM_REQUEST_LIST
    # at once instead of waiting out 3-5 s of "FTP: request timed out".
    assert "FTP: request timed out" not in text, session.log()
    # MAVProxy checks its parameters at 1 Hz: the first check tries FTP (Nak at once), the
    # next fetches the list; measured 1.98-2.03 s. Without the Nak no parameter came
    # within WAIT_S (10 s, measured).
    assert waited_s < 3.0, (waited_s, session.log())
    naks = [v.unsupported.get("MSG_FILE_TRANSFER_PROTOCOL", 0) for v in session.loop.path.vehicles]
    assert naks[0] >= 1  # vehicle 1, MAVProxy's target, was asked (and answered)
    # A mode the testbed does not fly is refused cleanly.
    session.type("long DO_SET_MODE 1 4")  # PX4 AUTO
    assert session.wait(lambda line: "DO_SET_MODE: UNSUPPORTED" in line), session.log()


def test_empty_mission_fence_and_rally_are_answered(session):
    for kind, word in (("wp", "waypoints"), ("fence", "fence items"), ("rally", "rally items")):
        session.type(f"{kind} list")
        line = session.wait(lambda line, word=word: f"Requesting 0 {word}" in line)
        assert line is not None, session.log()
    assert "fence breach" not in "\n".join(session.seen)


KEY = key_from_passphrase(PASSPHRASE)


@pytest.mark.parametrize("session", [(KEY, PASSPHRASE)], indirect=True)
def test_signed_mavproxy_with_the_same_passphrase_commands(session):
    packets, lost, _ = link_report(session)
    assert packets > 0 and lost == 0
    session.type("vehicle 2")
    session.type("long DO_CHANGE_ALTITUDE 130 0")
    assert session.wait(lambda line: "DO_CHANGE_ALTITUDE: ACCEPTED" in line), session.log()
    session.run_for(0.5)
    assert session.loop.laws[1].references[0] == 130.0
    c = session.loop.counters()["vehicles"]["2"]
    assert c["signing_good"] > 0
    assert c["signing_bad_signature"] == 0


@pytest.mark.parametrize("session", [(KEY, None)], indirect=True)
def test_unsigned_mavproxy_is_refused(session):
    session.type("vehicle 2")
    session.type("long DO_CHANGE_ALTITUDE 130 0")
    session.run_for(3.0)
    assert not any("COMMAND_ACK" in line for line in session.seen), session.log()
    assert session.loop.laws[1].references[0] == 100.0
    c = session.loop.counters()
    assert c["vehicles"]["2"]["signing_unsigned_rejected"] >= 1
    assert c["vehicles"]["2"]["command_long_accepted"] == 0
    assert c["rejected"]["unsigned"] >= 4  # every vehicle hears and refuses it
