"""External agents: separate processes over MAVLink on UDP, lockstep (sim/external.py)."""

from __future__ import annotations

import os
import re
import select
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from xrae_jsbsim.faults import AGENT_LOST, FAILSAFE_ENTRY
from xrae_jsbsim.mavlink.network import Network
from xrae_jsbsim.mavlink.protocol import Endpoint
from xrae_jsbsim.sim.external import ExternalAgent, ExternalSettings, References, frame_msgid
from xrae_jsbsim.sim.runner import run_scenario
from xrae_jsbsim.sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
FIG7 = ROOT / "scenarios" / "paper_fig7_link_loss.toml"
CONSENSUS = ROOT / "examples" / "consensus_pi.toml"
#: Bound on any one external run of these tests [s of wall time].
RUN_TIMEOUT_S = 900.0


# ---------------------------------------------------------------- unit: the port
def _port(settings: ExternalSettings | None = None, key: bytes | None = None) -> ExternalAgent:
    net = Network(2, [(1, 2)], with_gcs=True)
    for link in net.links():
        link.sink = lambda t, f: None
    return ExternalAgent(1, net, settings or ExternalSettings(port_base=0, tick_timeout_s=0.05),
                         [("XRAE_AGENT_ID", 1.0), ("XRAE_NBR_MASK", 2.0)],
                         References(300.0, 30.0), frozenset({"height"}), key)


def _frame(sysid: int, compid: int, msg: Any, key: bytes | None = None) -> bytes:
    if key is not None:  # signed as the run's endpoints sign (sim-time stamps)
        return Endpoint(sysid, compid, key).encode(msg, 0.0)
    return bytes(msg.pack(mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)))


def _hb() -> Any:
    return mavlink.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3)


@pytest.mark.network
def test_the_port_takes_only_its_own_agent_and_serves_its_parameters():
    port = _port()
    intruder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mine = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    intruder.bind(("127.0.0.1", 0))
    mine.bind(("127.0.0.1", 0))
    try:
        dest = ("127.0.0.1", port.port)
        intruder.sendto(_frame(1, 1, _hb()), dest)  # system 1 but not component 191
        mine.sendto(_frame(1, 191, _hb()), dest)
        intruder.sendto(_frame(1, 191, _hb()), dest)  # the right ids, but a second address
        mine.sendto(_frame(1, 191, mavlink.MAVLink_param_request_list_message(1, 1)), dest)
        time.sleep(0.2)
        port._drain(-1, 0.0)
        assert port.present and port.peer == mine.getsockname()
        assert port.stats.rejected_senders == 2 and port.stats.param_requests == 1
        mine.settimeout(2.0)
        names = []
        for _ in range(2):
            m = mavlink.MAVLink(None).decode(bytearray(mine.recvfrom(2048)[0]))
            names.append((m.param_id, m.param_value, m.param_count))
        assert names == [("XRAE_AGENT_ID", 1.0, 2), ("XRAE_NBR_MASK", 2.0, 2)]
        # Silent for absent_after_ticks (3) ticks: lost, its address released.
        for _ in range(3):
            port.step()
        assert not port.present and port.peer is None and port.stats.losses == 1
        assert port.stats.tick_timeouts == 3
        assert port.events == ["agent 1 lost at 0.000 s (no command for 3 ticks)"]
        intruder.sendto(_frame(1, 191, _hb()), dest)  # a restarted agent from a new address
        time.sleep(0.2)
        port.step()
        assert port.present and port.peer == intruder.getsockname()
        assert port.events[-1] == "agent 1 back at 0.000 s"
    finally:
        port.close()
        intruder.close()
        mine.close()


@pytest.mark.network
def test_with_signing_the_port_takes_any_signed_sender_and_no_unsigned_one():
    key = bytes(range(32))
    port = _port(key=key)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    try:
        dest = ("127.0.0.1", port.port)
        s.sendto(_frame(1, 191, _hb()), dest)  # unsigned
        s.sendto(_frame(1, 191, _hb(), key=bytes(32)), dest)  # signed with another key
        time.sleep(0.2)
        port._drain(-1, 0.0)
        assert not port.present and port.stats.rejected_senders == 2
        s.sendto(_frame(7, 191, _hb(), key=key), dest)  # signed with the run's key
        time.sleep(0.2)
        port._drain(-1, 0.0)
        assert port.present and port.peer == s.getsockname()
    finally:
        port.close()
        s.close()


def test_frames_are_held_until_the_tick_and_telemetry_closes_it():
    port = _port()
    try:
        sent: list[bytes] = []
        port.peer = ("127.0.0.1", 9)  # discard port: sendto succeeds, nobody listens
        port._send = sent.append  # type: ignore[method-assign]
        odo = _frame(1, 1, mavlink.MAVLink_odometry_message(
            2_000_000, 1, 12, 0, 0, -300, [1, 0, 0, 0], 30, 0, 0, 0, 0, 0, [0] * 21, [0] * 21,
            0, 0, 100))
        hud = _frame(1, 1, mavlink.MAVLink_vfr_hud_message(30, 30, 300, 0, 0, 50))
        dfa = _frame(2, 191, mavlink.MAVLink_debug_float_array_message(
            1_975_000, b"XRAE_X", 2, [0.5, 0.1] + [0.0] * 56))
        port.on_frame(2.0, odo)
        port.on_frame(2.0, hud)
        port.on_frame(2.0, dfa)
        assert sent == []
        port.step()  # not present: no waiting, frames handed over in tick order
        assert [frame_msgid(f) for f in sent] == [350, 331, 74]
        assert port._t_us == 2_000_000
    finally:
        port.close()


# ---------------------------------------------------------- processes (slow)
def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


class _Run:
    """``run_scenario`` with external agents in a thread of the test; ports from ``announce``."""

    def __init__(self, scenario: Path, plant: str, overrides: Sequence[str] = (),
                 tick_timeout_s: float = 1.0) -> None:
        self.scenario = load_scenario(scenario, overrides)
        self.ports: dict[int, int] = {}
        self.result: Any = None
        self.error: BaseException | None = None
        settings = ExternalSettings(port_base=0, tick_timeout_s=tick_timeout_s,
                                    connect_timeout_s=300.0)

        self.flying = threading.Event()

        def announce(line: str) -> None:
            if " agents connected after " in line:
                self.flying.set()
                return
            m = re.match(r"agent (\d+): udp 127\.0\.0\.1:(\d+) \(system \1, component 191\)",
                         line)
            assert m, line
            self.ports[int(m[1])] = int(m[2])

        def target() -> None:
            try:
                self.result = run_scenario(self.scenario, plant, external=settings,
                                           announce=announce)
            except BaseException as exc:  # reported by join()
                self.error = exc

        self.thread = threading.Thread(target=target, daemon=True)
        self.thread.start()
        deadline = time.monotonic() + 300.0
        while len(self.ports) < self.scenario.n_agents and time.monotonic() < deadline:
            assert self.thread.is_alive(), self.error
            time.sleep(0.1)
        assert len(self.ports) == self.scenario.n_agents

    def join(self, agents: list[subprocess.Popen[str]]) -> Any:
        self.thread.join(RUN_TIMEOUT_S)
        for a in agents:  # communicate: reads and closes their stderr pipes
            try:
                a.communicate(timeout=60)
            except subprocess.TimeoutExpired:
                a.kill()
                a.communicate()
        assert not self.thread.is_alive(), "the external run did not finish in time"
        if self.error is not None:
            raise self.error
        return self.result


def _agent(kind: str, i: int, port: int, scenario: Path, plant: str,
           overrides: Sequence[str] = ()) -> subprocess.Popen[str]:
    if kind == "ours":
        cmd = [sys.executable, "-m", "xrae_jsbsim.cli", "agent", "--id", str(i), "--port",
               str(port), str(scenario), "--plant", plant, "--idle-exit", "5",
               *[a for o in overrides for a in ("--set", o)]]
    else:
        cmd = [sys.executable, str(ROOT / "examples" / "pymavlink_agent.py"), "--id", str(i),
               "--port", str(port), "--idle-exit", "5"]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=_env())


@pytest.mark.slow
@pytest.mark.network
def test_four_external_agents_reproduce_the_inprocess_fig7_run():
    run = _Run(FIG7, "native")
    agents = [_agent("ours", i, p, FIG7, "native") for i, p in run.ports.items()]
    ext = run.join(agents)
    inproc = run_scenario(load_scenario(FIG7), "native")
    assert ext.transport == "external"
    e = ext.summary["formation"]["external_agents"]
    assert e["lost"] == [] and e["tick_timeouts"] == 0 and e["lockstep"]
    # Heights within float32 resolution (1e-3 m; the agents are the in-process code in
    # other processes, fed the same frames: measured 0.0 m, the same bits).
    assert np.abs(ext.height_m - inproc.height_m).max() < 1e-3
    assert ext.counters["links"] == inproc.counters["links"]  # every link, every counter
    print(f"lockstep, 4 external agents: {e['sim_to_wall_ratio']:.2f}x real time "
          f"(30 s in {e['flight_wall_s']:.1f} s of wall time)")


@pytest.mark.slow
@pytest.mark.network
def test_the_plain_pymavlink_agent_flies_the_formation_to_its_height_demands():
    run = _Run(CONSENSUS, "native", ["duration_s=40.0"])
    agents = [_agent("pymavlink", i, p, CONSENSUS, "native") for i, p in run.ports.items()]
    f = run.join(agents).summary["formation"]
    assert f["external_agents"]["lost"] == [] and f["external_agents"]["tick_timeouts"] == 0
    # Claim (ii): the +3, +1, -1, -2 m demands of 5 s are reached: within 5 cm (5 % of
    # the smallest step) at 40 s, through the loss of link 1-2 at 20 s.
    assert f["max_abs_final_height_error_m"] < 0.05
    assert f["max_abs_final_airspeed_error_mps"] < 0.05
    # Issue 23: no figure of the scenario's design for laws the testbed cannot ask
    assert f["spectral_abscissa"] is None and f["sampled_data"] is None
    assert f["stable_design"] is None and f["stable"] in (None, False)
    assert "external agents fly their own laws" in f["null_reasons"]["spectral_abscissa"]


class _Relay:
    """A UDP relay that parks an agent process, then lets it through as a new address.

    The agent is started with ``--port`` set to :attr:`port`; its frames are dropped
    until :meth:`open`, then forwarded to the vehicle's agent port from a socket of
    the relay's own (to the port: a new address identifying as the agent, as a
    restarted agent is), and the vehicle's frames are sent back to the agent.
    :meth:`wait_ready` returns once the agent's first HEARTBEAT arrived: it has
    trimmed and designed, and flies as soon as it is let through.
    """

    def __init__(self, vehicle_port: int) -> None:
        self.vehicle = ("127.0.0.1", vehicle_port)
        self.inner = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.outer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.inner.bind(("127.0.0.1", 0))
        self.outer.bind(("127.0.0.1", 0))
        self.port = self.inner.getsockname()[1]
        self.agent: tuple[str, int] | None = None
        self._ready, self._open, self._stop = (threading.Event() for _ in range(3))
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.inner, self.outer], [], [], 0.1)
            for sock in ready:
                try:
                    frame, addr = sock.recvfrom(2048)
                except OSError:
                    return
                if sock is self.inner:
                    self.agent = addr
                    self._ready.set()
                    if self._open.is_set():
                        self.outer.sendto(frame, self.vehicle)
                elif addr == self.vehicle and self.agent is not None:
                    self.inner.sendto(frame, self.agent)

    def wait_ready(self, timeout_s: float) -> bool:
        return self._ready.wait(timeout_s)

    def open(self) -> None:
        self._open.set()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self.inner.close()
        self.outer.close()


#: Pace of the kill-and-restart run [x real time]: the kill is timed in wall time at
#: this pace (lockstep also holds the run back to its agents: measured 1.65-2.6x on a
#: loaded machine, so the kill may come earlier in the flight, never later).
KILL_RUN_REALTIME_FACTOR = 4.0


@pytest.mark.slow
@pytest.mark.network
def test_a_killed_agent_is_held_at_trim_dropped_by_its_neighbours_and_can_come_back():
    # The restarted agent 2 is started (trim and design, tens of seconds on a loaded
    # machine) before the flight, parked behind a relay, and let through 2 s of wall time
    # (at least 2 s of flight) after agent 2 was lost (killed at about 10 s): to the
    # vehicle it is a new address identifying as agent 2, as a restarted process is, and
    # the flight need not leave it time to start. 40 s of flight at 4x real time.
    r_factor = KILL_RUN_REALTIME_FACTOR
    overrides = ["duration_s=40.0", f"transport.realtime_factor={r_factor}"]
    run = _Run(FIG7, "native", overrides, tick_timeout_s=1.0)
    settings = ExternalSettings(tick_timeout_s=1.0)
    # Lockstep: the flight stands still while the port waits for the killed agent's
    # commands (tick_timeout_s for each of absent_after_ticks ticks) before it is lost.
    lost_after_s = settings.tick_timeout_s * settings.absent_after_ticks
    relay = _Relay(run.ports[2])
    try:
        agents = [_agent("ours", i, p, FIG7, "native", overrides) for i, p in run.ports.items()]
        agents.append(_agent("ours", 2, relay.port, FIG7, "native", overrides))  # restarted
        assert relay.wait_ready(300.0) and run.flying.wait(300.0)
        time.sleep(10.0 / r_factor)  # about 10 s of flight
        agents[1].kill()
        agents[1].communicate()
        time.sleep(lost_after_s + 2.0)
        relay.open()
        r = run.join(agents)
    finally:
        relay.close()
    e = r.summary["formation"]["external_agents"]
    assert e["lost"] == [2] and e["absent_at_end"] == []
    assert [line.split(" at ")[0] for line in e["events"]] == ["agent 2 lost", "agent 2 back"]
    # The loss and the failsafe entry it caused are in the run's fault log (run.log).
    assert r.log is not None
    (lost,) = r.log.first_faults(AGENT_LOST)
    assert lost.source == "agent 2" and lost.count == 1
    assert e["events"][0].startswith(f"agent 2 lost at {lost.first.t_s:.3f} s")
    (held,) = r.log.first_faults(FAILSAFE_ENTRY)
    assert held.source == "vehicle 2" and held.count == 1 and "holding trim" in held.first.message
    # Its vehicle held trim with a STATUSTEXT warning, then took commands again ("resumed").
    v2 = r.counters["vehicles"]["2"]
    assert v2["failsafe_activations"] == 1 and v2["statustext_sent"] == 2
    assert all(r.counters["vehicles"][str(i)]["failsafe_activations"] == 0 for i in (1, 3, 4))
    # Its neighbours 1 and 4 got no vector from it for a while (they drop a stale sample:
    # a lost link), while agent 3 (no link to 2) never missed one.
    ticks = r.time_s.size
    links = r.counters["links"]
    assert links["agent2->agent1"]["sent"] < ticks - 40 and links["agent3->agent1"]["sent"] == ticks
    # Control resumed: back at trim height within 0.5 m at the end.
    assert r.summary["formation"]["max_abs_final_height_error_m"] < 0.5
