"""The MAVLink path's in-process agents whose laws batch: one BatchLaw step for all of them.

Each agent stays an :class:`~xrae_jsbsim.mavlink.agent.AgentController`: it
receives its frames, keeps its newest ODOMETRY, airspeed, wind, neighbour
samples and references, and owns its counters and fault log. What
:class:`AgentBatch` replaces is the agents' :meth:`AgentController.decide` at
the tick: every member's measurement is read from its newest ODOMETRY
(quaternion to Euler angles vectorized, the same operations as
:func:`~xrae_jsbsim.frames.quaternion_to_euler`), its neighbours' newest
samples become the inbox arrays of :class:`~controllers.batch.BatchLaw`, and
one batch step gives every member's command and shared vector; the checks of
:func:`~controllers.interface.check_output` (finite command clipped to the
limits, shared vector finite within float32's range) and the mapping to
normalized channels are vectorized. The agents' frames are then made as one
batch (:class:`~xrae_jsbsim.mavlink.batch_endpoints.AgentFrames`) and the
record takes the batch's neighbour use and saturation as
:class:`~xrae_jsbsim.sim.direct_batch.LawRows`.

The counters (``steps``, ``no_measurement``, ``commands_sent``,
``commands_clipped``, ``law_errors``, ``controller_faults``) and the fault log
are kept as each agent's own decide keeps them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from controllers.batch import OWN_COLUMNS, BatchLaw, BatchOutput
from controllers.errors import LawError
from controllers.interface import FLOAT32_MAX, ControlCommand, fault_text
from xrae_jsbsim.faults import CONTROLLER_FAULT
from xrae_jsbsim.frames import air_relative_v_mps
from xrae_jsbsim.mavlink.agent import AgentController, Decision

__all__ = ["AgentBatch"]

#: ODOMETRY value (time_usec, x, y, z, q0..q3, vx, vy, vz, p, q, r) of each OWN_COLUMNS
#: entry; -1 marks the Euler angles and the airspeed, which come apart.
_OD = {"u_mps": 8, "w_mps": 10, "q_rps": 12, "height_m": 3, "v_mps": 9, "p_rps": 11,
       "r_rps": 13, "north_m": 1, "east_m": 2}
_THETA, _VA, _PHI, _PSI, _H = (OWN_COLUMNS.index(c) for c in (
    "theta_rad", "airspeed_mps", "phi_rad", "psi_rad", "height_m"))


def _euler(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(phi, theta, psi) of unit quaternions ``q`` (N, 4), as quaternion_to_euler."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    phi = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    psi = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi


class AgentBatch:
    """The members (in ``batch``'s agent order) of one batched law on the MAVLink path.

    Parameters
    ----------
    batch
        The batched law of the members' laws (built before any step).
    controllers
        The in-process agent controllers of ``batch.agent_ids``, in that order.
    """

    def __init__(self, batch: BatchLaw, controllers: Sequence[AgentController]) -> None:
        self.batch = batch
        self.controllers = list(controllers)
        #: Agent index (0-based) of each member.
        self.index = batch.agent_ids - 1
        n = len(self.controllers)
        lim = [c.limits for c in self.controllers]
        self._lo = np.array([[c.elevator_min_rad, c.throttle_min, c.aileron_min_rad,
                              c.rudder_min_rad] for c in lim])
        self._hi = np.array([[c.elevator_max_rad, c.throttle_max, c.aileron_max_rad,
                              c.rudder_max_rad] for c in lim])
        ch = [c.channels for c in self.controllers]
        self._e = np.array([c.elevator_rad for c in ch])
        self._a = np.array([c.aileron_rad for c in ch])
        self._r = np.array([c.rudder_rad for c in ch])
        self._take = np.array([_OD.get(c, 0) for c in OWN_COLUMNS])
        receiver = batch.edge_receiver
        self._edges = list(zip(receiver.tolist(), batch.edge_sender.tolist(), strict=True))
        self._vectors = np.zeros((batch.table.n_edges, batch.shared_size))
        self._stamps = np.full(batch.table.n_edges, np.nan)
        self._seen: list[object] = [None] * batch.table.n_edges  # sample last taken per edge
        #: The batch's last neighbour use and law saturation per member (the record's).
        self.used = np.zeros(n, np.int32)
        self.dropped = np.zeros(n, np.int32)
        self.saturated = np.zeros((n, 4), bool)  # ControlCommand's order

    def decide(self) -> list[Decision | None]:
        """Every member's :meth:`AgentController.decide`, in one batch step."""
        cs = self.controllers
        n = len(cs)
        active = np.zeros(n, bool)
        rows: list[tuple[float, ...]] = []
        zero = (0.0,) * 14
        for p, c in enumerate(cs):
            c.stats.steps += 1
            od = c._odometry
            if od is None or not c._fresh or not math.isfinite(c._airspeed_mps):
                c.stats.no_measurement += 1
                rows.append(zero)
                continue
            c._fresh = False
            c._last_stamp_us = int(od[0])
            active[p] = True
            rows.append(od)
        out: list[Decision | None] = [None] * n
        if not active.any():
            return out
        od_arr = np.array(rows)
        stamps_us = np.array([int(r[0]) for r in rows], np.int64)
        own, v_air = self._own(od_arr, active)
        self._inbox()
        refs = np.array([c.references for c in cs], float)
        for t_us in np.unique(stamps_us[active]).tolist():  # one group in lockstep
            group = active & (stamps_us == t_us)
            self._group(int(t_us), group, own, v_air, refs, out)
        return out

    def _own(self, od: np.ndarray, active: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """The members' OWN_COLUMNS rows (N, 13) and air-relative v (N,) or None."""
        own = od[:, self._take].copy()
        phi, theta, psi = _euler(od[:, 4:8])
        own[:, _PHI], own[:, _THETA], own[:, _PSI] = phi, theta, psi
        own[:, _H] = -od[:, 3]
        own[:, _VA] = [c._airspeed_mps for c in self.controllers]
        winds = [c._wind_ned for c in self.controllers]
        if all(w is None for w in winds):
            return own, None
        v_air = od[:, 9].copy()  # body v where no wind was received (lateral_v_mps)
        for p, w in enumerate(winds):
            if w is not None and active[p]:
                v_air[p] = float(air_relative_v_mps(od[p, 9], phi[p], theta[p], psi[p], w))
        return own, v_air

    def _inbox(self) -> None:
        """Each edge's newest sample from its receiver's neighbour samples."""
        cs = self.controllers
        vectors, stamps, seen = self._vectors, self._stamps, self._seen
        for e, (r, sender) in enumerate(self._edges):
            s = cs[r]._samples.get(sender)
            if s is not None and s is not seen[e]:
                vectors[e] = s.vector
                stamps[e] = s.stamp_s
                seen[e] = s

    def _group(self, t_us: int, group: np.ndarray, own: np.ndarray, v_air: np.ndarray | None,
               refs: np.ndarray, out: list[Decision | None]) -> None:
        """The batch step of the members in ``group`` (one ODOMETRY stamp ``t_us``)."""
        t_s = t_us * 1e-6
        cs = self.controllers
        try:
            res = self.batch.step(t_s, own, self._vectors, self._stamps, refs, v_air, group)
        except LawError as exc:  # the clock went back: every member's law would refuse
            for p in np.nonzero(group)[0].tolist():
                self._fault(cs[p], t_s, exc, law_error=True)
            return
        nb = res.neighbours
        self.used[group] = (nb.n_used + nb.n_held)[group]
        self.dropped[group] = nb.n_dropped[group]
        self.saturated[group] = res.saturated[group]
        finite = np.isfinite(res.commands).all(axis=1)
        bounded = np.abs(res.shared).max(axis=1) <= FLOAT32_MAX  # NaN compares False too
        ok = group & res.ran & finite & bounded
        cmd = np.minimum(np.maximum(res.commands, self._lo), self._hi)
        clipped = (cmd != res.commands).any(axis=1)
        channels = self._channels(cmd).tolist()
        for p in np.nonzero(group & ~ok)[0].tolist():
            self._fault(cs[p], t_s, _refusal(res, p), law_error=not res.ran[p])
        cmd_rows = cmd.tolist()
        for p in np.nonzero(ok)[0].tolist():
            c = cs[p]
            c.stats.commands_clipped += bool(clipped[p])
            c.stats.commands_sent += 1
            e, thr, a, r = cmd_rows[p]
            c.last_command = ControlCommand(e, thr, a, r)
            out[p] = Decision(t_us, tuple(channels[p]), res.shared[p])

    def _channels(self, cmd: np.ndarray) -> np.ndarray:
        """:meth:`~xrae_jsbsim.mavlink.protocol.ChannelMap.to_channels` of the commands
        (N, 4: elevator, throttle, aileron, rudder): (N, 4) roll, pitch, yaw, throttle."""
        e, thr, a, r = cmd[:, 0], cmd[:, 1], cmd[:, 2], cmd[:, 3]
        pitch = np.where(e > 0.0, -e / self._e[:, 1], e / self._e[:, 0])
        roll = np.where(a > 0.0, a / self._a[:, 1], -a / self._a[:, 0])
        yaw = np.where(r > 0.0, -r / self._r[:, 1], r / self._r[:, 0])
        return np.column_stack([np.clip(roll, -1.0, 1.0), np.clip(pitch, -1.0, 1.0),
                                np.clip(yaw, -1.0, 1.0), np.clip(thr, 0.0, 1.0)])

    def _fault(self, c: AgentController, t_s: float, exc: Exception | str,
               law_error: bool) -> None:
        """A member's refused tick, counted and logged as its decide would."""
        if law_error:
            c.stats.law_errors += 1
        c.stats.controller_faults += 1
        text = exc if isinstance(exc, str) else fault_text(exc)
        c.faults.record(CONTROLLER_FAULT, f"agent {c.sysid}", t_s, text,
                        None if isinstance(exc, str) else exc)


def _refusal(res: BatchOutput, p: int) -> str:
    """What the per-agent path says of member ``p``'s refused output (fault_text's words)."""
    refusal = res.refusal(p)
    return "step raised LawError: non-finite input to the law" if refusal is None else refusal
