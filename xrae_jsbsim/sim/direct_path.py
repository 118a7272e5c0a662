"""The direct control path: the laws called in-process, without MAVLink.

The same controllers as on the MAVLink path, called with float64
measurements; each law's shared vector reaches its neighbours in memory with
the same one-tick delay, and the network's link cuts apply at law level (a
sample sent while its link is cut never arrives). Loss, latency and jitter
exist only on the MAVLink path. There are no vehicles: no failsafe, and a
reference change is set on the law at once.

A controller that raises, or returns what
:func:`~controllers.interface.check_output` rejects (a shared value beyond
float32's range included, as on the MAVLink path), is a *fault*: the
aircraft flies trim that tick, and so does one whose command is not finite
where it reaches the plant (the check a vehicle makes of what it receives);
a plug-in is called through its guard (:mod:`xrae_jsbsim.sim.plugin_guard`).
:meth:`DirectPath._record_fault` puts each, by kind, in the path's fault
log (:class:`~xrae_jsbsim.faults.FaultLog`: count, first and last, with the
traceback), as the MAVLink agents do in theirs; so does a
neighbour vector a cut link drops, as the network does on the MAVLink path.

Batched formations. The built-in laws (:class:`controllers.law.AgentLaw`) are
grouped by structure and each group runs as one
:class:`~controllers.batch.BatchLaw` (:mod:`xrae_jsbsim.sim.direct_batch`: the
inbox as arrays, the checks vectorized); the other controllers (plug-ins) are
called one by one beside them, and vectors pass between the two as between
any two agents. The commands, vectors, faults and record are the same as
with every law called on its own (to 1e-12 per tick: ``tests/test_batch_law.py``;
the paper's direct-path runs to 1e-9).
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from controllers.batch import batch_groups
from controllers.interface import (
    ControllerFaultError,
    NeighbourSample,
    OwnMeasurement,
    References,
    SlotReference,
    Tick,
    check_output,
    fault_text,
)
from xrae_jsbsim import states as st
from xrae_jsbsim.faults import CONTROLLER_FAULT, LINK_CUT, FaultLog
from xrae_jsbsim.formation_frame import FrameCommand
from xrae_jsbsim.frames import air_relative_v_mps
from xrae_jsbsim.mavlink.network import agent
from xrae_jsbsim.sim.control_path import ControlPath, LoopError, PathRows, PathSetup
from xrae_jsbsim.sim.direct_batch import OWN_TAKE, BatchSlot, LawRows, SlotTick

__all__ = ["DirectPath"]

_log = logging.getLogger(__name__)
#: The plant's control columns in ControlCommand's order (elevator, throttle, aileron, rudder).
_COLUMNS = np.array([st.ELEVATOR, st.THROTTLE, st.AILERON, st.RUDDER])


class DirectPath(ControlPath):
    """The laws of ``setup`` called directly (module docstring)."""

    def __init__(self, setup: PathSetup) -> None:
        if setup.ground:
            raise LoopError("ground sides talk MAVLink: use the MAVLink path, not direct")
        n = setup.n
        self.laws = setup.laws
        self.network = setup.network
        self._limits = setup.limits
        self._trim = setup.trim_controls
        self._inbox: list[dict[int, NeighbourSample]] = [{} for _ in range(n)]
        self._refs = np.tile(np.array(setup.references, float), (n, 1))
        self._details: list[Any] = [None] * n
        self._no_failsafe = np.zeros(n, bool)
        batches, rest = (batch_groups(self.laws) if setup.batch
                         else ([], list(range(n))))
        #: The batched groups of built-in laws (:mod:`xrae_jsbsim.sim.direct_batch`).
        self.slots = [BatchSlot(b, self.laws, self.network) for b in batches]
        #: Positions (0-based) of the controllers called one by one.
        self.rest = rest
        #: (sender, receiver) pairs of the one-by-one deliveries, in the per-agent order.
        alone = set(rest)
        self._rest_pairs = [(law.agent_id, i) for law in self.laws for i in law.neighbours
                            if i - 1 in alone]
        self._rows = LawRows(np.zeros(n, bool), np.zeros(n, np.int32), np.zeros(n, np.int32),
                             np.zeros((n, 4), bool))
        for slot in self.slots:
            self._rows.known[slot.index] = True
        #: The formation's moving frame (None: the paper's heights, Tick.slot None).
        self.frame = setup.frame
        #: Controller faults (the tick then flies trim) and vectors a cut link dropped,
        #: first and last per agent and per link.
        self.faults = FaultLog(_log)

    def commands(self, t_s: float, states: np.ndarray, airspeeds_mps: np.ndarray,
                 wind_ned_mps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Controls (N, 4) of every law called directly, and which laws ran (N,)."""
        controls = self._trim.copy()
        ran = np.zeros(len(self.laws), bool)
        v_air = self._air_relative_v(states, wind_ned_mps)
        faults: list[tuple[int, Exception]] = []
        slots = (self.frame.slots(t_s) if self.frame is not None
                 else [None] * len(self.laws))
        ticks = self._run_slots(t_s, states, airspeeds_mps, v_air, controls, ran, faults)
        shared: dict[int, np.ndarray] = {}
        for i in self.rest:
            vector = self._run_one(i, t_s, states, airspeeds_mps, v_air, slots[i], controls,
                                   ran, faults)
            if vector is not None:
                shared[i] = vector
        for i, exc in sorted(faults, key=lambda f: f[0]):
            self._record_fault(i + 1, t_s, exc)
        self._share(t_s, ticks, shared)
        return controls, ran

    def _run_slots(self, t_s: float, states: np.ndarray, airspeeds_mps: np.ndarray,
                   v_air: np.ndarray | None, controls: np.ndarray, ran: np.ndarray,
                   faults: list[tuple[int, Exception]]) -> list[SlotTick]:
        """Every batch's tick: commands into ``controls``, ``ran`` set, faults collected."""
        if not self.slots:
            return []
        own_all = np.column_stack([states, airspeeds_mps])[:, OWN_TAKE]
        ticks = []
        rows = self._rows
        for slot in self.slots:
            tick = slot.run(t_s, own_all, v_air, self._refs, self._limits)
            if tick.ok.all():
                controls[np.ix_(slot.index, _COLUMNS)] = tick.commands
                ran[slot.index] = True
            else:
                good = slot.index[tick.ok]
                controls[np.ix_(good, _COLUMNS)] = tick.commands[tick.ok]
                ran[good] = True
            rows.used[slot.index], rows.dropped[slot.index], rows.saturated[slot.index] = (
                slot.rows(tick))
            faults.extend((int(slot.index[p]), ControllerFaultError(text))
                          for p, text in tick.faults)
            ticks.append(tick)
        return ticks

    def _run_one(self, i: int, t_s: float, states: np.ndarray, airspeeds_mps: np.ndarray,
                 v_air: np.ndarray | None, slot: SlotReference | None, controls: np.ndarray,
                 ran: np.ndarray, faults: list[tuple[int, Exception]]) -> np.ndarray | None:
        """Controller ``i`` (0-based) called on its own with its ``slot``; its checked vector,
        or None."""
        law = self.laws[i]
        x = states[i].tolist()
        own = OwnMeasurement(
            u_mps=x[st.U], w_mps=x[st.W], q_rps=x[st.Q], theta_rad=x[st.THETA],
            height_m=x[st.HEIGHT], airspeed_mps=float(airspeeds_mps[i]), v_mps=x[st.V],
            p_rps=x[st.P], r_rps=x[st.R], phi_rad=x[st.PHI],
            v_air_mps=None if v_air is None else float(v_air[i]),
            north_m=x[st.NORTH], east_m=x[st.EAST], psi_rad=x[st.PSI],
        )
        refs = References(float(self._refs[i, 0]), float(self._refs[i, 1]))
        try:
            out = law.step(Tick(t_s, own, self._inbox[i], refs, slot))
            cmd, vector, _ = check_output(out, law.shared_size, self._limits)
        except Exception as exc:  # a controller fault: this aircraft flies trim
            faults.append((i, exc))
            return None
        row = (cmd.elevator_rad, cmd.throttle, cmd.aileron_rad, cmd.rudder_rad)
        if not math.isfinite(sum(row)):  # what reaches the plant, checked as a vehicle does
            faults.append((i, ControllerFaultError(
                f"non-finite command reached the plant {row}: flying trim")))
            return None
        ran[i] = True
        self._details[i] = out.detail if out.detail is not None else cmd
        controls[i, _COLUMNS] = row
        return vector

    def _record_fault(self, agent_id: int, t_s: float, exc: Exception) -> None:
        """Agent ``agent_id``'s controller fault at ``t_s`` [s] into the fault log, by kind
        (a plug-in's carries its own: sim.plugin_guard)."""
        self.faults.record(getattr(exc, "kind", CONTROLLER_FAULT), f"agent {agent_id}", t_s,
                           fault_text(exc), exc)

    def _vector_of(self, i: int, ticks: list[SlotTick], shared: dict[int, np.ndarray]
                   ) -> np.ndarray | None:
        """Agent ``i``'s (0-based) vector of this tick, or None (it faulted)."""
        if i in shared:
            return shared[i]
        for slot, tick in zip(self.slots, ticks, strict=True):
            where = np.nonzero(slot.index == i)[0]
            if where.size:
                p = int(where[0])
                if not tick.ok[p]:
                    return None
                vector = tick.out.shared[p].copy()
                vector.flags.writeable = False
                return vector
        return None

    def _share(self, t_s: float, ticks: list[SlotTick], shared: dict[int, np.ndarray]) -> None:
        """Each law's vector into its neighbours' inboxes, over the links up at ``t_s``; the
        vectors a cut link drops into the fault log, in the per-agent order (by sender)."""
        net = self.network
        cut: list[tuple[int, int, int]] = []  # (sender, position in its neighbours, receiver)
        for slot, tick in zip(self.slots, ticks, strict=True):
            up = slot.up(t_s)
            if slot.closed:
                has, sent = tick.ok[slot.src], tick.out.shared[slot.src]
            else:
                inner = slot.src >= 0
                has = np.zeros(len(slot.src), bool)
                has[inner] = tick.ok[slot.src[inner]]
                sent = np.zeros_like(slot.vectors)
                sent[inner] = tick.out.shared[slot.src[inner]]
            for e in slot.cross:
                vector = self._vector_of(int(slot.batch.edge_sender[e]) - 1, ticks, shared)
                if vector is not None:
                    has[e], sent[e] = True, vector
            slot.deliver(t_s, sent, has, up)
            for e in np.nonzero(has & ~up & slot.carried)[0].tolist():
                j, i = slot.link_name(e)
                cut.append((j, self.laws[j - 1].neighbours.index(i), i))
        for j, i in self._rest_pairs:
            vector = self._vector_of(j - 1, ticks, shared)
            if vector is None:
                continue
            if net.is_up(agent(j), agent(i), t_s):
                self._inbox[i - 1][j] = NeighbourSample(t_s, vector)
            else:
                cut.append((j, self.laws[j - 1].neighbours.index(i), i))
        for j, _, i in sorted(cut):
            self.faults.record(LINK_CUT, f"agent{j}->agent{i}", t_s,
                               "neighbour vector dropped: the link is cut")

    def _air_relative_v(self, states: np.ndarray, wind: np.ndarray) -> np.ndarray | None:
        """Each aircraft's air-relative lateral velocity [m/s], as the MAVLink agent forms it
        from WIND_COV: None while the air is still (no wind frame sent)."""
        if not wind.any():
            return None
        return np.asarray(air_relative_v_mps(states[:, st.V], states[:, st.PHI],
                                             states[:, st.THETA], states[:, st.PSI], wind),
                          float)

    def set_reference(self, agent_id: int, t_s: float, height_m: float | None,
                      airspeed_mps: float | None) -> None:
        """Set the law's references at once (no vehicle to command)."""
        if height_m is not None:
            self._refs[agent_id - 1, 0] = float(height_m)
        if airspeed_mps is not None:
            self._refs[agent_id - 1, 1] = float(airspeed_mps)

    def formation_command(self, t_s: float, command: FrameCommand) -> None:
        """The frame flies ``command`` from ``t_s`` [s] at once (no vehicle to command); its
        height and airspeed become every law's references too where the law tracks them,
        as the vehicles forward them on the MAVLink path."""
        if self.frame is None:
            super().formation_command(t_s, command)
            return
        command.apply(self.frame, t_s)
        for law in self.laws:
            tracked = law.tracked
            self.set_reference(
                law.agent_id, t_s,
                command.height_m if "height" in tracked else None,
                command.airspeed_mps if "airspeed" in tracked else None)

    def record_rows(self) -> PathRows:
        """No failsafe; the laws' references and details (the batches' as rows)."""
        return PathRows(self._no_failsafe, self._refs, self._details,
                        self._rows if self.slots else None)

    def counters(self) -> dict[str, Any]:
        """The links' counters (no frame is sent: cuts only)."""
        return {"links": self.network.counters()}

    def fault_logs(self) -> list[FaultLog]:
        """The path's own log (controller faults, cut links); the network sends no frame."""
        return [self.network.faults, self.faults]
