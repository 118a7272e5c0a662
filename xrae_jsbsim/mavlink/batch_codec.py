"""Batched MAVLink 2 frames: one message type for many endpoints, packed and parsed together.

A control tick of N aircraft sends N frames of each hot message (ODOMETRY,
VFR_HUD from the vehicles; SET_ACTUATOR_CONTROL_TARGET, DEBUG_FLOAT_ARRAY
from the agents). :mod:`.codec` frames them one by one with ``struct``;
this module frames all N of one type at once:

- the wire layout of a message is a numpy structured dtype taken from
  pymavlink's generated class (:func:`wire_dtype`: ``ordered_fieldnames``,
  ``fieldtypes``, ``array_lengths``, extensions last, as ``cls.unpacker``
  packs them), so the payloads of a batch are one array ``(N,)`` filled by
  columns;
- MAVLink 2's trailing-zero truncation, the headers (length, incompat
  flags, the sequence number of each sender's link, system and component,
  the 24-bit id) are computed over the whole batch with numpy;
- the CRC-16/MCRF4XX (X.25) with the message's CRC_EXTRA is computed for
  every frame of the batch in one compiled loop (numba, :func:`_frame_batch`,
  with the truncation and the headers), and a signed frame gets its
  signature per frame from ``hashlib.sha256`` (C).

:class:`BatchDecoder` reads a batch of received datagrams the same way: the
headers checked over the batch, the CRC per frame, the payloads (truncated
ones padded with zeros) gathered into one structured array. It vouches only
for what it fully checked (:data:`ACCEPTED`); a frame with a bad CRC, a wrong
length, a truncated datagram, unknown flags or another message id is
:data:`UNVOUCHED`, for the caller to hand to pymavlink's own parser, which
decides and counts, exactly as :class:`~.codec.FrameDecoder` does for one
frame; a signed frame whose signature (or replay stamp) the receiver refuses
is :data:`REJECTED` (counted by the receiver's
:meth:`~.signing.SigningMAVLink.check_signature`).

Both are byte for byte pymavlink's: tests/test_mavlink_batch_codec.py checks
them against stock pymavlink on random values, many sequence numbers,
signed and unsigned, valid and corrupted.
"""

from __future__ import annotations

import hashlib
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numba import njit
from pymavlink.dialects.v20 import common as mavlink2

__all__ = [
    "ACCEPTED",
    "REJECTED",
    "UNVOUCHED",
    "BatchDecoder",
    "BatchEncoder",
    "DecodedBatch",
    "SigningState",
    "wire_dtype",
]

_M = mavlink2
_MARKER_V2 = _M.PROTOCOL_MARKER_V2
_SIGNED = _M.MAVLINK_IFLAG_SIGNED
_SIG_LEN = _M.MAVLINK_SIGNATURE_BLOCK_LEN  # 13: link id, 6-byte timestamp, 6-byte signature
_HEADER_LEN = 10  # magic, len, incompat, compat, seq, sysid, compid, msgid[3]
_CRC_LEN = 2
_SIGN_PREFIX = struct.Struct("<BQ")

#: A frame the decoder checked in full and decoded.
ACCEPTED = 0
#: A signed frame whose signature or timestamp its receiver refused (counted there).
REJECTED = 1
#: A frame the decoder does not vouch for: hand it to pymavlink's parser.
UNVOUCHED = 2

#: MAVLink C types -> numpy (little endian, as the wire).
_NUMPY_TYPES = {
    "uint64_t": "<u8", "int64_t": "<i8", "double": "<f8", "uint32_t": "<u4",
    "int32_t": "<i4", "float": "<f4", "uint16_t": "<u2", "int16_t": "<i2",
    "uint8_t": "u1", "int8_t": "i1", "char": "S1",
}


def wire_dtype(cls: type[mavlink2.MAVLink_message]) -> np.dtype:
    """The payload of ``cls`` as a packed numpy structured dtype, fields in wire order.

    Arrays are subarray fields (``q`` of ODOMETRY is ``('<f4', (4,))``), char
    arrays byte strings (``name`` of DEBUG_FLOAT_ARRAY is ``S10``); the
    extension fields come last, as pymavlink's ``ordered_fieldnames`` and
    ``unpacker`` put them. The dtype's size is the untruncated payload's.

    Examples
    --------
    >>> dt = wire_dtype(mavlink2.MAVLink_vfr_hud_message)
    >>> dt.names, dt.itemsize
    (('airspeed', 'groundspeed', 'alt', 'climb', 'heading', 'throttle'), 20)
    """
    fields: list[tuple[Any, ...]] = []
    for k, name in enumerate(cls.ordered_fieldnames):
        ctype = cls.fieldtypes[cls.fieldnames.index(name)]
        ctype = ctype.removesuffix("_mavlink_version")  # HEARTBEAT's mavlink_version
        n = cls.array_lengths[k]
        if ctype == "char":
            fields.append((name, f"S{max(n, 1)}"))
        elif n:
            fields.append((name, _NUMPY_TYPES[ctype], (n,)))
        else:
            fields.append((name, _NUMPY_TYPES[ctype]))
    dtype = np.dtype(fields)
    if dtype.itemsize != cls.unpacker.size:  # pragma: no cover - a layout pymavlink lacks
        raise TypeError(f"{cls.msgname}: the structured dtype has {dtype.itemsize} bytes, "
                        f"pymavlink's unpacker {cls.unpacker.size}")
    return dtype


@dataclass
class SigningState:
    """What signs one sender's frames: its key, link id and next timestamp.

    pymavlink's ``MAVLink.signing`` has these attributes; a batch signs frame
    k with ``states[k]`` and advances its ``timestamp`` by one, as
    ``MAVLink_message.sign_packet`` does.
    """

    secret_key: bytes
    link_id: int
    timestamp: int


class _Signing(Protocol):
    secret_key: bytes | None
    link_id: int
    timestamp: int


@njit(cache=True)
def _crc_accumulate(crc: int, byte: int) -> int:  # pragma: no cover - compiled
    """One byte into a CRC-16/MCRF4XX (pymavlink's ``x25crc.accumulate``)."""
    tmp = byte ^ (crc & 0xFF)
    tmp = (tmp ^ (tmp << 4)) & 0xFF
    return ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF


@njit(cache=True)
def _frame_batch(rows: np.ndarray, seq: np.ndarray, sysid: np.ndarray, compid: np.ndarray,
                 msg_id: int, crc_extra: int, flags: int,
                 out: np.ndarray, lengths: np.ndarray) -> None:  # pragma: no cover - compiled
    """Frames (without signature) of payload bytes ``rows`` (M, L) into ``out`` (M, L + 12):
    MAVLink 2 truncation (trailing zeros, at least one byte), header, payload, CRC with
    ``crc_extra``; ``lengths[k]`` the bytes of frame k."""
    m, size = rows.shape
    for k in range(m):
        plen = size
        while plen > 1 and rows[k, plen - 1] == 0:
            plen -= 1
        out[k, 0] = 0xFD
        out[k, 1] = plen
        out[k, 2] = flags
        out[k, 3] = 0
        out[k, 4] = seq[k] & 0xFF
        out[k, 5] = sysid[k]
        out[k, 6] = compid[k]
        out[k, 7] = msg_id & 0xFF
        out[k, 8] = (msg_id >> 8) & 0xFF
        out[k, 9] = msg_id >> 16
        crc = 0xFFFF
        for i in range(1, 10):
            crc = _crc_accumulate(crc, out[k, i])
        for i in range(plen):
            b = rows[k, i]
            out[k, 10 + i] = b
            crc = _crc_accumulate(crc, b)
        crc = _crc_accumulate(crc, crc_extra)
        out[k, 10 + plen] = crc & 0xFF
        out[k, 11 + plen] = crc >> 8
        lengths[k] = 12 + plen


@njit(cache=True)
def _check_batch(buf: np.ndarray, starts: np.ndarray, lengths: np.ndarray, msg_id: int,
                 crc_extra: int, rows: np.ndarray, head: np.ndarray,
                 status: np.ndarray) -> None:  # pragma: no cover - compiled
    """Check the M datagrams ``buf[starts[k]:starts[k] + lengths[k]]``: a whole MAVLink 2
    frame of ``msg_id`` with flags 0 or signed, its length and CRC right; ``status[k]`` 0
    (good, unsigned), 1 (good, signed: signature not checked) or 2 (not vouched for);
    ``head[k]`` seq, sysid, compid; ``rows[k]`` the payload, zero-padded (zeros unless good)."""
    m, size = rows.shape
    for k in range(m):
        status[k] = 2
        n = lengths[k]
        s = starts[k]
        if n < 12 or buf[s] != 0xFD:
            continue
        plen = buf[s + 1]
        flags = buf[s + 2]
        if flags != 0 and flags != 1:
            continue
        if n != 12 + plen + (13 if flags == 1 else 0) or plen > size:
            continue
        if (buf[s + 7] | (buf[s + 8] << 8) | (buf[s + 9] << 16)) != msg_id:
            continue
        crc = 0xFFFF
        for i in range(1, 10 + plen):
            crc = _crc_accumulate(crc, buf[s + i])
        crc = _crc_accumulate(crc, crc_extra)
        if crc != (buf[s + 10 + plen] | (buf[s + 11 + plen] << 8)):
            continue
        head[k, 0] = buf[s + 4]
        head[k, 1] = buf[s + 5]
        head[k, 2] = buf[s + 6]
        for i in range(plen):
            rows[k, i] = buf[s + 10 + i]
        status[k] = flags


class BatchEncoder:
    """Frames of one message type for many senders at once (module docstring).

    Examples
    --------
    >>> enc = BatchEncoder(mavlink2.MAVLink_vfr_hud_message)
    >>> p = enc.empty(2)
    >>> p["airspeed"] = [17.0, 18.0]
    >>> p["heading"] = [90, 180]
    >>> a, b = enc.frames(p, seq=[0, 7], sysid=[1, 2], compid=[1, 1])
    >>> mav = mavlink2.MAVLink(None)
    >>> m = mav.decode(bytearray(b))
    >>> (m.airspeed, m.heading, m.get_seq(), m.get_srcSystem())
    (18.0, 180, 7, 2)
    """

    def __init__(self, cls: type[mavlink2.MAVLink_message]) -> None:
        self.cls = cls
        self.msg_id: int = cls.id
        self.crc_extra: int = cls.crc_extra
        self.dtype = wire_dtype(cls)
        self.size: int = self.dtype.itemsize

    def empty(self, n: int) -> np.ndarray:
        """Payloads (n,) of this message, every field zero."""
        return np.zeros(n, self.dtype)

    def frames(
        self, payloads: np.ndarray, seq: Sequence[int] | np.ndarray,
        sysid: Sequence[int] | np.ndarray, compid: Sequence[int] | np.ndarray,
        signing: Sequence[_Signing | SigningState] | None = None,
    ) -> list[bytes]:
        """Frame k of ``payloads[k]`` from (``sysid[k]``, ``compid[k]``) with sequence
        number ``seq[k]``; signed with ``signing[k]`` (its timestamp advanced) when given.

        The caller advances its senders' sequence numbers (one per frame).
        """
        m = len(payloads)
        if m == 0:
            return []
        rows = np.ascontiguousarray(payloads, self.dtype).view(np.uint8).reshape(m, self.size)
        width = self.size + _HEADER_LEN + _CRC_LEN
        buf = np.empty((m, width), np.uint8)
        lengths = np.empty(m, np.int64)
        _frame_batch(rows, np.asarray(seq, np.int64), np.asarray(sysid, np.int64),
                     np.asarray(compid, np.int64), self.msg_id, self.crc_extra,
                     _SIGNED if signing is not None else 0, buf, lengths)
        raw = buf.tobytes()
        out = [raw[start:start + n] for start, n in
               zip(range(0, m * width, width), lengths.tolist(), strict=True)]
        if signing is not None:
            out = [_signed(frame, s) for frame, s in zip(out, signing, strict=True)]
        return out


def _signed(frame: bytes, signing: _Signing | SigningState) -> bytes:
    """``frame`` with its MAVLink 2 signature (``sign_packet``); advances the timestamp."""
    key = signing.secret_key
    if key is None:
        raise ValueError("a signed batch needs a secret key for every sender")
    buf = frame + _SIGN_PREFIX.pack(signing.link_id, signing.timestamp)[:7]
    h = hashlib.sha256(key)
    h.update(buf)
    signing.timestamp += 1
    return buf + h.digest()[:6]


@dataclass
class DecodedBatch:
    """What :meth:`BatchDecoder.decode` found in a batch of M datagrams.

    Attributes
    ----------
    status
        (M,) :data:`ACCEPTED`, :data:`REJECTED` or :data:`UNVOUCHED` per datagram.
    sysid, compid, seq
        (M,) header fields (0 where the datagram has no header).
    values
        (M,) payloads in the message's :func:`wire_dtype`, zero-padded where
        truncated; all zeros where not accepted.
    """

    status: np.ndarray
    sysid: np.ndarray
    compid: np.ndarray
    seq: np.ndarray
    values: np.ndarray


class BatchDecoder:
    """Checks and decodes a batch of datagrams of one message type (module docstring)."""

    def __init__(self, cls: type[mavlink2.MAVLink_message]) -> None:
        self.cls = cls
        self.msg_id: int = cls.id
        self.dtype = wire_dtype(cls)
        self.size: int = self.dtype.itemsize
        self.crc_extra: int = cls.crc_extra

    def decode(self, frames: Sequence[bytes], receivers: Sequence[Any] | None = None
               ) -> DecodedBatch:
        """Check and decode ``frames``; ``receivers[k]`` (a pymavlink ``MAVLink``, e.g.
        :class:`~.signing.SigningMAVLink`) verifies the signature of frame k when it
        signs. Without ``receivers`` a frame is accepted unsigned only.

        As pymavlink (and :class:`~.codec.FrameDecoder`): a signed frame to a
        receiver without a key, or an unsigned one to a receiver with a key, is
        :data:`UNVOUCHED` (pymavlink's parser decides and counts).
        """
        m = len(frames)
        lengths = np.fromiter(map(len, frames), np.int64, m)
        starts = np.zeros(m, np.int64)
        np.cumsum(lengths[:-1], out=starts[1:])
        buf = np.frombuffer(b"".join(frames), np.uint8)
        rows = np.zeros((m, self.size), np.uint8)
        head = np.zeros((m, 3), np.uint8)
        checked = np.empty(m, np.int8)
        _check_batch(buf, starts, lengths, self.msg_id, self.crc_extra, rows, head, checked)
        status = np.where(checked == 2, UNVOUCHED, ACCEPTED).astype(np.int8)
        keys = [None] * m if receivers is None else [r.signing.secret_key for r in receivers]
        for k, (c, key) in enumerate(zip(checked.tolist(), keys, strict=True)):
            if c == 2:
                continue
            if key is None:  # pymavlink decides on a signed frame to an endpoint without a key
                if c == 1:
                    status[k] = UNVOUCHED
            elif c == 0:  # unsigned frame to a signing endpoint: pymavlink counts it
                status[k] = UNVOUCHED
            else:
                assert receivers is not None
                status[k] = self._verify(receivers[k], frames[k], head[k])
        rows[status != ACCEPTED] = 0
        values = rows.view(self.dtype).reshape(m)
        return DecodedBatch(status, head[:, 1], head[:, 2], head[:, 0], values)

    def _verify(self, mav: Any, frame: bytes, head: np.ndarray) -> int:
        """ACCEPTED or REJECTED: ``mav``'s verdict on the signature of ``frame``."""
        if mav.check_signature(bytearray(frame), int(head[1]), int(head[2])):
            return ACCEPTED
        callback = mav.signing.allow_unsigned_callback
        if callback is not None:  # as pymavlink does after a failed check
            callback(mav, self.msg_id)
        return REJECTED
