"""The direct path's batched formations: one :class:`~controllers.batch.BatchLaw` per group.

:class:`DirectPath <xrae_jsbsim.sim.direct_path.DirectPath>` hands every group of
built-in laws (:func:`controllers.batch.batch_groups`) to a :class:`BatchSlot`:
the group's inbox as arrays (one row per directed edge: the newest vector and its
stamp), the links of its edges, and the checks a per-agent call makes of its
output (:func:`~controllers.interface.check_output`: finite commands clipped to
the vehicles' limits, finite shared vectors within float32's range), vectorized.
Neighbour vectors reach an edge one tick late when its sender's link is up at the
tick, exactly as the per-agent path delivers them; only the edges whose link has
ever been cut (:attr:`~xrae_jsbsim.mavlink.network.Network.cut_count`) are
checked one by one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields
from typing import NamedTuple

import numpy as np

from controllers.batch import OWN_COLUMNS, BatchLaw, BatchOutput
from controllers.interface import FLOAT32_MAX, AgentControl, ControlLimits, OwnMeasurement
from xrae_jsbsim import states as st
from xrae_jsbsim.mavlink.network import Link, Network, agent

__all__ = ["OWN_TAKE", "BatchSlot", "LawRows", "SlotTick"]

#: Columns of ``[states (12), airspeed]`` in :data:`controllers.batch.OWN_COLUMNS`' order.
OWN_TAKE: np.ndarray = np.array([
    {"u_mps": st.U, "w_mps": st.W, "q_rps": st.Q, "theta_rad": st.THETA,
     "height_m": st.HEIGHT, "airspeed_mps": st.N_STATES, "v_mps": st.V, "p_rps": st.P,
     "r_rps": st.R, "phi_rad": st.PHI, "north_m": st.NORTH, "east_m": st.EAST,
     "psi_rad": st.PSI}[c] for c in OWN_COLUMNS])
#: ControlCommand's order (elevator, throttle, aileron, rudder) -> CONTROL_NAMES' order.
_TO_CONTROL_NAMES = [0, 2, 3, 1]


class LawRows(NamedTuple):
    """What batched laws report for the record, per agent (N,): the loop takes these
    rows where ``known`` instead of reading a per-agent detail."""

    #: The agent's row comes from a batch.
    known: np.ndarray
    #: Neighbour vectors used (fresh or held) and dropped.
    used: np.ndarray
    dropped: np.ndarray
    #: The law clipped the control (N, 4), CONTROL_NAMES order.
    saturated: np.ndarray


class SlotTick(NamedTuple):
    """One tick of a :class:`BatchSlot`: the batch's output and which agents passed the
    checks (their command applied, their vector sent)."""

    out: BatchOutput
    ok: np.ndarray
    commands: np.ndarray
    #: (position in the batch, message) of each agent whose output failed a check.
    faults: list[tuple[int, str]]


class BatchSlot:
    """One batch of the direct path (module docstring).

    Parameters
    ----------
    batch
        The group's batched law.
    laws
        Every controller of the formation (the senders' neighbour lists decide which
        edges carry their vectors, as on the per-agent path).
    network
        The links (cuts apply at law level).
    """

    def __init__(self, batch: BatchLaw, laws: Sequence[AgentControl], network: Network) -> None:
        self.batch = batch
        #: Agent index (0-based) of each member, in the batch's order.
        self.index = batch.agent_ids - 1
        receiver_id = batch.agent_ids[batch.edge_receiver]
        sender_id = batch.edge_sender
        member = {int(a): p for p, a in enumerate(batch.agent_ids.tolist())}
        #: Sender's position in the batch (E,), -1 for a sender of another group.
        self.src = np.array([member.get(int(j), -1) for j in sender_id.tolist()], np.int64)
        #: Whether the sender sends to the receiver at all (it lists it as a neighbour).
        self.carried = np.array([int(i) in set(laws[int(j) - 1].neighbours)
                                 for i, j in zip(receiver_id.tolist(), sender_id.tolist(),
                                                 strict=True)], bool)
        self.cross = [e for e in range(len(sender_id)) if self.src[e] < 0 and self.carried[e]]
        #: Every sender is a member (no vector from outside the batch).
        self.closed = bool((self.src >= 0).all())
        self._links: list[Link] = [network.link(agent(int(j)), agent(int(i)))
                                   for i, j in zip(receiver_id.tolist(), sender_id.tolist(),
                                                   strict=True)]
        self._network = network
        self._cut_count = -1
        self._cut_edges: list[int] = []
        e, n = batch.table.n_edges, batch.shared_size
        self.vectors = np.zeros((e, n))
        self.stamps = np.full(e, np.nan)

    def run(self, t_s: float, own_all: np.ndarray, v_air: np.ndarray | None,
            references: np.ndarray, limits: ControlLimits) -> SlotTick:
        """The batch's tick at ``t_s`` [s] on the formation's own rows (N, OWN_COLUMNS), the
        air-relative v (N,) or None and the references (N, 2); the outputs checked."""
        idx = self.index
        out = self.batch.step(t_s, own_all[idx], self.vectors, self.stamps, references[idx],
                              None if v_air is None else v_air[idx])
        lo = np.array([limits.elevator_min_rad, limits.throttle_min, limits.aileron_min_rad,
                       limits.rudder_min_rad])
        hi = np.array([limits.elevator_max_rad, limits.throttle_max, limits.aileron_max_rad,
                       limits.rudder_max_rad])
        finite_cmd = np.isfinite(out.commands).all(axis=1)
        bounded = np.abs(out.shared).max(axis=1) <= FLOAT32_MAX  # NaN compares False too
        ok = out.ran & finite_cmd & bounded
        faults = [(int(p), _fault_message(out, int(p), own_all[idx[p]], v_air, idx[p]))
                  for p in np.nonzero(~ok)[0].tolist()]
        commands = np.minimum(np.maximum(out.commands, lo), hi)
        return SlotTick(out, ok, commands, faults)

    def rows(self, tick: SlotTick) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(used, dropped, saturated (N_b, 4) in CONTROL_NAMES order) of the members."""
        nb = tick.out.neighbours
        return (nb.n_used + nb.n_held, nb.n_dropped,
                tick.out.saturated[:, _TO_CONTROL_NAMES])

    def up(self, t_s: float) -> np.ndarray:
        """Which edges' links are up at ``t_s`` [s] (E,) bool."""
        net = self._network
        if net.cut_count != self._cut_count:
            self._cut_count = net.cut_count
            self._cut_edges = [e for e, link in enumerate(self._links) if link.outages]
        up = np.ones(len(self._links), bool)
        for e in self._cut_edges:
            up[e] = self._links[e].is_up(t_s)
        return up

    def link_name(self, e: int) -> tuple[int, int]:
        """(sender id, receiver id) of edge ``e``."""
        b = self.batch
        return int(b.edge_sender[e]), int(b.agent_ids[b.edge_receiver[e]])

    def deliver(self, t_s: float, sent: np.ndarray, has: np.ndarray, up: np.ndarray) -> None:
        """Edges whose sender sent (``has`` (E,)) over a link up (``up``) take ``sent`` (E, n)
        with the stamp ``t_s``."""
        go = has & up & self.carried
        if go.all():
            self.vectors[...] = sent
            self.stamps.fill(t_s)
        else:
            np.copyto(self.vectors, sent, where=go[:, None])
            np.copyto(self.stamps, t_s, where=go)


def _fault_message(out: BatchOutput, p: int, own_row: np.ndarray, v_air: np.ndarray | None,
                   i: int) -> str:
    """What the per-agent path would say of member ``p``'s failed output (fault_text)."""
    refusal = out.refusal(p)
    if refusal is not None:
        return refusal
    values = dict(zip(OWN_COLUMNS, own_row.tolist(), strict=True))
    values["v_air_mps"] = 0.0 if v_air is None else float(v_air[i])
    names = [f.name for f in fields(OwnMeasurement) if not np.isfinite(values[f.name])]
    return (f"step raised LawError: non-finite input to agent {i + 1}'s law "
            f"({', '.join(names) or 't_s'}): check the state estimate before calling "
            "update()")
