"""Faster twins of pymavlink's frame packer and hot-frame decoder, byte-for-byte the same.

pymavlink (2.4.x, pure Python) spends most of a frame's cost on bookkeeping:
the decoder recomputes array offsets with ``sum(lengths[:k])`` for every
field of every frame (17 us for an ODOMETRY), the packer builds header
objects and copies bytearrays. The simulation loop sends ~800 frames per
simulated second for 4 aircraft, so this module keeps pymavlink's generated
message classes (field layout, ``unpacker`` structs, ``crc_extra``,
constructors) and replaces only those two routines:

- :func:`fast_pack`: the body of ``MAVLink_message._pack`` (trailing-zero
  truncation, header, CRC-16/MCRF4XX with crc_extra, optional signature) with
  precompiled structs; install it on a reused message with :func:`speed_up`.
- :class:`FrameDecoder`: the four control-loop messages checked and unpacked
  to value tuples; every other frame goes through pymavlink's own ``decode``.

tests/test_mavlink_codec.py checks both against stock pymavlink on random
frames of every message of the common dialect, valid and corrupted.
"""

from __future__ import annotations

import hashlib
import re
import struct
import types
from collections.abc import Callable
from typing import Any, Literal

from pymavlink.dialects.v20 import common as mavlink2

__all__ = [
    "FrameDecoder",
    "FrameEncoder",
    "HotFrame",
    "build_frame",
    "fast_pack",
    "speed_up",
    "wire_index",
]

_M = mavlink2
_HEADER_V2 = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
_SIGN_PREFIX = struct.Struct("<BQ")
_MARKER_V1 = _M.PROTOCOL_MARKER_V1
_MARKER_V2 = _M.PROTOCOL_MARKER_V2
_SIGNED = _M.MAVLINK_IFLAG_SIGNED
_SIG_LEN = _M.MAVLINK_SIGNATURE_BLOCK_LEN
_FORMAT_TOKEN = re.compile(r"(\d*)([a-zA-Z?])")
_HEADER_V2_TAIL = struct.Struct("<BBBBBBHB")  # the header after the magic byte
_MAGIC_V2 = bytes((_MARKER_V2,))
_mcrf4xx: Callable[[bytes, int], int] | None = getattr(_M, "mcrf4xx", None)


def _crc16_x25(data: bytes, crc: int) -> int:  # pragma: no cover - fastcrc is installed
    x = _M.x25crc()
    x.crc = crc
    x.accumulate(data)
    return int(x.crc)


#: CRC-16/MCRF4XX of bytes, continuing from a start value (0xFFFF for a new frame).
_crc16: Callable[[bytes, int], int] = _mcrf4xx if _mcrf4xx is not None else _crc16_x25


def _crc(data: bytes | bytearray) -> int:
    return _crc16(bytes(data) if isinstance(data, bytearray) else data, 0xFFFF)


def build_frame(
    mav: mavlink2.MAVLink, msg_id: int, crc_extra: int, payload: bytes
) -> tuple[bytes, bytes, int, int]:
    """One MAVLink 2 frame of ``payload`` as pymavlink's ``_pack`` builds it.

    Returns (frame, truncated payload, incompat flags, crc). Does not advance ``mav.seq``.
    """
    payload = payload.rstrip(b"\x00") or payload[:1]  # MAVLink 2 truncation, >= 1 byte
    plen = len(payload)
    signing = mav.signing
    flags = _SIGNED if signing.sign_outgoing else 0
    header = _HEADER_V2.pack(_MARKER_V2, plen, flags, 0, mav.seq, mav.srcSystem,
                             mav.srcComponent, msg_id & 0xFFFF, msg_id >> 16)
    crc = _crc(header[1:] + payload + bytes((crc_extra,)))
    buf = header + payload + _CRC.pack(crc)
    if flags:
        buf += _SIGN_PREFIX.pack(signing.link_id, signing.timestamp)[:7]
        h = hashlib.sha256(signing.secret_key)
        h.update(buf)
        buf += h.digest()[:6]
        signing.timestamp += 1
    return buf, payload, flags, crc


def fast_pack(
    self: mavlink2.MAVLink_message, mav: mavlink2.MAVLink, crc_extra: int, payload: bytes,
    force_mavlink1: bool = False,
) -> bytes:
    """Drop-in for ``MAVLink_message._pack`` (MAVLink 2 path); MAVLink 1 falls back."""
    if force_mavlink1:
        return mavlink2.MAVLink_message._pack(self, mav, crc_extra, payload, force_mavlink1)
    msg_id = self._header.msgId
    buf, payload, flags, crc = build_frame(mav, msg_id, crc_extra, payload)
    plen = len(payload)
    self._payload = payload
    self._header = _M.MAVLink_header(msg_id, flags, 0, plen, mav.seq, mav.srcSystem,
                                     mav.srcComponent)
    self._crc = crc
    self._msgbuf = bytearray(buf)
    return buf


def speed_up(msg: mavlink2.MAVLink_message) -> mavlink2.MAVLink_message:
    """Make ``msg.pack`` use :func:`fast_pack` (for a message object reused every tick)."""
    msg._pack = types.MethodType(fast_pack, msg)
    return msg


# -- hot path: payload tuples, no message objects -------------------------------


def wire_index(cls: type[mavlink2.MAVLink_message], field: str) -> int:
    """Index of ``field``'s first value in the tuple ``cls.unpacker.unpack`` returns."""
    index = 0
    for name in cls.ordered_fieldnames:
        if name == field:
            return index
        k = cls.fieldnames.index(name)
        n = cls.array_lengths[cls.ordered_fieldnames.index(name)]
        index += 1 if (n == 0 or cls.fieldtypes[k] == "char") else n
    raise KeyError(f"{cls.msgname} has no field {field!r}")


class FrameEncoder:
    """Frames of one message type from a payload packed in wire order (``cls.unpacker``)."""

    def __init__(self, cls: type[mavlink2.MAVLink_message]) -> None:
        self.cls = cls
        self.msg_id: int = cls.id
        self.crc_extra: int = cls.crc_extra
        self.unpacker: struct.Struct = cls.unpacker
        self._crc_extra = bytes((cls.crc_extra,))
        self._id_lo, self._id_hi = cls.id & 0xFFFF, cls.id >> 16

    def frame(self, mav: mavlink2.MAVLink, payload: bytes) -> bytes:
        """The next frame of ``mav`` carrying ``payload``; advances ``mav.seq``."""
        if not mav.signing.sign_outgoing:
            return self.frame_unsigned(mav, payload)
        buf = build_frame(mav, self.msg_id, self.crc_extra, payload)[0]
        mav.seq = (mav.seq + 1) & 0xFF
        return buf

    def frame_unsigned(self, mav: mavlink2.MAVLink, payload: bytes) -> bytes:
        """:meth:`frame` for an endpoint that does not sign (build_frame's unsigned branch)."""
        seq = mav.seq
        payload = payload.rstrip(b"\x00") or payload[:1]
        body = _HEADER_V2_TAIL.pack(len(payload), 0, 0, seq, mav.srcSystem,
                                    mav.srcComponent, self._id_lo, self._id_hi) + payload
        mav.seq = (seq + 1) & 0xFF
        return _MAGIC_V2 + body + _CRC.pack(_crc16(body + self._crc_extra, 0xFFFF))


#: (msg id, source system, source component, payload values in wire order)
HotFrame = tuple[int, int, int, tuple[Any, ...]]


class FrameDecoder:
    """Decodes well-formed single-frame datagrams of a few message types to value tuples.

    Returns None for anything it does not fully vouch for (other ids, bad
    length or CRC, unexpected flags, unsigned frames where signing is on), so
    that the caller hands the datagram to pymavlink's parser, which decides
    and counts. Signed frames are verified with ``mav.check_signature``.

    A frame sent to several receivers (a shared vector to every neighbour) is
    one ``bytes`` object handed to each: the decoder keeps the checked, decoded
    value tuple of the last ``bytes`` object it saw and hands the same
    immutable tuple to the next receiver of that object. The signature, which
    depends on the receiver's replay state, is still checked per receiver.
    """

    def __init__(
        self, classes: tuple[type[mavlink2.MAVLink_message], ...],
        heads: dict[int, str] | None = None,
    ) -> None:
        """``heads`` maps a message id to the first field *not* decoded (the values
        before it, in wire order, are all its receivers use; the CRC covers the whole frame)."""
        heads = heads or {}
        self._info: dict[int, tuple[bytes, struct.Struct]] = {}
        for cls in classes:
            unpacker = cls.unpacker
            if cls.id in heads:
                unpacker = _head_struct(cls, heads[cls.id])
            self._info[cls.id] = (bytes((cls.crc_extra,)), unpacker)
        self._last_data: bytes | None = None
        self._last: tuple[int, HotFrame] | None = None

    def decode(
        self, mav: mavlink2.MAVLink, data: bytes, stats: Any = None
    ) -> HotFrame | Literal[False] | None:
        """Value tuple, None (let pymavlink parse it), or False (rejected signature, counted).

        With ``stats`` (a :class:`~.protocol.ParseStats`), a decoded or rejected frame
        is counted there (``bytes_in``, ``frames_ok`` / ``bad_signature``).
        """
        if data is self._last_data:
            checked = self._last
        else:
            checked = self._check(data)
            if type(data) is bytes:  # immutable: safe to recognise by identity
                self._last_data, self._last = data, checked
        if checked is None:
            return None
        flags, hot = checked
        if mav.signing.secret_key is None:
            if flags:
                return None
        elif not flags:
            return None
        elif not mav.check_signature(bytearray(data), hot[1], hot[2]):
            callback = mav.signing.allow_unsigned_callback
            if callback is not None:  # as pymavlink does after a failed check
                callback(mav, hot[0])
            if stats is not None:
                stats.bytes_in += len(data)
                stats.bad_signature += 1
            return False
        if stats is not None:
            stats.bytes_in += len(data)
            stats.frames_ok += 1
        return hot

    def _check(self, data: bytes) -> tuple[int, HotFrame] | None:
        """(incompat flags, decoded frame) of a well-formed hot frame, else None."""
        n = len(data)
        if n < 12 or data[0] != _MARKER_V2:
            return None
        msg_id = data[7] | (data[8] << 8) | (data[9] << 16)
        info = self._info.get(msg_id)
        if info is None:
            return None
        mlen, flags = data[1], data[2]
        end = 10 + mlen
        if flags == 0:
            if n != end + 2:
                return None
        elif flags != _SIGNED or n != end + 2 + _SIG_LEN:
            return None
        crc_extra, unpacker = info
        if _crc16(data[1:end] + crc_extra, 0xFFFF) != data[end] | (data[end + 1] << 8):
            return None
        size = unpacker.size
        if mlen >= size:
            values = unpacker.unpack_from(data, 10)
        else:  # truncated trailing zeros (MAVLink 2)
            values = unpacker.unpack(data[10:end] + bytes(size - mlen))
        return flags, (msg_id, data[5], data[6], values)


def _head_struct(cls: type[mavlink2.MAVLink_message], field: str) -> struct.Struct:
    """Struct of the wire-order values of ``cls`` before ``field`` (see :func:`wire_index`)."""
    codes = []
    for token in _FORMAT_TOKEN.findall(cls.unpacker.format.lstrip("<")):
        count, code = token
        if code == "s":
            codes.append(f"{count}s")
        else:
            codes.extend([code] * int(count or 1))
    return struct.Struct("<" + "".join(codes[:wire_index(cls, field)]))
