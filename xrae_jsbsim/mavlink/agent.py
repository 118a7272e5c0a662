"""The agent controller: the companion computer of aircraft i, speaking MAVLink only.

Agent i is system i, component MAV_COMP_ID_ONBOARD_COMPUTER (191). It knows
its aircraft only from the ODOMETRY and VFR_HUD frames its vehicle sends and
its neighbours only from their DEBUG_FLOAT_ARRAY frames. At each control tick
(:meth:`AgentController.step`) it

1. forms an :class:`~controllers.law.OwnMeasurement` from the newest ODOMETRY
   (u, w, q, theta, height) and VFR_HUD (airspeed),
2. calls its controller's :meth:`~controllers.interface.AgentControl.step`
   with a :class:`~controllers.interface.Tick`: that time, the measurement,
   the newest sample of every neighbour (the controller decides what is
   stale) and its references,
3. checks the output (:func:`controllers.interface.check_output`) and
   returns a SET_ACTUATOR_CONTROL_TARGET for its vehicle, stamped with the
   ODOMETRY time (the time of the state it was computed from), and a
   DEBUG_FLOAT_ARRAY with the shared vector for its neighbours, stamped the
   same way. A controller that raises (a :class:`~controllers.errors.LawError`
   included) or returns a NaN, a wrong shape or a shared value beyond
   float32's range sends nothing that tick (``controller_faults``, by kind
   in the fault log; the vehicle's failsafe applies). A plug-in is called
   through its guard (:mod:`xrae_jsbsim.sim.plugin_guard`: a deadline, its
   BaseExceptions its own faults); the built-in law directly.

Shared-vector message (common dialect, id 350): DEBUG_FLOAT_ARRAY with
``name = "XRAE_X"``, ``array_id`` = number of entries n, ``data[:n]`` the
float32 vector in the order of the law's gain states, ``time_usec`` the state
time. A neighbour's vector therefore reaches the law one control tick after
it was formed (the law at tick k uses the vectors of tick k-1), in both the
MAVLink and the direct loop.

Reference changes arrive as COMMAND_LONG DO_CHANGE_ALTITUDE / DO_CHANGE_SPEED
forwarded by the own vehicle after it accepted them; the agent keeps them
(:attr:`AgentController.references`) and hands them to the controller each tick.
"""

from __future__ import annotations

import logging
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from controllers.errors import LawError
from controllers.interface import (
    AgentControl,
    ControlLimits,
    NeighbourSample,
    OwnMeasurement,
    References,
    SlotReference,
    Tick,
    check_output,
    fault_text,
)
from xrae_jsbsim.faults import CONTROLLER_FAULT, FaultLog
from xrae_jsbsim.frames import air_relative_v_mps
from xrae_jsbsim.mavlink.codec import wire_index
from xrae_jsbsim.mavlink.counters import Counters
from xrae_jsbsim.mavlink.formation_service import slot_from_values
from xrae_jsbsim.mavlink.neighbour_guard import SHARED_VALUE_MAX
from xrae_jsbsim.mavlink.protocol import (
    AGENT_COMPID,
    DFA,
    HOT_DECODER,
    ODOMETRY,
    SACT,
    SHARED_VECTOR_NAME,
    SLOT_SIZE,
    SLOT_VECTOR_NAME,
    VEHICLE_COMPID,
    VFR_HUD,
    WIND_COV,
    ChannelMap,
    Endpoint,
    mavlink2,
    quaternion_to_euler,
)

__all__ = ["AgentController", "AgentStats", "Decision"]

_log = logging.getLogger(__name__)
_M = mavlink2
_DFA_ID = DFA.msg_id
_DFA_TIME = wire_index(DFA.cls, "time_usec")
_DFA_ARRAY_ID = wire_index(DFA.cls, "array_id")
_DFA_NAME = wire_index(DFA.cls, "name")
_DFA_DATA = wire_index(DFA.cls, "data")
_ODOMETRY_ID = ODOMETRY.msg_id
_WIND_COV_ID = WIND_COV.msg_id
_WIND = slice(wire_index(WIND_COV.cls, "wind_x"), wire_index(WIND_COV.cls, "wind_z") + 1)
_VFR_HUD_ID = VFR_HUD.msg_id
_HUD_AIRSPEED = wire_index(VFR_HUD.cls, "airspeed")
# _finite_f32: every value of a MAVLink float field is a float32, so a sum of finite
# ones cannot overflow float64 and is finite exactly when all of them are (a NaN or
# an inf makes the sum NaN or inf): one C-level sum instead of a test per value.
_NAME_FIELD = SHARED_VECTOR_NAME.encode("ascii") + b"\x00"  # name[10], NUL-terminated
_SLOT_NAME_FIELD = SLOT_VECTOR_NAME.encode("ascii") + b"\x00"
# The sample of the last DEBUG_FLOAT_ARRAY values decoded (the decoder hands every
# neighbour the same tuple): (values, n, sample or None if not finite).
_last_sample: tuple[tuple[Any, ...] | None, int, NeighbourSample | None] = (None, 0, None)


def _shared_sample(v: tuple[Any, ...], n: int) -> NeighbourSample | None:
    """The neighbour sample of DEBUG_FLOAT_ARRAY values ``v`` (n entries); None if an entry
    is not finite or beyond ±:data:`~xrae_jsbsim.mavlink.neighbour_guard.SHARED_VALUE_MAX`.

    One sample per decoded frame, shared by all its receivers,
    as the direct path shares one sample among an agent's neighbours.
    """
    global _last_sample
    last_v, last_n, sample = _last_sample
    if v is last_v and n == last_n:
        return sample
    data = v[_DFA_DATA:_DFA_DATA + n]
    # finite (see _finite_f32) and within the shared state's bound: the neighbour links
    # refuse anything else (neighbour_guard), and an agent without them does the same
    if math.isfinite(sum(data)) and max(map(abs, data), default=0.0) <= SHARED_VALUE_MAX:
        sample = NeighbourSample(v[_DFA_TIME] * 1e-6, np.array(data, dtype=float))
    else:
        sample = None
    _last_sample = (v, n, sample)
    return sample


@dataclass
class AgentStats(Counters):
    """What an agent controller did [counts]."""

    steps: int = 0
    commands_sent: int = 0
    no_measurement: int = 0
    bad_measurements: int = 0
    old_measurements: int = 0
    law_errors: int = 0
    controller_faults: int = 0
    commands_clipped: int = 0
    neighbour_vectors: int = 0
    bad_vectors: int = 0
    reference_changes: int = 0
    reference_errors: int = 0
    ignored_messages: int = 0
    handler_errors: int = 0


class AgentController:
    """MAVLink agent controller of aircraft ``law.agent_id`` (module docstring).

    Parameters
    ----------
    law
        The agent's controller (:class:`~controllers.interface.AgentControl`);
        its ``agent_id`` is the MAVLink system id.
    channels
        Surface travel of the normalized actuator channels (the vehicle's).
    signing_key
        32-byte MAVLink 2 signing key, or None.
    references
        Initial (height [m], airspeed [m/s]) demands; default the controller's
        own ``references`` attribute (the built-in law has one: its trim).
    limits
        Actuator limits commands are clipped to; default the channels' travel.
    """

    def __init__(
        self, law: AgentControl, channels: ChannelMap, signing_key: bytes | None = None,
        references: tuple[float, float] | None = None, limits: ControlLimits | None = None,
    ) -> None:
        self.law = law
        self.sysid = int(law.agent_id)
        self.channels = channels
        self.endpoint = Endpoint(self.sysid, AGENT_COMPID, signing_key)  # primary: onboard
        self.stats = AgentStats()
        #: The controller's ``detail`` of its last good output (the law's Command), or its command.
        self.last_command: Any = None
        #: Controller faults and law errors: count, first and last, with the traceback.
        self.faults = FaultLog(_log)
        self._source = f"agent {self.sysid}"
        refs = references if references is not None else law.references  # type: ignore[attr-defined]
        self.references = References(float(refs[0]), float(refs[1]))
        self.limits = limits if limits is not None else _limits_of(channels)
        self._tracked = frozenset(law.tracked)
        self._n = int(law.shared_size)
        self._neighbours = frozenset(law.neighbours)
        self._samples: dict[int, NeighbourSample] = {}
        # Newest ODOMETRY values: time_usec, x, y, z, q[4], vx, vy, vz, p, q, r.
        self._odometry: tuple[float, ...] | None = None
        self._airspeed_mps = math.nan
        #: Newest wind estimate of the vehicle (WIND_COV, NED [m/s]); None: none received.
        self._wind_ned: np.ndarray | None = None
        self._fresh = False
        self._last_stamp_us = -1
        self._shared_head = struct.Struct(f"<QH10s{self._n}f")
        #: The newest slot the vehicle sent (XRAE_SLOT), handed to the law as ``Tick.slot``;
        #: None outside a formation frame (the paper's heights).
        self.slot: SlotReference | None = None
        self._name_raw = SHARED_VECTOR_NAME.encode("ascii")

    # -- input ---------------------------------------------------------------

    def receive(self, frame: bytes) -> None:
        """Take one datagram from the vehicle or a neighbour; never raises on bad input."""
        self.on_frame(0.0, frame)

    def on_frame(self, _t_s: float, frame: bytes) -> None:
        """:meth:`receive` with the network's sink signature ``sink(t_s, frame)``."""
        ep = self.endpoint
        try:
            hot = HOT_DECODER.decode(ep.mav, frame, ep.parse_stats)  # ep.parse_hot, inlined
            if hot is None:
                for msg in ep.parse(frame):
                    self._handle(msg)
                return
            if hot is False:
                return
            # The control-loop messages, as wire-order value tuples (see :mod:`.codec`).
            msg_id, src, comp, v = hot
            if msg_id == _DFA_ID and comp == AGENT_COMPID:
                if (src not in self._neighbours or v[_DFA_ARRAY_ID] != self._n
                        or not v[_DFA_NAME].startswith(_NAME_FIELD)):  # name == "XRAE_X"
                    self.stats.bad_vectors += 1
                    return
                self._keep_sample(src, _shared_sample(v, self._n))
            elif src != self.sysid or comp != VEHICLE_COMPID:
                self.stats.ignored_messages += 1
            elif msg_id == _ODOMETRY_ID:
                self._on_odometry(v)  # decoded up to yawspeed (HOT_DECODER's head)
            elif msg_id == _VFR_HUD_ID:
                self._on_airspeed(v[_HUD_AIRSPEED])
            elif msg_id == _WIND_COV_ID:
                self._on_wind(v[_WIND])
            elif msg_id == _DFA_ID:
                self._on_slot(v[_DFA_NAME], v[_DFA_ARRAY_ID],
                              v[_DFA_DATA:_DFA_DATA + SLOT_SIZE])
            else:
                self.stats.ignored_messages += 1
        except Exception:  # a handler bug must not stop the controller
            self.stats.handler_errors += 1

    def _handle(self, msg: mavlink2.MAVLink_message) -> None:
        """Any other message (pymavlink object)."""
        mtype = msg._type
        src = msg._header.srcSystem
        comp = msg._header.srcComponent
        if mtype == "DEBUG_FLOAT_ARRAY" and comp == AGENT_COMPID:
            self._on_vector(src, msg.name, msg.array_id, msg.time_usec, msg.data[:self._n])
        elif src != self.sysid or comp != VEHICLE_COMPID:
            self.stats.ignored_messages += 1
        elif mtype == "ODOMETRY":
            self._on_odometry((msg.time_usec, msg.x, msg.y, msg.z, *msg.q, msg.vx, msg.vy,
                               msg.vz, msg.rollspeed, msg.pitchspeed, msg.yawspeed))
        elif mtype == "VFR_HUD":
            self._on_airspeed(msg.airspeed)
        elif mtype == "WIND_COV":
            self._on_wind((msg.wind_x, msg.wind_y, msg.wind_z))
        elif mtype == "DEBUG_FLOAT_ARRAY":
            self._on_slot(msg.name.encode("ascii") + b"\x00", msg.array_id,
                          tuple(msg.data[:SLOT_SIZE]))
        elif mtype == "COMMAND_LONG" and msg.target_component == AGENT_COMPID:
            self._on_reference(msg)
        else:
            self.stats.ignored_messages += 1

    def _on_odometry(self, values: tuple[float, ...]) -> None:
        if not math.isfinite(sum(values[1:])):  # all finite (values are float32, _finite_f32)
            self.stats.bad_measurements += 1
            return
        if values[0] <= self._last_stamp_us:  # not newer than the state last used
            self.stats.old_measurements += 1
            return
        self._odometry = values
        self._fresh = True

    def _on_airspeed(self, airspeed_mps: float) -> None:
        if not (math.isfinite(airspeed_mps) and airspeed_mps >= 0.0):
            self.stats.bad_measurements += 1
            return
        self._airspeed_mps = airspeed_mps

    def _on_wind(self, wind_ned_mps: Sequence[float]) -> None:
        if not all(map(math.isfinite, wind_ned_mps)):
            self.stats.bad_measurements += 1
            return
        self._wind_ned = np.array(wind_ned_mps, dtype=float)

    def _on_slot(self, name: bytes, array_id: int, values: Sequence[float]) -> None:
        """The vehicle's XRAE_SLOT: the agent's slot in the formation frame (the newest
        received goes into every tick's ``Tick.slot`` from now on)."""
        if not name.startswith(_SLOT_NAME_FIELD) or array_id != SLOT_SIZE:
            self.stats.ignored_messages += 1
            return
        slot = slot_from_values(tuple(values))
        if slot is None:
            self.stats.bad_measurements += 1
            return
        self.slot = slot

    def _on_vector(
        self, src: int, name: str, array_id: int, time_usec: int, data: Sequence[float]
    ) -> None:
        n = self._n
        if src not in self._neighbours or name != SHARED_VECTOR_NAME or array_id != n:
            self.stats.bad_vectors += 1
            return
        if (not all(map(math.isfinite, data))
                or max(map(abs, data), default=0.0) > SHARED_VALUE_MAX):
            self.stats.bad_vectors += 1
            return
        self._keep_sample(src, NeighbourSample(time_usec * 1e-6, np.array(data, dtype=float)))

    def _keep_sample(self, src: int, sample: NeighbourSample | None) -> None:
        """Keep a neighbour's sample if it is the newest; None is a refused vector."""
        if sample is None:
            self.stats.bad_vectors += 1
            return
        last = self._samples.get(src)
        if last is None or sample.stamp_s >= last.stamp_s:
            self._samples[src] = sample
        self.stats.neighbour_vectors += 1

    def _on_reference(self, msg: mavlink2.MAVLink_message) -> None:
        if msg.command == _M.MAV_CMD_DO_CHANGE_ALTITUDE:
            name, value = "height", float(msg.param1)
        elif msg.command == _M.MAV_CMD_DO_CHANGE_SPEED and msg.param2 != -1.0:
            name, value = "airspeed", float(msg.param2)
        else:
            return
        if name not in self._tracked or not math.isfinite(value):
            self.stats.reference_errors += 1
            return
        h, v = self.references
        self.references = References(value, v) if name == "height" else References(h, value)
        self.stats.reference_changes += 1

    # -- control tick ----------------------------------------------------------

    def step(self) -> tuple[bytes, bytes] | None:
        """Run the law on the newest measurement; return (command frame, shared-vector frame).

        Returns None when no new ODOMETRY arrived since the previous step (the
        vehicle's failsafe then takes over if that lasts). :meth:`decide` and
        :meth:`frames_of`: a batch of agents frames their decisions together
        (:mod:`.batch_endpoints`), with the same bytes.
        """
        decision = self.decide()
        return None if decision is None else self.frames_of(decision)

    def decide(self) -> Decision | None:
        """The tick without its frames: the law run on the newest measurement, its command
        as normalized channels and its shared vector (None: no command this tick)."""
        self.stats.steps += 1
        od = self._odometry
        if od is None or not self._fresh or not math.isfinite(self._airspeed_mps):
            self.stats.no_measurement += 1
            return None
        self._fresh = False
        t_us, x, y, z, q0, q1, q2, q3, vx, vy, vz, p, q, r = od
        t_us = int(t_us)
        self._last_stamp_us = t_us
        t_s = t_us * 1e-6
        phi, theta, psi = quaternion_to_euler((q0, q1, q2, q3))
        wind = self._wind_ned
        v_air = None if wind is None else float(air_relative_v_mps(vy, phi, theta, psi, wind))
        own = OwnMeasurement(
            u_mps=vx, w_mps=vz, q_rps=q, theta_rad=theta, height_m=-z,
            airspeed_mps=self._airspeed_mps, v_mps=vy, p_rps=p, r_rps=r, phi_rad=phi,
            v_air_mps=v_air, north_m=x, east_m=y, psi_rad=psi,
        )
        try:
            output = self.law.step(Tick(t_s, own, self._samples, self.references, self.slot))
            cmd, vector, clipped = check_output(output, self._n, self.limits)
        except LawError as exc:  # e.g. a measurement the law refuses: no command this tick
            # A controller fault like any other (the vehicle's failsafe applies), counted
            # as one; ``law_errors`` says how many of the faults were the law's refusals.
            self.stats.law_errors += 1
            self.stats.controller_faults += 1
            self.faults.record(CONTROLLER_FAULT, self._source, t_s, fault_text(exc), exc)
            return None
        except Exception as exc:  # any controller bug: counted, the failsafe applies
            # A plug-in's (sim.plugin_guard) carries its kind: a missed deadline, a
            # BaseException of its own, a refused output (beyond float32's range too).
            self.stats.controller_faults += 1
            self.faults.record(getattr(exc, "kind", CONTROLLER_FAULT), self._source, t_s,
                               fault_text(exc), exc)
            return None
        self.stats.commands_clipped += clipped
        self.last_command = output.detail if output.detail is not None else cmd
        channels = self.channels.to_channels(
            cmd.elevator_rad, cmd.aileron_rad, cmd.rudder_rad, cmd.throttle
        )
        self.stats.commands_sent += 1
        return Decision(t_us, channels, vector)

    def frames_of(self, decision: Decision) -> tuple[bytes, bytes]:
        """The SET_ACTUATOR_CONTROL_TARGET and DEBUG_FLOAT_ARRAY frames of ``decision``."""
        t_us = decision.time_usec
        roll, pitch, yaw, thr = decision.channels
        command = SACT.unpacker.pack(t_us, roll, pitch, yaw, thr, 0.0, 0.0, 0.0, 0.0,
                                     0, self.sysid, VEHICLE_COMPID)
        shared = self._shared_head.pack(t_us, self._n, self._name_raw,
                                        *decision.vector.tolist())
        return self.endpoint.frame_pair(SACT, command, DFA, shared, t_us * 1e-6, "neighbour")


class Decision(NamedTuple):
    """What an agent decided at a tick (:meth:`AgentController.decide`).

    Attributes
    ----------
    time_usec
        Stamp of the state the command was computed from [us] (the ODOMETRY's).
    channels
        Normalized (roll, pitch, yaw, throttle) of SET_ACTUATOR_CONTROL_TARGET group 0.
    vector
        The shared vector (n,) for the neighbours, in the law's gain-state order.
    """

    time_usec: int
    channels: tuple[float, float, float, float]
    vector: np.ndarray


def _limits_of(channels: ChannelMap) -> ControlLimits:
    """The actuator limits of a channel map (throttle 0..1)."""
    (e_lo, e_hi), (a_lo, a_hi), (r_lo, r_hi) = (
        channels.elevator_rad, channels.aileron_rad, channels.rudder_rad)
    return ControlLimits(e_lo, e_hi, 0.0, 1.0, a_lo, a_hi, r_lo, r_hi)
