"""The simulation loop: a Plant, N vehicles, N agent controllers and the network.

:class:`SimulationLoop` steps the plant at ``physics_hz`` and runs the
control loop at ``control_hz`` (``physics_hz`` must be a multiple). It has two
control paths that share everything else:

- ``"mavlink"`` (default): every control action is a real MAVLink 2 frame
  through :class:`~xrae_jsbsim.mavlink.network.Network`: vehicle ODOMETRY and
  VFR_HUD to its agent, agent DEBUG_FLOAT_ARRAY to its neighbours, agent
  SET_ACTUATOR_CONTROL_TARGET to its vehicle; reference changes are
  COMMAND_LONGs from the ground station.
- ``"direct"``: the same controllers called with float64 measurements,
  neighbour vectors passed in memory with the same one-tick delay, and link
  cuts of the network applied at law level (a sample
  sent while its link is cut never arrives). Loss, latency and jitter exist
  only on the MAVLink path.

One control tick at t_k = k / control_hz, in order:

1. vehicles sample the plant and send their telemetry;
2. frames due at t_k are delivered (agents get ODOMETRY of t_k and the
   neighbour vectors of t_{k-1});
3. every agent runs its law and sends its command and its shared vector;
4. frames due are delivered (vehicles take the commands); vehicles check the
   command timeout;
5. the applied controls are set on the plant and the tick is recorded
   (:class:`~xrae_jsbsim.sim.record.Recorder`: states, applied controls,
   saturation, the references the agents hold, failsafe, neighbours used and
   dropped);
6. the plant advances one control period, frames with latency being
   delivered at the physics step they fall due.

With a command delay (``command_delay_steps`` > 0, the scenario's
``controller.command_delay_s``; :mod:`xrae_jsbsim.sim.command_delay`), step 5
hands the controls to a FIFO instead of the plant, and the plant receives
each command that many physics steps after it was sent, on every path (the
vehicles' commands, in-process or external agents, failsafe trim included).
Until the first one falls due the plant holds trim. The record then holds
what the plant applies (the delayed command); the saturation flags of a law
that reports them are those of the command it computed at the tick.

The scenario runner drives the loop with :meth:`SimulationLoop.step` or
:meth:`SimulationLoop.run_until`, applies disturbances to
:attr:`SimulationLoop.plant` between ticks, changes references with
:meth:`SimulationLoop.set_reference`, and reads :meth:`SimulationLoop.record`
and :meth:`SimulationLoop.counters`.

Before step 1 the loop checks every aircraft against the flight envelope
(:mod:`xrae_jsbsim.sim.envelope`). The first one outside it ends the run:
the tick is recorded as found (no law runs), :attr:`SimulationLoop.divergence`
says who, when and why, and :meth:`SimulationLoop.step` returns False.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np

from controllers.interface import (
    AgentControl,
    ControlLimits,
    NeighbourSample,
    OwnMeasurement,
    References,
    Tick,
    check_output,
    fault_text,
)
from controllers.law import Command
from xrae_jsbsim import states as st
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.faults import CONTROLLER_FAULT, LINK_CUT, FaultLog
from xrae_jsbsim.frames import air_relative_v_mps
from xrae_jsbsim.mavlink.agent import AgentController
from xrae_jsbsim.mavlink.counters import rejections
from xrae_jsbsim.mavlink.failsafe import FailsafeSettings
from xrae_jsbsim.mavlink.ground import GroundSide, GroundStation, UdpGroundLink
from xrae_jsbsim.mavlink.network import LinkKind, Network, NodeKind, agent, gcs, vehicle
from xrae_jsbsim.mavlink.protocol import ChannelMap, mavlink2
from xrae_jsbsim.mavlink.vehicle import Vehicle, VehicleSettings, odometry_tail
from xrae_jsbsim.plants.protocol import Plant, capabilities
from xrae_jsbsim.sensing import InsEkf, OnboardEstimation
from xrae_jsbsim.sim.command_delay import CommandPipe
from xrae_jsbsim.sim.envelope import HEIGHT_MIN_M, Divergence, check_envelope
from xrae_jsbsim.sim.record import Recorder, RunRecord

__all__ = ["CONTROL_PATHS", "LoopError", "SimulationLoop"]

#: The two control paths of :class:`SimulationLoop`.
CONTROL_PATHS: tuple[str, ...] = ("mavlink", "direct")


class LoopError(XraeError):
    """The loop was configured inconsistently (rates, agent ids, graph)."""


class SimulationLoop:
    """N aircraft of ``plant`` flown by ``laws`` (module docstring).

    Parameters
    ----------
    plant
        Any :class:`~xrae_jsbsim.plants.protocol.Plant`, with ``n_aircraft == len(laws)``.
    laws
        One controller per aircraft (:class:`~controllers.interface.AgentControl`, e.g.
        :class:`~controllers.law.AgentLaw`); ``laws[i].agent_id`` must be ``i + 1``.
    control_hz
        Control rate [Hz]; ``plant.physics_hz`` must be a multiple of it.
    path
        "mavlink" or "direct".
    network
        The network, with its faults set; default a fault-free one on the laws' graph.
    signing_key
        32-byte MAVLink 2 key: every endpoint signs and rejects unsigned frames.
    failsafe
        Command staleness limit and timeout of the vehicles.
    gcs_telemetry
        Send HEARTBEAT, SYS_STATUS, ATTITUDE, GLOBAL_POSITION_INT and VFR_HUD to
        the ground station (needed when a ground station watches, e.g. over UDP).
    ground
        Extra ground sides (e.g. :class:`~xrae_jsbsim.mavlink.ground.UdpGroundLink`);
        the in-process :attr:`ground_station` is always attached.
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
    agent_side
        Builds each agent's MAVLink side, ``agent_side(law, channels, signing_key,
        references, limits)``; default the in-process
        :class:`~xrae_jsbsim.mavlink.agent.AgentController`. The external-agent ports
        (:mod:`xrae_jsbsim.sim.external`) are the other one; ``laws`` then only
        describe the agents (ids, neighbours, tracked references).
    """

    def __init__(
        self,
        plant: Plant,
        laws: Sequence[AgentControl],
        control_hz: float,
        path: str = "mavlink",
        network: Network | None = None,
        signing_key: bytes | None = None,
        failsafe: FailsafeSettings | None = None,
        gcs_telemetry: bool = False,
        ground: Sequence[GroundSide] = (),
        realtime_factor: float | None = None,
        limits: ControlLimits | None = None,
        references: tuple[float, float] | None = None,
        record_every: int = 1,
        agent_side: Callable[..., Any] | None = None,
        sensing: OnboardEstimation | None = None,
        command_delay_steps: int = 0,
    ) -> None:
        self._check_config(plant, laws, control_hz, path, realtime_factor, record_every)
        if not (isinstance(command_delay_steps, int) and command_delay_steps >= 0):
            raise LoopError(f"command_delay_steps must be an integer >= 0, "
                            f"got {command_delay_steps!r}")
        #: The commands on their way to the plant (None: no command delay).
        self._pipe = CommandPipe(command_delay_steps) if command_delay_steps else None
        n = plant.n_aircraft
        self.plant = plant
        self.laws = tuple(laws)
        self.n = n
        self.path = path
        self.control_hz = float(control_hz)
        self.steps_per_tick = round(plant.physics_hz / control_hz)
        self.realtime_factor = realtime_factor
        self.record_every = int(record_every)
        edges = sorted({(min(i, j), max(i, j)) for law in laws for i in [law.agent_id]
                        for j in law.neighbours})
        self.network = network if network is not None else Network(n, edges, with_gcs=True)
        self._check_network(edges)
        self.gcs_telemetry = gcs_telemetry
        self.ground_station = GroundStation(signing_key)
        self._ground: list[GroundSide] = [self.ground_station, *ground]
        self.limits = _default_limits(laws) if limits is None else limits
        refs = self._build_endpoints(signing_key, failsafe, references, agent_side)
        self._wire()
        self._k = 0
        self._recorder = Recorder(n, tuple("height" in law.tracked for law in self.laws),
                                  tuple("airspeed" in law.tracked for law in self.laws))
        self._direct_inbox: list[dict[int, NeighbourSample]] = [{} for _ in range(n)]
        self._direct_refs = [refs] * n
        self._direct_details: list[Any] = [None] * n
        self._n_neighbours = np.array([len(law.neighbours) for law in self.laws], np.int32)
        #: Direct path: controller faults (the tick then flies trim) and vectors a cut link
        #: dropped, first and last per agent and per link.
        self.direct_faults = FaultLog(logging.getLogger(__name__))
        self._wall_start: float | None = None
        #: Set when an aircraft left the flight envelope (the run is over).
        self.divergence: Divergence | None = None
        #: The plant's optional capabilities (terrain, crash, air angles), resolved once.
        self._caps = capabilities(plant)
        self._ground_m = (HEIGHT_MIN_M if self._caps.terrain_height_m is None
                          else self._caps.terrain_height_m)
        #: Sensors and onboard estimators: the agents then read estimates, not the truth.
        self.sensing = sensing
        #: Reference commands this loop's own ground station sent (the scenario's steps).
        self.reference_commands_sent = 0

    @staticmethod
    def _check_config(plant: Plant, laws: Sequence[AgentControl], control_hz: float,
                      path: str, realtime_factor: float | None, record_every: int) -> None:
        if path not in CONTROL_PATHS:
            raise LoopError(f"unknown control path {path!r}; choose one of {CONTROL_PATHS}")
        n = plant.n_aircraft
        if len(laws) != n:
            raise LoopError(f"{len(laws)} laws for {n} aircraft: give one law per aircraft")
        for i, law in enumerate(laws, start=1):
            if law.agent_id != i:
                raise LoopError(
                    f"laws[{i - 1}] is for agent {law.agent_id}; agents are 1..{n} in order"
                )
        ratio = plant.physics_hz / control_hz if control_hz > 0 else 0.0
        if not (control_hz > 0 and ratio >= 1 and abs(ratio - round(ratio)) < 1e-9):
            raise LoopError(
                f"physics_hz ({plant.physics_hz}) must be a multiple of control_hz ({control_hz})"
            )
        if realtime_factor is not None and not realtime_factor > 0:
            raise LoopError(f"realtime factor must be positive, got {realtime_factor}")
        if not (isinstance(record_every, int) and record_every >= 1):
            raise LoopError(f"record_every must be a positive integer, got {record_every!r}")

    def _build_endpoints(self, signing_key: bytes | None, failsafe: FailsafeSettings | None,
                         references: tuple[float, float] | None,
                         agent_side: Callable[..., Any] | None) -> References:
        """Vehicles and agent controllers, one per aircraft; returns the initial references."""
        trim = self.plant.applied_controls()
        self._trim_controls = trim.copy()
        self.vehicles: list[Vehicle] = []
        self.agents: list[Any] = []  # AgentController, or what agent_side builds
        settings = VehicleSettings(control_hz=self.control_hz,
                                   failsafe=failsafe or FailsafeSettings())
        refs = (references if references is not None
                else getattr(self.laws[0], "references", None))
        if refs is None:
            raise LoopError("pass references=(height_m, airspeed_mps): the controllers "
                            "do not say their initial references")
        refs = References(float(refs[0]), float(refs[1]))
        channels = ChannelMap.from_limits(self.limits)
        side = AgentController if agent_side is None else agent_side
        for i, law in enumerate(self.laws, start=1):
            self.vehicles.append(Vehicle(i, trim[i - 1], channels, settings, refs.height_m,
                                         refs.airspeed_mps, signing_key,
                                         frozenset(law.tracked)))
            self.agents.append(side(law, channels, signing_key, refs, self.limits))
        return refs

    def _check_network(self, edges: list[tuple[int, int]]) -> None:
        net = self.network
        if net.n_agents != self.n:
            raise LoopError(f"network has {net.n_agents} agents, the plant {self.n} aircraft")
        missing = [e for e in edges if e not in net.edges]
        if missing:
            raise LoopError(f"the laws use links {missing} the network does not have")
        try:
            net.link(gcs(), vehicle(1))
        except XraeError:
            raise LoopError("the network needs GCS links: build it with with_gcs=True") from None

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
        tick; its COMMAND_ACK lands in :attr:`ground_station`. Direct path: the
        law's references are set at once.
        """
        if not 1 <= agent_id <= self.n:
            raise LoopError(f"agent {agent_id} does not exist; agents are 1..{self.n}")
        if self.path == "direct":
            h, v = self._direct_refs[agent_id - 1]
            self._direct_refs[agent_id - 1] = References(
                h if height_m is None else float(height_m),
                v if airspeed_mps is None else float(airspeed_mps))
            return
        t = self.time_s
        self.reference_commands_sent += (height_m is not None) + (airspeed_mps is not None)
        if height_m is not None:
            self.ground_station.command_long(
                t, agent_id, mavlink2.MAV_CMD_DO_CHANGE_ALTITUDE,
                (float(height_m), float(mavlink2.MAV_FRAME_GLOBAL)))
        if airspeed_mps is not None:
            self.ground_station.command_long(
                t, agent_id, mavlink2.MAV_CMD_DO_CHANGE_SPEED,
                (float(mavlink2.SPEED_TYPE_AIRSPEED), float(airspeed_mps), -1.0))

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
            self._record(t, states, airspeeds, wind, self._failsafe(),
                         ran=np.zeros(self.n, bool))
            return False
        seen, seen_air = (states, airspeeds) if self.sensing is None else self.sensing.measure(
            t, states, airspeeds)
        if self.path == "mavlink":
            controls, ran = self._mavlink_tick(t, seen, seen_air, wind)
        else:
            controls, ran = self._direct_tick(t, seen, seen_air, wind)
        g = self._k * self.steps_per_tick
        self._hand(g, controls)
        self._receive(g)
        if self._k % self.record_every == 0:
            self._record(t, states, airspeeds, wind, self._failsafe(), ran)
        self._advance(t)
        self._k += 1
        self._pace()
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

    def _failsafe(self) -> np.ndarray:
        if self.path == "direct":
            return np.zeros(self.n, bool)
        return np.array([v.watchdog.active for v in self.vehicles])

    def _references(self) -> list[References]:
        """The references in force, as the agents hold them (and hand them to their laws)."""
        if self.path == "direct":
            return self._direct_refs
        return [a.references for a in self.agents]

    def _details(self) -> list[Any]:
        if self.path == "direct":
            return self._direct_details
        return [getattr(a, "last_command", None) for a in self.agents]  # external ports: none

    def _record(self, t: float, states: np.ndarray, airspeeds: np.ndarray, wind: np.ndarray,
                failsafe: np.ndarray, ran: np.ndarray) -> None:
        """Record the tick: what the plant applies, what the laws held and did.

        Saturation: the plant's clipping, or-ed with the law's own (the built-in
        law's :class:`~controllers.law.Command`) or, for a controller that does
        not say, the applied control at a limit the loop clips to. Neighbour
        counts: the law's own; -1 for a controller that does not report them.
        """
        saturated = self.plant.saturated()
        applied = self.plant.applied_controls()
        used = np.zeros(self.n, np.int32)
        dropped = self._n_neighbours.copy()
        details = self._details()
        lim = self.limits
        lo = np.array([lim.elevator_min_rad, lim.aileron_min_rad, lim.rudder_min_rad,
                       lim.throttle_min])
        hi = np.array([lim.elevator_max_rad, lim.aileron_max_rad, lim.rudder_max_rad,
                       lim.throttle_max])
        for i in np.nonzero(ran)[0]:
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
        self._recorder.add(t, states, airspeeds, applied, saturated,
                           np.array(self._references()), failsafe, used, dropped, wind)

    def counters(self) -> dict[str, Any]:
        """Counters of every vehicle, agent, link and UDP ground link, and the frames
        the vehicles rejected by kind (``"rejected"``, :func:`~xrae_jsbsim.mavlink.counters.
        rejections`) (JSON-ready)."""
        vehicles = {str(v.sysid): _endpoint_counters(v) for v in self.vehicles}
        ground = {f"udp{k}": side.stats.as_dict() for k, side in enumerate(
            s for s in self._ground if isinstance(s, UdpGroundLink))}
        return {
            "vehicles": vehicles,
            "agents": {str(a.sysid): _endpoint_counters(a) for a in self.agents},
            "links": self.network.counters(),
            "ground": ground,
            "rejected": rejections(vehicles, ground),
            "reference_commands_sent": self.reference_commands_sent,
        }

    def close(self) -> None:
        """Close the ground sides (sockets)."""
        for side in self._ground:
            side.close()

    # -- MAVLink path ----------------------------------------------------------

    def _mavlink_tick(
        self, t: float, states: np.ndarray, airspeeds: np.ndarray, wind: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        net = self.network
        send_on = net.send_on
        for k, (v, x, va) in enumerate(zip(self.vehicles, states, airspeeds.tolist(),
                                           strict=True)):
            wind_frame = v.wind_telemetry(t, wind[k], x[st.HEIGHT])  # None in still air
            if wind_frame is not None:
                send_on(self._onboard_out[k], wind_frame, t)
            od, hud = v.controller_telemetry(t, x, va, self._estimate_tail(k))
            send_on(self._onboard_out[k], od, t)
            send_on(self._onboard_out[k], hud, t)
            if self.gcs_telemetry:
                for frame in v.gcs_telemetry(t):
                    send_on(self._gcs_out[k], frame, t)
        for side in self._ground:
            for frame in side.poll(t):
                send_on(self._ground_out, frame, t)
        net.deliver_due(t)
        ran = np.zeros(self.n, bool)
        for k, a in enumerate(self.agents):
            out = a.step()
            if out is not None:
                ran[k] = True
                send_on(self._agent_onboard[k], out[0], t)
                send_on(self._agent_radio[k], out[1], t)
        net.deliver_due(t)
        for k, v in enumerate(self.vehicles):
            for frame in v.check_failsafe(t):
                send_on(self._gcs_out[k], frame, t)
        net.deliver_due(t)
        return self._vehicle_controls(), ran

    def _estimate_tail(self, k: int) -> bytes | None:
        """ODOMETRY's covariance fields of vehicle k's estimate (None: the truth is sent)."""
        if self.sensing is None:
            return None
        pose, velocity = self.sensing.covariances(k)
        return odometry_tail(pose, velocity, InsEkf.ESTIMATOR_TYPE)

    def _vehicle_controls(self) -> np.ndarray:
        for v in self.vehicles:
            v.controls_changed = False
        return np.array([v.applied_controls() for v in self.vehicles])

    def _pump(self, t: float) -> None:
        """Deliver every frame due at ``t``, including replies that fall due at once."""
        self.network.deliver_due(t)

    def _wire(self) -> None:
        """Connect every link to its receiver and cache the links each node sends on."""
        net = self.network
        for link in net.links():
            dst = link.dst
            if dst.kind is NodeKind.AGENT:
                link.sink = self.agents[dst.index - 1].on_frame
            elif dst.kind is NodeKind.VEHICLE:
                came_on = "gcs" if link.src.kind is NodeKind.GCS else "onboard"
                link.sink = partial(self._to_vehicle, self.vehicles[dst.index - 1], came_on)
            else:
                link.sink = self._to_ground
        self._onboard_out = [net.outgoing(vehicle(v.sysid), LinkKind.ONBOARD)
                             for v in self.vehicles]
        self._gcs_out = [net.outgoing(vehicle(v.sysid), LinkKind.GCS) for v in self.vehicles]
        self._agent_onboard = [net.outgoing(agent(a.sysid), LinkKind.ONBOARD)
                               for a in self.agents]
        self._agent_radio = [net.outgoing(agent(a.sysid), LinkKind.NEIGHBOUR)
                             for a in self.agents]
        self._ground_out = net.outgoing(gcs(), LinkKind.GCS)

    def _to_vehicle(self, v: Vehicle, came_on: str, t: float, frame: bytes) -> None:
        replies = v.receive(t, frame, came_on)
        for link_name, reply in replies:
            out = self._gcs_out if link_name == "gcs" else self._onboard_out
            self.network.send_on(out[v.sysid - 1], reply, t)

    def _to_ground(self, t: float, frame: bytes) -> None:
        for side in self._ground:
            side.deliver(t, frame)

    def _hand(self, step: int, controls: np.ndarray) -> None:
        """Controls sent at physics step ``step``: to the plant, or into the command delay."""
        if self._pipe is None:
            self.plant.set_controls(controls)
        else:
            self._pipe.push(step, controls)

    def _receive(self, step: int) -> None:
        """Set on the plant the newest delayed command due at physics step ``step``."""
        if self._pipe is not None:
            due = self._pipe.pop_due(step)
            if due is not None:
                self.plant.set_controls(due)

    def _advance(self, t: float) -> None:
        """Step the plant one control period, delivering delayed frames and delayed
        commands at their physics step."""
        plant = self.plant
        net = self.network
        n_steps = self.steps_per_tick
        g0 = self._k * n_steps
        pipe = self._pipe
        frames = self.path == "mavlink" and net.in_flight > 0
        if not frames and (pipe is None or not pipe.due_between(g0 + 1, g0 + n_steps - 1)):
            plant.step(n_steps)
            return
        dt = 1.0 / plant.physics_hz
        for s in range(n_steps):
            if s > 0 and frames and net.in_flight:
                self._pump(t + s * dt)
                if any(v.controls_changed for v in self.vehicles):
                    self._hand(g0 + s, self._vehicle_controls())
            if s > 0:
                self._receive(g0 + s)
            plant.step(1)

    # -- direct path -----------------------------------------------------------

    def _direct_tick(self, t: float, states: np.ndarray, airspeeds: np.ndarray,
                     wind: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Controls (N, 4) of every law called directly, and which laws ran (N,)."""
        controls = self.plant.applied_controls().copy()
        ran = np.zeros(self.n, bool)
        trim = self._trim_controls
        shared: list[np.ndarray | None] = []
        v_air = self._air_relative_v(states, wind)
        for i, (law, x, va) in enumerate(zip(self.laws, states.tolist(), airspeeds.tolist(),
                                             strict=True)):
            own = OwnMeasurement(
                u_mps=x[st.U], w_mps=x[st.W], q_rps=x[st.Q], theta_rad=x[st.THETA],
                height_m=x[st.HEIGHT], airspeed_mps=va, v_mps=x[st.V], p_rps=x[st.P],
                r_rps=x[st.R], phi_rad=x[st.PHI], v_air_mps=v_air[i],
            )
            row = controls[i]
            try:
                out = law.step(Tick(t, own, self._direct_inbox[i], self._direct_refs[i]))
                cmd, vector, _ = check_output(out, law.shared_size, self.limits)
            except Exception as exc:  # a controller fault: counted, this aircraft flies trim
                self.direct_faults.record(CONTROLLER_FAULT, f"agent {i + 1}", t,
                                          fault_text(exc), exc)
                row[:] = trim[i]
                shared.append(None)
                continue
            ran[i] = True
            self._direct_details[i] = out.detail if out.detail is not None else cmd
            row[st.ELEVATOR] = cmd.elevator_rad
            row[st.AILERON] = cmd.aileron_rad
            row[st.RUDDER] = cmd.rudder_rad
            row[st.THROTTLE] = cmd.throttle
            shared.append(vector)
        net = self.network
        for law, vec in zip(self.laws, shared, strict=True):
            if vec is None:
                continue
            j = law.agent_id
            sample = NeighbourSample(t, vec)
            for i in law.neighbours:
                if net.is_up(agent(j), agent(i), t):
                    self._direct_inbox[i - 1][j] = sample
                else:
                    self.direct_faults.record(LINK_CUT, f"agent{j}->agent{i}", t,
                                              "neighbour vector dropped: the link is cut")
        return controls, ran

    def _air_relative_v(self, states: np.ndarray, wind: np.ndarray) -> list[float | None]:
        """Each aircraft's air-relative lateral velocity [m/s], as the MAVLink agent forms it
        from WIND_COV: None while the air is still (no wind frame sent)."""
        if not wind.any():
            return [None] * self.n
        v = air_relative_v_mps(states[:, st.V], states[:, st.PHI], states[:, st.THETA],
                               states[:, st.PSI], wind)
        return list(np.asarray(v).tolist())

    def _pace(self) -> None:
        if self.realtime_factor is None:
            return
        now = time.perf_counter()
        if self._wall_start is None:
            self._wall_start = now
            return
        ahead = self.time_s / self.realtime_factor - (now - self._wall_start)
        if ahead > 0:
            time.sleep(ahead)


def _default_limits(laws: Sequence[AgentControl]) -> ControlLimits:
    """The controllers' own ``limits`` when they have them, else the aircraft file's."""
    own = getattr(laws[0], "limits", None)
    if isinstance(own, ControlLimits):
        return own
    from xrae_jsbsim.sim.laws import aircraft_law_limits

    return aircraft_law_limits()


def _endpoint_counters(node: Vehicle | AgentController) -> dict[str, int]:
    ep = node.endpoint
    return {
        **node.stats.as_dict(),
        **{"parse_" + k: v for k, v in ep.parse_stats.as_dict().items()},
        **{"signing_" + k: v for k, v in ep.signing_stats.as_dict().items()},
    }
