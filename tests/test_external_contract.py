"""The agent contract seen by agents written from docs/mavlink.md ("External agents").

Short runs on the linear plant: a plain pymavlink ``mavutil`` agent without
``MAVLINK20`` (it speaks MAVLink 1) is told why the port refuses it.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
FIG7 = ROOT / "scenarios" / "paper_fig7_link_loss.toml"
#: Bound on a run of these tests [s of wall time].
RUN_TIMEOUT_S = 120.0

#: A plain pymavlink agent as a newcomer writes it: mavutil, its token in AUTH_KEY and a
#: HEARTBEAT each 0.2 s for at most argv[3] s (the test stops it
#: when the run has ended). Without MAVLINK20 in its environment
#: mavutil speaks MAVLink 1.
_MAVUTIL_AGENT = r"""
import sys, time
from pymavlink import mavutil
port, token_file, wall_s = int(sys.argv[1]), sys.argv[2], float(sys.argv[3])
token = dict(l.split() for l in open(token_file))["1"]
m = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1,
                               source_component=191)
end = time.monotonic() + wall_s
while time.monotonic() < end:
    m.mav.auth_key_send(token.encode("ascii"))
    m.mav.heartbeat_send(18, 8, 0, 0, 4)
    time.sleep(0.2)
"""


def _clean_env() -> dict[str, str]:
    """The environment of a newcomer's shell: no MAVLINK20, no MAVLINK_DIALECT."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("MAVLINK")}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env["PYTHONUNBUFFERED"] = "1"
    return env


@pytest.mark.network
@pytest.mark.slow
def test_a_mavlink1_mavutil_agent_is_told_to_set_mavlink20_within_the_timeout(tmp_path: Path):
    connect_timeout_s = 3.0
    tokens = tmp_path / "tokens"
    run = subprocess.Popen(
        [sys.executable, "-m", "xrae_jsbsim.cli", "run", str(FIG7), "--plant", "linear",
         "--agents", "external", "--agent-port-base", "0", "--agent-token-file", str(tokens),
         "--connect-timeout", str(connect_timeout_s), "--out", str(tmp_path / "out")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_clean_env())
    agent = None
    try:
        assert run.stdout is not None
        port = None
        for line in run.stdout:  # the run prints its ports, then the token file, then waits
            m = re.match(r"agent 1: udp 127\.0\.0\.1:(\d+) ", line)
            if m:
                port = int(m[1])
            if line.startswith("agent tokens: "):
                break
        assert port is not None
        started = time.monotonic()
        agent = subprocess.Popen(
            [sys.executable, "-c", _MAVUTIL_AGENT, str(port), str(tokens),
             str(connect_timeout_s + 2.0)],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=_clean_env())
        _, err = run.communicate(timeout=RUN_TIMEOUT_S)
        waited_s = time.monotonic() - started
    finally:
        for p in (run, agent):
            if p is not None and p.poll() is None:
                p.kill()
                p.communicate()
    print(err, f"waited {waited_s:.2f} s")
    assert run.returncode == 2, err  # the CLI's exit code of bad input (XraeError)
    # The run gave up after its timeout, not later: 3 s plus the start of the process
    # and the flush of the summary (measured 3.46 s, 28 frames; 5 s of slack for a loaded machine).
    assert waited_s < connect_timeout_s + 5.0, waited_s
    hint = [line for line in err.splitlines() if line.startswith("agent 1 (port ")]
    assert len(hint) == 1, err
    m = re.fullmatch(r"agent 1 \(port (\d+)\): received (\d+) MAVLink 1 frames from "
                     r"127\.0\.0\.1:(\d+): set MAVLINK20=1 \(pymavlink's mavutil speaks "
                     r"MAVLink 1 unless it is set\)", hint[0])
    assert m, hint[0]
    assert int(m[1]) == port
    # Two frames each 0.2 s for at most the 3 s the port waited (measured 28): at least
    # two rounds (the agent's start-up of pymavlink may eat most of the 3 s on a loaded
    # machine), and no more than 2 x (3 s / 0.2 s + 2) were sent before the run gave up.
    assert 4 <= int(m[2]) <= 2 * (connect_timeout_s / 0.2 + 2), m[2]
    # The other agents never sent anything: named as missing, with no MAVLink 1 line.
    assert re.search(r"agents 1 \(port \d+\), 2 \(port \d+\), 3 \(port \d+\), 4 \(port "
                     r"\d+\) did not identify within 3 s", err), err


def test_the_guard_counts_mavlink1_frames_by_sender_and_names_them_most_first():
    from pymavlink.dialects.v10 import common as mavlink1
    from pymavlink.dialects.v20 import common as mavlink2

    from xrae_jsbsim.mavlink.protocol import Endpoint
    from xrae_jsbsim.sim.port_guard import MAVLINK1_HINT, PortGuard

    guard = PortGuard(1, "0" * 32, False, Endpoint(1, 1))
    v1 = bytes(mavlink1.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3).pack(
        mavlink1.MAVLink(None, srcSystem=1, srcComponent=191)))
    v2 = bytes(mavlink2.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3).pack(
        mavlink2.MAVLink(None, srcSystem=1, srcComponent=191)))
    assert v1[0] == 0xFE and v2[0] == 0xFD
    assert guard.mavlink1_hint() is None
    for _ in range(3):
        assert not guard.admit(v1, ("127.0.0.1", 5001), 0.0)
    assert not guard.admit(v1, ("127.0.0.1", 5002), 0.0)
    assert not guard.admit(v2, ("127.0.0.1", 5003), 0.0)  # MAVLink 2 without token: not v1
    assert not guard.admit(b"\xfe\x00", ("127.0.0.1", 5004), 0.0)  # a short v1 start too
    assert guard.mavlink1 == {"127.0.0.1:5001": 3, "127.0.0.1:5002": 1, "127.0.0.1:5004": 1}
    assert guard.mavlink1_hint() == (
        "received 3 MAVLink 1 frames from 127.0.0.1:5001, 1 MAVLink 1 frame from "
        f"127.0.0.1:5002, 1 MAVLink 1 frame from 127.0.0.1:5004: {MAVLINK1_HINT}")
    reasons = {c["reason"] for c in guard.claimants()}
    assert reasons == {"not_mavlink2", "missing_token"}


def _param_list(params: list[tuple[str, float]]) -> dict[str, float]:
    """PARAM_REQUEST_LIST through an agent port serving ``params``: its PARAM_VALUE answers."""
    import socket

    from pymavlink.dialects.v20 import common as mavlink2

    from controllers.interface import References
    from xrae_jsbsim.mavlink.network import Network
    from xrae_jsbsim.sim.external import ExternalAgent, ExternalSettings

    net = Network(1, [], with_gcs=True)
    for link in net.links():
        link.sink = lambda t, f: None
    port = ExternalAgent(1, net, ExternalSettings(port_base=0, tick_timeout_s=0.05), params,
                         References(300.0, 30.0), frozenset({"height"}))
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(("127.0.0.1", 0))
        sock.settimeout(2.0)
        mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=191)
        for msg in (mavlink2.MAVLink_auth_key_message(port.token.encode("ascii")),
                    mavlink2.MAVLink_param_request_list_message(1, 1)):
            sock.sendto(bytes(msg.pack(mav)), ("127.0.0.1", port.port))
        deadline = time.monotonic() + 2.0
        while port.stats.param_requests == 0 and time.monotonic() < deadline:
            port._drain(-1, 0.0)
            time.sleep(0.01)
        parser = mavlink2.MAVLink(None)
        got: dict[str, float] = {}
        while len(got) < len(params):
            msg = parser.parse_char(sock.recv(2048))
            got[msg.param_id] = msg.param_value
        return got
    finally:
        sock.close()
        port.close()


@pytest.mark.network
def test_the_agent_port_serves_the_travel_of_every_surface_with_the_channel_signs():
    from controllers.interface import References
    from xrae_jsbsim.mavlink.protocol import ChannelMap
    from xrae_jsbsim.sim.external import agent_parameters

    # Distinct, asymmetric travel (float32-exact: PARAM_VALUE carries a float32).
    ch = ChannelMap(elevator_rad=(-0.25, 0.375), aileron_rad=(-0.3125, 0.125),
                    rudder_rad=(-0.0625, 0.5))
    params = agent_parameters(1, 1, [], 40.0, 0.5, 0.1, ch, (0.0, 0.5, 0.0),
                              References(300.0, 30.0))
    got = _param_list(params)
    travel = {name: got[name] for name in ("XRAE_ELEV_MIN", "XRAE_ELEV_MAX", "XRAE_AIL_MIN",
                                           "XRAE_AIL_MAX", "XRAE_RUD_MIN", "XRAE_RUD_MAX")}
    assert travel == {"XRAE_ELEV_MIN": -0.25, "XRAE_ELEV_MAX": 0.375, "XRAE_AIL_MIN": -0.3125,
                      "XRAE_AIL_MAX": 0.125, "XRAE_RUD_MIN": -0.0625, "XRAE_RUD_MAX": 0.5}
    # The documented channel signs (docs/mavlink.md, "External agents"): roll +1 = aileron
    # at XRAE_AIL_MAX, pitch +1 = elevator at XRAE_ELEV_MIN, yaw +1 = rudder at XRAE_RUD_MIN,
    # and -1 the other limit; exact (the map multiplies by +/-1).
    assert ch.to_surfaces(1.0, 1.0, 1.0, 0.5)[:3] == (
        travel["XRAE_ELEV_MIN"], travel["XRAE_AIL_MAX"], travel["XRAE_RUD_MIN"])
    assert ch.to_surfaces(-1.0, -1.0, -1.0, 0.5)[:3] == (
        travel["XRAE_ELEV_MAX"], travel["XRAE_AIL_MIN"], travel["XRAE_RUD_MAX"])


def test_a_positive_surface_moves_the_native_aircraft_as_the_agent_contract_says():
    import numpy as np

    from xrae_jsbsim.plants.registry import make_plant
    from xrae_jsbsim.sim.runner import operating_point
    from xrae_jsbsim.sim.scenario import load_scenario
    from xrae_jsbsim.states import AILERON, ELEVATOR, PHI, PSI, RUDDER, THETA

    op = operating_point(load_scenario(FIG7, []), "native")
    moved = {}
    for k in (ELEVATOR, AILERON, RUDDER):
        plant = make_plant("native", op, 1, 120.0)
        x0 = plant.states()[0]
        u = np.array([[op.elevator_rad, 0.0, 0.0, op.throttle]])
        u[0, k] += np.deg2rad(2.0)  # +2 deg from trim, held 0.25 s
        plant.set_controls(u)
        plant.step(30)
        moved[k] = np.rad2deg(plant.states()[0] - x0)
    # Measured: elevator dtheta -2.07 deg; aileron dphi +2.59 deg (adverse yaw dpsi -0.69);
    # rudder dpsi -1.32 deg (and dphi -1.04 through the sideslip). Bounds at a quarter of
    # the measured figures: the signs are the claim, not the magnitudes.
    assert moved[ELEVATOR][THETA] < -0.5   # positive elevator: nose down
    assert moved[AILERON][PHI] > 0.6       # positive aileron: rolls right
    assert moved[RUDDER][PSI] < -0.3       # positive rudder: nose left


def _start_run(tmp_path: Path, overrides: list[str], connect_timeout_s: float
               ) -> tuple[subprocess.Popen[str], dict[int, int], Path]:
    """``xrae-jsbsim run FIG7 --plant linear --agents external`` on ephemeral ports: the
    process, its agent ports (agent id -> port) and its token file, once written."""
    tokens = tmp_path / "tokens"
    run = subprocess.Popen(
        [sys.executable, "-m", "xrae_jsbsim.cli", "run", str(FIG7), "--plant", "linear",
         "--agents", "external", "--agent-port-base", "0", "--agent-token-file", str(tokens),
         "--connect-timeout", str(connect_timeout_s), "--out", str(tmp_path / "out"),
         *[a for o in overrides for a in ("--set", o)]],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_clean_env())
    assert run.stdout is not None
    ports: dict[int, int] = {}
    for line in run.stdout:  # the run prints its ports, then the token file, then waits
        m = re.match(r"agent (\d+): udp 127\.0\.0\.1:(\d+) ", line)
        if m:
            ports[int(m[1])] = int(m[2])
        if line.startswith("agent tokens: "):
            break
    return run, ports, tokens


@pytest.mark.network
@pytest.mark.slow
def test_both_reference_agents_exit_0_on_the_end_of_run_signal(tmp_path: Path,
                                                              agent_law_file: Any):
    overrides = ["duration_s=1.0", "disturbances.impulses=[]", "comms.cuts=[]"]  # 1 s of it
    laws = agent_law_file(FIG7, "linear", overrides)
    run, ports, tokens = _start_run(tmp_path, overrides, 60.0)
    agents: list[subprocess.Popen[str]] = []
    try:
        assert sorted(ports) == [1, 2, 3, 4]
        for i, port in ports.items():  # agents 1, 2: xrae-jsbsim agent; 3, 4: the example
            common = ["--id", str(i), "--port", str(port), "--idle-exit", "60",
                      "--token-file", str(tokens)]
            cmd = ([sys.executable, "-m", "xrae_jsbsim.cli", "agent", str(FIG7), "--plant",
                    "linear", *[a for o in overrides for a in ("--set", o)], *common,
                    "--design-file", str(laws)]
                   if i <= 2 else
                   [sys.executable, str(ROOT / "examples" / "pymavlink_agent.py"), *common])
            agents.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                           text=True, env=_clean_env() | {"MAVLINK20": "1"}))
        _, err = run.communicate(timeout=RUN_TIMEOUT_S)
        assert run.returncode == 0, err
        ended = time.monotonic()
        # --idle-exit 60: an agent that exits within 15 s of the run's end was told (the
        # measured exits are under 0.1 s; 15 s leaves room for a loaded machine).
        results = [a.communicate(timeout=15.0) for a in agents]
        exit_s = time.monotonic() - ended
    finally:
        for p in (run, *agents):
            if p.poll() is None:
                p.kill()
                p.communicate()
    print(f"agents exited {exit_s:.2f} s after the run")
    assert [a.returncode for a in agents] == [0, 0, 0, 0], results
    for i, (a_out, a_err) in enumerate(results, start=1):
        assert f"agent {i}: the run ended" in a_out + a_err, (a_out, a_err)


@pytest.mark.network
def test_the_initial_references_have_names_apart_from_the_vehicles_and_old_aliases():
    from controllers.interface import References
    from xrae_jsbsim.mavlink.protocol import ChannelMap
    from xrae_jsbsim.sim.external import DEPRECATED_ALIASES, agent_parameters

    params = agent_parameters(2, 4, [1, 3], 40.0, 0.5, 0.1, ChannelMap(), (0.0, 0.5, 0.0),
                              References(312.5, 27.25))  # float32-exact
    got = _param_list(params)
    assert got["XRAE_HREF_INIT"] == 312.5 and got["XRAE_VREF_INIT"] == 27.25
    # The old names answer the same values for one release, after every other parameter
    # (an agent that reads by index sees the other indices unchanged by the aliases).
    assert DEPRECATED_ALIASES == {"XRAE_H_REF": "XRAE_HREF_INIT", "XRAE_V_REF": "XRAE_VREF_INIT"}
    assert [name for name, _ in params[-2:]] == ["XRAE_H_REF", "XRAE_V_REF"]
    assert got["XRAE_H_REF"] == 312.5 and got["XRAE_V_REF"] == 27.25
    # The port serves no vehicle name: "XRAE_HREF" / "XRAE_VREF" always mean the
    # vehicle's references in force (mavlink/vehicle.py's table).
    assert "XRAE_HREF" not in got and "XRAE_VREF" not in got
