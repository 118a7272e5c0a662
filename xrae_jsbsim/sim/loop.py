"""The simulation loop: a Plant, N agent controllers, their control path and the network.

:class:`SimulationLoop` steps the plant at ``physics_hz`` and runs the
control loop at ``control_hz`` (``physics_hz`` must be a multiple). How the
laws get their measurements and how their commands come back is the *control
path* (:mod:`xrae_jsbsim.sim.control_path`), one class each:

- ``"mavlink"`` (default, :class:`~xrae_jsbsim.sim.mavlink_path.MavlinkPath`):
  every control action is a real MAVLink 2 frame through
  :class:`~xrae_jsbsim.mavlink.network.Network` between vehicles and agents;
  reference changes are COMMAND_LONGs from the ground station. With external
  agents (:mod:`xrae_jsbsim.sim.external`) the agents are separate processes
  behind UDP ports (:class:`~xrae_jsbsim.sim.external.ExternalPath`).
- ``"direct"`` (:class:`~xrae_jsbsim.sim.direct_path.DirectPath`): the same
  controllers called with float64 measurements, neighbour vectors passed in
  memory with the same one-tick delay, and link cuts of the network applied
  at law level. Loss, latency and jitter exist only on the MAVLink path.

The loop owns what every path shares. One control tick at t_k = k / control_hz:

1. every aircraft is checked against the flight envelope
   (:mod:`xrae_jsbsim.sim.envelope`); the first one outside it ends the run:
   the tick is recorded as found (no law runs), :attr:`SimulationLoop.divergence`
   says who, when and why, and :meth:`SimulationLoop.step` returns False;
2. the sensors measure (when the run has them);
3. the path runs the tick (:meth:`ControlPath.commands`) and returns the
   controls the vehicles apply;
4. the controls are handed to the plant and the tick is recorded
   (:class:`~xrae_jsbsim.sim.record.Recorder`: states, applied controls,
   saturation, the references the agents hold, failsafe, neighbours used and
   dropped);
5. the plant advances one control period, the path delivering frames with
   latency at the physics step they fall due (:meth:`ControlPath.during_physics`).

With a command delay (``command_delay_steps`` > 0, the scenario's
``controller.command_delay_s``; :mod:`xrae_jsbsim.sim.command_delay`), step 4
hands the controls to a FIFO instead of the plant, and the plant receives
each command that many physics steps after it was sent, on every path (the
vehicles' commands, in-process or external agents, failsafe trim included).
Until the first one falls due the plant holds trim. The record then holds
what the plant applies (the delayed command); the saturation flags of a law
that reports them are those of the command it computed at the tick.

The scenario runner builds a :class:`LoopConfig`, drives the loop with
:meth:`SimulationLoop.step` or :meth:`SimulationLoop.run_until`, applies
disturbances to :attr:`SimulationLoop.plant` between ticks, changes
references with :meth:`SimulationLoop.set_reference`, and reads
:meth:`SimulationLoop.record`, :meth:`SimulationLoop.counters` and
:meth:`SimulationLoop.faults` (the path's).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from controllers.interface import AgentControl, ControlLimits, References
from controllers.law import Command
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.faults import FaultSummary, merge
from xrae_jsbsim.formation_frame import FormationFrame, FrameCommand
from xrae_jsbsim.mavlink.failsafe import FailsafeSettings
from xrae_jsbsim.mavlink.ground import GroundSide
from xrae_jsbsim.mavlink.network import Network, gcs, vehicle
from xrae_jsbsim.plants.protocol import Plant, capabilities
from xrae_jsbsim.sensing import OnboardEstimation
from xrae_jsbsim.sim.command_delay import CommandPipe
from xrae_jsbsim.sim.control_path import ControlPath, LoopError, PathSetup
from xrae_jsbsim.sim.direct_path import DirectPath
from xrae_jsbsim.sim.envelope import HEIGHT_MIN_M, Divergence, check_envelope
from xrae_jsbsim.sim.mavlink_path import MavlinkPath
from xrae_jsbsim.sim.record import Recorder, RunRecord

if TYPE_CHECKING:
    from xrae_jsbsim.sim.external import ExternalAgents

__all__ = ["CONTROL_PATHS", "LoopConfig", "LoopError", "SimulationLoop"]

#: The control paths of :class:`SimulationLoop`, by the name :attr:`LoopConfig.path` takes.
_PATH_CLASSES: dict[str, type[DirectPath] | type[MavlinkPath]] = {
    "mavlink": MavlinkPath, "direct": DirectPath}
#: The names of the control paths.
CONTROL_PATHS: tuple[str, ...] = tuple(_PATH_CLASSES)


@dataclass(frozen=True)
class LoopConfig:
    """How a :class:`SimulationLoop` runs: rates, path, MAVLink settings, recording.

    Attributes
    ----------
    control_hz
        Control rate [Hz]; the plant's ``physics_hz`` must be a multiple of it.
    path
        "mavlink" or "direct" (:data:`CONTROL_PATHS`).
    signing_key
        32-byte MAVLink 2 key: every endpoint signs and rejects unsigned frames.
    failsafe
        Command staleness limit and timeout of the vehicles.
    gcs_telemetry
        Send HEARTBEAT, SYS_STATUS, ATTITUDE, GLOBAL_POSITION_INT and VFR_HUD to
        the ground station (needed when a ground station watches, e.g. over UDP).
    realtime_factor
        Pace simulated time at this multiple of wall time; None runs as fast as possible.
    limits
        Actuator limits of the vehicles (channel travel; commands are clipped to them);
        default the controllers' own ``limits`` attribute if they have one, else the
        aircraft file's.
    references
        Initial (height [m], airspeed [m/s]) demands of every agent; default the
        controllers' own ``references`` attribute (the built-in law's trim).
    record_every
        Record every this many control ticks (1: every tick); a divergence is
        always recorded.
    command_delay_steps
        Physics steps between a command leaving the vehicle and the plant receiving it
        (module docstring); 0: at once.
    batch
        Run the built-in laws of the formation batched
        (:class:`controllers.batch.BatchLaw`) where the path can (the direct path);
        False calls every law on its own (the per-agent path, for comparison).
    """

    control_hz: float
    path: str = "mavlink"
    signing_key: bytes | None = field(default=None, repr=False)
    failsafe: FailsafeSettings = field(default_factory=FailsafeSettings)
    gcs_telemetry: bool = False
    realtime_factor: float | None = None
    limits: ControlLimits | None = None
    references: tuple[float, float] | None = None
    record_every: int = 1
    command_delay_steps: int = 0
    batch: bool = True

    def __post_init__(self) -> None:
        if self.path not in CONTROL_PATHS:
            raise LoopError(f"unknown control path {self.path!r}; choose one of "
                            f"{CONTROL_PATHS}")
        if not self.control_hz > 0:
            raise LoopError(f"control_hz must be positive, got {self.control_hz}")
        if self.realtime_factor is not None and not self.realtime_factor > 0:
            raise LoopError(f"realtime factor must be positive, got {self.realtime_factor}")
        if not (isinstance(self.record_every, int) and self.record_every >= 1):
            raise LoopError(f"record_every must be a positive integer, "
                            f"got {self.record_every!r}")
        if not (isinstance(self.command_delay_steps, int) and self.command_delay_steps >= 0):
            raise LoopError(f"command_delay_steps must be an integer >= 0, "
                            f"got {self.command_delay_steps!r}")


class SimulationLoop:
    """N aircraft of ``plant`` flown by ``laws`` as ``config`` says (module docstring).

    Parameters
    ----------
    plant
        Any :class:`~xrae_jsbsim.plants.protocol.Plant`, with ``n_aircraft == len(laws)``.
    laws
        One controller per aircraft (:class:`~controllers.interface.AgentControl`, e.g.
        :class:`~controllers.law.AgentLaw`); ``laws[i].agent_id`` must be ``i + 1``.
        With external agents they only describe the agents (ids, neighbours, tracked
        references).
    config
        Rates, control path, MAVLink settings, recording (:class:`LoopConfig`).
    network
        The network, with its faults set; default a fault-free one on the laws' graph.
    ground
        Extra ground sides (e.g. :class:`~xrae_jsbsim.mavlink.ground.UdpGroundLink`);
        the MAVLink path's in-process ``ground_station`` is always attached.
    sensing
        Sensors and onboard estimators: the agents then read estimates, not the truth.
    external
        The agent ports of external agents (:class:`~xrae_jsbsim.sim.external.
        ExternalAgents`): the MAVLink path with these in place of in-process agents.
    frame
        The formation's moving frame (:class:`~xrae_jsbsim.formation_frame.FormationFrame`),
        the run's authoritative one: every law gets its slot in ``Tick.slot``, the record
        keeps the slots and the frame (``RunRecord.slot_m``, ``.frame``); None: the
        paper's heights.
    """

    def __init__(self, plant: Plant, laws: Sequence[AgentControl], config: LoopConfig,
                 network: Network | None = None, ground: Sequence[GroundSide] = (),
                 sensing: OnboardEstimation | None = None,
                 external: ExternalAgents | None = None,
                 frame: FormationFrame | None = None) -> None:
        _check_plant(plant, laws, config.control_hz)
        n = plant.n_aircraft
        self.plant = plant
        self.laws = tuple(laws)
        self.n = n
        self.config = config
        self.control_hz = float(config.control_hz)
        self.steps_per_tick = round(plant.physics_hz / config.control_hz)
        edges = sorted({(min(i, j), max(i, j)) for law in laws for i in [law.agent_id]
                        for j in law.neighbours})
        self.network = network if network is not None else Network(n, edges, with_gcs=True)
        _check_network(self.network, n, edges)
        self.limits = _default_limits(laws) if config.limits is None else config.limits
        #: Sensors and onboard estimators: the agents then read estimates, not the truth.
        self.sensing = sensing
        setup = PathSetup(self.laws, self.control_hz, plant.applied_controls().copy(),
                          self.limits, _initial_references(config, self.laws), self.network,
                          config.signing_key, config.failsafe, config.gcs_telemetry,
                          tuple(ground), sensing, frame, config.batch)
        #: The formation's moving frame (None: the paper's heights).
        self.frame = frame
        #: The control path (:mod:`xrae_jsbsim.sim.control_path`).
        self.path: ControlPath = _make_path(config.path, setup, external)
        #: The commands on their way to the plant (None: no command delay).
        self._pipe = (CommandPipe(config.command_delay_steps) if config.command_delay_steps
                      else None)
        self._k = 0
        self._recorder = Recorder(n, tuple("height" in law.tracked for law in self.laws),
                                  tuple("airspeed" in law.tracked for law in self.laws),
                                  in_frame=frame is not None)
        self._n_neighbours = np.array([len(law.neighbours) for law in self.laws], np.int32)
        lim = self.limits
        self._lo = np.array([lim.elevator_min_rad, lim.aileron_min_rad, lim.rudder_min_rad,
                             lim.throttle_min])
        self._hi = np.array([lim.elevator_max_rad, lim.aileron_max_rad, lim.rudder_max_rad,
                             lim.throttle_max])
        self._wall_start: float | None = None
        #: Set when an aircraft left the flight envelope (the run is over).
        self.divergence: Divergence | None = None
        #: The plant's optional capabilities (terrain, crash, air angles), resolved once.
        self._caps = capabilities(plant)
        self._ground_m = (HEIGHT_MIN_M if self._caps.terrain_height_m is None
                          else self._caps.terrain_height_m)

    # -- public API ------------------------------------------------------------

    @property
    def time_s(self) -> float:
        """Time of the next control tick [s]."""
        return self._k / self.control_hz

    def set_reference(
        self, agent_id: int, height_m: float | None = None, airspeed_mps: float | None = None
    ) -> None:
        """Change agent ``agent_id``'s references [m, m/s]; None leaves one unchanged.

        MAVLink path: the in-process ground station sends COMMAND_LONG
        DO_CHANGE_ALTITUDE / DO_CHANGE_SPEED to vehicle ``agent_id`` at the next
        tick; its COMMAND_ACK lands in the path's ``ground_station``. Direct path:
        the law's references are set at once.
        """
        if not 1 <= agent_id <= self.n:
            raise LoopError(f"agent {agent_id} does not exist; agents are 1..{self.n}")
        self.path.set_reference(agent_id, self.time_s, height_m, airspeed_mps)

    def formation_command(self, command: FrameCommand) -> None:
        """Fly ``command`` on the formation frame from the next tick on.

        MAVLink path: the in-process ground station sends it to every vehicle
        (MAV_CMD_CONDITION_YAW, DO_CHANGE_SPEED, DO_CHANGE_ALTITUDE, PARAM_SET of
        XRAE_FORM_*) at the next tick, and the frame takes it from the vehicles that
        accepted it; direct path: the frame takes it at once.
        """
        self.path.formation_command(self.time_s, command)

    def step(self) -> bool:
        """Run one control tick and advance the plant one control period.

        Returns False, without running the laws or advancing, when an aircraft
        is outside the flight envelope (:attr:`divergence` says which); the
        tick is recorded as found.

        Raises
        ------
        LoopError
            Called again after a divergence: the run is over (time no longer
            advances, so a loop on :attr:`time_s` would never end).
        """
        if self.divergence is not None:
            raise LoopError(f"the run is over: agent {self.divergence.agent_id} "
                            f"{self.divergence.outcome}; step() no longer advances")
        t = self.time_s
        states = self.plant.states()
        airspeeds = self.plant.airspeeds_mps()
        wind = self.plant.wind_ned()  # read once: the telemetry, the laws and the record
        angles = self._caps.aero_angles_rad
        self.divergence = (check_envelope(t, states, airspeeds, self._ground_m,
                                          None if angles is None else angles())
                           or self._crash(t))
        if self.divergence is not None:
            self._record(t, states, airspeeds, wind, ran=np.zeros(self.n, bool))
            return False
        seen, seen_air = (states, airspeeds) if self.sensing is None else self.sensing.measure(
            t, states, airspeeds)
        controls, ran = self.path.commands(t, seen, seen_air, wind)
        if self._pipe is None:
            self.plant.set_controls(controls)
        else:
            self._delay(self._pipe, self._k * self.steps_per_tick, controls)
        if self._k % self.config.record_every == 0:
            self._record(t, states, airspeeds, wind, ran)
        self._advance(t)
        self._k += 1
        if self.config.realtime_factor is not None:
            self._pace(self.config.realtime_factor)
        return True

    def run_until(self, t_end_s: float) -> None:
        """Step until the next tick would be at or after ``t_end_s`` [s], or a divergence."""
        n_ticks = round(t_end_s * self.control_hz) - self._k
        for _ in range(max(0, n_ticks)):
            if not self.step():
                return

    def record(self) -> RunRecord:
        """Everything recorded so far, agent-major (:class:`~xrae_jsbsim.sim.record.RunRecord`)."""
        if not len(self._recorder):
            raise LoopError("nothing recorded yet: call step() or run_until() first")
        return self._recorder.record()

    def counters(self) -> dict[str, Any]:
        """The control path's counters (JSON-ready): on the MAVLink path those of every
        vehicle, agent, link and UDP ground link and the frames the vehicles rejected by
        kind; on the direct path the links'."""
        return self.path.counters()

    def faults(self) -> tuple[FaultSummary, ...]:
        """Every fault of the path's endpoints, merged: count, first and last of each kind
        and source, in the order of the first occurrences (:func:`~xrae_jsbsim.faults.merge`)."""
        return merge(self.path.fault_logs())

    def close(self) -> None:
        """Release what the path holds (the ground sides' sockets)."""
        self.path.close()

    def _crash(self, t: float) -> Divergence | None:
        """The first aircraft the plant holds on the terrain (plants that model it)."""
        crashed = self._caps.crashed
        if crashed is None:
            return None
        hit = np.nonzero(crashed())[0]
        if not hit.size:
            return None
        return Divergence(int(hit[0]) + 1, t, f"flew into the terrain ({self._ground_m:g} m)")

    # -- recording -------------------------------------------------------------

    def _record(self, t: float, states: np.ndarray, airspeeds: np.ndarray, wind: np.ndarray,
                ran: np.ndarray) -> None:
        """Record the tick: what the plant applies, what the laws held and did.

        Saturation: the plant's clipping, or-ed with the law's own (the built-in
        law's :class:`~controllers.law.Command`) or, for a controller that does
        not say, the applied control at a limit the loop clips to. Neighbour
        counts: the law's own; -1 for a controller that does not report them (a
        mark of the record only: the summary makes it null, timeseries.csv nan).
        """
        failsafe, references, details, rows = self.path.record_rows()
        saturated = self.plant.saturated()
        applied = self.plant.applied_controls()
        used = np.zeros(self.n, np.int32)
        dropped = self._n_neighbours.copy()
        lo, hi = self._lo, self._hi
        one_by_one = ran
        if rows is not None:  # batched laws: their rows at once
            batched = ran & rows.known
            used[batched] = rows.used[batched]
            dropped[batched] = rows.dropped[batched]
            saturated[batched] |= rows.saturated[batched] & ~failsafe[batched, None]
            one_by_one = ran & ~rows.known
        for i in np.nonzero(one_by_one)[0].tolist():
            c = details[i]
            if isinstance(c, Command):
                used[i] = len(c.neighbours_used) + len(c.neighbours_held)
                dropped[i] = len(c.neighbours_dropped)
                law_sat = (c.elevator_saturated, c.aileron_saturated, c.rudder_saturated,
                           c.throttle_saturated)  # CONTROL_NAMES order
            else:
                used[i] = dropped[i] = -1
                law_sat = (applied[i] <= lo) | (applied[i] >= hi)
            if not failsafe[i]:  # a vehicle in failsafe applies trim, not the command
                saturated[i] |= np.asarray(law_sat, bool)
        frame = self.frame
        self._recorder.add(t, states, airspeeds, applied, saturated,
                           np.array(references), failsafe, used, dropped, wind,
                           None if frame is None else frame.slot_positions(t),
                           None if frame is None else frame.state(t).row())

    # -- the plant's side of the commands --------------------------------------

    def _delay(self, pipe: CommandPipe, step: int, controls: np.ndarray) -> None:
        """Controls sent at physics step ``step`` into the command delay ``pipe``; the plant
        takes what falls due then (:meth:`_receive`)."""
        pipe.push(step, controls)
        self._receive(step)

    def _receive(self, step: int) -> None:
        """Set on the plant the newest delayed command due at physics step ``step``."""
        if self._pipe is not None:
            due = self._pipe.pop_due(step)
            if due is not None:
                self.plant.set_controls(due)

    def _advance(self, t: float) -> None:
        """Step the plant one control period, the path delivering delayed frames and the
        pipe delayed commands at their physics step."""
        plant = self.plant
        n_steps = self.steps_per_tick
        g0 = self._k * n_steps
        pipe = self._pipe
        path = self.path
        frames = path.frames_in_flight()
        if not frames and (pipe is None or not pipe.due_between(g0 + 1, g0 + n_steps - 1)):
            plant.step(n_steps)
            return
        dt = 1.0 / plant.physics_hz
        for s in range(n_steps):
            if s > 0:
                controls = path.during_physics(t + s * dt) if frames else None
                if controls is None:
                    self._receive(g0 + s)
                elif pipe is None:
                    plant.set_controls(controls)
                else:
                    self._delay(pipe, g0 + s, controls)
            plant.step(1)

    def _pace(self, factor: float) -> None:
        """Sleep until wall time catches up with simulated time over ``factor``."""
        now = time.perf_counter()
        if self._wall_start is None:
            self._wall_start = now
            return
        ahead = self.time_s / factor - (now - self._wall_start)
        if ahead > 0:
            time.sleep(ahead)


def _default_limits(laws: Sequence[AgentControl]) -> ControlLimits:
    """The controllers' own ``limits`` when they have them, else the aircraft file's."""
    own = getattr(laws[0], "limits", None)
    if isinstance(own, ControlLimits):
        return own
    from xrae_jsbsim.sim.laws import aircraft_law_limits

    return aircraft_law_limits()


def _check_plant(plant: Plant, laws: Sequence[AgentControl], control_hz: float) -> None:
    """One law per aircraft, agents 1..N in order, physics_hz a multiple of control_hz."""
    n = plant.n_aircraft
    if len(laws) != n:
        raise LoopError(f"{len(laws)} laws for {n} aircraft: give one law per aircraft")
    for i, law in enumerate(laws, start=1):
        if law.agent_id != i:
            raise LoopError(
                f"laws[{i - 1}] is for agent {law.agent_id}; agents are 1..{n} in order"
            )
    ratio = plant.physics_hz / control_hz
    if not (ratio >= 1 and abs(ratio - round(ratio)) < 1e-9):
        raise LoopError(
            f"physics_hz ({plant.physics_hz}) must be a multiple of control_hz ({control_hz})"
        )


def _check_network(net: Network, n: int, edges: list[tuple[int, int]]) -> None:
    """The network has the laws' agents, their links and the ground links."""
    if net.n_agents != n:
        raise LoopError(f"network has {net.n_agents} agents, the plant {n} aircraft")
    missing = [e for e in edges if e not in net.edges]
    if missing:
        raise LoopError(f"the laws use links {missing} the network does not have")
    try:
        net.link(gcs(), vehicle(1))
    except XraeError:
        raise LoopError("the network needs GCS links: build it with with_gcs=True") from None


def _initial_references(config: LoopConfig, laws: Sequence[AgentControl]) -> References:
    """The configured initial references, else the controllers' own."""
    refs = (config.references if config.references is not None
            else getattr(laws[0], "references", None))
    if refs is None:
        raise LoopError("pass references=(height_m, airspeed_mps): the controllers "
                        "do not say their initial references")
    return References(float(refs[0]), float(refs[1]))


def _make_path(name: str, setup: PathSetup, external: ExternalAgents | None) -> ControlPath:
    """The control path named ``name``; external agents' ports in place of in-process agents."""
    cls = _PATH_CLASSES[name]
    if external is None:
        return cls(setup)
    if cls is not MavlinkPath:
        raise LoopError("external agents talk MAVLink: use the MAVLink path, not direct")
    return external.path(setup)
