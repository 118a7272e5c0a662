"""The fast codec is pymavlink, byte for byte: same frames, same decoded fields, same errors."""

from __future__ import annotations

import math
import random
import struct

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.linear_plant import paper_operating_point
from xrae_jsbsim.mavlink import AGENT_COMPID, ChannelMap, Endpoint, codec, key_from_passphrase
from xrae_jsbsim.mavlink.agent import AgentController
from xrae_jsbsim.mavlink.formation import paper_laws
from xrae_jsbsim.mavlink.protocol import mavlink2
from xrae_jsbsim.mavlink.vehicle import Vehicle, VehicleSettings

M = mavlink2
KEY = key_from_passphrase("codec")


def random_value(rng: random.Random, code: str):
    if code in "fd":
        return rng.choice([0.0, -1.5, 3.25, 1e-3, rng.uniform(-1e3, 1e3)])
    if code == "s":
        return b""
    size = struct.calcsize("<" + code)
    signed = code.islower() and code not in "c"
    bits = 8 * size
    lo, hi = (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) if signed else (0, 2**bits - 1)
    return rng.choice([0, lo, hi, rng.randint(lo, hi)])


def random_message(rng: random.Random, cls):
    """An instance of ``cls`` with random field values of the right types."""
    args = []
    for name, ftype in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        n = cls.array_lengths[cls.ordered_fieldnames.index(name)]
        if ftype == "char":
            size = rng.randint(0, max(1, n))
            args.append(bytes(rng.choice(b"ABCxyz_09") for _ in range(size)))
            continue
        code = {"float": "f", "double": "d", "int8_t": "b", "uint8_t": "B", "int16_t": "h",
                "uint16_t": "H", "int32_t": "i", "uint32_t": "I", "int64_t": "q",
                "uint64_t": "Q", "uint8_t_mavlink_version": "B"}[ftype]
        if n:
            args.append([random_value(rng, code) for _ in range(n)])
        else:
            args.append(random_value(rng, code))
    return cls(*args)


def fields(m):
    return {k: (list(v) if isinstance(v, list | tuple) else v) for k, v in m.to_dict().items()}


@pytest.mark.parametrize("signed", [False, True])
def test_fast_pack_and_decode_equal_pymavlink_for_every_message(signed):
    rng = random.Random(5)
    stock_tx, fast_tx = M.MAVLink(None, 7, 42), M.MAVLink(None, 7, 42)
    stock_rx = M.MAVLink(None, 1, 1)
    fast_rx = M.MAVLink(None, 1, 1)
    if signed:
        for mav in (stock_tx, fast_tx, stock_rx, fast_rx):
            mav.signing.secret_key = KEY
            mav.signing.sign_outgoing = True
            mav.signing.timestamp = 10**12
    checked = 0
    for cls in sorted(set(M.mavlink_map.values()), key=lambda c: c.id):
        msg = random_message(rng, cls)
        want = msg.pack(stock_tx)
        got = codec.fast_pack(msg, fast_tx, cls.crc_extra, _payload(msg, fast_tx))
        stock_tx.seq = fast_tx.seq = (stock_tx.seq + 1) % 256
        assert got == want, cls.msgname  # byte-identical frames
        a = stock_rx.decode(bytearray(want))
        b = codec.decode(fast_rx, bytearray(want))
        assert b.get_type() == a.get_type()
        assert fields(b) == fields(a), cls.msgname
        assert (b.get_srcSystem(), b.get_srcComponent(), b.get_seq()) == (7, 42, a.get_seq())
        checked += 1
    assert checked > 200  # the whole common dialect


def _payload(msg, mav) -> bytes:
    """The payload the generated ``pack`` hands to ``_pack`` (captured, not recomputed)."""
    box = {}

    def grab(mav_, crc_extra, payload, force_mavlink1=False):
        box["p"] = payload
        return b""

    msg._pack = grab
    msg.pack(mav)
    del msg._pack
    return box["p"]


def test_corrupted_frames_raise_the_same_errors():
    rng = random.Random(9)
    tx = M.MAVLink(None, 3, 1)
    for _ in range(2000):
        cls = rng.choice(list(M.mavlink_map.values()))
        frame = bytearray(random_message(rng, cls).pack(tx))
        frame[rng.randrange(1, len(frame))] ^= 1 << rng.randrange(8)
        outcomes = []
        stock = M.MAVLink(None, 1, 1).decode

        def fast(b):
            return codec.decode(M.MAVLink(None, 1, 1), b)

        for decode in (stock, fast):
            try:
                outcomes.append(("ok", decode(bytearray(frame)).get_type()))
            except M.MAVError as err:
                outcomes.append(("error", err.message))
        assert outcomes[0] == outcomes[1]


def test_hot_frames_of_vehicle_and_agent_equal_pymavlink_objects():
    """The four control-loop messages, as the vehicle and agent send them."""
    op = paper_operating_point(height_m=100.0)
    law = paper_laws(op, (-0.349, 0.349))[0]
    channels = ChannelMap.from_limits(law.limits)
    v = Vehicle(1, op.controls, channels, VehicleSettings(50.0), 100.0, 30.0)
    x = op.state.copy()
    x[[st.NORTH, st.EAST, st.W, st.Q, st.PHI, st.PSI]] = [12.0, -3.0, -2.0, 0.05, 0.01, 0.3]
    od, hud = v.controller_telemetry(1.26, x, 30.2)
    ref = M.MAVLink(None, 1, 1)
    (o,) = Endpoint(1, AGENT_COMPID).parse(od)
    want = M.MAVLink_odometry_message(
        1_260_000, M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_FRD, 12.0, -3.0, -100.0, o.q,
        x[st.U], 0.0, -2.0, 0.0, 0.05, 0.0, [math.nan] + [0.0] * 20, [math.nan] + [0.0] * 20,
        0, M.MAV_ESTIMATOR_TYPE_NAIVE, 100).pack(ref)
    assert od[10:] == want[10:]  # same payload and CRC (the header differs in seq only)
    (h,) = Endpoint(1, AGENT_COMPID).parse(hud)
    ref.seq = 1
    want = M.MAVLink_vfr_hud_message(30.2, h.groundspeed, 17, 60, 100.0, h.climb).pack(ref)
    assert hud[10:] == want[10:]
    agent = AgentController(law, channels)
    agent.receive(od)
    agent.receive(hud)
    cmd_frame, vec_frame = agent.step()
    rx = Endpoint(9, 9)
    (c,) = rx.parse(cmd_frame)
    (d,) = rx.parse(vec_frame)
    assert c.get_type() == "SET_ACTUATOR_CONTROL_TARGET"
    assert (c.time_usec, c.target_system, c.target_component, c.group_mlx) == (1_260_000, 1, 1, 0)
    cmd = agent.last_command
    np.testing.assert_allclose(channels.to_surfaces(*c.controls[:4]),
                               (cmd.elevator_rad, 0.0, 0.0, cmd.throttle), atol=1e-7)
    assert (d.name, d.array_id, d.time_usec) == ("XRAE_X", 7, 1_260_000)
    np.testing.assert_allclose(d.data[:7], law.shared_vector(), rtol=1e-6, atol=1e-7)
    assert all(value == 0.0 for value in d.data[7:])


def test_wire_index_matches_unpacked_tuples():
    cls = M.MAVLink_debug_float_array_message
    t = cls.unpacker.unpack(cls.unpacker.pack(5, 7, b"XRAE_X", *range(58)))
    assert t[codec.wire_index(cls, "time_usec")] == 5
    assert t[codec.wire_index(cls, "array_id")] == 7
    assert t[codec.wire_index(cls, "name")].rstrip(b"\x00") == b"XRAE_X"
    assert t[codec.wire_index(cls, "data") + 3] == 3.0
    with pytest.raises(KeyError):
        codec.wire_index(cls, "nope")
