"""What the simulation loop asks of a control path, and what it hands one.

:class:`~xrae_jsbsim.sim.loop.SimulationLoop` owns the plant, the flight
envelope, the command delay, the record and the pacing; a *control path*
owns how the laws get their measurements and how their commands come back:
its references, its failsafe and its counters. Three paths implement
:class:`ControlPath`:

- :class:`~xrae_jsbsim.sim.direct_path.DirectPath`: the laws called in-process;
- :class:`~xrae_jsbsim.sim.mavlink_path.MavlinkPath`: vehicles and in-process
  agents exchanging MAVLink 2 frames over the network (in-process or UDP ground);
- :class:`~xrae_jsbsim.sim.external.ExternalPath`: the same vehicles, with
  agents as separate processes behind UDP ports.

The loop drives a path through these phases, once per control tick at
t_k (PyFlyt's vehicles step through phases the same way):

1. :meth:`ControlPath.commands`: the tick's measurements in, the controls
   (N, 4) the vehicles apply and which laws ran out;
2. :meth:`ControlPath.during_physics`: at each physics step inside the
   control period while :meth:`ControlPath.frames_in_flight` (frames with
   latency), deliver what falls due; new controls when they changed;
3. :meth:`ControlPath.record_rows`: what the record takes from the path
   (failsafe, references held, the laws' details);

and, between ticks, :meth:`ControlPath.set_reference` (the scenario's
reference steps); at the end :meth:`ControlPath.counters`,
:meth:`ControlPath.fault_logs` and :meth:`ControlPath.close`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from controllers.interface import AgentControl, ControlLimits, References
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.faults import FaultLog
from xrae_jsbsim.formation_frame import FormationFrame, FrameCommand
from xrae_jsbsim.mavlink.failsafe import FailsafeSettings
from xrae_jsbsim.mavlink.ground import GroundSide
from xrae_jsbsim.mavlink.network import Network
from xrae_jsbsim.sensing import OnboardEstimation

__all__ = ["ControlPath", "LoopError", "PathRows", "PathSetup"]


class LoopError(XraeError):
    """The loop was configured inconsistently (rates, agent ids, graph)."""


@dataclass(frozen=True)
class PathSetup:
    """Everything the loop hands a control path when it builds it.

    Attributes
    ----------
    laws
        One controller per aircraft, agent ids 1..N in order.
    control_hz
        Control rate [Hz].
    trim_controls
        The plant's controls (N, 4) at the start: what a faulted law or a
        vehicle in failsafe applies.
    limits
        Actuator limits commands are clipped to.
    references
        Initial (height [m], airspeed [m/s]) demands of every agent.
    network
        The links, with their faults (cuts apply to every path; loss and
        latency to MAVLink frames).
    signing_key
        32-byte MAVLink 2 key (None: unsigned).
    failsafe
        Command staleness limit and timeout of the vehicles.
    gcs_telemetry
        Vehicles also send the ground-station streams.
    ground
        Extra ground sides (UDP links); the MAVLink paths add their in-process station.
    sensing
        Sensors and estimators (None: the agents read the true state).
    frame
        The formation's moving frame, the run's one (None: the paper's heights, no slots):
        the path hands every law its slot (``Tick.slot``) and flies the frame commands.
    batch
        Batch the built-in laws where the path can (False: every law on its own).
    """

    laws: tuple[AgentControl, ...]
    control_hz: float
    trim_controls: np.ndarray
    limits: ControlLimits
    references: References
    network: Network
    signing_key: bytes | None
    failsafe: FailsafeSettings
    gcs_telemetry: bool
    ground: tuple[GroundSide, ...]
    sensing: OnboardEstimation | None
    frame: FormationFrame | None = None
    batch: bool = True

    @property
    def n(self) -> int:
        """Number of aircraft."""
        return len(self.laws)


class PathRows(NamedTuple):
    """What the record takes from a path at one tick."""

    #: Aircraft whose vehicle holds trim because its commands stopped (N,) bool.
    failsafe: np.ndarray
    #: The references in force, as the agents hold them (and hand them to their laws):
    #: one References per agent, or an (N, 2) array of height [m] and airspeed [m/s].
    references: Sequence[References] | np.ndarray
    #: Each law's last ``detail`` (the built-in law's Command) or command; None: none known.
    details: Sequence[Any]
    #: Rows of batched laws (:class:`~xrae_jsbsim.sim.direct_batch.LawRows`: neighbour use
    #: and the law's saturation per agent, where ``known``) in place of their details;
    #: None: every row from ``details``.
    law_rows: Any = None


class ControlPath(ABC):
    """One way for the laws to fly the plant (module docstring: the phases)."""

    @abstractmethod
    def commands(self, t_s: float, states: np.ndarray, airspeeds_mps: np.ndarray,
                 wind_ned_mps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Run the tick at ``t_s`` [s] on the measurements (states (N, 12), airspeeds
        (N,) [m/s], the plant's wind (N, 3) NED [m/s]).

        Returns the controls (N, 4) to hand to the plant and which laws ran (N,) bool.
        """

    def frames_in_flight(self) -> bool:
        """Whether frames wait for delivery inside the control period (latency)."""
        return False

    def during_physics(self, t_s: float) -> np.ndarray | None:
        """Deliver what falls due at ``t_s`` [s] between ticks; the controls (N, 4) when
        they changed, else None."""
        return None

    @abstractmethod
    def set_reference(self, agent_id: int, t_s: float, height_m: float | None,
                      airspeed_mps: float | None) -> None:
        """Change agent ``agent_id``'s references [m, m/s] at ``t_s`` [s]; None: unchanged."""

    def formation_command(self, t_s: float, command: FrameCommand) -> None:
        """Fly ``command`` on the formation frame from ``t_s`` [s] (the scenario's events).

        Raises
        ------
        LoopError
            The run has no formation frame.
        """
        raise LoopError("this run has no formation frame: give [formation] a shape or slots")

    @abstractmethod
    def record_rows(self) -> PathRows:
        """Failsafe, references and details of the tick just run, for the record."""

    @abstractmethod
    def counters(self) -> dict[str, Any]:
        """The path's counters (JSON-ready)."""

    @abstractmethod
    def fault_logs(self) -> list[FaultLog]:
        """The fault logs of the path's endpoints (count, first and last of each kind of
        fault and source: controller faults, failsafe entries, cut links...)."""

    def close(self) -> None:
        """Release what the path holds (sockets); the default holds none."""
        return None

