"""Neighbour data that cannot lie (issue 24 item 1): an attacking agent changes no other aircraft.

Agent 1 attacks its neighbours (agents 2 and 3 in the paper's graph 1-2, 1-3,
2-4, 3-4) with the forgeries of :mod:`hostile_neighbour`: future stamps,
vectors under agent 4's system id, 3e38, 1e39, inf and NaN entries, and a
flood. The neighbour links (:mod:`xrae_jsbsim.mavlink.neighbour_guard`) refuse
every forgery, so the flight is the undisturbed one bit for bit, every refused
frame is counted by kind in ``formation.mavlink_rejected``, and
``formation.refused_senders`` names agent 1 (and the system id it claimed).
In process (a wrapped agent 1 on the MAVLink path) and as an external agent
process (``--agents external``, lockstep). The flights: Fig. 7's scenario on the
linear plant for 3 s (impulse at 0.5 s, link 1-2 cut at 2 s).
"""

from __future__ import annotations

import json
import math
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hostile_neighbour import ATTACKS, EXPECTED_KIND, forgeries
from test_external import _agent, _env, _Run

from xrae_jsbsim.cli import main
from xrae_jsbsim.commands.exit_codes import EXIT_FAULTS
from xrae_jsbsim.commands.run import refused_sender_lines
from xrae_jsbsim.faults import FaultLog
from xrae_jsbsim.mavlink.agent import AgentController
from xrae_jsbsim.mavlink.counters import Counters
from xrae_jsbsim.mavlink.neighbour_guard import (
    FLOOD_BURST,
    FLOOD_RATE_PER_TICK,
    FUTURE_STAMP_TOLERANCE_TICKS,
    NEIGHBOUR_REJECTION_KINDS,
    SHARED_VALUE_MAX,
    NeighbourGuard,
)
from xrae_jsbsim.mavlink.network import LinkKind, Network, agent
from xrae_jsbsim.mavlink.protocol import AGENT_COMPID, ChannelMap, Endpoint, mavlink2
from xrae_jsbsim.mavlink.signing import key_from_passphrase
from xrae_jsbsim.plants.linear_plant import paper_operating_point
from xrae_jsbsim.sim.control_path import PathSetup
from xrae_jsbsim.sim.laws import paper_laws
from xrae_jsbsim.sim.mavlink_path import AgentSide, MavlinkPath
from xrae_jsbsim.sim.runner import RunResult, run_scenario
from xrae_jsbsim.sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
FIG7 = ROOT / "scenarios" / "paper_fig7_link_loss.toml"
SHORT = ["duration_s=3.0", "disturbances.impulses.0.time_s=0.5", "comms.cuts.0.at_s=2.0"]
CONTROL_HZ = 40.0  # Fig. 7's control rate
ATTACKER = ROOT / "tests" / "hostile_neighbour.py"


def _vector(sysid: int, t_s: float, values: list[float], stamp_s: float | None = None,
            key: bytes | None = None, name: bytes = b"XRAE_X") -> bytes:
    stamp = t_s if stamp_s is None else stamp_s
    msg = mavlink2.MAVLink_debug_float_array_message(round(stamp * 1e6), name, len(values),
                                                     values + [0.0] * (58 - len(values)))
    return Endpoint(sysid, AGENT_COMPID, key).encode(msg, t_s)


# ------------------------------------------------------------------ unit: the guard
def test_each_check_refuses_its_kind_and_an_honest_vector_passes() -> None:
    g = NeighbourGuard(CONTROL_HZ)
    tol_s = FUTURE_STAMP_TOLERANCE_TICKS / CONTROL_HZ
    t = 5.0
    assert g.check(1, _vector(1, t, [0.5, -2.0]), t) is None
    # the stated tolerance: one tick ahead passes, two are refused (1 us resolution)
    assert g.check(1, _vector(1, t, [0.5], stamp_s=t + tol_s), t) is None
    assert g.check(1, _vector(1, t, [0.5], stamp_s=t + 2 * tol_s), t) == "future_stamp"
    assert g.check(1, _vector(4, t, [0.5]), t) == "spoofed_sender"
    assert g.check(1, Endpoint(1, 1).encode(mavlink2.MAVLink_debug_float_array_message(
        int(t * 1e6), b"XRAE_X", 1, [0.0] * 58), t), t) == "spoofed_sender"  # wrong component
    assert g.check(1, _vector(1, t, [SHARED_VALUE_MAX]), t) is None  # the bound itself
    assert g.check(1, _vector(1, t, [3e38]), t) == "out_of_range"
    assert g.check(1, _vector(1, t, [-1.5e9]), t) == "out_of_range"
    for bad in (math.inf, -math.inf, math.nan):
        assert g.check(1, _vector(1, t, [0.0, bad]), t) == "non_finite"
    assert g.check(1, _vector(1, t, [0.5], name=b"OTHER"), t) == "not_shared_vector"
    hb = Endpoint(1, AGENT_COMPID).encode(mavlink2.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3), t)
    assert g.check(1, hb, t) == "not_shared_vector"
    honest = _vector(1, t, [0.5])
    assert g.check(1, honest[:20], t) == "not_shared_vector"  # truncated
    assert g.check(1, b"", t) == "not_shared_vector"


def test_a_signed_honest_vector_passes_and_a_signature_does_not_make_a_spoof_agent_4s() -> None:
    key = key_from_passphrase("neighbours")
    g = NeighbourGuard(CONTROL_HZ)
    assert g.check(2, _vector(2, 1.0, [1.0, 2.0], key=key), 1.0) is None
    assert g.check(2, _vector(4, 1.0, [1.0, 2.0], key=key), 1.0) == "spoofed_sender"
    assert g.check(2, _vector(2, 1.0, [1.0], stamp_s=1e3, key=key), 1.0) == "future_stamp"


def test_the_radio_allowance_passes_every_honest_pattern_and_caps_a_flood() -> None:
    g = NeighbourGuard(CONTROL_HZ)
    dt = 1.0 / CONTROL_HZ
    frame = _vector(1, 0.0, [0.1])  # the stamp is checked, not the pace: one frame reused
    # one per tick for 10,000 ticks (250 s), and a real-time agent answering 4 ticks at once
    assert all(g.check(1, frame, k * dt) is None for k in range(10_000))
    t = 10_000 * dt + 3 * dt
    assert [g.check(1, frame, t) for _ in range(4)] == [None] * 4
    # a flood in one tick: the burst passes, nothing more; then the sustained rate per tick
    f = NeighbourGuard(CONTROL_HZ)
    frame = _vector(3, 0.0, [0.1])
    verdicts = [f.check(3, frame, 1.0) for _ in range(1000)]
    assert verdicts.count(None) == FLOOD_BURST and verdicts.count("rate_limited") == 996
    later = [f.check(3, frame, 1.0 + 10 * dt) for _ in range(1000)]
    assert later.count(None) == FLOOD_BURST  # 10 ticks refill at most the burst
    per_tick = [sum(f.check(3, frame, 1.0 + (10 + k) * dt) is None for _ in range(50))
                for k in range(1, 41)]
    # sustained: FLOOD_RATE_PER_TICK a tick (2), to float rounding of the refill (1..3)
    assert sum(per_tick) == pytest.approx(40 * FLOOD_RATE_PER_TICK, abs=1)
    # another agent's radio has its own allowance
    assert f.check(2, _vector(2, 0.0, [0.1]), 1.0 + 50 * dt) is None


def test_the_network_counts_a_refused_frame_once_per_sender_and_never_sends_it() -> None:
    net = Network(3, [(1, 2), (1, 3)])
    got: list[tuple[int, bytes]] = []
    for link in net.links():
        link.sink = (lambda j: lambda t, f: got.append((j, f)))(link.dst.index)
    guard = net.guard_neighbours(CONTROL_HZ)
    radio = net.outgoing(agent(1), LinkKind.NEIGHBOUR)
    honest = _vector(1, 1.0, [0.2])
    net.send_on(radio, honest, 1.0)
    net.send_on(radio, _vector(3, 1.0, [9.0]), 1.0)  # agent 1 as agent 3
    net.send(agent(1), LinkKind.NEIGHBOUR, _vector(1, 1.0, [0.2], stamp_s=1000.0), 1.0)
    net.send_to(agent(1), agent(2), _vector(1, 1.0, [math.nan]), 1.0)
    net.deliver_due(1.0)
    assert got == [(2, honest), (3, honest)]
    assert guard.refused == {**dict.fromkeys(NEIGHBOUR_REJECTION_KINDS, 0),
                             "spoofed_sender": 1, "future_stamp": 1, "non_finite": 1}
    assert net.link(agent(1), agent(2)).stats.sent == 1  # the refused never count as sent
    assert guard.senders() == [
        {"agent": 1, "system_id": 1, "component_id": 191,
         "links": ["agent1->agent2", "agent1->agent3"],
         "by_kind": {"future_stamp": 1, "non_finite": 1}, "total": 2},
        {"agent": 1, "system_id": 3, "component_id": 191,
         "links": ["agent1->agent2", "agent1->agent3"],
         "by_kind": {"spoofed_sender": 1}, "total": 1}]


def test_an_agent_without_the_gate_still_refuses_huge_and_non_finite_vectors() -> None:
    """The receiving side (an ``xrae-jsbsim agent`` process fed by another simulator)."""
    law = paper_laws(paper_operating_point(), (-0.349, 0.349))[1]  # agent 2: neighbours 1, 4
    ctrl = AgentController(law, ChannelMap.from_limits(law.limits))
    good = [0.5] * law.shared_size
    hb = Endpoint(4, AGENT_COMPID).encode(mavlink2.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3),
                                          1.0)
    ctrl.receive(_vector(1, 1.0, good))
    for bad in (3e38, -2e9, math.inf, math.nan):
        ctrl.receive(_vector(1, 1.02, [bad, *good[1:]]))  # newer: would replace the good one
        # two frames in one datagram: pymavlink's route (_on_vector), not the fast decoder's
        ctrl.receive(hb + _vector(4, 1.02, [*good[:-1], bad]))
    assert ctrl.stats.neighbour_vectors == 1 and ctrl.stats.bad_vectors == 8
    assert ctrl._samples[1].stamp_s == 1.0 and 4 not in ctrl._samples
    np.testing.assert_array_equal(ctrl._samples[1].vector, np.float32(good))


# ------------------------------------------------------------- in process: a wrapped agent
class _Attacker:
    """Agent 1's side as an attacker: its honest agent, plus forgeries sent before its answer."""

    def __init__(self, honest: AgentController, network: Network,
                 attacks: tuple[str, ...], key: bytes | None = None) -> None:
        self._honest = honest
        self._key = key
        self._net = network
        self._radio = network.outgoing(agent(1), LinkKind.NEIGHBOUR)
        self._attacks = attacks
        self.sent = dict.fromkeys(attacks, 0)
        self.answers = 0

    sysid = property(lambda self: self._honest.sysid)
    references = property(lambda self: self._honest.references)
    endpoint = property(lambda self: self._honest.endpoint)

    @property
    def stats(self) -> Counters:
        return self._honest.stats

    @property
    def faults(self) -> FaultLog:
        return self._honest.faults

    def on_frame(self, t_s: float, frame: bytes, /) -> None:
        self._honest.on_frame(t_s, frame)

    def step(self) -> tuple[bytes, bytes] | None:
        out = self._honest.step()
        if out is not None:
            t_s = struct.unpack_from("<Q", out[1], 10)[0] * 1e-6
            for attack, frames in forgeries(out[1], self._attacks, self._key).items():
                for f in frames:
                    self._net.send_on(self._radio, f, t_s)
                self.sent[attack] += len(frames)
            self.answers += 1
        return out


def _attacked(monkeypatch: pytest.MonkeyPatch, attacks: tuple[str, ...],
              overrides: tuple[str, ...] = (), key: bytes | None = None
              ) -> tuple[RunResult, _Attacker]:
    original = MavlinkPath._agent_side
    made: list[_Attacker] = []

    def agent_side(self: MavlinkPath, agent_id: int, channels: ChannelMap,
                   setup: PathSetup) -> AgentSide:
        side = original(self, agent_id, channels, setup)
        if agent_id != 1:
            return side
        assert isinstance(side, AgentController)
        made.append(_Attacker(side, self.network, attacks, key))
        return made[-1]

    with monkeypatch.context() as m:
        m.setattr(MavlinkPath, "_agent_side", agent_side)
        result = run_scenario(load_scenario(FIG7, [*SHORT, *overrides]), "linear")
    return result, made[0]


@pytest.fixture(scope="module")
def undisturbed() -> RunResult:
    return run_scenario(load_scenario(FIG7, SHORT), "linear")


def _check_refusals(f: Any, sent: dict[str, int], admitted_of_flood: int) -> None:
    """Every forgery counted by its kind, the attacker named (``f``: the formation summary)."""
    want = dict.fromkeys(NEIGHBOUR_REJECTION_KINDS, 0)
    for attack, n in sent.items():
        want[EXPECTED_KIND[attack]] += n
    want["rate_limited"] -= admitted_of_flood
    assert {k: f["mavlink_rejected"][k] for k in want} == want
    assert f["mavlink_rejected"]["total"] == sum(want.values())
    rows = f["refused_senders"]
    assert {r["agent"] for r in rows} == {1}  # only the attacker, none of its victims
    spoofed = [r for r in rows if r["system_id"] == 4]
    assert bool(spoofed) == ("spoof" in sent)
    assert sum(r["total"] for r in rows) == sum(want.values())
    assert all(r["links"] == ["agent1->agent2", "agent1->agent3"] for r in rows)


@pytest.mark.parametrize("attack", ATTACKS)
def test_an_attack_in_process_changes_no_aircraft_and_names_the_attacker(
        monkeypatch: pytest.MonkeyPatch, undisturbed: RunResult, attack: str) -> None:
    result, attacker = _attacked(monkeypatch, (attack,))
    # bit-identical (tolerance 0): a refused frame never reaches a neighbour, and the
    # flood's admitted frames are the honest vector itself
    np.testing.assert_array_equal(result.height_m, undisturbed.height_m)
    np.testing.assert_array_equal(result.record.controls, undisturbed.record.controls)
    f = result.summary["formation"]
    assert not result.record.failsafe.any()
    # every tick of 0..3 s at 40 Hz answered, with forgeries
    assert attacker.answers == result.time_s.size == 121 and attacker.sent[attack] > 0
    # the flood's copies that passed: link 1->3 carried them besides the honest frames
    admitted = result.counters["links"]["agent1->agent3"]["sent"] - attacker.answers
    if attack == "flood":
        # at most the burst at first and the sustained allowance beyond the honest frame
        assert 0 <= admitted <= FLOOD_BURST + (FLOOD_RATE_PER_TICK - 1) * attacker.answers
    _check_refusals(f, attacker.sent, max(0, admitted) if attack == "flood" else 0)


def test_every_attack_at_once_in_process(monkeypatch: pytest.MonkeyPatch,
                                         undisturbed: RunResult) -> None:
    result, attacker = _attacked(monkeypatch, ATTACKS)
    np.testing.assert_array_equal(result.height_m, undisturbed.height_m)
    admitted = result.counters["links"]["agent1->agent3"]["sent"] - attacker.answers
    _check_refusals(result.summary["formation"], attacker.sent, admitted)
    lines = refused_sender_lines(result.run_summary.formation.refused_senders or ())
    assert len(lines) == 1 and lines[0].startswith("agent 1 sent ")
    assert "also as system 4 component 191" in lines[0]


def test_a_signed_attacker_holding_the_runs_key_changes_nothing(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Signed with the run's key (as any agent of the run can), the forgeries still fail."""
    key_file = tmp_path / "key.txt"
    key_file.write_text("neighbours\n", encoding="utf-8")
    signed = (f'transport.signing_key_file="{key_file}"',)
    reference = run_scenario(load_scenario(FIG7, [*SHORT, *signed]), "linear")
    result, attacker = _attacked(monkeypatch, ATTACKS, signed, key_from_passphrase("neighbours"))
    np.testing.assert_array_equal(result.height_m, reference.height_m)
    assert not result.record.failsafe.any()
    admitted = result.counters["links"]["agent1->agent3"]["sent"] - attacker.answers
    _check_refusals(result.summary["formation"], attacker.sent, admitted)
    assert result.summary["formation"]["mavlink_rejected"]["unsigned"] == 0  # all were signed


@pytest.mark.slow  # the results folder with its figures: 1.2 to 2.3 s measured
def test_run_prints_one_line_naming_the_attacker_and_exits_with_faults(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    made: list[_Attacker] = []
    original = MavlinkPath._agent_side

    def agent_side(self: MavlinkPath, agent_id: int, channels: ChannelMap,
                   setup: PathSetup) -> AgentSide:
        side = original(self, agent_id, channels, setup)
        if agent_id == 1 and isinstance(side, AgentController):
            made.append(_Attacker(side, self.network, ("future", "spoof")))
            return made[-1]
        return side

    monkeypatch.setattr(MavlinkPath, "_agent_side", agent_side)
    code = main(["run", str(FIG7), "--plant", "linear", "--out", str(tmp_path / "run"),
                 "--quiet", *[a for o in SHORT for a in ("--set", o)]])
    err = capsys.readouterr().err
    assert code == EXIT_FAULTS  # refused hostile frames are faults (0 with --allow-faults)
    n = made[0].sent["future"]
    named = [line for line in err.splitlines() if "neighbour frame(s) the network refused" in line]
    assert named == [f"warning: paper_fig7_link_loss on linear: agent 1 sent {2 * n} neighbour "
                     f"frame(s) the network refused (future_stamp {n}, spoofed_sender {n}), "
                     "also as system 4 component 191, on agent1->agent2, agent1->agent3"]
    assert f"{2 * n} refused frame(s) (spoofed_sender {n}, future_stamp {n})" in err
    summary = json.loads((tmp_path / "run" / "summary.json").read_text(encoding="utf-8"))
    (entry,) = summary["runs"].values()
    senders = entry["formation"]["refused_senders"]
    assert [(r["agent"], r["system_id"], r["total"]) for r in senders] == [(1, 1, n), (1, 4, n)]


def test_without_the_guard_the_future_stamp_would_steer_the_neighbours(
        monkeypatch: pytest.MonkeyPatch, undisturbed: RunResult) -> None:
    """The test can see an attack: with every frame admitted, agents 2 and 3 move."""
    monkeypatch.setattr(NeighbourGuard, "check", lambda self, source, frame, t_s: None)
    result, _ = _attacked(monkeypatch, ("future",))
    moved = np.abs(result.height_m - undisturbed.height_m).max(axis=1)
    # measured 7.5 mm (agent 2, whose link to 1 is cut at 2 s: the future sample never
    # goes stale) and 0.15 mm (agent 3) in 3 s; thresholds a fifth and two thirds of that
    assert moved[1] > 1.5e-3 and moved[2] > 1e-4  # [m]


def test_an_honest_run_refuses_nothing(undisturbed: RunResult) -> None:
    f = undisturbed.summary["formation"]
    assert f["refused_senders"] == []
    assert all(f["mavlink_rejected"][k] == 0 for k in NEIGHBOUR_REJECTION_KINDS)


# ----------------------------------------------------------- an external attacker process
def _attacker_process(port: int, token_file: Path, design_file: Path) -> subprocess.Popen[str]:
    cmd = [sys.executable, str(ATTACKER), "--attack", "all", str(FIG7), "--port", str(port),
           "--plant", "linear", "--idle-exit", "5", "--token-file", str(token_file),
           "--design-file", str(design_file), *[a for o in SHORT for a in ("--set", o)]]
    env = _env()
    env["PYTHONPATH"] = str(ROOT / "tests") + ":" + env["PYTHONPATH"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)


@pytest.mark.slow
@pytest.mark.network
def test_an_external_attacker_process_changes_no_other_aircraft(undisturbed: RunResult,
                                                                tmp_path: Path,
                                                                agent_law_file: Any) -> None:
    tokens = tmp_path / "fig7.agent-tokens"  # agent 1 is the run's own (its token), hostile
    run = _Run(FIG7, "linear", SHORT, token_file=tokens)
    laws = agent_law_file(FIG7, "linear", SHORT)
    attacker = _attacker_process(run.ports[1], tokens, laws)
    agents = [_agent("ours", i, p, FIG7, "linear", SHORT, token_file=tokens, design_file=laws)
              for i, p in run.ports.items() if i != 1]
    result = run.join(agents)
    out, err = attacker.communicate(timeout=60)
    assert attacker.returncode == 0, err
    sent = json.loads(out.strip().splitlines()[-1])
    answers = sent.pop("honest")
    f = result.summary["formation"]
    # the other vehicles bit for bit as the undisturbed in-process run (the agents are the
    # in-process code in other processes: 0 m apart, measured); the attacker's own too
    np.testing.assert_array_equal(result.height_m[1:], undisturbed.height_m[1:])
    assert f["external_agents"]["lost"] == [] and f["external_agents"]["tick_timeouts"] == 0
    assert not result.record.failsafe[1:].any()
    assert answers == result.time_s.size == 121
    admitted = result.counters["links"]["agent1->agent3"]["sent"] - answers
    assert 0 <= admitted <= FLOOD_BURST + (FLOOD_RATE_PER_TICK - 1) * answers
    # The frames as system 4 never leave agent 1's port (sim/port_guard: only (1, 191) is
    # agent 1): refused there as wrong_ids and named among the port's refused claimants.
    spoofed = sent.pop("spoof")
    (claim,) = [c for c in f["external_agents"]["refused_claimants"] if c["system_id"] == 4]
    assert (claim["agent"], claim["reason"], claim["frames"]) == (1, "wrong_ids", spoofed)
    _check_refusals(f, sent, admitted)

