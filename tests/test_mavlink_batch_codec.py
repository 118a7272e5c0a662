"""The batched codec (xrae_jsbsim.mavlink.batch_codec) against stock pymavlink, byte for byte.

Every frame a batch packs is compared with the frame pymavlink's own
``MAVLink_message.pack`` builds from the same values, sequence number,
system, component and signing state; every frame the batch decoder accepts
must be one pymavlink accepts with the same values, and every frame pymavlink
refuses (bad CRC, bad signature, replay, truncated, wrong length) must not be
accepted. Values are random (seeded), so both the float32 rounding and
MAVLink 2's trailing-zero truncation are exercised on each run.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from xrae_jsbsim.mavlink.batch_codec import (
    ACCEPTED,
    REJECTED,
    UNVOUCHED,
    BatchDecoder,
    BatchEncoder,
    SigningState,
    wire_dtype,
)
from xrae_jsbsim.mavlink.signing import SigningMAVLink

#: The messages a control tick sends (ODOMETRY, VFR_HUD, WIND_COV from the vehicles,
#: SET_ACTUATOR_CONTROL_TARGET and DEBUG_FLOAT_ARRAY from the agents) and a few with
#: extensions, char arrays, signed and 64-bit fields.
CLASSES = (
    mavlink2.MAVLink_odometry_message,
    mavlink2.MAVLink_vfr_hud_message,
    mavlink2.MAVLink_wind_cov_message,
    mavlink2.MAVLink_set_actuator_control_target_message,
    mavlink2.MAVLink_debug_float_array_message,
    mavlink2.MAVLink_attitude_message,
    mavlink2.MAVLink_global_position_int_message,
    mavlink2.MAVLink_heartbeat_message,
    mavlink2.MAVLink_statustext_message,
    mavlink2.MAVLink_gps_raw_int_message,
    mavlink2.MAVLink_sys_status_message,
)
KEY = bytes(range(32))


def _random_payloads(enc: BatchEncoder, m: int, rng: np.random.Generator) -> np.ndarray:
    """(m,) payloads of random values; about a third of the fields zero (truncation)."""
    p = enc.empty(m)
    raw = p.view(np.uint8).reshape(m, enc.size)
    raw[:] = rng.integers(0, 256, raw.shape, dtype=np.uint8)
    fields = enc.dtype.fields
    assert fields is not None
    for name in fields:
        field = p[name]
        kind = fields[name][0].base.kind
        if kind == "f":  # finite floats of every magnitude (random bytes give NaNs)
            field[...] = rng.standard_normal(field.shape) * 10.0 ** rng.integers(
                -3, 6, field.shape)
        elif kind == "S":
            width = fields[name][0].itemsize
            field[...] = [bytes(rng.integers(65, 91, rng.integers(0, width + 1)).astype(
                np.uint8)) for _ in range(m)]
        zero = rng.random(field.shape[:1]) < 0.3
        field[zero] = 0
    # trailing runs of zeros of every length: the end of the payload is where truncation bites
    for k in range(m):
        cut = rng.integers(0, enc.size + 1)
        raw[k, cut:] = 0
    return p


def _pymavlink_message(cls: type[mavlink2.MAVLink_message], row: np.void) -> Any:
    """pymavlink's message of one structured payload row (its own constructor)."""
    args = []
    for name in cls.fieldnames:
        v = row[name]
        if isinstance(v, np.ndarray):
            args.append(v.tolist())
        elif isinstance(v, bytes):
            args.append(v)
        else:
            args.append(v.item())
    return cls(*args)


def _pymavlink_frame(cls, row, seq: int, sysid: int, compid: int,
                     signing: tuple[int, int] | None) -> bytes:
    mav = mavlink2.MAVLink(None, sysid, compid)
    mav.seq = seq
    if signing is not None:
        mav.signing.secret_key = KEY
        mav.signing.link_id, mav.signing.timestamp = signing
        mav.signing.sign_outgoing = True
    return bytes(_pymavlink_message(cls, row).pack(mav))


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.msgname)
def test_dtype_is_pymavlinks_wire_layout(cls: type[mavlink2.MAVLink_message]) -> None:
    """A structured row's bytes are ``cls.unpacker``'s packing of the same values
    (exact: the same IEEE bytes)."""
    enc = BatchEncoder(cls)
    rng = np.random.default_rng(cls.id)
    p = _random_payloads(enc, 20, rng)
    assert wire_dtype(cls).itemsize == cls.unpacker.size
    for row in p:
        values = cls.unpacker.unpack(row.tobytes())
        assert cls.unpacker.pack(*values) == row.tobytes()
        # the fields by name (pymavlink's constructor) land where the dtype puts them
        msg = _pymavlink_message(cls, row)
        msg.pack(mavlink2.MAVLink(None, 1, 1))
        assert bytes(msg.get_payload()).ljust(cls.unpacker.size, b"\x00") == row.tobytes()


@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.msgname)
def test_frames_equal_pymavlinks(cls: type[mavlink2.MAVLink_message], signed: bool) -> None:
    """Batch frames are pymavlink's frames byte for byte, over random values, all 256
    sequence numbers and senders, signed (random link ids and timestamps) and unsigned."""
    enc = BatchEncoder(cls)
    rng = np.random.default_rng(1000 + cls.id + signed)
    m = 300
    p = _random_payloads(enc, m, rng)
    seq = rng.integers(0, 256, m)
    seq[:256] = np.arange(256)
    sysid = rng.integers(1, 256, m)
    compid = rng.integers(0, 256, m)
    link_id = rng.integers(0, 256, m)
    stamp = rng.integers(0, 2**48 - 1, m)
    states = None
    if signed:
        states = [SigningState(KEY, 0, 0) for _ in range(m)]
        for s, lid, ts in zip(states, link_id.tolist(), stamp.tolist(), strict=True):
            s.link_id, s.timestamp = lid, ts
    frames = enc.frames(p, seq, sysid, compid, states)
    assert len(frames) == m
    for k in range(m):
        expected = _pymavlink_frame(cls, p[k], int(seq[k]), int(sysid[k]), int(compid[k]),
                                    (int(link_id[k]), int(stamp[k])) if signed else None)
        assert frames[k] == expected, f"frame {k}"
        if signed:
            assert states is not None and states[k].timestamp == stamp[k] + 1


def _receiver(signed: bool) -> SigningMAVLink:
    mav = SigningMAVLink(None, 200, 1)
    mav.robust_parsing = True
    if signed:
        mav.enable_signing(KEY)
    return mav


def _pymavlink_accepts(mav: SigningMAVLink, frame: bytes) -> Any:
    """pymavlink's verdict on one datagram: the message, or None if it refused it."""
    try:
        msgs = mav.parse_buffer(frame) or []
    except mavlink2.MAVError:
        return None
    good = [m for m in msgs if m.get_type() not in ("BAD_DATA",) and
            not m.get_type().startswith("UNKNOWN")]
    return good[0] if good else None


@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
@pytest.mark.parametrize("cls", CLASSES[:5], ids=lambda c: c.msgname)
def test_decoder_accepts_what_pymavlink_accepts(
        cls: type[mavlink2.MAVLink_message], signed: bool) -> None:
    """Valid frames: accepted, values equal to pymavlink's decoding (exact, the same
    float32 bytes); corrupted ones (a flipped bit anywhere, a cut tail, a wrong key, a
    replayed stamp): never accepted where pymavlink refuses them."""
    enc = BatchEncoder(cls)
    dec = BatchDecoder(cls)
    rng = np.random.default_rng(2000 + cls.id + signed)
    m = 120
    p = _random_payloads(enc, m, rng)
    sender = SigningMAVLink(None, 7, 191)
    if signed:
        sender.enable_signing(KEY)
    frames = enc.frames(p, np.arange(m), np.full(m, 7), np.full(m, 191),
                        [sender.signing] * m if signed else None)
    # valid: every one accepted by a fresh receiver each (pymavlink's and ours apart)
    ours = [_receiver(signed) for _ in range(m)]
    theirs = [_receiver(signed) for _ in range(m)]
    got = dec.decode(frames, ours)
    assert (got.status == ACCEPTED).all()
    for k in range(m):
        msg = _pymavlink_accepts(theirs[k], frames[k])
        assert msg is not None
        assert bytes(got.values[k:k + 1].view(np.uint8)) == p[k].tobytes()
        assert (got.sysid[k], got.compid[k], got.seq[k]) == (7, 191, k % 256)
    # corrupted copies
    bad: list[bytes] = []
    for k, f in enumerate(frames):
        b = bytearray(f)
        choice = k % 4
        if choice == 0:  # one bit flipped anywhere
            i = int(rng.integers(0, len(b)))
            b[i] ^= 1 << int(rng.integers(0, 8))
        elif choice == 1:  # the datagram cut short
            b = b[:int(rng.integers(0, len(b)))]
        elif choice == 2:  # a byte appended
            b.append(int(rng.integers(0, 256)))
        else:  # a payload byte changed, CRC kept
            b[10 + int(rng.integers(0, b[1]))] ^= 0x5A
        bad.append(bytes(b))
    ours = [_receiver(signed) for _ in range(m)]
    theirs = [_receiver(signed) for _ in range(m)]
    got = dec.decode(bad, ours)
    refused = 0
    for k in range(m):
        msg = _pymavlink_accepts(theirs[k], bad[k])
        if msg is None:
            refused += 1
            assert got.status[k] != ACCEPTED, f"frame {k}: pymavlink refuses it"
        elif got.status[k] == ACCEPTED:  # then with pymavlink's values
            payload = bytes(msg.get_payload()).ljust(enc.size, b"\x00")
            assert bytes(got.values[k:k + 1].view(np.uint8)) == payload
    assert refused >= m // 2  # the flips, cuts and payload changes at least


def test_decoder_refuses_bad_signatures_and_replays() -> None:
    """A frame signed with another key is REJECTED and counted as a bad signature; the
    same good frame a second time is REJECTED as a replay; unsigned frames to a signing
    receiver are left to pymavlink (UNVOUCHED), as are signed ones to a receiver without
    a key."""
    cls = mavlink2.MAVLink_debug_float_array_message
    enc, dec = BatchEncoder(cls), BatchDecoder(cls)
    p = _random_payloads(enc, 3, np.random.default_rng(5))
    good, forged = SigningMAVLink(None, 3, 191), SigningMAVLink(None, 3, 191)
    good.enable_signing(KEY)
    forged.enable_signing(bytes(32))
    forged.signing.timestamp = good.signing.timestamp
    frames = enc.frames(p, [0, 1, 2], [3] * 3, [191] * 3, [good.signing] * 3)
    fake = enc.frames(p[:1], [3], [3], [191], [forged.signing])
    plain = enc.frames(p[:1], [4], [3], [191])
    rx = _receiver(True)
    got = dec.decode([frames[0], fake[0], frames[0], frames[1], plain[0]], [rx] * 5)
    assert got.status.tolist() == [ACCEPTED, REJECTED, REJECTED, ACCEPTED, UNVOUCHED]
    assert (rx.stats.good, rx.stats.bad_signature, rx.stats.replayed) == (2, 1, 1)
    assert dec.decode([frames[2]], [_receiver(False)]).status.tolist() == [UNVOUCHED]
    assert dec.decode(plain, None).status.tolist() == [ACCEPTED]


def test_decoder_leaves_other_messages_and_junk_to_pymavlink() -> None:
    """Another message id, MAVLink 1, unknown flags, empty and short datagrams:
    UNVOUCHED, with no value decoded."""
    cls = mavlink2.MAVLink_vfr_hud_message
    enc, dec = BatchEncoder(cls), BatchDecoder(cls)
    p = _random_payloads(enc, 1, np.random.default_rng(6))
    ok = enc.frames(p, [0], [1], [1])[0]
    other = BatchEncoder(mavlink2.MAVLink_attitude_message).frames(
        _random_payloads(BatchEncoder(mavlink2.MAVLink_attitude_message), 1,
                         np.random.default_rng(7)), [0], [1], [1])[0]
    v1 = bytes(mavlink2.MAVLink_vfr_hud_message(1, 2, 3, 4, 5, 6).pack(
        mavlink2.MAVLink(None, 1, 1), force_mavlink1=True))
    flags = bytearray(ok)
    flags[2] = 0x02
    got = dec.decode([other, v1, bytes(flags), b"", ok[:5], ok])
    assert got.status.tolist() == [UNVOUCHED] * 5 + [ACCEPTED]
    assert not got.values[:5].view(np.uint8).any()


def test_encoder_does_not_touch_the_payload_array() -> None:
    """Framing reads the payloads; a caller may reuse its array for the next tick."""
    enc = BatchEncoder(mavlink2.MAVLink_odometry_message)
    p = _random_payloads(enc, 4, np.random.default_rng(8))
    before = copy.deepcopy(p)
    enc.frames(p, [0] * 4, [1] * 4, [1] * 4)
    assert p.tobytes() == before.tobytes()
    assert enc.frames(enc.empty(0), [], [], []) == []
