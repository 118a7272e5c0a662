"""MAVLink 2 signing: forged, wrongly signed and replayed commands have no effect."""

from __future__ import annotations

import numpy as np
import pytest

from xrae_jsbsim.mavlink import AGENT_COMPID, Endpoint, key_from_passphrase
from xrae_jsbsim.mavlink.network import LinkKind, agent
from xrae_jsbsim.mavlink.protocol import mavlink2
from xrae_jsbsim.mavlink.signing import SigningMAVLink
from xrae_jsbsim.plants.linear_plant import LinearPlant, paper_operating_point
from xrae_jsbsim.sim.loop import LoopConfig, SimulationLoop

LIMITS_RAD = (-0.349, 0.349)
KEY = key_from_passphrase("xrae-formation")
CONTROL_HZ = 50.0
FORGE_FROM_S, FORGE_TO_S = 3.0, 5.0  # forged frames every tick over [3, 5) s: 100 frames


def make_loop(signing_key):
    from xrae_jsbsim.sim.laws import paper_laws

    op = paper_operating_point(height_m=100.0)
    plant = LinearPlant(op, 4, 100.0, elevator_limits_rad=LIMITS_RAD)
    plant.apply_w_impulse(0, 1.0)
    return SimulationLoop(plant, paper_laws(op, LIMITS_RAD),
                          LoopConfig(CONTROL_HZ, signing_key=signing_key))


def forged_actuators(t_s, key=None):
    """Full nose-down, zero throttle for vehicle 1, claiming to come from agent 1.

    Stamped 0.1 s in the future, so that without signing it wins over the
    genuine commands of the next ticks (they look out of order).
    """
    ep = Endpoint(1, AGENT_COMPID, key)
    msg = mavlink2.MAVLink_set_actuator_control_target_message(
        round((t_s + 0.1) * 1e6), 0, 1, 1, [0.0, -1.0, 0.0, 0.0, 0, 0, 0, 0])
    return ep.encode(msg, t_s)


def run(loop, forge=None, until_s=8.0):
    while loop.time_s < until_s - 1e-9:
        t = loop.time_s
        if forge is not None and FORGE_FROM_S <= t < FORGE_TO_S - 1e-9:
            loop.path.ground_station.send_raw(forge(t))
        if not loop.step():
            break  # an aircraft left the flight envelope: the run is over
    return loop.record()


@pytest.fixture(scope="module")
def signed_reference():
    return run(make_loop(KEY))


@pytest.mark.slow
def test_signing_does_not_change_the_flight(signed_reference):
    unsigned = run(make_loop(None))
    # Signing adds 13 bytes to each frame and nothing to its payload: identical runs.
    np.testing.assert_array_equal(unsigned.states, signed_reference.states)


@pytest.mark.slow
def test_forged_unsigned_command_has_no_effect(signed_reference):
    loop = make_loop(KEY)
    rec = run(loop, forge=forged_actuators)
    np.testing.assert_array_equal(rec.states, signed_reference.states)  # bit for bit
    np.testing.assert_array_equal(rec.controls, signed_reference.controls)
    c = loop.counters()["vehicles"]["1"]
    assert c["signing_unsigned_rejected"] == 100  # one per forged frame
    assert c["commands_accepted"] == 400  # only its agent's 400 commands
    # Without signing the same forgery still changes nothing: actuator commands are
    # taken only on the onboard link, never from the ground link.
    open_loop = make_loop(None)
    rec_open = run(open_loop, forge=forged_actuators)
    np.testing.assert_array_equal(rec_open.states, signed_reference.states)
    c_open = open_loop.counters()["vehicles"]["1"]
    assert c_open["commands_wrong_link"] == 100
    assert c_open["commands_accepted"] == 400


@pytest.mark.slow
def test_wrong_key_is_rejected(signed_reference):
    loop = make_loop(KEY)
    other = key_from_passphrase("not-the-key")
    rec = run(loop, forge=lambda t: forged_actuators(t, other))
    np.testing.assert_array_equal(rec.states, signed_reference.states)
    assert loop.counters()["vehicles"]["1"]["signing_bad_signature"] == 100


@pytest.mark.slow
def test_replayed_frames_are_rejected(signed_reference, monkeypatch):
    loop = make_loop(KEY)
    captured: list[bytes] = []
    send_on = loop.network.send_on

    def spy(links, frame, t_s):
        if links and links[0].src == agent(1) and links[0].kind is LinkKind.ONBOARD \
                and t_s < 1.0:
            captured.append(frame)  # genuine, correctly signed commands of agent 1
        send_on(links, frame, t_s)

    monkeypatch.setattr(loop.network, "send_on", spy)
    run(loop, until_s=FORGE_FROM_S)
    assert len(captured) == 50
    replay = iter(captured)
    rec = run(loop, forge=lambda t: next(replay), until_s=4.0)
    n = round(CONTROL_HZ * (4.0 - FORGE_FROM_S))
    np.testing.assert_array_equal(rec.states, signed_reference.states[:, : len(rec.time_s)])
    assert loop.counters()["vehicles"]["1"]["signing_replayed"] == n


def test_forged_timestamp_cannot_lock_out_the_sender():
    """A wrongly signed frame with a far-future timestamp must not advance the stream clock."""
    rx = SigningMAVLink(None, 1, 1)
    rx.enable_signing(KEY)
    tx = SigningMAVLink(None, 1, AGENT_COMPID)
    tx.enable_signing(KEY)
    bad = SigningMAVLink(None, 1, AGENT_COMPID)
    bad.enable_signing(key_from_passphrase("attacker"))
    bad.signing.timestamp += 10**9  # about 3 hours ahead
    msg = mavlink2.MAVLink_heartbeat_message(1, 0, 0, 0, 4, 3)
    rx.robust_parsing = True
    assert rx.parse_char(msg.pack(bad)).get_type() == "BAD_DATA"
    assert rx.parse_char(msg.pack(tx)).get_type() == "HEARTBEAT"
    assert (rx.stats.bad_signature, rx.stats.good) == (1, 1)
