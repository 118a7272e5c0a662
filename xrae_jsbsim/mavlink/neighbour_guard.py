"""The gate of the neighbour links: only an agent's own, timely, bounded shared vectors pass.

Every frame that enters a NEIGHBOUR link of the
:class:`~xrae_jsbsim.mavlink.network.Network` (agent i -> agent j) comes from
agent i's radio: the network knows the link, so it knows the sender.
:class:`NeighbourGuard` lets a frame onto agent i's neighbour links only when

1. it is a MAVLink 2 DEBUG_FLOAT_ARRAY named ``"XRAE_X"`` whose declared
   entries (``array_id``) fit its payload (else ``not_shared_vector``);
2. its header names agent i, system i, component 191: the link's own agent
   (else ``spoofed_sender``: agent 1 writing as agent 4);
3. its stamp (``time_usec``) is no later than the network's clock plus
   :data:`FUTURE_STAMP_TOLERANCE_TICKS` control ticks (else ``future_stamp``: a
   stamp from the future would win over every honest sample and never go stale);
4. every entry is finite (else ``non_finite``) and no larger in magnitude than
   :data:`SHARED_VALUE_MAX` (else ``out_of_range``);
5. agent i's radio has a token left (:data:`FLOOD_RATE_PER_TICK`,
   :data:`FLOOD_BURST`; else ``rate_limited``): a flood cannot crowd the honest
   frames out of the receivers' ports, so no honest agent times out.

A refused frame never enters a link (it is not counted as sent), so the
receivers keep the last good vector of each neighbour and their staleness
rules run on honest stamps. Each refusal is counted by kind
(:data:`NEIGHBOUR_REJECTION_KINDS`) and by sender (:meth:`NeighbourGuard.senders`:
the agent whose radio it came from, the system and component ids it claimed,
the links it was meant for), which the run's summary reports as
``formation.mavlink_rejected`` and ``formation.refused_senders``.

The signature of a signed frame is the receivers' to check (their endpoints
count unsigned, forged and replayed frames); the guard reads the header and
payload only, and a valid signature does not make a frame from agent 1 agent
4's.
"""

from __future__ import annotations

import functools
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.mavlink.protocol import AGENT_COMPID, DFA, SHARED_VECTOR_NAME

__all__ = [
    "FLOAT32_MAX",
    "FLOOD_BURST",
    "FLOOD_RATE_PER_TICK",
    "FUTURE_STAMP_TOLERANCE_TICKS",
    "NEIGHBOUR_REJECTION_KINDS",
    "SHARED_VALUE_MAX",
    "NeighbourGuard",
    "RefusedSender",
]

#: How far past the network's clock a stamp may lie, in control ticks [ticks]. One tick:
#: in lockstep every stamp is the time of an ODOMETRY already sent (age >= 0), but an
#: external agent in real time may answer a tick's ODOMETRY after its port moved on, or
#: a vehicle's microsecond stamp may round up past the tick's float time; neither reaches
#: a whole tick ahead, and a stamp one tick ahead is what an honest agent's next vector
#: carries, so it cannot outrank the samples to come by more than one tick.
FUTURE_STAMP_TOLERANCE_TICKS = 1.0

#: Largest |x| a float32 holds: a finite DEBUG_FLOAT_ARRAY entry never exceeds it.
FLOAT32_MAX = 3.4028235e38

#: Largest |entry| of a shared vector a neighbour takes. The built-in laws share deviations
#: from trim inside the flight envelope (m/s, rad/s, rad, m: below 100) and integrators of
#: the height and airspeed errors [m s, m], which a kilometre of error over the longest
#: scenario (1e6 s, sim.scenario.limits.MAX_DURATION_S) keeps below 1e9; a plug-in's vector
#: must stay within it too (docs/controllers.md). 3e38, finite and within float32's range,
#: is refused: multiplied by a gain it saturates every neighbour's surfaces.
SHARED_VALUE_MAX = 1.0e9

#: Sustained shared vectors one agent's radio may send per control tick [1/tick]: an honest
#: agent sends one; two leave room for a real-time agent answering two ticks at once.
FLOOD_RATE_PER_TICK = 2.0
#: Shared vectors one agent's radio may send at once, beyond the sustained rate [frames]:
#: a real-time agent delayed by the scheduler for up to four ticks catches up within it.
FLOOD_BURST = 4.0

#: Kinds of refused neighbour frame, in the order the guard tests them (module docstring).
NEIGHBOUR_REJECTION_KINDS: tuple[str, ...] = (
    "not_shared_vector", "spoofed_sender", "future_stamp", "non_finite", "out_of_range",
    "rate_limited",
)

_MARKER_V2 = 0xFD
_HEADER = 10  # MAVLink 2: magic, len, incompat, compat, seq, sysid, compid, msgid[3]
_CRC = 2
_SIGNATURE = 13
_SIGNED = 0x01
_DFA_ID = DFA.msg_id
_DFA_LEN = DFA.unpacker.size  # <QH10s58f: time_usec, array_id, name, data (wire order)
_MAX_ENTRIES = 58
_NAME = SHARED_VECTOR_NAME.encode("ascii")
_HEAD = struct.Struct("<QH10s")  # the fields before ``data`` (wire order)


@functools.cache
def _entries(n: int) -> struct.Struct:
    """The first ``n`` float32 entries of ``data``."""
    return struct.Struct(f"<{n}f")


@dataclass
class RefusedSender:
    """Refused frames of one sender [counts].

    Attributes
    ----------
    agent
        The agent whose radio the frames came from (the links' source).
    system_id, component_id
        The ids the frames claimed in their header; -1 when a frame was too short to
        have a header.
    links
        The directed links (``"agent1->agent2"``) the frames were meant for.
    by_kind
        Refused frames by kind (:data:`NEIGHBOUR_REJECTION_KINDS`).
    """

    agent: int
    system_id: int
    component_id: int
    links: set[str] = field(default_factory=set)
    by_kind: dict[str, int] = field(default_factory=dict)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready, with ``total``; links sorted."""
        return {"agent": self.agent, "system_id": self.system_id,
                "component_id": self.component_id, "links": sorted(self.links),
                "by_kind": dict(self.by_kind), "total": sum(self.by_kind.values())}


class NeighbourGuard:
    """The checks of the module docstring for a run at ``control_hz`` [Hz].

    Examples
    --------
    >>> from xrae_jsbsim.mavlink.protocol import Endpoint, mavlink2
    >>> guard = NeighbourGuard(40.0)
    >>> def vector(sysid, t_s, x):
    ...     msg = mavlink2.MAVLink_debug_float_array_message(
    ...         int(t_s * 1e6), b"XRAE_X", 1, [x] + [0.0] * 57)
    ...     return Endpoint(sysid, 191).encode(msg, t_s)
    >>> guard.check(1, vector(1, 2.0, 0.5), 2.0) is None
    True
    >>> [guard.check(1, f, 2.0) for f in (vector(4, 2.0, 0.5), vector(1, 1000.0, 0.5),
    ...                                   vector(1, 2.0, 3e38))]
    ['spoofed_sender', 'future_stamp', 'out_of_range']
    """

    def __init__(self, control_hz: float) -> None:
        if not (math.isfinite(control_hz) and control_hz > 0.0):
            raise XraeError(f"the neighbour links' control rate must be a positive number "
                            f"of Hz, got {control_hz}")
        self.control_hz = float(control_hz)
        #: Latest stamp accepted, relative to the network's clock [s].
        self.tolerance_s = FUTURE_STAMP_TOLERANCE_TICKS / self.control_hz
        self._rate_per_s = FLOOD_RATE_PER_TICK * self.control_hz
        #: Each agent's radio: (tokens, time of the last refill [s]).
        self._buckets: dict[int, tuple[float, float]] = {}
        #: Refused frames by kind [counts].
        self.refused = dict.fromkeys(NEIGHBOUR_REJECTION_KINDS, 0)
        self._senders: dict[tuple[int, int, int], RefusedSender] = {}

    def check(self, source: int, frame: bytes, t_s: float) -> str | None:
        """None if agent ``source`` may send ``frame`` to its neighbours at ``t_s`` [s];
        else the kind of refusal. An admitted frame takes a token of ``source``'s radio."""
        kind = self._content(source, frame, t_s)
        if kind is not None:
            return kind
        tokens, last = self._buckets.get(source, (FLOOD_BURST, t_s))
        tokens = min(FLOOD_BURST, tokens + max(0.0, t_s - last) * self._rate_per_s)
        if tokens < 1.0:
            self._buckets[source] = (tokens, max(t_s, last))
            return "rate_limited"
        self._buckets[source] = (tokens - 1.0, max(t_s, last))
        return None

    def check_batch(self, sources: Sequence[int], frames: Sequence[bytes], t_s: float
                    ) -> list[str | None]:
        """:meth:`check` of ``frames[k]`` from agent ``sources[k]`` for every k, in order:
        the content checks vectorized over the batch (:func:`_contents`), the radios'
        tokens taken frame by frame as :meth:`check` takes them."""
        kinds = _contents(sources, frames, t_s + self.tolerance_s)
        buckets = self._buckets
        rate = self._rate_per_s
        out: list[str | None] = []
        for source, kind in zip(sources, kinds, strict=True):
            if kind is None:
                tokens, last = buckets.get(source, (FLOOD_BURST, t_s))
                tokens = min(FLOOD_BURST, tokens + max(0.0, t_s - last) * rate)
                if tokens < 1.0:
                    kind = "rate_limited"
                else:
                    tokens -= 1.0
                buckets[source] = (tokens, max(t_s, last))
            out.append(kind)
        return out

    def _content(self, source: int, frame: bytes, t_s: float) -> str | None:
        """The refusal of ``frame``'s header, stamp or values; None if they pass."""
        if len(frame) < _HEADER + _CRC or frame[0] != _MARKER_V2:
            return "not_shared_vector"
        plen = frame[1]
        end = _HEADER + plen
        tail = _CRC + (_SIGNATURE if frame[2] & _SIGNED else 0)
        msg_id = frame[7] | (frame[8] << 8) | (frame[9] << 16)
        if msg_id != _DFA_ID or plen > _DFA_LEN or len(frame) < end + tail:
            return "not_shared_vector"
        payload = bytes(frame[_HEADER:end]).ljust(_DFA_LEN, b"\x00")  # MAVLink 2 trims zeros
        time_usec, n, name = _HEAD.unpack_from(payload)
        if name.rstrip(b"\x00") != _NAME or not 1 <= n <= _MAX_ENTRIES:
            return "not_shared_vector"
        if (frame[5], frame[6]) != (source, AGENT_COMPID):
            return "spoofed_sender"
        if time_usec * 1e-6 > t_s + self.tolerance_s:
            return "future_stamp"
        data = _entries(n).unpack_from(payload, _HEAD.size)
        if not math.isfinite(sum(data)):  # float32 entries: finite sum iff all finite
            return "non_finite"
        if max(map(abs, data)) > SHARED_VALUE_MAX:  # below FLOAT32_MAX: 3e38 is refused
            return "out_of_range"
        return None

    def refuse(self, source: int, frame: bytes, kind: str, links: tuple[str, ...]) -> None:
        """Count a frame :meth:`check` refused as ``kind``, meant for ``links``."""
        self.refused[kind] += 1
        ids = (frame[5], frame[6]) if len(frame) >= 7 else (-1, -1)
        key = (source, *ids)
        sender = self._senders.get(key)
        if sender is None:
            sender = self._senders[key] = RefusedSender(source, ids[0], ids[1])
        sender.links.update(links)
        sender.by_kind[kind] = sender.by_kind.get(kind, 0) + 1

    def senders(self) -> list[dict[str, object]]:
        """Every sender of refused frames (:meth:`RefusedSender.as_dict`), by agent and ids."""
        return [self._senders[k].as_dict() for k in sorted(self._senders)]


_NAME_FIELD = np.frombuffer(_NAME.ljust(10, b"\x00"), np.uint8)
_KINDS = np.array([None, *NEIGHBOUR_REJECTION_KINDS[:5]], dtype=object)


def _contents(sources: Sequence[int], frames: Sequence[bytes], latest_s: float
              ) -> list[str | None]:
    """:meth:`NeighbourGuard._content` of every frame of a batch, vectorized: the refusal
    of ``frames[k]`` from agent ``sources[k]`` (None if it passes), the first of the
    module docstring's kinds 1-4 that applies, stamps later than ``latest_s`` [s] future."""
    m = len(frames)
    if m == 0:
        return []
    lengths = np.fromiter(map(len, frames), np.int64, m)
    starts = np.zeros(m, np.int64)
    np.cumsum(lengths[:-1], out=starts[1:])
    buf = np.frombuffer(b"".join(frames) + bytes(_HEADER + _DFA_LEN), np.uint8)
    head = buf[starts[:, None] + np.arange(_HEADER)].astype(np.int64)
    plen = head[:, 1]
    tail = _CRC + np.where(head[:, 2] & _SIGNED, _SIGNATURE, 0)
    msg_id = head[:, 7] | (head[:, 8] << 8) | (head[:, 9] << 16)
    framed = ((lengths >= _HEADER + _CRC) & (head[:, 0] == _MARKER_V2) & (msg_id == _DFA_ID)
              & (plen <= _DFA_LEN) & (lengths >= _HEADER + plen + tail))
    cols = np.arange(_DFA_LEN)
    take = framed[:, None] & (cols < plen[:, None])
    rows = np.where(take, buf[np.where(take, starts[:, None] + _HEADER + cols, 0)], 0
                    ).astype(np.uint8)
    time_usec = rows[:, :8].copy().view("<u8")[:, 0]
    n = rows[:, 8:10].copy().view("<u2")[:, 0].astype(np.int64)
    shared = (framed & (rows[:, 10:20] == _NAME_FIELD).all(axis=1)
              & (n >= 1) & (n <= _MAX_ENTRIES))
    spoofed = (head[:, 5] != np.asarray(sources, np.int64)) | (head[:, 6] != AGENT_COMPID)
    future = time_usec * 1e-6 > latest_s
    data = rows[:, _HEAD.size:].copy().view("<f4").astype(np.float64)
    used = np.arange(_MAX_ENTRIES) < n[:, None]
    non_finite = ~np.where(used, np.isfinite(data), True).all(axis=1)
    out_of_range = np.where(used & ~np.isnan(data), np.abs(data), 0.0).max(
        axis=1) > SHARED_VALUE_MAX
    kind = np.select([~shared, spoofed, future, non_finite, out_of_range], [1, 2, 3, 4, 5], 0)
    return _KINDS[kind].tolist()
