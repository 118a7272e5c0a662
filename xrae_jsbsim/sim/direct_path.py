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
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from controllers.interface import (
    ControllerFaultError,
    NeighbourSample,
    OwnMeasurement,
    References,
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

__all__ = ["DirectPath"]

_log = logging.getLogger(__name__)
#: The plant's control columns in ControlCommand's order (elevator, throttle, aileron, rudder).
_COLUMNS = [st.ELEVATOR, st.THROTTLE, st.AILERON, st.RUDDER]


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
        self._refs = [setup.references] * n
        self._details: list[Any] = [None] * n
        self._no_failsafe = np.zeros(n, bool)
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
        shared: list[np.ndarray | None] = []
        v_air = self._air_relative_v(states, wind_ned_mps)
        slots = (self.frame.slots(t_s) if self.frame is not None
                 else [None] * len(self.laws))
        for i, (law, x, va) in enumerate(zip(self.laws, states.tolist(),
                                             airspeeds_mps.tolist(), strict=True)):
            own = OwnMeasurement(
                u_mps=x[st.U], w_mps=x[st.W], q_rps=x[st.Q], theta_rad=x[st.THETA],
                height_m=x[st.HEIGHT], airspeed_mps=va, v_mps=x[st.V], p_rps=x[st.P],
                r_rps=x[st.R], phi_rad=x[st.PHI], v_air_mps=v_air[i],
                north_m=x[st.NORTH], east_m=x[st.EAST], psi_rad=x[st.PSI],
            )
            try:
                out = law.step(Tick(t_s, own, self._inbox[i], self._refs[i], slots[i]))
                cmd, vector, _ = check_output(out, law.shared_size, self._limits)
            except Exception as exc:  # a controller fault: this aircraft flies trim
                self._record_fault(i + 1, t_s, exc)
                shared.append(None)
                continue
            row = (cmd.elevator_rad, cmd.throttle, cmd.aileron_rad, cmd.rudder_rad)
            if not math.isfinite(sum(row)):  # what reaches the plant, checked as a vehicle does
                self._record_fault(i + 1, t_s, ControllerFaultError(
                    f"non-finite command reached the plant {row}: flying trim"))
                shared.append(None)
                continue
            ran[i] = True
            self._details[i] = out.detail if out.detail is not None else cmd
            controls[i, _COLUMNS] = row
            shared.append(vector)
        self._share(t_s, shared)
        return controls, ran

    def _record_fault(self, agent_id: int, t_s: float, exc: Exception) -> None:
        """Agent ``agent_id``'s controller fault at ``t_s`` [s] into the fault log, by kind
        (a plug-in's carries its own: sim.plugin_guard)."""
        self.faults.record(getattr(exc, "kind", CONTROLLER_FAULT), f"agent {agent_id}", t_s,
                           fault_text(exc), exc)

    def _share(self, t_s: float, shared: list[np.ndarray | None]) -> None:
        """Each law's vector into its neighbours' inboxes, over the links up at ``t_s``."""
        net = self.network
        inbox = self._inbox
        for law, vec in zip(self.laws, shared, strict=True):
            if vec is None:
                continue
            j = law.agent_id
            sample = NeighbourSample(t_s, vec)
            for i in law.neighbours:
                if net.is_up(agent(j), agent(i), t_s):
                    inbox[i - 1][j] = sample
                else:
                    self.faults.record(LINK_CUT, f"agent{j}->agent{i}", t_s,
                                       "neighbour vector dropped: the link is cut")

    def _air_relative_v(self, states: np.ndarray, wind: np.ndarray) -> list[float | None]:
        """Each aircraft's air-relative lateral velocity [m/s], as the MAVLink agent forms it
        from WIND_COV: None while the air is still (no wind frame sent)."""
        if not wind.any():
            return [None] * len(self.laws)
        v = air_relative_v_mps(states[:, st.V], states[:, st.PHI], states[:, st.THETA],
                               states[:, st.PSI], wind)
        return list(np.asarray(v).tolist())

    def set_reference(self, agent_id: int, t_s: float, height_m: float | None,
                      airspeed_mps: float | None) -> None:
        """Set the law's references at once (no vehicle to command)."""
        h, v = self._refs[agent_id - 1]
        self._refs[agent_id - 1] = References(
            h if height_m is None else float(height_m),
            v if airspeed_mps is None else float(airspeed_mps))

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
        """No failsafe; the laws' references and details."""
        return PathRows(self._no_failsafe, self._refs, self._details)

    def counters(self) -> dict[str, Any]:
        """The links' counters (no frame is sent: cuts only)."""
        return {"links": self.network.counters()}

    def fault_logs(self) -> list[FaultLog]:
        """The path's own log (controller faults, cut links); the network sends no frame."""
        return [self.network.faults, self.faults]
