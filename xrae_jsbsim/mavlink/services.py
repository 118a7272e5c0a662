"""The autopilot services a vehicle answers for ground stations and SDKs.

Every request a ground station may send gets the answer its MAVLink
microservice specifies, or a clean refusal that is counted:

- commands (COMMAND_LONG and COMMAND_INT, the same set): DO_CHANGE_ALTITUDE,
  DO_CHANGE_SPEED, CONDITION_YAW (a formation's heading, :mod:`.formation_service`;
  unsupported without a formation frame), REQUEST_MESSAGE,
  REQUEST_AUTOPILOT_CAPABILITIES, GET_HOME_POSITION,
  SET_MESSAGE_INTERVAL, GET_MESSAGE_INTERVAL, COMPONENT_ARM_DISARM, DO_SET_MODE
  (and the SET_MODE message that stands for it); any other: COMMAND_ACK
  MAV_RESULT_UNSUPPORTED;
- the parameter protocol (:mod:`.params`);
- the mission protocol for missions, fences and rally points: the vehicle
  holds none (MISSION_REQUEST_LIST -> MISSION_COUNT 0; an upload of items ->
  MISSION_ACK MAV_MISSION_UNSUPPORTED; MISSION_CLEAR_ALL -> MISSION_ACK ACCEPTED);
- PING (a request, target 0/0, is echoed to its sender) and TIMESYNC (a
  request, tc1 = 0, is answered with the vehicle clock in ns);
- MAVLink FTP (FILE_TRANSFER_PROTOCOL): the vehicle has no file server; every
  request addressed to it gets a Nak with error UnknownCommand at once
  (:func:`~.messages.ftp_nak`), so that a ground station trying FTP first
  (MAVProxy's parameter download) falls back without waiting out its time-outs.

docs/mavlink.md lists every message and command and what is refused and why.
"""

from __future__ import annotations

import math
from typing import Protocol

from xrae_jsbsim.mavlink.counters import VehicleStats
from xrae_jsbsim.mavlink.messages import ftp_nak
from xrae_jsbsim.mavlink.params import ParamAnswer, ParameterTable
from xrae_jsbsim.mavlink.protocol import AGENT_COMPID, VEHICLE_COMPID, Endpoint, Reply, mavlink2

__all__ = ["GroundServices", "ServedVehicle"]

_M = mavlink2
_NS_PER_S = 1_000_000_000
_MISSION_TYPES = (_M.MAV_MISSION_TYPE_MISSION, _M.MAV_MISSION_TYPE_FENCE,
                  _M.MAV_MISSION_TYPE_RALLY)
#: Messages that need no answer and change nothing: taken silently.
_QUIET = frozenset({"HEARTBEAT", "SYSTEM_TIME", "MISSION_ACK", "COMMAND_ACK", "RADIO_STATUS"})


#: The reference output each reference command changes (forwarded to an agent tracking it).
_REFERENCE_OUTPUTS = {_M.MAV_CMD_DO_CHANGE_ALTITUDE: "height",
                      _M.MAV_CMD_DO_CHANGE_SPEED: "airspeed"}


class ServedVehicle(Protocol):
    """What the services need of the vehicle they answer for (:class:`~.vehicle.Vehicle`).

    Declared here so that this module does not import the vehicle that owns it.
    """

    sysid: int
    endpoint: Endpoint
    stats: VehicleStats
    params: ParameterTable
    tracked: frozenset[str]

    def for_me(self, target_system: int, target_component: int) -> bool:
        """Whether a request addresses this vehicle."""
        ...

    def count_unsupported(self, what: str) -> None:
        """Count a request the vehicle does not support, by name."""
        ...

    def message(self, msg_id: int, t_s: float) -> mavlink2.MAVLink_message | None:
        """The message ``msg_id`` as the vehicle would send it now (None: not one it sends)."""
        ...

    def set_interval(self, msg_id: int, interval_us: float) -> int:
        """Set a stream's interval; returns a MAV_RESULT."""
        ...

    def interval_us(self, msg_id: int) -> int | None:
        """A stream's interval [us] (None: not streamed)."""
        ...

    def custom_mode(self) -> int:
        """The HEARTBEAT custom mode the vehicle reports."""
        ...

    def change_altitude(self, height_m: float, frame: float) -> int:
        """Apply MAV_CMD_DO_CHANGE_ALTITUDE; returns a MAV_RESULT."""
        ...

    def change_speed(self, speed_type: float, airspeed_mps: float) -> int:
        """Apply MAV_CMD_DO_CHANGE_SPEED; returns a MAV_RESULT."""
        ...

    def condition_yaw(self, target_deg: float, rate_dps: float, direction: float,
                      relative: float) -> int:
        """Apply MAV_CMD_CONDITION_YAW (the formation's heading); returns a MAV_RESULT."""
        ...


class GroundServices:
    """Request handlers of one vehicle (see the module docstring)."""

    def __init__(self, vehicle: ServedVehicle) -> None:
        self.v = vehicle
        self._handlers = {
            "COMMAND_LONG": self._on_command_long,
            "COMMAND_INT": self._on_command_int,
            "PARAM_REQUEST_LIST": self._on_param,
            "PARAM_REQUEST_READ": self._on_param,
            "PARAM_SET": self._on_param,
            "PING": self._on_ping,
            "TIMESYNC": self._on_timesync,
            "MISSION_REQUEST_LIST": self._on_mission,
            "MISSION_COUNT": self._on_mission,
            "MISSION_CLEAR_ALL": self._on_mission,
            "MISSION_REQUEST_INT": self._on_mission,
            "MISSION_REQUEST": self._on_mission,
            "MISSION_ITEM_INT": self._on_mission,
            "MISSION_ITEM": self._on_mission,
            "MISSION_SET_CURRENT": self._on_mission,
            "SET_MODE": self._on_set_mode,
            "FILE_TRANSFER_PROTOCOL": self._on_ftp,
        }

    def handle(self, t_s: float, msg: mavlink2.MAVLink_message, link: str,
               replies: list[Reply]) -> None:
        """Answer one message from a ground station (or from the agent, for commands)."""
        mtype = msg._type
        handler = self._handlers.get(mtype)
        if handler is not None:
            handler(t_s, msg, link, replies)
        elif mtype in _QUIET:
            self.v.stats.ignored_messages += 1
        elif mtype == "SETUP_SIGNING":
            # The key is the run's (--signing-passphrase / --signing-key-file), never
            # one sent over the link it protects; the spec has no answer to this message.
            self.v.stats.setup_signing_refused += 1
        else:
            self.v.count_unsupported(f"MSG_{mtype}")

    def _reply(self, replies: list[Reply], link: str, t_s: float,
               msg: mavlink2.MAVLink_message) -> None:
        replies.append((link, self.v.endpoint.encode(msg, t_s, link)))

    # -- commands ------------------------------------------------------------

    def _on_command_long(self, t_s: float, msg: mavlink2.MAVLink_message, link: str,
                         replies: list[Reply]) -> None:
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
                  msg.param7)
        self._command(t_s, msg, params, link, replies)

    def _on_command_int(self, t_s: float, msg: mavlink2.MAVLink_message, link: str,
                        replies: list[Reply]) -> None:
        params = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y),
                  msg.z)
        self._command(t_s, msg, params, link, replies)

    def _command(self, t_s: float, msg: mavlink2.MAVLink_message,
                 params: tuple[float, ...], link: str, replies: list[Reply]) -> None:
        v = self.v
        if not v.for_me(msg.target_system, msg.target_component):
            return
        stats = v.stats
        result, then = self._execute(t_s, msg.command, params)
        if result == _M.MAV_RESULT_ACCEPTED:
            stats.command_long_accepted += 1
        elif result == _M.MAV_RESULT_UNSUPPORTED:
            stats.command_long_unsupported += 1
            v.count_unsupported(f"CMD_{msg.command}")
        else:
            stats.command_long_denied += 1
        self._reply(replies, link, t_s, _M.MAVLink_command_ack_message(
            msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))
        if then is not None:  # the answer a command asked for comes after its ACK
            self._reply(replies, link, t_s, then)
        output = _REFERENCE_OUTPUTS.get(msg.command)
        if result == _M.MAV_RESULT_ACCEPTED and output in v.tracked:
            # to the agent whose law tracks it (in a formation frame a vehicle accepts a
            # height or airspeed for the formation also when its law does not)
            forward = _M.MAVLink_command_long_message(
                v.sysid, AGENT_COMPID, msg.command, 0, *params)
            replies.append(("onboard", v.endpoint.encode(forward, t_s)))

    def _execute(
        self, t_s: float, command: int, p: tuple[float, ...]
    ) -> tuple[int, mavlink2.MAVLink_message | None]:
        """MAV_RESULT of a command, and the message it asks for (or None)."""
        v = self.v
        if command == _M.MAV_CMD_DO_CHANGE_ALTITUDE:
            return v.change_altitude(p[0], p[1]), None
        if command == _M.MAV_CMD_DO_CHANGE_SPEED:
            return v.change_speed(p[0], p[1]), None
        if command == _M.MAV_CMD_CONDITION_YAW:
            return v.condition_yaw(p[0], p[1], p[2], p[3]), None
        if command == _M.MAV_CMD_REQUEST_MESSAGE:
            m = v.message(_msg_id(p[0]), t_s)
            return (_M.MAV_RESULT_ACCEPTED, m) if m is not None else (
                _M.MAV_RESULT_UNSUPPORTED, None)
        if command == _M.MAV_CMD_GET_HOME_POSITION:  # deprecated for REQUEST_MESSAGE 242
            return _M.MAV_RESULT_ACCEPTED, v.message(_M.MAVLINK_MSG_ID_HOME_POSITION, t_s)
        if command == _M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            return _M.MAV_RESULT_ACCEPTED, v.message(_M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, t_s)
        if command == _M.MAV_CMD_SET_MESSAGE_INTERVAL:
            return v.set_interval(_msg_id(p[0]), p[1]), None
        if command == _M.MAV_CMD_GET_MESSAGE_INTERVAL:
            mid = _msg_id(p[0])
            interval = v.interval_us(mid)
            if interval is None:
                return _M.MAV_RESULT_UNSUPPORTED, None
            return _M.MAV_RESULT_ACCEPTED, _M.MAVLink_message_interval_message(mid, interval)
        if command == _M.MAV_CMD_COMPONENT_ARM_DISARM:
            # Always armed in flight: arming is already true, disarming is refused.
            return (_M.MAV_RESULT_ACCEPTED if p[0] == 1.0 else _M.MAV_RESULT_DENIED), None
        if command == _M.MAV_CMD_DO_SET_MODE:
            # The only mode is the one the vehicle is in (OFFBOARD, MANUAL in failsafe).
            same = (int(p[0]) & _M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                    and v.custom_mode() == (int(p[1]) & 0xFF) << 16)
            return (_M.MAV_RESULT_ACCEPTED if same else _M.MAV_RESULT_UNSUPPORTED), None
        return _M.MAV_RESULT_UNSUPPORTED, None

    def _on_set_mode(self, t_s: float, msg: mavlink2.MAVLink_message, link: str,
                     replies: list[Reply]) -> None:
        """SET_MODE (deprecated for DO_SET_MODE): answered as ArduPilot and PX4 do, with
        the COMMAND_ACK of MAV_CMD_DO_SET_MODE."""
        v = self.v
        if not v.for_me(msg.target_system, VEHICLE_COMPID):
            return
        same = (msg.base_mode & _M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                and msg.custom_mode == v.custom_mode())
        result = _M.MAV_RESULT_ACCEPTED if same else _M.MAV_RESULT_UNSUPPORTED
        if same:
            v.stats.command_long_accepted += 1
        else:
            v.stats.command_long_unsupported += 1
            v.count_unsupported("MSG_SET_MODE")
        self._reply(replies, link, t_s, _M.MAVLink_command_ack_message(
            _M.MAV_CMD_DO_SET_MODE, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))

    def _on_ftp(self, t_s: float, msg: mavlink2.MAVLink_message, link: str,
                replies: list[Reply]) -> None:
        """FILE_TRANSFER_PROTOCOL: Nak UnknownCommand (no FTP server), counted as unsupported."""
        v = self.v
        if not v.for_me(msg.target_system, msg.target_component):
            return
        v.count_unsupported("MSG_FILE_TRANSFER_PROTOCOL")
        nak = ftp_nak(msg)
        if nak is not None:
            self._reply(replies, link, t_s, nak)

    # -- parameters ------------------------------------------------------------

    def _on_param(self, t_s: float, msg: mavlink2.MAVLink_message, link: str,
                  replies: list[Reply]) -> None:
        v = self.v
        if not v.for_me(msg.target_system, msg.target_component):
            return
        v.stats.param_requests += 1
        table = v.params
        if msg._type == "PARAM_REQUEST_LIST":
            for k in range(len(table)):
                self._reply(replies, link, t_s, table.message(k))
            return
        answer: ParamAnswer
        if msg._type == "PARAM_REQUEST_READ":
            answer = table.read(msg.param_id, msg.param_index)
        else:
            answer = table.set(msg.param_id, msg.param_value)
            what = answer[0]
            if what == "set":
                v.stats.param_changes += 1
            elif what in ("read_only", "bad_value"):
                v.stats.param_set_refused += 1
        index = answer[1]
        if index is None:
            v.stats.param_unknown += 1  # the spec: no answer for a parameter that does not exist
            return
        self._reply(replies, link, t_s, table.message(index))

    # -- ping, timesync ---------------------------------------------------------

    def _on_ping(self, t_s: float, msg: mavlink2.MAVLink_message, link: str,
                 replies: list[Reply]) -> None:
        if msg.target_system != 0 or msg.target_component != 0:
            self.v.stats.ignored_messages += 1  # a response to someone's ping: not ours
            return
        self._reply(replies, link, t_s, _M.MAVLink_ping_message(
            msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()))

    def _on_timesync(self, t_s: float, msg: mavlink2.MAVLink_message, link: str,
                     replies: list[Reply]) -> None:
        if msg.tc1 != 0:
            self.v.stats.ignored_messages += 1  # a response: the vehicle sends no requests
            return
        self._reply(replies, link, t_s,
                    _M.MAVLink_timesync_message(round(t_s * _NS_PER_S), msg.ts1))

    # -- mission protocol ---------------------------------------------------------

    def _on_mission(self, t_s: float, msg: mavlink2.MAVLink_message, link: str,
                    replies: list[Reply]) -> None:
        v = self.v
        if not v.for_me(msg.target_system, msg.target_component):
            return
        v.stats.mission_requests += 1
        mtype = msg._type
        kind = getattr(msg, "mission_type", _M.MAV_MISSION_TYPE_MISSION)
        src, comp = msg.get_srcSystem(), msg.get_srcComponent()
        if kind not in _MISSION_TYPES and kind != _M.MAV_MISSION_TYPE_ALL:
            answer = _M.MAV_MISSION_UNSUPPORTED
        elif mtype == "MISSION_REQUEST_LIST":
            self._reply(replies, link, t_s, _M.MAVLink_mission_count_message(src, comp, 0, kind))
            return
        elif mtype == "MISSION_CLEAR_ALL" or (mtype == "MISSION_COUNT" and msg.count == 0):
            answer = _M.MAV_MISSION_ACCEPTED  # nothing to clear: the vehicle holds none
        elif mtype in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_SET_CURRENT"):
            answer = _M.MAV_MISSION_INVALID_SEQUENCE  # no item has that number
        else:  # an upload: the vehicle flies its formation law, not missions
            answer = _M.MAV_MISSION_UNSUPPORTED
            v.count_unsupported(f"MISSION_{kind}")
        self._reply(replies, link, t_s, _M.MAVLink_mission_ack_message(src, comp, answer, kind))


def _msg_id(param: float) -> int:
    """A message id carried in a float command parameter (-1 for NaN)."""
    return int(param) if math.isfinite(param) else -1

