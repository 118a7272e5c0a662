"""The MAVLink path with its hot frames batched flies exactly as one frame at a time.

``MavlinkPath`` frames the vehicles' telemetry and the in-process agents'
answers in batches, and checks the agents' shared vectors at the neighbour
gate in one batch, from :data:`~xrae_jsbsim.sim.mavlink_path.BATCH_MIN_AGENTS`
agents on. Here that threshold is lowered to 1 so that the paper's 4-agent
runs take the batched route, and each run is compared with the same run one
frame at a time: the same heights bit for bit and the same counters of every
vehicle, agent and link, with a cut link, a lossy link with latency and
jitter, signing, and a hostile agent 1 forging shared vectors.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_hostile_neighbours import _attacked

from xrae_jsbsim.mavlink.neighbour_guard import NEIGHBOUR_REJECTION_KINDS
from xrae_jsbsim.sim import mavlink_path
from xrae_jsbsim.sim.runner import RunResult, run_scenario
from xrae_jsbsim.sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
FIG7 = ROOT / "scenarios" / "paper_fig7_link_loss.toml"
SHORT = ["duration_s=3.0", "disturbances.impulses.0.time_s=0.5", "comms.cuts.0.at_s=2.0",
         "comms.impairments=[{link = [], loss_probability = 0.2, latency_s = 0.01, "
         "jitter_s = 0.02}]"]


def _run(monkeypatch: pytest.MonkeyPatch, batched: bool, overrides: list[str],
         plant: str = "linear") -> RunResult:
    with monkeypatch.context() as m:
        m.setattr(mavlink_path, "BATCH_MIN_AGENTS", 1 if batched else 10**6)
        return run_scenario(load_scenario(FIG7, overrides), plant)


def _same(a: RunResult, b: RunResult) -> None:
    np.testing.assert_array_equal(a.height_m, b.height_m)  # bit for bit
    np.testing.assert_array_equal(a.record.controls, b.record.controls)
    assert a.counters["vehicles"] == b.counters["vehicles"]
    assert a.counters["agents"] == b.counters["agents"]
    assert a.counters["links"] == b.counters["links"]
    assert a.counters["rejected"] == b.counters["rejected"]


@pytest.mark.slow  # two 3 s runs of the linear plant with their designs: 2-3 s measured
def test_batched_frames_fly_as_one_by_one_with_faulty_links(
        monkeypatch: pytest.MonkeyPatch) -> None:
    one, batch = _run(monkeypatch, False, SHORT), _run(monkeypatch, True, SHORT)
    _same(one, batch)
    links: Any = batch.counters["links"]
    assert links["agent1->agent2"]["dropped_cut"] > 0  # the cut bit
    assert links["agent3->agent4"]["dropped_loss"] > 0  # and the loss
    assert batch.counters["agents"]["1"]["commands_sent"] == 3 * 40 + 1  # ticks 0 to 3 s


@pytest.mark.slow  # two signed 3 s runs: 2-3 s measured
def test_batched_signed_frames_fly_as_one_by_one(monkeypatch: pytest.MonkeyPatch,
                                                tmp_path: Path) -> None:
    key = tmp_path / "key"
    key.write_text("batch-passphrase\n")
    signed = [*SHORT, f'transport.signing_key_file = "{key}"']
    one, batch = _run(monkeypatch, False, signed), _run(monkeypatch, True, signed)
    _same(one, batch)
    agents: Any = batch.counters["agents"]
    assert agents["2"]["signing_good"] > 0 and agents["2"]["signing_bad_signature"] == 0


@pytest.mark.slow  # two attacked 3 s runs: 2-4 s measured
def test_batched_gate_refuses_what_the_gate_refuses(monkeypatch: pytest.MonkeyPatch) -> None:
    """Agent 1 (a wrapped agent, so not in the batch) forges every kind; the batched
    honest agents' vectors pass the gate in one batch: the same refusals by kind and
    sender, the same flight."""
    runs = []
    for batched in (False, True):
        with monkeypatch.context() as m:
            m.setattr(mavlink_path, "BATCH_MIN_AGENTS", 1 if batched else 10**6)
            result, attacker = _attacked(m, ("future", "spoof", "huge", "nan", "flood"))
        runs.append((result, attacker))
    (one, a1), (batch, a2) = runs
    assert a1.sent == a2.sent
    np.testing.assert_array_equal(one.height_m, batch.height_m)
    assert one.counters["rejected"] == batch.counters["rejected"]
    assert one.counters["refused_senders"] == batch.counters["refused_senders"]
    kinds: Any = batch.counters["rejected"]
    assert all(kinds[k] > 0 for k in NEIGHBOUR_REJECTION_KINDS if k != "not_shared_vector")


@pytest.mark.slow  # four 3 s runs in a moving frame: 4-8 s measured
def test_batched_frames_fly_a_moving_frame_as_one_by_one(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A V of four turning and changing shape (the frame's XRAE_SLOT before ODOMETRY, the
    formation commands through the vehicles): batched frames and inbox, laws one by one
    (batched laws take no slot), the same flight and counters bit for bit."""
    from test_formation_paths import BASE

    from xrae_jsbsim.sim.scenario import scenario_from_dict

    runs = []
    for batched in (False, True):
        with monkeypatch.context() as m:
            m.setattr(mavlink_path, "BATCH_MIN_AGENTS", 1 if batched else 10**6)
            runs.append(run_scenario(scenario_from_dict(BASE), "linear"))
    one, batch = runs
    _same(one, batch)
    assert batch.record.slot_m is not None
    np.testing.assert_array_equal(one.record.slot_m, batch.record.slot_m)
    assert batch.counters["formation_commands_flown"] == 4
    # every law was handed its slot (XRAE_SLOT parsed by the agents) at every tick, batched
    from test_formation_paths import _fly, _slot_array

    flown = []
    for batched in (False, True):
        with monkeypatch.context() as m:
            m.setattr(mavlink_path, "BATCH_MIN_AGENTS", 1 if batched else 10**6)
            flown.append(_fly(BASE, "mavlink")[0])
    for a, b in zip(*flown, strict=True):
        assert len(a.ticks) == len(b.ticks) == 3 * 40
        for ta, tb in zip(a.ticks, b.ticks, strict=True):
            assert ta.slot is not None and tb.slot is not None
            np.testing.assert_array_equal(_slot_array(ta.slot), _slot_array(tb.slot))
