"""Hostile input: malformed and adversarial frames never crash a vehicle or break a limit."""

from __future__ import annotations

import math
import random
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hs

from xrae_jsbsim.mavlink import AGENT_COMPID, GCS_COMPID, GCS_SYSID, Endpoint
from xrae_jsbsim.mavlink.protocol import mavlink2
from xrae_jsbsim.plants.linear_plant import LinearPlant, paper_operating_point
from xrae_jsbsim.sim.laws import paper_laws
from xrae_jsbsim.sim.loop import LoopConfig, SimulationLoop

M = mavlink2
LIMITS_RAD = (-0.349, 0.349)
FRAMES_PER_TICK = 25
DURATION_S = 8.0  # 400 ticks at 50 Hz -> 10,000 hostile datagrams
HOSTILE = [math.nan, math.inf, -math.inf, 1e30, -1e30, 1.0000001, -3.0, 2.0]


class Hostile:
    """Seeded generator of bad frames of every kind the issue lists."""

    def __init__(self, seed: int) -> None:
        self.rng = random.Random(seed)
        self.gcs = Endpoint(GCS_SYSID, GCS_COMPID)
        self.spoof = Endpoint(1, AGENT_COMPID)
        self.kinds: dict[str, int] = {}

    def _valid(self, t_s: float) -> bytes:
        r = self.rng
        choice = r.randrange(4)
        if choice == 0:
            ch = [r.choice(HOSTILE) if r.random() < 0.5 else r.uniform(-1, 1) for _ in range(8)]
            stamp = max(0, round((t_s + r.uniform(-2.0, 0.5)) * 1e6))
            msg = M.MAVLink_set_actuator_control_target_message(
                stamp, r.choice([0, 0, 1, 255]), r.choice([0, 1, 2, 7]), r.choice([0, 1, 5]), ch)
            return self.spoof.encode(msg, t_s)
        if choice == 1:
            cmd = r.choice([M.MAV_CMD_DO_CHANGE_ALTITUDE, M.MAV_CMD_DO_CHANGE_SPEED, 0, 65535])
            params = [r.choice([*HOSTILE, 100.0, -1.0, 0.0]) for _ in range(7)]
            msg = M.MAVLink_command_long_message(r.choice([0, 1, 9]), r.choice([0, 1]), cmd,
                                                 r.randrange(256), *params)
            return self.gcs.encode(msg, t_s)
        if choice == 2:
            return self.gcs.encode(M.MAVLink_param_request_read_message(
                1, 1, bytes(r.randrange(256) for _ in range(16)), r.randrange(-5, 40)), t_s)
        return self.gcs.encode(M.MAVLink_heartbeat_message(
            r.randrange(256), r.randrange(256), r.randrange(256), 0, r.randrange(256), 3), t_s)

    def frame(self, t_s: float) -> bytes:
        r = self.rng
        kind = r.choice(["garbage", "bitflip", "truncated", "unknown_id", "hostile_values",
                         "bad_incompat", "junk_signature", "concatenated", "oversized_len"])
        self.kinds[kind] = self.kinds.get(kind, 0) + 1
        valid = self._valid(t_s)
        if kind == "garbage":
            return bytes(r.randrange(256) for _ in range(r.randrange(1, 300)))
        if kind == "bitflip":
            b = bytearray(valid)
            for _ in range(r.randrange(1, 4)):
                b[r.randrange(1, len(b))] ^= 1 << r.randrange(8)
            return bytes(b)
        if kind == "truncated":
            return valid[: r.randrange(1, len(valid))]
        if kind == "unknown_id":
            payload = bytes(r.randrange(256) for _ in range(r.randrange(1, 40)))
            header = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, 0, 1, 1,
                                 r.randrange(20000, 65535), 0)
            return header + payload + bytes(r.randrange(256) for _ in range(2))
        if kind == "bad_incompat":
            b = bytearray(valid)
            b[2] = r.randrange(2, 256)
            return bytes(b)
        if kind == "junk_signature":
            b = bytearray(valid)
            b[2] = 1  # claims to be signed
            return bytes(b) + bytes(r.randrange(256) for _ in range(13))
        if kind == "concatenated":
            return valid + bytes(r.randrange(256) for _ in range(r.randrange(1, 30))) + valid
        if kind == "oversized_len":
            b = bytearray(valid)
            b[1] = 255
            return bytes(b)
        return valid  # hostile_values: well-formed frame, adversarial content


@pytest.mark.slow
def test_ten_thousand_hostile_frames_during_a_run():
    op = paper_operating_point(height_m=100.0)
    plant = LinearPlant(op, 4, 100.0, elevator_limits_rad=LIMITS_RAD)
    plant.apply_w_impulse(0, 1.0)
    loop = SimulationLoop(plant, paper_laws(op, LIMITS_RAD), LoopConfig(50.0, gcs_telemetry=True))
    hostile = Hostile(seed=20261214)
    lo = np.array([LIMITS_RAD[0], -0.35, -0.35, 0.0])
    hi = np.array([LIMITS_RAD[1], 0.35, 0.35, 1.0])
    sent = 0
    while loop.time_s < DURATION_S - 1e-9:
        for _ in range(FRAMES_PER_TICK):
            loop.path.ground_station.send_raw(hostile.frame(loop.time_s))
            sent += 1
        loop.step()  # no exception may escape
        for v in loop.path.vehicles:  # what the vehicle commands, before the plant's own clip
            c = v.applied_controls()
            assert np.all(np.isfinite(c))
            assert np.all(c >= lo - 1e-12)
            assert np.all(c <= hi + 1e-12)
    assert sent >= 10_000
    assert loop.time_s == DURATION_S  # the run completed
    assert min(hostile.kinds.values()) > 900  # every kind of attack was tried ~1,100 times
    c = loop.counters()["vehicles"]
    for i in "1234":  # every vehicle heard every datagram and counted each (at least once)
        counted = sum(v for k, v in c[i].items()
                      if k.startswith("parse_") and k != "parse_bytes_in")
        assert counted >= sent
        assert c[i]["parse_bad_crc"] > 1000
        assert c[i]["parse_unknown_msgid"] > 500
        assert c[i]["parse_truncated"] > 500
        assert c[i]["parse_bad_flags"] > 500
        assert c[i]["commands_wrong_link"] > 500  # actuator frames on the ground link
        assert c[i]["handler_errors"] == 0
    assert loop.record().states.shape == (4, 400, 12)
    assert np.isfinite(loop.record().states).all()


@pytest.mark.slow
@settings(max_examples=300, deadline=None)
@given(hs.lists(hs.binary(min_size=0, max_size=400), min_size=1, max_size=5))
def test_endpoint_parse_never_raises(datagrams):
    ep = Endpoint(1, 1)
    for d in datagrams:
        msgs = ep.parse(d)
        assert isinstance(msgs, list)
    s = ep.parse_stats
    assert s.bytes_in == sum(len(d) for d in datagrams)


@pytest.mark.slow
def test_hostile_frames_to_an_agent_never_escape():
    """Spoofed ODOMETRY (old, NaN), bad neighbour vectors and garbage, straight to agent 1."""
    op = paper_operating_point(height_m=100.0)
    plant = LinearPlant(op, 4, 100.0, elevator_limits_rad=LIMITS_RAD)
    loop = SimulationLoop(plant, paper_laws(op, LIMITS_RAD), LoopConfig(50.0))
    rng = random.Random(3)
    spoof_vehicle = Endpoint(1, 1)
    spoof_neighbour = Endpoint(2, AGENT_COMPID)
    sent = 0
    while loop.time_s < 4.0 - 1e-9:
        t = loop.time_s
        for _ in range(5):
            r = rng.random()
            if r < 0.3:
                stamp = max(0, round((t - rng.uniform(0.0, 2.0)) * 1e6))  # older than now
                vals = [rng.choice([math.nan, 1.0, 1e30]) for _ in range(13)]
                frame = spoof_vehicle.encode(M.MAVLink_odometry_message(
                    stamp, 1, 12, *vals[:3], vals[3:7], *vals[7:13], [0.0] * 21, [0.0] * 21,
                    0, 0, 0), t)
            elif r < 0.6:
                n = rng.choice([4, 7, 9])
                data = [rng.choice([math.nan, math.inf, 0.5]) for _ in range(n)] + [0.0] * (58 - n)
                frame = spoof_neighbour.encode(M.MAVLink_debug_float_array_message(
                    round(t * 1e6), rng.choice([b"XRAE_X", b"OTHER"]), n, data), t)
            else:
                frame = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 120)))
            loop.path.agents[0].receive(frame)  # must not raise
            sent += 1
        loop.step()
    a = loop.counters()["agents"]["1"]
    assert sent == 1000
    assert a["handler_errors"] == 0
    assert a["law_errors"] == 0  # bad measurements are filtered before the law sees them
    assert a["bad_measurements"] + a["old_measurements"] > 100
    assert a["bad_vectors"] > 100
    assert loop.counters()["vehicles"]["1"]["commands_accepted"] == 200  # every tick commanded
    assert np.isfinite(loop.record().controls).all()
