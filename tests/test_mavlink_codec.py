"""The fast codec is pymavlink, byte for byte: same frames, same decoded fields, same errors."""

from __future__ import annotations

import math
import random
import struct

import numpy as np
import pytest

from xrae_jsbsim import states as st
from xrae_jsbsim.mavlink import AGENT_COMPID, ChannelMap, Endpoint, codec, key_from_passphrase
from xrae_jsbsim.mavlink.agent import AgentController
from xrae_jsbsim.mavlink.protocol import mavlink2
from xrae_jsbsim.mavlink.vehicle import Vehicle, VehicleSettings
from xrae_jsbsim.plants.linear_plant import paper_operating_point
from xrae_jsbsim.sim.laws import paper_laws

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
def test_fast_pack_equals_pymavlink_for_every_message(signed):
    rng = random.Random(5)
    stock_tx, fast_tx = M.MAVLink(None, 7, 42), M.MAVLink(None, 7, 42)
    stock_rx = M.MAVLink(None, 1, 1)
    if signed:
        for mav in (stock_tx, fast_tx, stock_rx):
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
        b = stock_rx.decode(bytearray(got))  # stock pymavlink takes the frame
        assert b.get_type() == msg.get_type()
        assert (b.get_srcSystem(), b.get_srcComponent()) == (7, 42)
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


HOT_CLASSES = (M.MAVLink_odometry_message, M.MAVLink_vfr_hud_message,
               M.MAVLink_set_actuator_control_target_message,
               M.MAVLink_debug_float_array_message, M.MAVLink_wind_cov_message)


def _wire_values(cls, frame: bytes) -> tuple:
    """The wire-order values of a frame's payload, zero-padded (as pymavlink unpacks it)."""
    mlen = frame[1]
    payload = frame[10:10 + mlen]
    return cls.unpacker.unpack(payload + bytes(cls.unpacker.size - mlen))


@pytest.mark.parametrize("signed", [False, True])
def test_frame_encoder_and_decoder_equal_pymavlink_for_the_hot_messages(signed):
    """FrameEncoder's frames are pymavlink's byte for byte; FrameDecoder's values are its fields."""
    rng = random.Random(11)
    stock_tx, fast_tx, rx = M.MAVLink(None, 3, 191), M.MAVLink(None, 3, 191), M.MAVLink(None, 9, 9)
    if signed:
        for mav in (stock_tx, fast_tx, rx):
            mav.signing.secret_key = KEY
            mav.signing.sign_outgoing = True
            mav.signing.timestamp = 10**12
    decoder = codec.FrameDecoder(HOT_CLASSES)
    for _ in range(50):
        for cls in HOT_CLASSES:
            msg = random_message(rng, cls)
            want = msg.pack(stock_tx)
            stock_tx.seq = (stock_tx.seq + 1) % 256
            values = _wire_values(cls, want)
            got = codec.FrameEncoder(cls).frame(fast_tx, cls.unpacker.pack(*values))
            assert got == want, cls.msgname  # byte-identical frames, seq advanced alike
            assert fast_tx.seq == stock_tx.seq
            hot = decoder.decode(rx, want)
            assert hot == (cls.id, 3, 191, values), cls.msgname
            stock = M.MAVLink(None, 9, 9).decode(bytearray(want))
            assert stock.get_type() == cls.msgname


def test_hot_decoder_head_and_rejections():
    """A head-only layout gives pymavlink's leading values; a corrupt frame is left to pymavlink."""
    cls = M.MAVLink_odometry_message
    decoder = codec.FrameDecoder((cls,), heads={cls.id: "pose_covariance"})
    tx, rx = M.MAVLink(None, 2, 1), M.MAVLink(None, 2, 191)
    msg = random_message(random.Random(3), cls)
    frame = msg.pack(tx)
    n_head = codec.wire_index(cls, "pose_covariance")
    assert n_head == 14  # time_usec, x, y, z, q[4], vx, vy, vz, rollspeed, pitchspeed, yawspeed
    hot = decoder.decode(rx, frame)
    assert hot is not None and hot is not False
    assert hot[3] == _wire_values(cls, frame)[:n_head]
    bad = bytearray(frame)
    bad[12] ^= 0x01  # payload bit flip: CRC fails
    assert decoder.decode(rx, bytes(bad)) is None
    assert decoder.decode(rx, frame[:-1]) is None  # truncated
    signed_rx = M.MAVLink(None, 2, 191)
    signed_rx.signing.secret_key = KEY
    assert decoder.decode(signed_rx, frame) is None  # unsigned where signing is on


def test_one_bytes_object_to_several_receivers_is_decoded_once_and_counted_by_each():
    """The shared vector goes to every neighbour as one bytes object: one decode, same tuple."""
    cls = M.MAVLink_debug_float_array_message
    decoder = codec.FrameDecoder((cls,))
    calls = []
    check = decoder._check
    decoder._check = lambda data: calls.append(1) or check(data)  # type: ignore[method-assign]
    tx = Endpoint(1, AGENT_COMPID)
    frame = tx.encode(M.MAVLink_debug_float_array_message(5, b"XRAE_X", 7, [1.5] * 58), 0.0)
    a, b = Endpoint(2, AGENT_COMPID), Endpoint(3, AGENT_COMPID)
    ra = decoder.decode(a.mav, frame, a.parse_stats)
    rb = decoder.decode(b.mav, frame, b.parse_stats)
    assert ra is rb and ra is not None and ra is not False
    assert len(calls) == 1
    assert a.parse_stats.frames_ok == b.parse_stats.frames_ok == 1
    assert a.parse_stats.bytes_in == b.parse_stats.bytes_in == len(frame)
    copy = bytes(bytearray(frame))  # equal bytes, another object: checked again
    assert decoder.decode(a.mav, copy) == ra
    assert len(calls) == 2


def test_shared_decode_still_checks_each_signature_and_replay():
    """With signing, the cached decode never skips a receiver's signature or replay check."""
    cls = M.MAVLink_set_actuator_control_target_message
    decoder = codec.FrameDecoder((cls,))
    tx = Endpoint(1, AGENT_COMPID, KEY)
    frame = tx.encode(cls(1000, 0, 1, 1, [0.1] * 8), 0.0)
    a, b = Endpoint(1, 1, KEY), Endpoint(2, 1, key_from_passphrase("other"))
    assert decoder.decode(a.mav, frame, a.parse_stats) not in (None, False)
    assert decoder.decode(b.mav, frame, b.parse_stats) is False  # wrong key
    assert decoder.decode(a.mav, frame, a.parse_stats) is False  # replayed
    assert a.signing_stats.replayed == 1
    assert b.signing_stats.bad_signature == 1
    assert a.parse_stats.bad_signature == b.parse_stats.bad_signature == 1


def test_agents_take_one_shared_vector_frame_alike_and_reject_bad_ones():
    """Two neighbours of agent 2 get the same frame; bad name, size or values are counted."""
    op = paper_operating_point(height_m=100.0)
    laws = paper_laws(op, (-0.349, 0.349))
    channels = ChannelMap.from_limits(laws[0].limits)
    receivers = [AgentController(law, channels) for law in laws if 2 in law.neighbours]
    assert len(receivers) >= 2
    n = len(laws[1].gains.states)
    tx = Endpoint(2, AGENT_COMPID)
    dfa = M.MAVLink_debug_float_array_message

    def vector(name: bytes, size: int, value: float, t_us: int) -> bytes:
        return tx.encode(dfa(t_us, name, size, [value] * n + [0.0] * (58 - n)), 0.0)

    good = vector(b"XRAE_X", n, 0.25, 2_000_000)
    for agent in receivers:
        agent.receive(good)
    samples = [agent._samples[2] for agent in receivers]
    for s in samples:
        assert s.stamp_s == 2.0
        np.testing.assert_array_equal(s.vector, [0.25] * n)
    for frame in (vector(b"XRAE_Y", n, 0.25, 3_000_000), vector(b"XRAE_XY", n, 0.25, 3_000_000),
                  vector(b"XRAE_X", n + 1, 0.25, 3_000_000),
                  vector(b"XRAE_X", n, math.nan, 3_000_000)):
        for agent in receivers:
            agent.receive(frame)
    for agent, s in zip(receivers, samples, strict=True):
        assert agent.stats.neighbour_vectors == 1
        assert agent.stats.bad_vectors == 4
        assert agent._samples[2] is s  # the bad frames changed nothing


@pytest.mark.parametrize("bad", [[math.nan], [math.inf], [-math.inf], [math.inf, -math.inf]])
def test_agent_rejects_any_non_finite_odometry_or_vector_value(bad):
    """The one-sum finiteness test catches NaN, inf and infinities that would cancel."""
    op = paper_operating_point(height_m=100.0)
    laws = paper_laws(op, (-0.349, 0.349))
    channels = ChannelMap.from_limits(laws[0].limits)
    agent = AgentController(laws[0], channels)
    v = Vehicle(1, op.controls, channels, VehicleSettings(50.0), 100.0, 30.0)
    x = op.state.copy()
    for k, value in zip((st.U, st.W, st.Q, st.P), bad, strict=False):
        x[k] = value
    od, hud = v.controller_telemetry(1.0, x, 30.0)
    agent.receive(od)
    agent.receive(hud)
    assert agent.stats.bad_measurements == 1
    assert agent.step() is None  # no measurement: no command
    j = laws[0].neighbours[0]
    n = len(laws[0].gains.states)
    data = [0.1] * n
    data[:len(bad)] = bad
    frame = Endpoint(j, AGENT_COMPID).encode(M.MAVLink_debug_float_array_message(
        1_000_000, b"XRAE_X", n, data + [0.0] * (58 - n)), 0.0)
    agent.receive(frame)
    assert agent.stats.bad_vectors == 1 and j not in agent._samples
