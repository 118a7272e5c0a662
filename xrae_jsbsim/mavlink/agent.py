"""The agent controller: the companion computer of aircraft i, speaking MAVLink only.

Agent i is system i, component MAV_COMP_ID_ONBOARD_COMPUTER (191). It knows
its aircraft only from the ODOMETRY and VFR_HUD frames its vehicle sends and
its neighbours only from their DEBUG_FLOAT_ARRAY frames. At each control tick
(:meth:`AgentController.step`) it

1. forms an :class:`~controllers.law.OwnMeasurement` from the newest ODOMETRY
   (u, w, q, theta, height) and VFR_HUD (airspeed),
2. runs :meth:`controllers.law.AgentLaw.update` with the newest sample of
   every neighbour (the law's neighbour policy decides what is stale),
3. returns a SET_ACTUATOR_CONTROL_TARGET for its vehicle, stamped with the
   ODOMETRY time (the time of the state it was computed from), and a
   DEBUG_FLOAT_ARRAY with :meth:`AgentLaw.shared_vector` for its neighbours,
   stamped the same way.

Shared-vector message (common dialect, id 350): DEBUG_FLOAT_ARRAY with
``name = "XRAE_X"``, ``array_id`` = number of entries n, ``data[:n]`` the
float32 vector in the order of the law's gain states, ``time_usec`` the state
time. A neighbour's vector therefore reaches the law one control tick after
it was formed (the law at tick k uses the vectors of tick k-1), in both the
MAVLink and the direct loop.

Reference changes arrive as COMMAND_LONG DO_CHANGE_ALTITUDE / DO_CHANGE_SPEED
forwarded by the own vehicle after it accepted them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.errors import LawError
from controllers.law import AgentLaw, Command, NeighbourSample, OwnMeasurement
from xrae_jsbsim.mavlink.protocol import (
    AGENT_COMPID,
    SHARED_VECTOR_NAME,
    VEHICLE_COMPID,
    ChannelMap,
    Endpoint,
    mavlink2,
    quaternion_to_euler,
)

__all__ = ["AgentController", "AgentStats"]

_M = mavlink2
_DFA_LEN = 58  # entries of DEBUG_FLOAT_ARRAY.data


@dataclass
class AgentStats:
    """What an agent controller did [counts]."""

    steps: int = 0
    commands_sent: int = 0
    no_measurement: int = 0
    bad_measurements: int = 0
    neighbour_vectors: int = 0
    bad_vectors: int = 0
    reference_changes: int = 0
    reference_errors: int = 0
    ignored_messages: int = 0
    handler_errors: int = 0

    def as_dict(self) -> dict[str, int]:
        """Counters by name."""
        return dict(self.__dict__)


class AgentController:
    """MAVLink agent controller of aircraft ``law.agent_id`` (module docstring).

    Parameters
    ----------
    law
        The agent's control law; its ``agent_id`` is the MAVLink system id.
    channels
        Surface travel of the normalized actuator channels (the vehicle's).
    signing_key
        32-byte MAVLink 2 signing key, or None.
    """

    def __init__(
        self, law: AgentLaw, channels: ChannelMap, signing_key: bytes | None = None
    ) -> None:
        self.law = law
        self.sysid = int(law.agent_id)
        self.channels = channels
        self.endpoint = Endpoint(self.sysid, AGENT_COMPID, signing_key)
        self.stats = AgentStats()
        self.last_command: Command | None = None
        self._n = len(law.gains.states)
        self._neighbours = frozenset(law.neighbours)
        self._samples: dict[int, NeighbourSample] = {}
        self._odometry: mavlink2.MAVLink_message | None = None
        self._airspeed_mps = math.nan
        self._fresh = False
        self._actuators = _M.MAVLink_set_actuator_control_target_message(
            0, 0, self.sysid, VEHICLE_COMPID, [0.0] * 8
        )
        self._shared = _M.MAVLink_debug_float_array_message(
            0, SHARED_VECTOR_NAME.encode("ascii"), self._n, [0.0] * _DFA_LEN
        )

    # -- input ---------------------------------------------------------------

    def receive(self, frame: bytes) -> None:
        """Take one datagram from the vehicle or a neighbour; never raises on bad input."""
        for msg in self.endpoint.parse(frame):
            try:
                self._handle(msg)
            except Exception:  # a handler bug must not stop the controller
                self.stats.handler_errors += 1

    def _handle(self, msg: mavlink2.MAVLink_message) -> None:
        mtype = msg._type
        src = msg._header.srcSystem
        comp = msg._header.srcComponent
        if mtype == "DEBUG_FLOAT_ARRAY" and comp == AGENT_COMPID:
            self._on_vector(src, msg)
        elif src != self.sysid or comp != VEHICLE_COMPID:
            self.stats.ignored_messages += 1
        elif mtype == "ODOMETRY":
            values = (msg.x, msg.y, msg.z, *msg.q, msg.vx, msg.vy, msg.vz,
                      msg.rollspeed, msg.pitchspeed, msg.yawspeed)
            if not all(map(math.isfinite, values)):
                self.stats.bad_measurements += 1
                return
            self._odometry = msg
            self._fresh = True
        elif mtype == "VFR_HUD":
            if not (math.isfinite(msg.airspeed) and msg.airspeed >= 0.0):
                self.stats.bad_measurements += 1
                return
            self._airspeed_mps = msg.airspeed
        elif mtype == "COMMAND_LONG" and msg.target_component == AGENT_COMPID:
            self._on_reference(msg)
        else:
            self.stats.ignored_messages += 1

    def _on_vector(self, src: int, msg: mavlink2.MAVLink_message) -> None:
        n = self._n
        if src not in self._neighbours or msg.name != SHARED_VECTOR_NAME or msg.array_id != n:
            self.stats.bad_vectors += 1
            return
        vec = np.array(msg.data[:n], dtype=float)
        if not np.isfinite(vec).all():
            self.stats.bad_vectors += 1
            return
        stamp = msg.time_usec * 1e-6
        last = self._samples.get(src)
        if last is None or stamp >= last.stamp_s:
            self._samples[src] = NeighbourSample(stamp, vec)
        self.stats.neighbour_vectors += 1

    def _on_reference(self, msg: mavlink2.MAVLink_message) -> None:
        try:
            if msg.command == _M.MAV_CMD_DO_CHANGE_ALTITUDE:
                self.law.set_reference(height_m=msg.param1)
            elif msg.command == _M.MAV_CMD_DO_CHANGE_SPEED and msg.param2 != -1.0:
                self.law.set_reference(airspeed_mps=msg.param2)
            else:
                return
        except LawError:
            self.stats.reference_errors += 1
            return
        self.stats.reference_changes += 1

    # -- control tick ----------------------------------------------------------

    def step(self) -> tuple[bytes, bytes] | None:
        """Run the law on the newest measurement; return (command frame, shared-vector frame).

        Returns None when no new ODOMETRY arrived since the previous step (the
        vehicle's failsafe then takes over if that lasts).
        """
        self.stats.steps += 1
        od = self._odometry
        if od is None or not self._fresh or not math.isfinite(self._airspeed_mps):
            self.stats.no_measurement += 1
            return None
        self._fresh = False
        t_us = od.time_usec
        t_s = t_us * 1e-6
        phi, theta, _ = quaternion_to_euler(od.q)
        own = OwnMeasurement(
            u_mps=od.vx, w_mps=od.vz, q_rps=od.pitchspeed, theta_rad=theta,
            height_m=-od.z, airspeed_mps=self._airspeed_mps,
            v_mps=od.vy, p_rps=od.rollspeed, r_rps=od.yawspeed, phi_rad=phi,
        )
        cmd = self.law.update(t_s, own, self._samples)
        self.last_command = cmd
        roll, pitch, yaw, thr = self.channels.to_channels(
            cmd.elevator_rad, cmd.aileron_rad, cmd.rudder_rad, cmd.throttle
        )
        act = self._actuators
        act.time_usec = t_us
        act.controls = [roll, pitch, yaw, thr, 0.0, 0.0, 0.0, 0.0]
        shared = self._shared
        shared.time_usec = t_us
        vec = self.law.shared_vector().tolist()
        shared.data = vec + [0.0] * (_DFA_LEN - len(vec))
        ep = self.endpoint
        self.stats.commands_sent += 1
        return ep.encode(act, t_s), ep.encode(shared, t_s)
