"""The in-process agents' received frames parsed together, per message type.

On the MAVLink path the network hands each frame to its link's sink, one at a
time, as before: the links' counters, cuts, loss and latency are untouched.
For the in-process agents of a batched formation the sink only notes the
frame (:meth:`AgentInbox.sink`); after each delivery :meth:`AgentInbox.flush`
parses what arrived: the ODOMETRY, VFR_HUD and (the neighbours')
DEBUG_FLOAT_ARRAY frames of all agents by type with
:class:`~xrae_jsbsim.mavlink.batch_codec.BatchDecoder`
(headers, lengths, CRCs in one compiled loop; each signed frame verified by
its receiver's endpoint), and each accepted frame goes to the receiving
agent's own handler with the values :class:`~xrae_jsbsim.mavlink.codec.FrameDecoder`
would have given it (the same checks and counters: ``ignored_messages``,
``bad_measurements``, ``old_measurements``, ``bad_vectors``,
``neighbour_vectors``, the parse and signing counters). Every other frame,
and every frame the batch decoder does not vouch for, goes to the agent's
:meth:`~xrae_jsbsim.mavlink.agent.AgentController.on_frame` as before, in
the order it arrived. Agents never answer a frame, so parsing them after the
delivery instead of during it changes nothing the network sees.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from controllers.interface import NeighbourSample
from xrae_jsbsim.mavlink.agent import AgentController
from xrae_jsbsim.mavlink.batch_codec import ACCEPTED, REJECTED, BatchDecoder
from xrae_jsbsim.mavlink.neighbour_guard import SHARED_VALUE_MAX
from xrae_jsbsim.mavlink.protocol import (
    AGENT_COMPID,
    DFA,
    ODOMETRY,
    SHARED_VECTOR_NAME,
    VEHICLE_COMPID,
    VFR_HUD,
)

__all__ = ["AgentInbox"]

_ODOMETRY_FIELDS = ("x", "y", "z", "q", "vx", "vy", "vz", "rollspeed", "pitchspeed",
                    "yawspeed")
_NAME = np.frombuffer(SHARED_VECTOR_NAME.encode("ascii") + b"\x00", np.uint8)
_NAME_AT = 8 + 2  # DEBUG_FLOAT_ARRAY wire order: time_usec (8), array_id (2), name[10]


class AgentInbox:
    """The frames for the in-process agents ``agents`` (index k: agent k + 1), parsed
    together after each delivery (module docstring)."""

    def __init__(self, agents: Sequence[AgentController | None]) -> None:
        self.agents = list(agents)
        self._frames: list[tuple[int, float, bytes]] = []
        self._decoders = {enc.msg_id: BatchDecoder(enc.cls) for enc in (ODOMETRY, VFR_HUD, DFA)}
        self._handlers: dict[int, Callable[[list[int], list[bytes], np.ndarray,
                                             np.ndarray], None]] = {
            ODOMETRY.msg_id: self._odometry, VFR_HUD.msg_id: self._airspeed,
            DFA.msg_id: self._vectors}

    def sink(self, k: int) -> Callable[[float, bytes], None]:
        """The network sink of the links into agent ``k`` (0-based): notes the frame."""
        note = self._frames.append

        def receive(t_s: float, frame: bytes) -> None:
            note((k, t_s, frame))
        return receive

    def flush(self) -> None:
        """Parse every frame noted since the last flush (module docstring), each agent's in
        the order they arrived: a frame that would be parsed before one that arrived
        earlier for the same agent (signing stamps must grow per stream) first parses
        what is pending."""
        if not self._frames:
            return
        noted = self._frames.copy()
        self._frames.clear()  # in place: the sinks hold its append
        groups: dict[int, tuple[list[int], list[bytes]]] = {}
        rank: dict[int, int] = {}  # agent -> rank of the group of its last pending frame
        keys: set[tuple[int, int, int]] = set()  # (agent, message, sender) pending
        agents = self.agents
        for k, t_s, frame in noted:
            msg_id = (frame[7] | (frame[8] << 8) | (frame[9] << 16)
                      if len(frame) >= 12 and frame[0] == 0xFD else -1)
            if msg_id not in self._decoders or (msg_id == DFA.msg_id
                                                and frame[6] != AGENT_COMPID):
                # any other message, and the vehicle's own DEBUG_FLOAT_ARRAY (XRAE_SLOT)
                if k in rank:
                    self._parse_all(groups)
                    rank.clear()
                    keys.clear()
                agents[k].on_frame(t_s, frame)  # type: ignore[union-attr]
                continue
            order = list(groups).index(msg_id) if msg_id in groups else len(groups)
            key = (k, msg_id, frame[5])
            if key in keys or order < rank.get(k, -1):
                self._parse_all(groups)
                rank.clear()
                keys.clear()
                order = 0
            ks, fs = groups.setdefault(msg_id, ([], []))
            ks.append(k)
            fs.append(frame)
            rank[k] = order
            keys.add(key)
        self._parse_all(groups)

    def _parse_all(self, groups: dict[int, tuple[list[int], list[bytes]]]) -> None:
        """Parse the pending groups (message id -> receivers, frames), in their order."""
        for msg_id, (ks, fs) in groups.items():
            self._parse(msg_id, ks, fs)
        groups.clear()

    def _parse(self, msg_id: int, ks: list[int], frames: list[bytes]) -> None:
        agents = self.agents
        got = self._decoders[msg_id].decode(frames, [agents[k].endpoint.mav  # type: ignore
                                                      for k in ks])
        status = got.status.tolist()
        good = [p for p, s in enumerate(status) if s == ACCEPTED]
        for p, s in enumerate(status):
            c = agents[ks[p]]
            assert c is not None
            if s == ACCEPTED:
                ps = c.endpoint.parse_stats
                ps.bytes_in += len(frames[p])
                ps.frames_ok += 1
            elif s == REJECTED:  # a bad signature, counted by the receiver's check
                ps = c.endpoint.parse_stats
                ps.bytes_in += len(frames[p])
                ps.bad_signature += 1
            else:  # not vouched for: the agent's own parser decides and counts
                c.on_frame(0.0, frames[p])
        if good:
            idx = np.array(good)
            self._handlers[msg_id]([ks[p] for p in good], [frames[p] for p in good],
                                   got.values[idx], np.column_stack([got.sysid[idx],
                                                                     got.compid[idx]]))

    def _own(self, c: AgentController, src: int, comp: int) -> bool:
        """A frame from the agent's own vehicle; else counted as ignored (as on_frame)."""
        if src != c.sysid or comp != VEHICLE_COMPID:
            c.stats.ignored_messages += 1
            return False
        return True

    def _odometry(self, ks: list[int], frames: list[bytes], v: np.ndarray,
                  ids: np.ndarray) -> None:
        cols = np.column_stack([v[f].reshape(len(v), -1) for f in _ODOMETRY_FIELDS]).astype(float)
        stamps = v["time_usec"].tolist()
        for k, t_us, row, (src, comp) in zip(ks, stamps, cols.tolist(), ids.tolist(),
                                             strict=True):
            c = self.agents[k]
            assert c is not None
            if self._own(c, src, comp):
                self._guarded(c, c._on_odometry, (t_us, *row))

    def _airspeed(self, ks: list[int], frames: list[bytes], v: np.ndarray,
                  ids: np.ndarray) -> None:
        for k, va, (src, comp) in zip(ks, v["airspeed"].astype(float).tolist(), ids.tolist(),
                                      strict=True):
            c = self.agents[k]
            assert c is not None
            if self._own(c, src, comp):
                self._guarded(c, c._on_airspeed, va)

    def _vectors(self, ks: list[int], frames: list[bytes], v: np.ndarray,
                 ids: np.ndarray) -> None:
        raw = v.view(np.uint8).reshape(len(v), -1)
        named = (raw[:, _NAME_AT:_NAME_AT + len(_NAME)] == _NAME).all(axis=1).tolist()
        sizes = v["array_id"].tolist()
        data = v["data"].astype(float)
        stamps = v["time_usec"].tolist()
        samples: dict[int, NeighbourSample | None] = {}  # one sample per frame object
        for p, (k, (src, comp)) in enumerate(zip(ks, ids.tolist(), strict=True)):
            c = self.agents[k]
            assert c is not None
            if comp != AGENT_COMPID:
                c.stats.ignored_messages += 1  # on_frame: not from an agent, nor odometry
                continue
            n = c._n
            if src not in c._neighbours or sizes[p] != n or not named[p]:
                c.stats.bad_vectors += 1
                continue
            key = id(frames[p])
            if key not in samples:
                row = data[p, :n]
                ok = math.isfinite(float(row.sum())) and float(
                    np.abs(row).max(initial=0.0)) <= SHARED_VALUE_MAX
                samples[key] = NeighbourSample(stamps[p] * 1e-6, row.copy()) if ok else None
            self._guarded(c, c._keep_sample, src, samples[key])

    @staticmethod
    def _guarded(c: AgentController, handler: Callable[..., None], *args: object) -> None:
        """``handler(*args)``; an exception is the agent's handler error, as in on_frame."""
        try:
            handler(*args)
        except Exception:  # a handler bug must not stop the controller
            c.stats.handler_errors += 1
