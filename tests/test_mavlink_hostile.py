"""A hostile process on the same host: forged, replayed and misplaced frames change nothing.

The documented secure settings for UDP runs (docs/mavlink.md, "Signing"):
a signing key on every endpoint, the UDP ground link taking datagrams only
from the ground station's address. A separate Python process, using stock
pymavlink only, binds the ground-station port (as any local process can
while no ground station runs), captures the vehicles' signed telemetry and
sends forged unsigned actuator frames and ground commands, frames signed
with a wrong key, an actuator frame with ``time_usec = 1e15`` and replays of
captured signed frames; a second socket on another port sends the same
forgeries. The flight must equal an undisturbed run (heights within 1e-6 m;
they are in fact bit-identical) and every frame must be counted.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from xrae_jsbsim.mavlink import UdpGroundLink
from xrae_jsbsim.mavlink.network import agent, vehicle
from xrae_jsbsim.mavlink.protocol import AGENT_COMPID, Endpoint, mavlink2
from xrae_jsbsim.mavlink.signing import key_from_passphrase
from xrae_jsbsim.plants.linear_plant import LinearPlant, paper_operating_point
from xrae_jsbsim.sim.laws import paper_laws
from xrae_jsbsim.sim.loop import LoopConfig, SimulationLoop

M = mavlink2
LIMITS_RAD = (-0.349, 0.349)
CONTROL_HZ = 50.0
KEY = key_from_passphrase("xrae-formation")
HEIGHT_TOL_M = 1e-6  # the bound; rejected frames leave no trace, so in fact 0
WALL_LIMIT_S = 25.0
MIN_TICKS = 500  # 10 s simulated

ATTACKER = textwrap.dedent("""
    import hashlib, json, socket, sys, time
    from pymavlink.dialects.v20 import common as M
    gcs_port, secure = int(sys.argv[1]), sys.argv[2] == "1"
    listen = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listen.bind(("127.0.0.1", gcs_port))       # the ground station's address
    listen.settimeout(10.0)
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    other.bind(("127.0.0.1", 0))               # any other address
    captured, vehicles_at = [], None
    while len(captured) < 40:                  # the vehicles' own (signed) frames
        data, vehicles_at = listen.recvfrom(65535)
        captured.append(data)
    def mav(sysid, compid, key=None):
        m = M.MAVLink(None, sysid, compid)
        if key is not None:
            m.signing.secret_key, m.signing.sign_outgoing = key, True
            m.signing.timestamp = int((time.time() - 1420070400) * 1e5)
        return m
    rogue = mav(255, 190)
    wrong = mav(255, 190, hashlib.sha256(b"not-the-key").digest())
    sent = {"actuators": 0, "commands": 0, "wrong_key": 0, "future": 0, "replays": 0,
            "other_address": 0}
    for k in range(30):
        for i in (1, 2, 3, 4):
            sact = M.MAVLink_set_actuator_control_target_message(
                0, 0, i, 1, [1.0, 1.0, 1.0, 1.0, 0, 0, 0, 0])
            listen.sendto(sact.pack(mav(i, 191)), vehicles_at)
            sent["actuators"] += 1
            future = M.MAVLink_set_actuator_control_target_message(
                10**15, 0, i, 1, [0.0, 1.0, 0.0, 1.0, 0, 0, 0, 0])
            listen.sendto(future.pack(mav(i, 191)), vehicles_at); sent["future"] += 1
            if secure:
                cmd = M.MAVLink_command_long_message(i, 1, M.MAV_CMD_DO_CHANGE_ALTITUDE, 0,
                                                     400.0, 0, 0, 0, 0, 0, 0)
                listen.sendto(cmd.pack(rogue), vehicles_at); sent["commands"] += 1
                listen.sendto(cmd.pack(wrong), vehicles_at); sent["wrong_key"] += 1
                other.sendto(cmd.pack(rogue), vehicles_at); sent["other_address"] += 1
            other.sendto(sact.pack(mav(i, 191)), vehicles_at); sent["other_address"] += 1
        time.sleep(0.01)
    if secure:
        for frame in captured:                  # each captured frame, twice
            listen.sendto(frame, vehicles_at)
            listen.sendto(frame, vehicles_at)
            sent["replays"] += 2
    print(json.dumps(sent), flush=True)
""")


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def make_loop(key: bytes | None, ground: list) -> SimulationLoop:
    op = paper_operating_point(height_m=100.0)
    plant = LinearPlant(op, 4, 100.0, elevator_limits_rad=LIMITS_RAD)
    plant.apply_w_impulse(1, 1.0)  # something to regulate
    return SimulationLoop(plant, paper_laws(op, LIMITS_RAD),
                          LoopConfig(CONTROL_HZ, gcs_telemetry=True, signing_key=key),
                          ground=ground)


def attacked_run(secure: bool) -> tuple[SimulationLoop, dict[str, int]]:
    port = free_udp_port()
    udp = UdpGroundLink(gcs_port=port)
    loop = make_loop(KEY if secure else None, [udp])
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # stock pymavlink only
    proc = subprocess.Popen([sys.executable, "-c", ATTACKER, str(port), "1" if secure else "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    start = time.monotonic()
    try:
        while time.monotonic() - start < WALL_LIMIT_S:
            loop.step()
            time.sleep(0.002)  # ~2 ms a tick: the attacker runs while the aircraft fly
            if proc.poll() is not None and round(loop.time_s * CONTROL_HZ) >= MIN_TICKS:
                break
        for _ in range(10):  # take in what is still queued in the socket
            loop.step()
    finally:
        loop.close()
        if proc.poll() is None:
            proc.kill()  # only the process this test started
        out, err = proc.communicate(timeout=5)
    assert proc.returncode == 0, err
    return loop, json.loads(out.strip().splitlines()[-1])  # the attacker's own tally


def undisturbed(secure: bool, n_ticks: int) -> SimulationLoop:
    loop = make_loop(KEY if secure else None, [])
    for _ in range(n_ticks):
        loop.step()
    return loop


@pytest.mark.network
@pytest.mark.slow
def test_hostile_process_changes_nothing_with_the_secure_settings():
    loop, sent = attacked_run(secure=True)
    rec = loop.record()
    ref = undisturbed(True, rec.time_s.size).record()
    assert np.max(np.abs(rec.height_m - ref.height_m)) <= HEIGHT_TOL_M
    np.testing.assert_array_equal(rec.controls, ref.controls)
    assert not rec.failsafe.any()
    assert [law.references[0] for law in loop.laws] == [100.0] * 4  # no DO_CHANGE_ALTITUDE
    c = loop.counters()
    r = c["rejected"]
    n = 4  # vehicles: every datagram on the shared ground channel reaches all four
    assert r["wrong_source_address"] == sent["other_address"]
    assert r["unsigned"] == n * (sent["actuators"] + sent["future"] + sent["commands"])
    assert r["bad_signature"] == n * sent["wrong_key"]
    # Each captured frame twice: the second copy is a replay for every vehicle; the
    # first is one for none (a stream the vehicle never heard) or it is its own frame.
    assert r["replay"] >= n * sent["replays"] // 2
    assert r["wrong_source"] > 0  # a vehicle's own frames sent back to it
    for i in "1234":
        assert c["vehicles"][i]["commands_accepted"] == rec.time_s.size  # only its agent's
        assert c["vehicles"][i]["command_long_accepted"] == 0


@pytest.mark.network
@pytest.mark.slow
def test_without_signing_actuator_frames_on_the_ground_link_have_no_effect():
    loop, sent = attacked_run(secure=False)
    rec = loop.record()
    ref = undisturbed(False, rec.time_s.size).record()
    assert np.max(np.abs(rec.height_m - ref.height_m)) <= HEIGHT_TOL_M
    assert not rec.failsafe.any()
    r = loop.counters()["rejected"]
    assert r["wrong_link"] == 4 * (sent["actuators"] + sent["future"])
    assert r["wrong_source_address"] == sent["other_address"]


@pytest.mark.slow
def test_a_future_time_usec_on_the_onboard_link_is_never_adopted():
    """One frame stamped 1e15 us put a vehicle in failsafe for the rest of a run."""
    ref = undisturbed(False, 200).record()
    loop = make_loop(None, [])
    companion = Endpoint(3, AGENT_COMPID)  # a buggy or forged companion on vehicle 3's bus
    for k in range(200):
        if k in (20, 21, 22):
            frame = companion.encode(M.MAVLink_set_actuator_control_target_message(
                10**15, 0, 3, 1, [0.0, 1.0, 0.0, 1.0, 0, 0, 0, 0]), loop.time_s)
            loop.network.send_to(agent(3), vehicle(3), frame, loop.time_s)
        loop.step()
    rec = loop.record()
    np.testing.assert_array_equal(rec.height_m, ref.height_m)
    assert not rec.failsafe.any()
    c = loop.counters()
    assert c["vehicles"]["3"]["commands_future"] == 3
    assert c["vehicles"]["3"]["commands_out_of_order"] == 0
    assert c["rejected"]["future_time"] == 3
