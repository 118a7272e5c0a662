"""A stock MAVProxy (from PyPI) as the ground station over UDP on loopback."""

from __future__ import annotations

import os
import queue
import shutil
import socket
import subprocess
import sys
import threading
import time

import pytest

from xrae_jsbsim.mavlink import UdpGroundLink
from xrae_jsbsim.plants.linear_plant import LinearPlant, paper_operating_point
from xrae_jsbsim.sim.laws import paper_laws
from xrae_jsbsim.sim.loop import SimulationLoop

pytestmark = [pytest.mark.network, pytest.mark.slow]

LIMITS_RAD = (-0.349, 0.349)
WALL_LIMIT_S = 40.0  # the whole exchange must finish within this wall time
REALTIME_FACTOR = 4.0  # simulated seconds per wall second (HEARTBEAT at 4 Hz wall)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def reader(stream, lines: queue.Queue) -> None:
    for line in iter(stream.readline, ""):
        lines.put(line.rstrip("\n"))


@pytest.fixture
def mavproxy(tmp_path):
    exe = shutil.which("mavproxy.py")
    if exe is None:
        pytest.skip("mavproxy.py not installed (pip install mavproxy)")
    port = free_udp_port()
    env = {**os.environ, "HOME": str(tmp_path), "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, exe, f"--master=udpin:127.0.0.1:{port}", "--no-state",
         "--default-modules=cmdlong", "--source-system=255"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, cwd=tmp_path, env=env,
    )
    lines: queue.Queue = queue.Queue()
    thread = threading.Thread(target=reader, args=(proc.stdout, lines), daemon=True)
    thread.start()
    try:
        yield port, proc, lines
    finally:
        proc.stdin.close()  # EOF on its console: MAVProxy shuts down by itself
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()  # only the process this fixture started
            proc.wait(timeout=5)
        thread.join(timeout=5)
        proc.stdout.close()


def test_mavproxy_sees_four_vehicles_and_commands_one(mavproxy):
    port, proc, lines = mavproxy
    op = paper_operating_point(height_m=100.0)
    plant = LinearPlant(op, 4, 100.0, elevator_limits_rad=LIMITS_RAD)
    udp = UdpGroundLink(gcs_port=port)
    loop = SimulationLoop(plant, paper_laws(op, LIMITS_RAD), 50.0, gcs_telemetry=True,
                          ground=[udp], realtime_factor=REALTIME_FACTOR)
    seen: list[str] = []
    detected: set[int] = set()
    sent_command = False
    acked = False
    start = time.monotonic()
    try:
        while time.monotonic() - start < WALL_LIMIT_S:
            loop.step()
            while not lines.empty():
                line = lines.get()
                seen.append(line)
                if "Detected vehicle" in line:
                    detected.add(int(line.split("Detected vehicle ")[1].split(":")[0]))
                if "Got COMMAND_ACK: DO_CHANGE_ALTITUDE: ACCEPTED" in line:
                    acked = True
            if detected >= {1, 2, 3, 4} and not sent_command:
                proc.stdin.write("vehicle 3\nlong DO_CHANGE_ALTITUDE 120 0\n")
                proc.stdin.flush()
                sent_command = True
            if acked and loop.laws[2].references[0] == 120.0:
                break
    finally:
        loop.close()
    log = "\n".join(seen[-30:])
    assert detected == {1, 2, 3, 4}, log  # system ids 1-4, component 1
    assert acked, log
    # Only agent 3's height reference changed, and only vehicle 3 accepted a command.
    assert [law.references[0] for law in loop.laws] == [100.0, 100.0, 120.0, 100.0]
    counters = loop.counters()["vehicles"]
    assert [counters[i]["command_long_accepted"] for i in "1234"] == [0, 0, 1, 0]
    assert counters["1"]["wrong_target"] >= 1  # vehicle 1 saw the command and filtered it
    assert udp.received >= 1
    assert udp.sent > 0
