"""The MAVLink control path: vehicles and agents exchanging MAVLink 2 frames.

Every control action is a real MAVLink 2 frame through the
:class:`~xrae_jsbsim.mavlink.network.Network`: vehicle ODOMETRY and VFR_HUD
(and WIND_COV in wind) to its agent, agent DEBUG_FLOAT_ARRAY to its
neighbours, agent SET_ACTUATOR_CONTROL_TARGET to its vehicle; reference
changes are COMMAND_LONGs from the in-process ground station. Cuts, loss,
latency, jitter, signing, the vehicles' command watchdog (failsafe) and every
counter apply as the network and the endpoints define them.

One tick (:meth:`MavlinkPath.commands`), in order:

1. vehicles send their telemetry of t_k, ground sides what they queued;
2. frames due at t_k are delivered (agents get ODOMETRY of t_k and the
   neighbour vectors of t_{k-1});
3. every agent runs its law and sends its command and its shared vector;
4. frames due are delivered (vehicles take the commands); vehicles check the
   command timeout; what that sends is delivered;
5. the vehicles' applied controls go back to the loop.

The way of a command to the plant: the agent's frame leaves on its onboard
link (:meth:`Network.send_on`), :meth:`Network.deliver_due` hands it to the
link's sink, which is the vehicle's :meth:`Vehicle.receive` with its replies
sent on (:class:`_VehicleInbox`); the vehicle's applied controls are read
once per tick (and at a physics step where a delayed frame changed them).
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from controllers.batch import BatchLaw, batch_groups
from controllers.interface import References, SlotReference
from xrae_jsbsim import states as st
from xrae_jsbsim.faults import FaultLog
from xrae_jsbsim.formation_frame import FormationFrame, FrameCommand
from xrae_jsbsim.mavlink.agent import AgentController, Decision
from xrae_jsbsim.mavlink.batch_endpoints import AgentFrames, VehicleTelemetry
from xrae_jsbsim.mavlink.counters import Counters, rejections
from xrae_jsbsim.mavlink.formation_service import FormationService
from xrae_jsbsim.mavlink.ground import ALL_VEHICLES, GroundSide, GroundStation, UdpGroundLink
from xrae_jsbsim.mavlink.messages import GpsFix
from xrae_jsbsim.mavlink.network import Link, LinkKind, Network, NodeKind, agent, gcs, vehicle
from xrae_jsbsim.mavlink.protocol import ChannelMap, Endpoint, mavlink2
from xrae_jsbsim.mavlink.tlog import TlogRecorder
from xrae_jsbsim.mavlink.vehicle import Vehicle, VehicleSettings, odometry_tail
from xrae_jsbsim.sensing import InsEkf, OnboardEstimation
from xrae_jsbsim.sim.control_path import ControlPath, PathRows, PathSetup
from xrae_jsbsim.sim.direct_batch import LawRows
from xrae_jsbsim.sim.mavlink_batch import AgentBatch
from xrae_jsbsim.sim.mavlink_inbox import AgentInbox
from xrae_jsbsim.vehicle_limits import FORMATION_SHAPES

__all__ = ["BATCH_MIN_AGENTS", "AgentSide", "MavlinkPath", "endpoint_counters"]

#: Smallest formation whose hot frames are framed and checked in batches
#: (:mod:`xrae_jsbsim.mavlink.batch_endpoints`, ``NeighbourGuard.check_batch``): a batch
#: costs a few hundred microseconds a tick whatever its size, which 4 agents do not
#: repay (docs/performance.md: +40 % CPU per agent-tick at N = 4, -17 % at N = 100).
#: Smaller formations frame one endpoint at a time; the bytes are the same either way.
BATCH_MIN_AGENTS = 16
#: ControlCommand's order (elevator, throttle, aileron, rudder) -> CONTROL_NAMES' order.
_TO_CONTROL_NAMES = [0, 2, 3, 1]

class AgentSide(Protocol):
    """What stands where an agent stands on the MAVLink path: the in-process
    :class:`~xrae_jsbsim.mavlink.agent.AgentController`, or an external agent's port
    (:class:`~xrae_jsbsim.sim.external.ExternalAgent`)."""

    @property
    def sysid(self) -> int:
        """The agent's MAVLink system id (its agent id)."""

    @property
    def references(self) -> References:
        """The references the agent holds."""

    @property
    def endpoint(self) -> Endpoint:
        """Its MAVLink endpoint (parse and signing counters)."""

    @property
    def stats(self) -> Counters:
        """What it did [counts]."""

    @property
    def faults(self) -> FaultLog:
        """Its faults (count, first and last of each kind)."""

    def on_frame(self, t_s: float, frame: bytes, /) -> None:
        """A frame the network delivers to the agent at ``t_s`` [s]."""

    def step(self) -> tuple[bytes, bytes] | None:
        """Run the tick: the command and shared-vector frames to send, or None (none, or
        sent already)."""


class _VehicleInbox:
    """The sink of the links into one vehicle: the vehicle receives, its replies go out."""

    __slots__ = ("_gcs", "_net", "_onboard", "_vehicle")

    def __init__(self, v: Vehicle, net: Network, gcs_out: list[Link],
                 onboard_out: list[Link]) -> None:
        self._vehicle = v
        self._net = net
        self._gcs = gcs_out
        self._onboard = onboard_out

    def onboard(self, t_s: float, frame: bytes) -> None:
        """A frame from the agent side (its commands)."""
        replies = self._vehicle.receive(t_s, frame, "onboard")
        if replies:
            self._reply(t_s, replies)

    def from_gcs(self, t_s: float, frame: bytes) -> None:
        """A frame from a ground side."""
        replies = self._vehicle.receive(t_s, frame, "gcs")
        if replies:
            self._reply(t_s, replies)

    def _reply(self, t_s: float, replies: list[tuple[str, bytes]]) -> None:
        for link_name, reply in replies:
            self._net.send_on(self._gcs if link_name == "gcs" else self._onboard, reply, t_s)


class MavlinkPath(ControlPath):
    """Vehicles and in-process agents over the network (module docstring)."""

    def __init__(self, setup: PathSetup) -> None:
        self.network = setup.network
        self.control_hz = setup.control_hz
        #: The gate of the neighbour links: only each agent's own, timely, bounded vectors.
        self.neighbour_guard = setup.network.guard_neighbours(setup.control_hz)
        self.laws = setup.laws
        self._gcs_telemetry = setup.gcs_telemetry
        self._sensing = setup.sensing
        #: The in-process ground station (reference commands, ACKs, STATUSTEXTs).
        self.ground_station = GroundStation(setup.signing_key)
        self._ground: list[GroundSide] = [self.ground_station, *setup.ground]
        channels = ChannelMap.from_limits(setup.limits)
        settings = VehicleSettings(control_hz=setup.control_hz, failsafe=setup.failsafe)
        refs = setup.references
        #: The in-process agent controllers (:meth:`_agent_side` makes them).
        self._controllers: list[AgentController] = []
        #: The run's one formation frame (None: the paper's heights): the vehicles take its
        #: commands, the path flies them on it and hands every vehicle its agent's slot.
        self.frame = setup.frame
        self.vehicles = [Vehicle(law.agent_id, setup.trim_controls[k], channels, settings,
                                 refs.height_m, refs.airspeed_mps, setup.signing_key,
                                 frozenset(law.tracked), _formation_service(setup.frame))
                         for k, law in enumerate(setup.laws)]
        for v in self.vehicles[1:]:  # one clock (SYSTEM_TIME's origin) for the whole run
            v.unix_start_s = self.vehicles[0].unix_start_s
        self.agents: list[AgentSide] = [self._agent_side(law.agent_id, channels, setup)
                                        for law in setup.laws]
        for v in self.vehicles:  # GPS_RAW_INT: the simulated receiver's fixes, when there is one
            v.gps_receiver = setup.sensing is not None
        net = self.network
        self._onboard_out = [net.outgoing(vehicle(v.sysid), LinkKind.ONBOARD)
                             for v in self.vehicles]
        self._gcs_out = [net.outgoing(vehicle(v.sysid), LinkKind.GCS) for v in self.vehicles]
        self._agent_onboard = [net.outgoing(agent(a.sysid), LinkKind.ONBOARD)
                               for a in self.agents]
        self._agent_radio = [net.outgoing(agent(a.sysid), LinkKind.NEIGHBOUR)
                             for a in self.agents]
        self._ground_out = net.outgoing(gcs(), LinkKind.GCS)
        #: The ground's link to one vehicle, by system id (a frame of a port of its own).
        self._ground_to = {link.dst.index: [link] for link in self._ground_out}
        self._wire()
        self._telemetry = VehicleTelemetry(self.vehicles)  # ODOMETRY, VFR_HUD framed together
        self._agent_frames = AgentFrames()  # the in-process agents' answers framed together
        self._in_process = self._in_process_agents()
        # batched laws take no slot: a formation in a moving frame steps each agent's law
        self._agent_batches = (self._law_batches() if setup.batch and setup.frame is None
                               else [])
        self._law_rows = _law_rows(len(self.agents), self._agent_batches)
        self._inbox = self._agent_inbox()  # their frames parsed together
        #: Reference commands this path's own ground station sent (the scenario's steps), as
        #: the vehicles count them (a formation command: one per vehicle it reaches).
        self.reference_commands_sent = 0
        #: Parameter writes this path's own ground station sent (the formation's shape,
        #: spacing and bank limit: one per vehicle).
        self.parameter_commands_sent = 0
        #: Formation commands the frame flew (distinct per tick, from the vehicles).
        self.formation_commands_flown = 0

    def _in_process_agents(self) -> list[AgentController | None]:
        """Each agent side that is an in-process agent controller of a formation of at least
        :data:`BATCH_MIN_AGENTS` (batched), else None (wrapped, external: on its own)."""
        batched = len(self.agents) >= BATCH_MIN_AGENTS
        return [a if batched and type(a) is AgentController else None for a in self.agents]

    def _agent_inbox(self) -> AgentInbox:
        """The inbox of the in-process agents, made the sink of the links into them."""
        inbox = AgentInbox(self._in_process)
        for link in self.network.links():
            if link.dst.kind is NodeKind.AGENT and self._in_process[link.dst.index - 1]:
                link.sink = inbox.sink(link.dst.index - 1)
        return inbox

    def _agent_side(self, agent_id: int, channels: ChannelMap, setup: PathSetup) -> AgentSide:
        """Agent ``agent_id``'s side: the in-process agent controller of its law."""
        controller = AgentController(setup.laws[agent_id - 1], channels, setup.signing_key,
                                     setup.references, setup.limits)
        self._controllers.append(controller)
        return controller

    def _wire(self) -> None:
        """Connect every link to its receiver."""
        inboxes = [_VehicleInbox(v, self.network, self._gcs_out[k], self._onboard_out[k])
                   for k, v in enumerate(self.vehicles)]
        for link in self.network.links():
            dst = link.dst
            if dst.kind is NodeKind.AGENT:
                link.sink = self.agents[dst.index - 1].on_frame
            elif dst.kind is NodeKind.VEHICLE:
                inbox = inboxes[dst.index - 1]
                link.sink = inbox.from_gcs if link.src.kind is NodeKind.GCS else inbox.onboard
            else:
                link.sink = self._to_ground

    def _to_ground(self, t_s: float, frame: bytes) -> None:
        for side in self._ground:
            side.deliver(t_s, frame)

    # -- the tick ----------------------------------------------------------------

    def commands(self, t_s: float, states: np.ndarray, airspeeds_mps: np.ndarray,
                 wind_ned_mps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tick over MAVLink (module docstring); the vehicles' controls and who ran.

        In a formation frame the ground sides go first: the frame takes the commands the
        vehicles accepted at t, and every vehicle sends its agent's slot of t (XRAE_SLOT)
        before ODOMETRY, inside the tick's inputs (docs/mavlink.md, "The tick")."""
        net = self.network
        send_on = net.send_on
        onboard_out = self._onboard_out
        slots = None
        if self.frame is not None:
            self._poll_ground(t_s)
            self._deliver(t_s)
            slots = self._fly_frame(t_s)
        # WIND_COV and XRAE_SLOT first (they take sequence numbers before ODOMETRY's), then
        # every vehicle's ODOMETRY and VFR_HUD at once
        early: list[list[bytes]] = []
        for k, (v, x) in enumerate(zip(self.vehicles, states, strict=True)):
            wind_frame = v.wind_telemetry(t_s, wind_ned_mps[k], x[st.HEIGHT])  # None: still
            early.append(([] if wind_frame is None else [wind_frame])
                         + ([] if slots is None else [v.slot_telemetry(t_s, slots[k])]))
        telemetry = self._controller_telemetry(t_s, states, airspeeds_mps)
        for k, (v, pre, (od, hud)) in enumerate(zip(self.vehicles, early, telemetry,
                                                      strict=True)):
            for frame in pre:
                send_on(onboard_out[k], frame, t_s)
            send_on(onboard_out[k], od, t_s)
            send_on(onboard_out[k], hud, t_s)
            if self._gcs_telemetry:
                if self._sensing is not None:
                    _give_gps_fix(self._sensing, k, v)
                for frame in v.gcs_telemetry(t_s):
                    send_on(self._gcs_out[k], frame, t_s)
        if slots is None:
            self._poll_ground(t_s)
        self._deliver(t_s)
        ran = self._run_agents(t_s)
        self._deliver(t_s)
        for k, v in enumerate(self.vehicles):
            for frame in v.check_failsafe(t_s):
                send_on(self._gcs_out[k], frame, t_s)
        self._deliver(t_s)
        return self._vehicle_controls(), ran

    def _deliver(self, t_s: float) -> None:
        """Deliver every frame due at ``t_s`` [s]; the in-process agents parse theirs."""
        self.network.deliver_due(t_s)
        self._inbox.flush()

    def _controller_telemetry(self, t_s: float, states: np.ndarray,
                              airspeeds_mps: np.ndarray) -> list[tuple[bytes, bytes]]:
        """Every vehicle's ODOMETRY and VFR_HUD of the tick, framed together
        (:class:`~xrae_jsbsim.mavlink.batch_endpoints.VehicleTelemetry`); one by one in a
        formation under :data:`BATCH_MIN_AGENTS` or when a state is not finite (the
        vehicle's own checks then apply)."""
        tails = [self._estimate_tail(k) for k in range(len(self.vehicles))]
        if (len(self.vehicles) >= BATCH_MIN_AGENTS and np.isfinite(states).all()
                and np.isfinite(airspeeds_mps).all()):
            od, hud = self._telemetry.frames(t_s, states, airspeeds_mps, tails)
            return list(zip(od, hud, strict=True))
        return [v.controller_telemetry(t_s, x, va, tail) for v, x, va, tail in
                zip(self.vehicles, states, airspeeds_mps.tolist(), tails, strict=True)]

    def _poll_ground(self, t_s: float) -> None:
        """Send what the ground sides queued (to one vehicle or all)."""
        send_on = self.network.send_on
        for side in self._ground:
            for to, frame in side.poll(t_s):
                send_on(self._ground_out if to == ALL_VEHICLES else self._ground_to.get(to, []),
                        frame, t_s)

    def _fly_frame(self, t_s: float) -> list[SlotReference]:
        """The formation commands the vehicles accepted onto the frame (each distinct command
        of the tick once, in the order first seen); every agent's slot at ``t_s``."""
        frame = self.frame
        assert frame is not None
        taken: list[FrameCommand] = []
        for v in self.vehicles:
            if v.formation is not None:
                taken.extend(c for c in v.formation.take() if c not in taken)
        for command in taken:
            command.apply(frame, t_s)
        self.formation_commands_flown += len(taken)
        return frame.slots(t_s)

    def _run_agents(self, t_s: float) -> np.ndarray:
        """Step every agent side; send what it answers, in agent order. Which agents ran
        (N,) bool. The in-process agents decide first and frame together
        (:class:`~xrae_jsbsim.mavlink.batch_endpoints.AgentFrames`); any other side steps
        at its turn (a wrapped agent may send frames of its own meanwhile)."""
        send_on = self.network.send_on
        decisions: dict[int, Decision] = {}
        for b in self._agent_batches:
            for k, d in zip(b.index.tolist(), b.decide(), strict=True):
                if d is not None:
                    decisions[k] = d
        law_rows = self._law_rows
        for k, c in enumerate(self._in_process):
            if c is not None and (law_rows is None or not law_rows.known[k]) and (
                    d := c.decide()) is not None:
                decisions[k] = d
        decisions = dict(sorted(decisions.items()))
        decided = [self._agent_controller(k) for k in decisions]
        framed = dict(zip(decisions, self._agent_frames.frames(
            decided, list(decisions.values())), strict=True))
        verdicts = self._vet(framed, t_s)
        ran = np.zeros(len(self.agents), bool)
        net = self.network
        for k, (a, c) in enumerate(zip(self.agents, self._in_process, strict=True)):
            out = framed.get(k) if c is not None else a.step()
            if out is not None:
                ran[k] = True
                send_on(self._agent_onboard[k], out[0], t_s)
                if k in verdicts:
                    net.send_vetted(self._agent_radio[k], out[1], t_s, verdicts[k])
                else:
                    send_on(self._agent_radio[k], out[1], t_s)
        return ran

    def _agent_controller(self, k: int) -> AgentController:
        c = self._in_process[k]
        assert c is not None
        return c

    def _law_batches(self) -> list[AgentBatch]:
        """The batched laws (:func:`controllers.batch.batch_groups`) of the in-process
        agents' controllers, each with its agents."""
        members = [c for c in self._in_process if c is not None]
        if not members:
            return []
        batches, _ = batch_groups([c.law for c in members])
        by_id = {c.sysid: c for c in members}
        return [AgentBatch(b, [by_id[int(i)] for i in b.agent_ids.tolist()])
                for b in batches if isinstance(b, BatchLaw)]

    def _vet(self, framed: dict[int, tuple[bytes, bytes]], t_s: float) -> dict[int, str | None]:
        """The neighbour guard's verdicts on the shared vectors of ``framed`` (agent index ->
        frames), checked as one batch; only agents with neighbour links (the network
        checks nothing else)."""
        if self.network.guard is None:
            return {}
        radio = self._agent_radio
        ks = [k for k in framed if radio[k]]
        kinds = self.network.guard.check_batch([self.agents[k].sysid for k in ks],
                                               [framed[k][1] for k in ks], t_s)
        return dict(zip(ks, kinds, strict=True))

    def _estimate_tail(self, k: int) -> bytes | None:
        """ODOMETRY's covariance fields of vehicle k's estimate (None: the truth is sent)."""
        if self._sensing is None:
            return None
        pose, velocity = self._sensing.covariances(k)
        return odometry_tail(pose, velocity, InsEkf.ESTIMATOR_TYPE)

    def _vehicle_controls(self) -> np.ndarray:
        for v in self.vehicles:
            v.controls_changed = False
        return np.array([v.applied_controls() for v in self.vehicles])

    def frames_in_flight(self) -> bool:
        """Frames wait in the network (latency, or sent at a physics step)."""
        return self.network.in_flight > 0

    def during_physics(self, t_s: float) -> np.ndarray | None:
        """Deliver every frame due at ``t_s`` [s]; the vehicles' controls if one changed."""
        net = self.network
        if not net.in_flight:
            return None
        self._deliver(t_s)
        if any(v.controls_changed for v in self.vehicles):
            return self._vehicle_controls()
        return None

    # -- between ticks and at the end ------------------------------------------------

    def set_reference(self, agent_id: int, t_s: float, height_m: float | None,
                      airspeed_mps: float | None) -> None:
        """The ground station sends COMMAND_LONG DO_CHANGE_ALTITUDE / DO_CHANGE_SPEED to
        vehicle ``agent_id`` at the next tick; its COMMAND_ACK lands in :attr:`ground_station`."""
        self.reference_commands_sent += (height_m is not None) + (airspeed_mps is not None)
        if height_m is not None:
            self.ground_station.command_long(
                t_s, agent_id, mavlink2.MAV_CMD_DO_CHANGE_ALTITUDE,
                (float(height_m), float(mavlink2.MAV_FRAME_GLOBAL)))
        if airspeed_mps is not None:
            self.ground_station.command_long(
                t_s, agent_id, mavlink2.MAV_CMD_DO_CHANGE_SPEED,
                (float(mavlink2.SPEED_TYPE_AIRSPEED), float(airspeed_mps), -1.0))

    def formation_command(self, t_s: float, command: FrameCommand) -> None:
        """The ground station sends ``command`` to every vehicle at the next tick: PARAM_SET
        XRAE_FORM_SHAPE, XRAE_FORM_SPACE, XRAE_FORM_BANK, then COMMAND_LONG CONDITION_YAW,
        DO_CHANGE_SPEED, DO_CHANGE_ALTITUDE (docs/mavlink.md); the frame flies what the
        vehicles accept (:meth:`_fly_frame`)."""
        if self.frame is None:
            super().formation_command(t_s, command)
            return
        gs, n = self.ground_station, len(self.vehicles)
        params = []
        if command.shape is not None:
            params.append(("XRAE_FORM_SHAPE", float(FORMATION_SHAPES.index(command.shape))))
        if command.spacing_m is not None:
            params.append(("XRAE_FORM_SPACE", float(command.spacing_m)))
        if command.bank_limit_rad is not None:
            params.append(("XRAE_FORM_BANK", math.degrees(command.bank_limit_rad)))
        for name, value in params:
            gs.param_set(t_s, ALL_VEHICLES, name, value)
        self.parameter_commands_sent += n * len(params)
        if command.heading_rad is not None:  # an absolute course in 0..360 deg, as asked
            deg = math.degrees(command.heading_rad)
            gs.command_long(t_s, ALL_VEHICLES, mavlink2.MAV_CMD_CONDITION_YAW, (
                deg if command.relative else deg % 360.0, math.degrees(command.rate_rps),
                float(command.direction), float(command.relative)))
        if command.airspeed_mps is not None:
            gs.command_long(t_s, ALL_VEHICLES, mavlink2.MAV_CMD_DO_CHANGE_SPEED,
                            (float(mavlink2.SPEED_TYPE_AIRSPEED), command.airspeed_mps, -1.0))
        if command.height_m is not None:
            gs.command_long(t_s, ALL_VEHICLES, mavlink2.MAV_CMD_DO_CHANGE_ALTITUDE,
                            (command.height_m, float(mavlink2.MAV_FRAME_GLOBAL)))
        self.reference_commands_sent += n * sum(
            x is not None for x in (command.heading_rad, command.airspeed_mps, command.height_m))

    def record_rows(self) -> PathRows:
        """The vehicles' failsafe; the references and last commands the agents hold."""
        rows = self._law_rows
        if rows is not None:
            for b in self._agent_batches:
                rows.used[b.index], rows.dropped[b.index] = b.used, b.dropped
                rows.saturated[b.index] = b.saturated[:, _TO_CONTROL_NAMES]
        return PathRows(np.array([v.watchdog.active for v in self.vehicles]),
                        self._references(), self._details(), rows)

    def _references(self) -> list[References]:
        return [a.references for a in self.agents]

    def _details(self) -> list[Any]:
        return [c.last_command for c in self._controllers]

    def counters(self) -> dict[str, Any]:
        """Counters of every vehicle, agent, link and UDP ground link, the frames the
        vehicles and the neighbour links refused by kind (``"rejected"``,
        :func:`~xrae_jsbsim.mavlink.counters.rejections`) and the senders of the refused
        neighbour frames (``"refused_senders"``,
        :meth:`~xrae_jsbsim.mavlink.neighbour_guard.NeighbourGuard.senders`) (JSON-ready)."""
        vehicles = {str(v.sysid): endpoint_counters(v) for v in self.vehicles}
        ground = {f"udp{k}": side.stats.as_dict() for k, side in enumerate(
            s for s in self._ground if isinstance(s, UdpGroundLink))}
        return {
            "vehicles": vehicles,
            "agents": {str(a.sysid): endpoint_counters(a) for a in self.agents},
            "links": self.network.counters(),
            "ground": ground,
            "rejected": rejections(vehicles, ground, self.neighbour_guard.refused),
            "refused_senders": self.neighbour_guard.senders(),
            "reference_commands_sent": self.reference_commands_sent,
            **({} if self.frame is None else {
                "parameter_commands_sent": self.parameter_commands_sent,
                "formation_commands_flown": self.formation_commands_flown}),
        }

    def attach_tlog(self, recorder: TlogRecorder) -> None:
        """Record every frame on the network into ``recorder`` from now on, stamped with
        the vehicles' clock (their SYSTEM_TIME origin; :mod:`~xrae_jsbsim.mavlink.tlog`)."""
        recorder.origin_unix_s = self.vehicles[0].unix_start_s
        self.network.tap = recorder.record

    def fault_logs(self) -> list[FaultLog]:
        """The fault logs of the agent sides, the vehicles and the network."""
        return [*(a.faults for a in self.agents), *(v.faults for v in self.vehicles),
                self.network.faults]

    def close(self) -> None:
        """Close the ground sides (sockets)."""
        for side in self._ground:
            side.close()


def _law_rows(n: int, batches: list[AgentBatch]) -> LawRows | None:
    """The record's rows of the batched laws' agents (None: no batch)."""
    if not batches:
        return None
    rows = LawRows(np.zeros(n, bool), np.zeros(n, np.int32), np.zeros(n, np.int32),
                   np.zeros((n, 4), bool))
    for b in batches:
        rows.known[b.index] = True
    return rows


def _formation_service(frame: FormationFrame | None) -> FormationService | None:
    """A vehicle's formation commands in ``frame`` (None: no frame)."""
    if frame is None:
        return None
    spacing = 30.0 if frame.spacing_m is None else frame.spacing_m
    return FormationService(frame.shape, spacing, math.degrees(frame.limits.bank_limit_rad))


def endpoint_counters(node: Vehicle | AgentSide) -> dict[str, int]:
    """A vehicle's or agent side's counters with its endpoint's parse and signing counters."""
    return node.endpoint.counters_with(node.stats)


def _give_gps_fix(sensing: OnboardEstimation, k: int, v: Vehicle) -> None:
    """Hand vehicle ``v`` the newest fix of aircraft ``k``'s receiver if it is a new one
    (GPS_RAW_INT then reports it, with the receiver's 1-sigma accuracies)."""
    fix = sensing.last_gps[k]
    if fix is None or (v.gps_fix is not None and v.gps_fix.time_s == fix[0]):
        return
    spec = sensing.sensors.spec
    t_fix, p, vel = fix
    v.gps_fix = GpsFix(t_fix, (float(p[0]), float(p[1]), float(p[2])),
                       (float(vel[0]), float(vel[1]), float(vel[2])),
                       spec.gps_horizontal_sigma_m, spec.gps_vertical_sigma_m,
                       spec.gps_velocity_sigma_mps, False)
