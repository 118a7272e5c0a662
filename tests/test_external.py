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
from xrae_jsbsim.sim.external import (
    PORT_SIGNING_LINK_ID,
    ExternalAgent,
    ExternalSettings,
    References,
    frame_msgid,
)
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


def _auth(token: str) -> Any:
    return mavlink.MAVLink_auth_key_message(token.encode("ascii"))


def _claims(port: ExternalAgent) -> dict[tuple[str, int, int, str], int]:
    return {(c["address"], c["system_id"], c["component_id"], c["reason"]): c["frames"]
            for c in port.guard.claimants()}


def _addr(sock: socket.socket) -> str:
    host, p = sock.getsockname()
    return f"{host}:{p}"


@pytest.mark.network
def test_the_port_takes_only_the_agent_with_its_token_and_keeps_it_after_a_loss():
    port = _port()
    intruder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mine = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    intruder.bind(("127.0.0.1", 0))
    mine.bind(("127.0.0.1", 0))
    try:
        dest = ("127.0.0.1", port.port)
        intruder.sendto(_frame(1, 1, _hb()), dest)  # system 1 but not component 191
        intruder.sendto(_frame(1, 191, _hb()), dest)  # the right ids, no token: a squatter
        intruder.sendto(_frame(1, 191, _auth("0" * 32)), dest)  # a guessed token
        mine.sendto(_frame(1, 191, _auth(port.token)), dest)
        mine.sendto(_frame(1, 191, _hb()), dest)
        intruder.sendto(_frame(1, 191, _hb()), dest)  # still no token: a second claimant
        mine.sendto(_frame(1, 191, mavlink.MAVLink_param_request_list_message(1, 1)), dest)
        time.sleep(0.2)
        port._drain(-1, 0.0)
        assert port.present and port.peer == mine.getsockname()
        assert port.stats.rejected_senders == 4 and port.stats.param_requests == 1
        assert port.stats.identifications == 1
        # Every refused frame named by claimant: its address, its ids, why.
        bad = _addr(intruder)
        assert _claims(port) == {(bad, 1, 191, "missing_token"): 2, (bad, 1, 1, "wrong_ids"): 1,
                                 (bad, 1, 191, "wrong_token"): 1}
        mine.settimeout(2.0)
        names = []
        for _ in range(2):
            m = mavlink.MAVLink(None).decode(bytearray(mine.recvfrom(2048)[0]))
            names.append((m.param_id, m.param_value, m.param_count))
        assert names == [("XRAE_AGENT_ID", 1.0, 2), ("XRAE_NBR_MASK", 2.0, 2)]
        # Silent for absent_after_ticks (3) ticks: lost. The port stays the agent's: its
        # address sends nothing more until it shows the token again.
        for _ in range(3):
            port.step()
        assert not port.present and port.peer is None and port.stats.losses == 1
        assert port.guard.owner == mine.getsockname()
        assert port.stats.tick_timeouts == 3
        assert port.events == ["agent 1 lost at 0.000 s (no command for 3 ticks)"]
        intruder.sendto(_frame(1, 191, _hb()), dest)  # squatting on the lost agent's port
        time.sleep(0.2)
        port.step()
        assert not port.present and _claims(port)[(bad, 1, 191, "missing_token")] == 3
        restarted = intruder  # the agent restarted from a new address, with its token
        restarted.sendto(_frame(1, 191, _auth(port.token)), dest)
        time.sleep(0.2)
        port.step()
        assert port.present and port.peer == restarted.getsockname()
        assert port.events[-1] == "agent 1 back at 0.000 s"
    finally:
        port.close()
        intruder.close()
        mine.close()


@pytest.mark.network
def test_with_signing_the_port_takes_only_its_agent_signed_with_the_key():
    key = bytes(range(32))
    port = _port(key=key)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    other.bind(("127.0.0.1", 0))
    try:
        dest = ("127.0.0.1", port.port)
        s.sendto(_frame(1, 191, _hb()), dest)  # unsigned
        s.sendto(_frame(1, 191, _hb(), key=bytes(32)), dest)  # signed with another key
        s.sendto(_frame(7, 191, _hb(), key=key), dest)  # the key, but another agent's ids
        time.sleep(0.2)
        port._drain(-1, 0.0)
        assert not port.present and port.stats.rejected_senders == 3
        genuine = _frame(1, 191, _hb(), key=key)
        s.sendto(genuine, dest)  # signed with the run's key, as agent 1
        time.sleep(0.2)
        port._drain(-1, 0.0)
        assert port.present and port.peer == s.getsockname()
        other.sendto(genuine, dest)  # the same frame replayed from another address
        time.sleep(0.2)
        port._drain(-1, 0.0)
        assert port.peer == s.getsockname()
        a, b = _addr(s), _addr(other)
        assert _claims(port) == {(a, 1, 191, "unsigned"): 1, (a, 1, 191, "bad_signature"): 1,
                                 (a, 7, 191, "wrong_ids"): 1, (b, 1, 191, "replayed"): 1}
    finally:
        port.close()
        s.close()
        other.close()


def test_the_port_signs_its_answers_on_a_stream_of_its_own():
    # The port answers as the vehicle (1, 1) with a clock of its own: on link id 1, so a
    # receiver keeps its timestamps apart from the vehicle's stream (link id 0).
    key = bytes(range(32))
    port = _port(key=key)
    try:
        assert port.endpoint.mav.signing.link_id == PORT_SIGNING_LINK_ID == 1
        frame = port.endpoint.encode(mavlink.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3), 0.0)
        assert frame[-13] == PORT_SIGNING_LINK_ID
    finally:
        port.close()


@pytest.mark.network
def test_in_real_time_a_command_of_the_previous_tick_keeps_the_agent_present():
    # Real time: the agent answers the telemetry after the port has sent it, so its
    # command arrives stamped with the tick before. It must not count as missing (it did:
    # every agent lost and back every 3 ticks); only 3 ticks and absent_after_s (0.5 s)
    # without any new command is a loss.
    port = _port(ExternalSettings(port_base=0, lockstep=False))
    me = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    me.bind(("127.0.0.1", 0))
    dest = ("127.0.0.1", port.port)

    def command(t_us: int) -> bytes:
        return _frame(1, 191, mavlink.MAVLink_set_actuator_control_target_message(
            t_us, 0, 1, 1, [0.0] * 8))

    try:
        me.sendto(_frame(1, 191, _auth(port.token)), dest)
        time.sleep(0.1)
        for k in range(40):  # 1 s at 40 Hz, each command one tick behind
            port._t_us = k * 25_000
            if k:
                me.sendto(command((k - 1) * 25_000), dest)
                time.sleep(0.005)
            port.step()
        assert port.present and port.stats.losses == 0 and port.events == []
        for k in range(40, 59):  # silent for 19 ticks = 0.475 s: not yet lost
            port._t_us = k * 25_000
            port.step()
        assert port.present
        port._t_us = 59 * 25_000  # 0.5 s after the last tick with a command: lost
        port.step()
        assert not port.present and port.events == ["agent 1 lost at 1.475 s (no command "
                                                    "for 20 ticks)"]
    finally:
        port.close()
        me.close()


def test_the_token_file_is_its_owners_only_and_read_back_per_agent(tmp_path: Path,
                                                                  monkeypatch: Any):
    from xrae_jsbsim.sim.port_guard import (
        TOKEN_ENV,
        TokenFileError,
        new_token,
        read_token,
        write_token_file,
    )

    tokens = {1: new_token(), 2: new_token()}
    assert len(tokens[1]) == 32 and int(tokens[1], 16) >= 0 and tokens[1] != tokens[2]
    path = tmp_path / "run.agent-tokens"
    path.write_text("an earlier run's\n")
    path.chmod(0o644)
    write_token_file(path, tokens)  # replaced, created anew with mode 0600
    assert path.stat().st_mode & 0o777 == 0o600
    assert read_token(2, path) == tokens[2]
    with pytest.raises(TokenFileError, match="no token of agent 3"):
        read_token(3, path)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(TokenFileError, match="not a regular file"):  # never blocks on it
        read_token(1, fifo)
    monkeypatch.setenv(TOKEN_ENV, tokens[1])
    assert read_token(1, None) == tokens[1]
    monkeypatch.delenv(TOKEN_ENV)
    assert read_token(1, None) is None


def test_signing_clocks_never_fall_behind_the_wall_clock():
    from xrae_jsbsim.mavlink.signing import SigningMAVLink

    mav = SigningMAVLink(None, 1, 1)
    mav.enable_signing(bytes(32))
    mav._clock_base_ticks -= 120 * 100_000  # as if created two minutes before the flight
    mav.advance_signing_clock(0.0)
    wall = int((time.time() - 1_420_070_400) * 100_000)
    # Within 1 s of the wall clock (a peer refuses a new stream a minute behind its own).
    assert abs(mav.signing.timestamp - wall) < 100_000


def test_frames_are_held_until_the_tick_and_telemetry_closes_it():
    port = _port()
    try:
        sent: list[bytes] = []
        port.guard.owner = ("127.0.0.1", 9)  # discard port: sendto succeeds, nobody listens
        port.guard.proven = True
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
    """``run_scenario`` with external agents in a thread of the test; ports from ``announce``.

    Unsigned runs write the agents' tokens to ``token_file`` (the run's rule); the
    constructor returns once the file is there, so that agents started after it find it.
    """

    def __init__(self, scenario: Path, plant: str, overrides: Sequence[str] = (),
                 tick_timeout_s: float = 1.0, token_file: Path | None = None,
                 lockstep: bool = True, signing_key: bytes | None = None) -> None:
        self.scenario = load_scenario(scenario, overrides)
        self.ports: dict[int, int] = {}
        self.result: Any = None
        self.error: BaseException | None = None
        self.token_file = token_file
        settings = ExternalSettings(port_base=0, tick_timeout_s=tick_timeout_s,
                                    connect_timeout_s=300.0, lockstep=lockstep,
                                    token_file=token_file)

        self.flying = threading.Event()
        tokens_written = threading.Event()

        def announce(line: str) -> None:
            if " agents connected after " in line:
                self.flying.set()
                return
            if line.startswith("agent tokens: "):
                tokens_written.set()
                return
            m = re.match(r"agent (\d+): udp 127\.0\.0\.1:(\d+) \(system \1, component 191\)",
                         line)
            assert m, line
            self.ports[int(m[1])] = int(m[2])

        def target() -> None:
            try:
                self.result = run_scenario(self.scenario, plant, external=settings,
                                           announce=announce, signing_key=signing_key)
            except BaseException as exc:  # reported by join()
                self.error = exc

        self.thread = threading.Thread(target=target, daemon=True)
        self.thread.start()
        deadline = time.monotonic() + 300.0
        while len(self.ports) < self.scenario.n_agents and time.monotonic() < deadline:
            assert self.thread.is_alive(), self.error
            time.sleep(0.1)
        assert len(self.ports) == self.scenario.n_agents
        if token_file is not None and signing_key is None:
            assert tokens_written.wait(60.0), self.error
            assert token_file.stat().st_mode & 0o777 == 0o600  # its owner's only

    def join(self, agents: list[subprocess.Popen[str]]) -> Any:
        self.thread.join(RUN_TIMEOUT_S)
        errors = []
        for a in agents:  # communicate: reads and closes their stderr pipes
            try:
                errors.append(a.communicate(timeout=60)[1] or "")
            except subprocess.TimeoutExpired:
                a.kill()
                a.communicate()
        assert not self.thread.is_alive(), "the external run did not finish in time"
        # An agent given a law file (--design-file) flew the law built from it.
        assert not [e for e in errors if "design file not used" in e], errors
        if self.error is not None:
            raise self.error
        if self.token_file is not None:
            assert not self.token_file.exists()  # the run removes its spent tokens
        return self.result


def _agent(kind: str, i: int, port: int, scenario: Path, plant: str,
           overrides: Sequence[str] = (), token_file: Path | None = None,
           passphrase_file: Path | None = None,
           design_file: Path | None = None) -> subprocess.Popen[str]:
    """An agent process: ``ours`` (xrae-jsbsim agent), ``pymavlink`` (the example) or
    ``plain_signed`` (tests/agents/plain_signed_agent.py, pymavlink's setup_signing).

    ``design_file``: ours builds its law from this law file (conftest's ``agent_law_file``)
    instead of designing it."""
    if kind == "ours":
        cmd = [sys.executable, "-m", "xrae_jsbsim.cli", "agent", "--id", str(i), "--port",
               str(port), str(scenario), "--plant", plant, "--idle-exit", "5",
               *[a for o in overrides for a in ("--set", o)],
               *(() if design_file is None else ("--design-file", str(design_file)))]
    elif kind == "pymavlink":
        cmd = [sys.executable, str(ROOT / "examples" / "pymavlink_agent.py"), "--id", str(i),
               "--port", str(port), "--idle-exit", "5"]
    else:
        assert passphrase_file is not None
        cmd = [sys.executable, str(ROOT / "tests" / "agents" / "plain_signed_agent.py"),
               "--id", str(i), "--port", str(port), "--passphrase-file", str(passphrase_file)]
    if token_file is not None and kind != "plain_signed":
        cmd += ["--token-file", str(token_file)]
    if passphrase_file is not None and kind != "plain_signed":
        cmd += ["--signing-key-file", str(passphrase_file)]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=_env())


@pytest.mark.slow
@pytest.mark.network
def test_four_external_agents_reproduce_the_inprocess_fig7_run(tmp_path: Path,
                                                               agent_law_file: Any):
    tokens = tmp_path / "fig7.agent-tokens"
    run = _Run(FIG7, "native", token_file=tokens)
    laws = agent_law_file(FIG7, "native")
    agents = [_agent("ours", i, p, FIG7, "native", token_file=tokens, design_file=laws)
              for i, p in run.ports.items()]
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
def test_the_plain_pymavlink_agent_flies_the_formation_to_its_height_demands(tmp_path: Path):
    tokens = tmp_path / "consensus.agent-tokens"
    run = _Run(CONSENSUS, "native", ["duration_s=40.0"], token_file=tokens)
    agents = [_agent("pymavlink", i, p, CONSENSUS, "native", token_file=tokens)
              for i, p in run.ports.items()]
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
def test_a_killed_agent_is_held_at_trim_dropped_by_its_neighbours_and_can_come_back(
        tmp_path: Path, agent_law_file: Any):
    # The restarted agent 2 is started (trim and design, tens of seconds on a loaded
    # machine) before the flight, parked behind a relay, and let through 2 s of wall time
    # (at least 2 s of flight) after agent 2 was lost (killed at about 10 s): to the
    # vehicle it is a new address identifying as agent 2, as a restarted process is, and
    # the flight need not leave it time to start. 40 s of flight at 4x real time.
    r_factor = KILL_RUN_REALTIME_FACTOR
    overrides = ["duration_s=40.0", f"transport.realtime_factor={r_factor}"]
    tokens = tmp_path / "fig7.agent-tokens"
    run = _Run(FIG7, "native", overrides, tick_timeout_s=1.0, token_file=tokens)
    settings = ExternalSettings(tick_timeout_s=1.0)
    # Lockstep: the flight stands still while the port waits for the killed agent's
    # commands (tick_timeout_s for each of absent_after_ticks ticks) before it is lost.
    lost_after_s = settings.tick_timeout_s * settings.absent_after_ticks
    relay = _Relay(run.ports[2])
    try:
        laws = agent_law_file(FIG7, "native", overrides)
        agents = [_agent("ours", i, p, FIG7, "native", overrides, tokens, design_file=laws)
                  for i, p in run.ports.items()]
        agents.append(_agent("ours", 2, relay.port, FIG7, "native", overrides, tokens,
                             design_file=laws))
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


# ------------------------------------------- issue 24: real time, signing, squatters
#: Agents' passphrase of the signed runs (its key: SHA-256, as the run derives it).
PASSPHRASE = "xrae-external-test"
#: A short Fig. 7 (impulse at 9 s, link 1-2 cut at 9.2 s) on the linear plant.
SHORT_FIG7 = ["duration_s=10.0"]

_SQUATTER = """
import socket, sys, time
from pymavlink.dialects.v20 import common as mavlink
port, sysid, wall_s = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("127.0.0.1", 0))
print(s.getsockname()[1], flush=True)
mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=191)
end = time.monotonic() + wall_s
while time.monotonic() < end:
    s.sendto(mavlink.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3).pack(mav), ("127.0.0.1", port))
    time.sleep(0.02)
"""


def _squatter(port: int, sysid: int, wall_s: float) -> tuple[subprocess.Popen[str], str]:
    """A process sending only HEARTBEATs as (sysid, 191) to ``port`` at 50 Hz; its address."""
    proc = subprocess.Popen([sys.executable, "-c", _SQUATTER, str(port), str(sysid),
                             str(wall_s)], stdout=subprocess.PIPE, text=True, env=_env())
    assert proc.stdout is not None
    return proc, f"127.0.0.1:{proc.stdout.readline().strip()}"


def _passphrase_file(tmp_path: Path) -> tuple[Path, bytes]:
    from xrae_jsbsim.mavlink.signing import key_from_passphrase

    path = tmp_path / "passphrase"
    path.write_text(PASSPHRASE + "\n", encoding="ascii")
    path.chmod(0o600)
    return path, key_from_passphrase(PASSPHRASE)


def _no_failsafe_and_no_replay(r: Any) -> None:
    for i, v in r.counters["vehicles"].items():
        assert v["failsafe_activations"] == 0, i
        assert v.get("signing_replayed", 0) == 0 and v.get("signing_bad_signature", 0) == 0, i


def _verdicts(r: Any) -> dict[str, Any]:
    """What the flight says (an external run has no design figures: ``stable`` and the
    certificate are null for it, "external agents fly their own laws")."""
    f = r.summary["formation"]
    c = f["flight_checks"]
    return {"outcome": r.summary["outcome"], "settled": f["settled"],
            "saturation_limited": f["saturation_limited"],
            **{k: c[k] for k in ("finite_and_in_envelope", "vehicles_in_failsafe",
                                 "saturation_limited", "settling_expected", "settled")}}


@pytest.mark.slow
@pytest.mark.network
def test_fig7_with_four_external_agents_in_real_time_loses_none_and_keeps_the_verdicts(
        tmp_path: Path, agent_law_file: Any):
    # The lost/back cycle (1064 warnings in 10 s): in real time a command answers the
    # telemetry the port sent at the tick before (measured 1065 of 1070 one tick late),
    # and the port waited for a command stamped with the tick being sent.
    # Fig. 7 to 15 s: the impulse (9 s), the cut (9.2 s) and 5.8 s after it, in 15 s of
    # wall time instead of 30 (the whole 30 s run, by hand: no agent lost, no event,
    # the lockstep run's verdicts; docs/controllers.md).
    tokens = tmp_path / "fig7.agent-tokens"
    overrides = ["transport.realtime_factor=1.0", "duration_s=15.0"]
    run = _Run(FIG7, "native", overrides, token_file=tokens, lockstep=False)
    laws = agent_law_file(FIG7, "native", overrides)
    agents = [_agent("ours", i, p, FIG7, "native", overrides, tokens, design_file=laws)
              for i, p in run.ports.items()]
    rt = run.join(agents)
    e = rt.summary["formation"]["external_agents"]
    assert not e["lockstep"] and e["lost"] == [] and e["events"] == []
    assert e["refused_claimants"] == []
    _no_failsafe_and_no_replay(rt)
    lockstep = run_scenario(load_scenario(FIG7, ["duration_s=15.0"]), "native")  # = ext. lockstep
    assert _verdicts(rt) == _verdicts(lockstep)
    # The commands of a real-time run act one tick (25 ms) later than in lockstep: the
    # heights stay within 5 cm of the lockstep run's (the impulse moves them 0.8 m).
    diff = np.abs(rt.height_m - lockstep.height_m).max()
    assert diff < 0.05
    print(f"real time, 4 external agents: {e['sim_to_wall_ratio']:.2f}x real time, "
          f"largest height difference to lockstep {diff:.4f} m")


@pytest.mark.slow
@pytest.mark.network
# Signed lockstep is flown by the signed squatter test below (every vehicle by its own
# agent, no failsafe, no replay, the in-process heights bit for bit): only real time here.
@pytest.mark.parametrize("lockstep", [False], ids=["realtime"])
def test_signed_external_runs_fly_every_vehicle_as_in_process(tmp_path: Path, lockstep: bool,
                                                              agent_law_file: Any):
    passphrase, key = _passphrase_file(tmp_path)
    overrides = SHORT_FIG7 + ([] if lockstep else ["transport.realtime_factor=1.0"])
    run = _Run(FIG7, "linear", overrides, lockstep=lockstep, signing_key=key)
    laws = agent_law_file(FIG7, "linear", overrides)
    agents = [_agent("ours", i, p, FIG7, "linear", overrides, passphrase_file=passphrase,
                     design_file=laws) for i, p in run.ports.items()]
    ext = run.join(agents)
    e = ext.summary["formation"]["external_agents"]
    assert e["lost"] == [] and e["events"] == [] and e["refused_claimants"] == []
    _no_failsafe_and_no_replay(ext)
    inproc = run_scenario(load_scenario(FIG7, SHORT_FIG7), "linear", signing_key=key)
    assert _verdicts(ext) == _verdicts(inproc)
    diff = np.abs(ext.height_m - inproc.height_m).max()
    # Lockstep: the same bits (the agents are the in-process code fed the same frames);
    # real time: one tick later commands, within 5 cm (as the unsigned real-time run).
    assert diff == 0.0 if lockstep else diff < 0.05


@pytest.mark.slow
@pytest.mark.network
def test_signed_pymavlink_example_and_plain_setup_signing_agents_fly(tmp_path: Path):
    passphrase, key = _passphrase_file(tmp_path)
    overrides = ["duration_s=21.0"]  # the scenario's link cut is at 20 s
    run = _Run(CONSENSUS, "linear", overrides, signing_key=key)
    kinds = {1: "pymavlink", 2: "pymavlink", 3: "plain_signed", 4: "plain_signed"}
    agents = [_agent(kinds[i], i, p, CONSENSUS, "linear", passphrase_file=passphrase)
              for i, p in run.ports.items()]
    r = run.join(agents)
    e = r.summary["formation"]["external_agents"]
    assert e["lost"] == [] and e["refused_claimants"] == []
    _no_failsafe_and_no_replay(r)
    ticks = r.time_s.size
    accepted = {i: v["commands_accepted"] for i, v in r.counters["vehicles"].items()}
    print(f"{ticks} ticks, commands accepted {accepted}, {e['tick_timeouts']} tick timeouts")
    # A command taken at every tick but those a lockstep tick waited out (1 s each; a few
    # on a loaded machine, each followed by the late command: no failsafe above).
    assert all(n >= ticks - e["tick_timeouts"] for n in accepted.values()), accepted


@pytest.mark.slow
@pytest.mark.network
@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
def test_a_squatter_before_and_during_the_run_never_flies_and_is_named(tmp_path: Path,
                                                                       signed: bool,
                                                                       agent_law_file: Any):
    passphrase, key = _passphrase_file(tmp_path)
    tokens = tmp_path / "fig7.agent-tokens"
    run = _Run(FIG7, "linear", SHORT_FIG7, token_file=tokens,
               signing_key=key if signed else None)
    before, before_addr = _squatter(run.ports[1], 1, 120.0)  # before any agent starts
    time.sleep(1.0)
    laws = agent_law_file(FIG7, "linear", SHORT_FIG7)
    agents = [_agent("ours", i, p, FIG7, "linear", SHORT_FIG7, None if signed else tokens,
                     passphrase if signed else None, design_file=laws)
              for i, p in run.ports.items()]
    assert run.flying.wait(300.0)
    during, during_addr = _squatter(run.ports[3], 3, 120.0)  # in flight
    try:
        ext = run.join(agents)
    finally:
        for proc in (before, during):
            proc.kill()
            proc.communicate()
    e = ext.summary["formation"]["external_agents"]
    print(f"connect {e['connect_wall_s']:.1f} s, flight {e['flight_wall_s']:.1f} s of wall time")
    assert e["lost"] == [] and e["events"] == []
    reason = "unsigned" if signed else "missing_token"
    named = {(c["agent"], c["address"], c["system_id"], c["component_id"], c["reason"]): c
             for c in e["refused_claimants"]}
    assert set(named) == {(1, before_addr, 1, 191, reason), (3, during_addr, 3, 191, reason)}
    assert named[(1, before_addr, 1, 191, reason)]["first_t_s"] == 0.0  # before the flight
    assert all(c["frames"] > 0 for c in named.values())
    _no_failsafe_and_no_replay(ext)
    # Every vehicle, the squatted ones too, flew by its own agent: the heights of the
    # undisturbed lockstep run, bit for bit.
    inproc = run_scenario(load_scenario(FIG7, SHORT_FIG7), "linear",
                          signing_key=key if signed else None)
    assert np.array_equal(ext.height_m, inproc.height_m)
