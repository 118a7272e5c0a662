"""The vehicle endpoint: one simulated aircraft as a MAVLink 2 autopilot.

Vehicle i is system i, component 1 (MAV_COMP_ID_AUTOPILOT1). It

- sends its controller ODOMETRY and VFR_HUD at every control tick,
- sends ground stations the telemetry of :data:`STREAMS` (HEARTBEAT, SYS_STATUS,
  BATTERY_STATUS, GPS_RAW_INT, ... at their default rates; ATTITUDE,
  GLOBAL_POSITION_INT and VFR_HUD at ``gcs_telemetry_hz``), rates a ground
  station can change with MAV_CMD_SET_MESSAGE_INTERVAL, one sequence number per link,
- accepts SET_ACTUATOR_CONTROL_TARGET (group 0) only on the onboard link,
  only from its agent, and applies it from its next physics step, when fresh
  and not from the future (see :mod:`.failsafe`),
- answers ground stations as :mod:`.services` describes (commands, parameters,
  missions, PING, TIMESYNC), and forwards accepted reference changes to its agent,
- holds trim controls and says so in a STATUSTEXT when commands stop.

It never raises on input and never commands a surface past its limits;
every rejected frame is counted in :class:`VehicleStats`. docs/mavlink.md is
the contract.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import struct
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from controllers.interface import SlotReference
from xrae_jsbsim import states as st
from xrae_jsbsim.faults import FAILSAFE_ENTRY, HANDLER_ERROR, REFUSED, FaultLog
from xrae_jsbsim.mavlink import messages as mm
from xrae_jsbsim.mavlink.codec import wire_index
from xrae_jsbsim.mavlink.counters import VehicleStats, rejections
from xrae_jsbsim.mavlink.failsafe import CommandWatchdog, FailsafeSettings, Verdict
from xrae_jsbsim.mavlink.formation_service import (
    FORMATION_PARAMS,
    FormationService,
    slot_payload,
)
from xrae_jsbsim.mavlink.params import Parameter, ParameterTable
from xrae_jsbsim.mavlink.protocol import (
    AGENT_COMPID,
    DFA,
    HOT_DECODER,
    ODOMETRY,
    SACT,
    VEHICLE_COMPID,
    VFR_HUD,
    WIND_COV,
    ChannelMap,
    Endpoint,
    Reply,
    euler_to_quaternion,
    mavlink2,
    usec_to_seconds,
)
from xrae_jsbsim.mavlink.services import GroundServices
from xrae_jsbsim.vehicle_limits import AIRSPEED_RANGE_MPS, HEIGHT_RANGE_M

__all__ = [
    "AIRSPEED_RANGE_MPS", "HEIGHT_RANGE_M", "STREAMS", "Reply", "Vehicle", "VehicleSettings",
    "VehicleStats", "odometry_tail",
]

_log = logging.getLogger(__name__)
_M = mavlink2
_CHANNEL_TOLERANCE = 1e-6  # float32 slack on the normalized channel ranges
_NAN21 = [math.nan] + [0.0] * 20  # "covariance unknown" (first element NaN, MAVLink spec)
# ODOMETRY payload = head (time_usec, x, y, z, q[4], vx, vy, vz, rates[3]) + constant tail.
_ODOMETRY_HEAD = struct.Struct("<Q13f")
_ODOMETRY_TAIL_STRUCT = struct.Struct("<21f21fBBBBb")
_ODOMETRY_TAIL = _ODOMETRY_TAIL_STRUCT.pack(
    *_NAN21, *_NAN21, _M.MAV_FRAME_LOCAL_NED, _M.MAV_FRAME_BODY_FRD, 0,
    _M.MAV_ESTIMATOR_TYPE_NAIVE, 100,
)
_UPPER6 = np.triu_indices(6)


def odometry_tail(pose_cov: np.ndarray, velocity_cov: np.ndarray, estimator_type: int) -> bytes:
    """ODOMETRY's fields after the rates for an estimate with its covariances.

    ``pose_cov`` over (x, y, z, roll, pitch, yaw) in NED and ``velocity_cov``
    over (vx, vy, vz, rollspeed, pitchspeed, yawspeed) in body FRD, 6x6 each,
    sent as their upper triangles row by row (the MAVLink field order);
    quality 0 (not rated).
    """
    return _ODOMETRY_TAIL_STRUCT.pack(
        *np.asarray(pose_cov)[_UPPER6].tolist(), *np.asarray(velocity_cov)[_UPPER6].tolist(),
        _M.MAV_FRAME_LOCAL_NED, _M.MAV_FRAME_BODY_FRD, 0, int(estimator_type), 0)
assert _ODOMETRY_HEAD.size + len(_ODOMETRY_TAIL) == ODOMETRY.unpacker.size
_SACT_CLS = _M.MAVLink_set_actuator_control_target_message
_SACT_ID = SACT.msg_id
_SACT_TIME = wire_index(_SACT_CLS, "time_usec")
_SACT_CONTROLS = wire_index(_SACT_CLS, "controls")
_SACT_GROUP = wire_index(_SACT_CLS, "group_mlx")
_SACT_TARGET_SYS = wire_index(_SACT_CLS, "target_system")
_SACT_TARGET_COMP = wire_index(_SACT_CLS, "target_component")
_US_PER_S = 1_000_000
_VERSION = (0, 1, 0)  # flight_sw_version of AUTOPILOT_VERSION (the package's major.minor.patch)
#: Ground-station streams in the order they are sent within a tick: message id ->
#: default rate [Hz]; None = ``gcs_telemetry_hz``. PX4's defaults (mavlink_main.cpp,
#: MAVLINK_MODE_NORMAL) for GPS_RAW_INT, LOCAL_POSITION_NED (1 Hz) and HOME_POSITION
#: (0.5 Hz); ACTUATOR_OUTPUT_STATUS at PX4's SERVO_OUTPUT_RAW rate (1 Hz); BATTERY_STATUS
#: at SYS_STATUS's 1 Hz and right after it: MAVSDK reads the battery from SYS_STATUS
#: until its first BATTERY_STATUS, and would hold SYS_STATUS's "not sent" as 65.5 V
#: (docs/mavlink.md, the telemetry table).
STREAMS: dict[int, float | None] = {
    _M.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    _M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    _M.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    _M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    _M.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
    _M.MAVLINK_MSG_ID_ATTITUDE: None,
    _M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: None,
    _M.MAVLINK_MSG_ID_VFR_HUD: None,
    _M.MAVLINK_MSG_ID_GPS_RAW_INT: 1.0,
    _M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 1.0,
    _M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: 1.0,
    _M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
}


@dataclass(frozen=True)
class VehicleSettings:
    """Rates, ranges and origin of a vehicle endpoint.

    Attributes
    ----------
    control_hz
        Rate of ODOMETRY to the agent and of the control loop [Hz].
    gcs_telemetry_hz
        Rate of ATTITUDE, GLOBAL_POSITION_INT and VFR_HUD to ground stations [Hz].
    failsafe
        Command staleness limit and timeout.
    height_range_m
        Heights DO_CHANGE_ALTITUDE accepts (MSL) [m].
    airspeed_range_mps
        Airspeeds DO_CHANGE_SPEED accepts [m/s].
    origin_lat_deg, origin_lon_deg
        Geodetic position of the NED origin [deg] (flat Earth around it).
    home_height_m
        Height that GLOBAL_POSITION_INT.relative_alt is measured from [m].
    """

    control_hz: float
    gcs_telemetry_hz: float = 10.0
    failsafe: FailsafeSettings = field(default_factory=FailsafeSettings)
    height_range_m: tuple[float, float] = HEIGHT_RANGE_M
    airspeed_range_mps: tuple[float, float] = AIRSPEED_RANGE_MPS
    origin_lat_deg: float = 47.397742
    origin_lon_deg: float = 8.545594
    home_height_m: float = 0.0


class Vehicle:
    """MAVLink vehicle endpoint of aircraft ``sysid``.

    Parameters
    ----------
    sysid
        System id, 1..255.
    trim_controls
        Controls (4,) held in failsafe, ``CONTROL_NAMES`` order.
    channels
        Surface travel the normalized actuator channels map onto.
    settings
        Rates, ranges, failsafe.
    height_ref_m, airspeed_ref_mps
        Initial references [m, m/s] (reported in parameters; changed by commands).
    signing_key
        32-byte MAVLink 2 signing key, or None for no signing.
    tracked
        References the agent's law can follow ("height", "airspeed"); a
        command for any other is denied.
    """

    def __init__(
        self,
        sysid: int,
        trim_controls: np.ndarray,
        channels: ChannelMap,
        settings: VehicleSettings,
        height_ref_m: float,
        airspeed_ref_mps: float,
        signing_key: bytes | None = None,
        tracked: frozenset[str] = frozenset({"height", "airspeed"}),
        formation: FormationService | None = None,
    ) -> None:
        self.sysid = int(sysid)
        self.endpoint = Endpoint(self.sysid, VEHICLE_COMPID, signing_key)
        self.channels = channels
        self.tracked = tracked
        self.settings = settings
        self.trim_controls = np.array(trim_controls, dtype=float)
        self.commanded = self.trim_controls.copy()
        self.height_ref_m = float(height_ref_m)
        self.airspeed_ref_mps = float(airspeed_ref_mps)
        self.watchdog = CommandWatchdog(settings.failsafe)
        self.stats = VehicleStats()
        #: Failsafe entries, handler errors and refused frames by kind: count, first and last.
        self.faults = FaultLog(_log)
        self._refused: dict[str, int] = {}  # refused frames by kind, as last noted
        #: Unsupported requests by name ("CMD_<id>", "MSG_<type>", "MISSION_<type>").
        self.unsupported: dict[str, int] = {}
        self.controls_changed = True
        self.geodesy = mm.Geodesy(settings.origin_lat_deg, settings.origin_lon_deg,
                                  settings.home_height_m)
        self._unix_start_s = time.time()
        self._tick = 0
        self._x: list[float] | None = None  # newest state row sent to the agent
        self._airspeed_mps = math.nan
        self._wind_sent = (0.0, 0.0, 0.0)
        self._every: dict[int, int] = {}  # stream message id -> ticks between sends (0 = off)
        #: GPS_RAW_INT reports :attr:`gps_fix`, the simulated receiver's (True), or the ideal
        #: fix of the state sent to the agent (False: ideal sensing).
        self.gps_receiver = False
        #: The receiver's newest fix (None: none yet); read only with :attr:`gps_receiver`.
        self.gps_fix: mm.GpsFix | None = None
        for mid in STREAMS:
            self.set_interval(mid, 0.0)
        #: The formation commands it takes (None: the paper's heights, no formation frame).
        self.formation = formation
        self.params = self._parameters()
        self.services = GroundServices(self)

    # -- telemetry -----------------------------------------------------------

    def controller_telemetry(
        self, t_s: float, state: np.ndarray, airspeed_mps: float,
        estimate_tail: bytes | None = None,
    ) -> tuple[bytes, bytes]:
        """ODOMETRY and VFR_HUD frames of ``state`` (12,) at ``t_s`` [s] for the agent.

        ``state`` is the true state (covariance unknown, estimator type naive) or,
        with ``estimate_tail`` (:func:`odometry_tail`), the onboard estimate.
        """
        x = state.tolist()
        self._x = x
        self._airspeed_mps = airspeed_mps
        q = euler_to_quaternion(x[st.PHI], x[st.THETA], x[st.PSI])
        odometry = _ODOMETRY_HEAD.pack(
            round(t_s * 1e6), x[st.NORTH], x[st.EAST], -x[st.HEIGHT], *q,
            x[st.U], x[st.V], x[st.W], x[st.P], x[st.Q], x[st.R],
        ) + (_ODOMETRY_TAIL if estimate_tail is None else estimate_tail)
        vn, ve, vd = mm.body_to_ned(x)
        hud = VFR_HUD.unpacker.pack(
            airspeed_mps, math.hypot(vn, ve), x[st.HEIGHT], -vd,
            int(math.degrees(x[st.PSI]) % 360.0),
            max(0, min(100, round(100.0 * float(self.applied_controls()[st.THROTTLE])))),
        )
        ep = self.endpoint
        self.stats.frames_sent += 2
        return ep.frame_pair(ODOMETRY, odometry, VFR_HUD, hud, t_s)

    def took_state(self, x: list[float], airspeed_mps: float) -> None:
        """Keep state row ``x`` (12 values) and ``airspeed_mps`` [m/s] as the newest sent
        to the agent and count its ODOMETRY and VFR_HUD: what :meth:`controller_telemetry`
        does beside its frames, when a batch (:class:`~.batch_endpoints.VehicleTelemetry`)
        frames them."""
        self._x = x
        self._airspeed_mps = airspeed_mps
        self.stats.frames_sent += 2

    def wind_telemetry(self, t_s: float, wind_ned_mps: np.ndarray,
                       height_m: float) -> bytes | None:
        """WIND_COV of the wind at the aircraft (NED [m/s], at ``height_m``) for the agent, or None.

        Sent (before ODOMETRY) only when the wind differs from the one last
        sent, calm air at the start: a run in still air sends none. The
        wind is the vehicle's air-data estimate; here the truth (variances and
        accuracies 0), with ideal and realistic sensing alike.
        """
        w = (float(wind_ned_mps[0]), float(wind_ned_mps[1]), float(wind_ned_mps[2]))
        if w == self._wind_sent:
            return None
        self._wind_sent = w
        payload = WIND_COV.unpacker.pack(round(t_s * 1e6), *w, 0.0, 0.0, float(height_m),
                                         0.0, 0.0)
        self.stats.frames_sent += 1
        return self.endpoint.frame(WIND_COV, payload, t_s)

    def gcs_telemetry(self, t_s: float) -> list[bytes]:
        """Ground-station frames due at this control tick (call once per tick, after
        :meth:`controller_telemetry`), on the GCS link's own sequence."""
        tick = self._tick
        self._tick += 1
        out: list[bytes] = []
        ep = self.endpoint
        for mid, every in self._every.items():
            if every and tick % every == 0:
                msg = self.message(mid, t_s)
                if msg is not None:
                    out.append(ep.encode(msg, t_s, "gcs"))
        self.stats.frames_sent += len(out)
        return out

    def message(self, msg_id: int, t_s: float) -> mavlink2.MAVLink_message | None:
        """The message ``msg_id`` now (periodic or on MAV_CMD_REQUEST_MESSAGE); None if
        the vehicle does not send it (or has no state yet)."""
        failsafe = self.watchdog.active
        if msg_id == _M.MAVLINK_MSG_ID_HEARTBEAT:
            return mm.heartbeat(failsafe)
        if msg_id == _M.MAVLINK_MSG_ID_SYS_STATUS:
            ps, vs = self.endpoint.parse_stats, self.stats
            errors = (ps.bad_prefix + ps.bad_crc + ps.bad_length + ps.bad_signature
                      + ps.truncated + ps.other_errors)
            return mm.sys_status(failsafe, errors, (vs.commands_stale, vs.commands_bad_value,
                                                    vs.wrong_target, self.watchdog.activations),
                                 self._gps(t_s) is not None)
        if msg_id == _M.MAVLINK_MSG_ID_BATTERY_STATUS:
            return mm.battery_status()
        if msg_id == _M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE:
            return mm.extended_sys_state()
        if msg_id == _M.MAVLINK_MSG_ID_SYSTEM_TIME:
            return mm.system_time(t_s, self._unix_start_s)
        if msg_id == _M.MAVLINK_MSG_ID_HOME_POSITION:
            return mm.home_position(t_s, self.geodesy)
        if msg_id == _M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return mm.autopilot_version(self.sysid, _VERSION)
        x = self._x
        if x is None:
            return None
        if msg_id == _M.MAVLINK_MSG_ID_ATTITUDE:
            return mm.attitude(t_s, x)
        if msg_id == _M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            return mm.global_position_int(t_s, x, self.geodesy)
        if msg_id == _M.MAVLINK_MSG_ID_VFR_HUD:
            return mm.vfr_hud(x, self._airspeed_mps, float(self.applied_controls()[st.THROTTLE]))
        if msg_id == _M.MAVLINK_MSG_ID_GPS_RAW_INT:
            return mm.gps_raw_int(self._gps(t_s), self.geodesy)
        if msg_id == _M.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            return mm.local_position_ned(t_s, x)
        if msg_id == _M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS:
            return mm.actuator_output_status(t_s, self.applied_controls().tolist())
        return None

    def _gps(self, t_s: float) -> mm.GpsFix | None:
        """The fix GPS_RAW_INT reports at ``t_s`` [s]: the receiver's newest, or the ideal
        one of the state (None: no fix, or no state yet)."""
        if self.gps_receiver:
            return self.gps_fix
        return None if self._x is None else mm.GpsFix.of_state(t_s, self._x)

    def set_interval(self, msg_id: int, interval_us: float) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL: ``interval_us`` > 0 [us], 0 default, -1 off.

        The interval is rounded to whole control ticks (at least one: a faster
        rate than ``control_hz`` is sent at ``control_hz``). Returns the MAV_RESULT.
        """
        if msg_id not in STREAMS:
            return _M.MAV_RESULT_UNSUPPORTED
        hz = self.settings.control_hz
        if interval_us == 0.0:
            rate = STREAMS[msg_id]
            rate_hz = self.settings.gcs_telemetry_hz if rate is None else rate
            every = max(1, round(hz / rate_hz)) if rate_hz > 0.0 else 0
        elif interval_us == -1.0:
            every = 0
        elif interval_us > 0.0 and math.isfinite(interval_us):
            every = max(1, round(interval_us / _US_PER_S * hz))
        else:
            return _M.MAV_RESULT_DENIED
        self._every[msg_id] = every
        return _M.MAV_RESULT_ACCEPTED

    def interval_us(self, msg_id: int) -> int | None:
        """MAV_CMD_GET_MESSAGE_INTERVAL: interval [us], -1 when off; None if never sent."""
        if msg_id not in STREAMS:
            return None
        every = self._every[msg_id]
        return round(every * _US_PER_S / self.settings.control_hz) if every else -1

    def custom_mode(self) -> int:
        """HEARTBEAT custom_mode now (OFFBOARD, or MANUAL in failsafe; see :mod:`.messages`)."""
        return mm.CUSTOM_MODE_FAILSAFE if self.watchdog.active else mm.CUSTOM_MODE_NORMAL

    # -- input ---------------------------------------------------------------

    def receive(self, t_s: float, frame: bytes, link: str) -> list[Reply]:
        """Handle one datagram received at ``t_s`` [s] on a link of kind ``link``.

        Returns the frames to send back, each with the link kind to send it on
        ("gcs", "onboard"). Never raises on bad input.
        """
        replies: list[Reply] = []
        ep = self.endpoint
        hot = HOT_DECODER.decode(ep.mav, frame, ep.parse_stats)  # ep.parse_hot, inlined
        if hot is not None:
            if hot is False:  # a bad signature, counted by the decoder
                self._note_refusals(t_s)
            else:
                msg_id, src, comp, v = hot
                if msg_id == _SACT_ID:
                    accepted = self.stats.commands_accepted
                    if link != "onboard":
                        self.stats.commands_wrong_link += 1
                    elif src != self.sysid or comp != AGENT_COMPID:
                        self.stats.commands_wrong_source += 1
                    else:
                        self._on_actuators(t_s, v[_SACT_TARGET_SYS], v[_SACT_TARGET_COMP],
                                           v[_SACT_GROUP], v[_SACT_CONTROLS:_SACT_CONTROLS + 4],
                                           v[_SACT_TIME])
                    if self.stats.commands_accepted == accepted:
                        self._note_refusals(t_s)
                elif src == self.sysid and comp == VEHICLE_COMPID:
                    self.stats.own_source += 1
                    self._note_refusals(t_s)
                else:
                    self.stats.ignored_messages += 1
            return replies
        for msg in ep.parse(frame):
            try:
                self._dispatch(t_s, msg, link, replies)
            except Exception as exc:  # a handler bug must not take the aircraft down
                self.stats.handler_errors += 1
                self.faults.record(HANDLER_ERROR, f"vehicle {self.sysid}", t_s,
                                   f"{msg.get_type()} handler raised {type(exc).__name__}: "
                                   f"{exc}", exc)
        self._note_refusals(t_s)  # frames off the hot path are few: check each
        self.stats.frames_sent += len(replies)
        return replies

    def _note_refusals(self, t_s: float) -> None:
        """Put the frames refused since the last call, by kind, into the fault log at ``t_s``.

        Called after a frame that may have been refused (never after an accepted
        command), so it costs nothing on the hot path of a run without refusals.
        """
        now = rejections({str(self.sysid): self.endpoint.counters_with(self.stats)}, {})
        for kind, n in now.items():
            grown = n - self._refused.get(kind, 0)
            if grown > 0 and kind not in ("total", "wrong_source_address"):
                self._refused[kind] = n
                self.faults.record(REFUSED + kind, f"vehicle {self.sysid}", t_s,
                                   f"frame refused: {kind}", occurrences=grown)

    def _dispatch(self, t_s: float, msg: mavlink2.MAVLink_message, link: str,
                  replies: list[Reply]) -> None:
        src, comp = msg.get_srcSystem(), msg.get_srcComponent()
        if src == self.sysid and comp == VEHICLE_COMPID:
            self.stats.own_source += 1  # an echo or a forgery of this vehicle's own frames
        elif msg._type == "SET_ACTUATOR_CONTROL_TARGET":
            if link != "onboard":
                self.stats.commands_wrong_link += 1
            elif src != self.sysid or comp != AGENT_COMPID:
                self.stats.commands_wrong_source += 1
            else:
                self._on_actuators(t_s, msg.target_system, msg.target_component,
                                   msg.group_mlx, msg.controls[:4], msg.time_usec)
        else:
            self.services.handle(t_s, msg, link, replies)

    def for_me(self, target_system: int, target_component: int) -> bool:
        """True for a message to this vehicle or broadcast; counts ``wrong_target`` otherwise."""
        if target_system in (0, self.sysid) and target_component in (0, VEHICLE_COMPID):
            return True
        self.stats.wrong_target += 1
        return False

    def count_unsupported(self, what: str) -> None:
        """Count a request the vehicle does not support (by name in :attr:`unsupported`)."""
        self.stats.unsupported += 1
        self.unsupported[what] = self.unsupported.get(what, 0) + 1

    def _on_actuators(
        self, t_s: float, target_system: int, target_component: int, group: int,
        channels: Sequence[float], time_usec: int,
    ) -> None:
        if ((target_system != self.sysid and target_system != 0)
                or (target_component != VEHICLE_COMPID and target_component != 0)):
            self.stats.wrong_target += 1  # self.for_me, inlined
            return
        if group != 0:
            self.stats.commands_wrong_group += 1
            return
        roll, pitch, yaw, throttle = channels
        tol = 1.0 + _CHANNEL_TOLERANCE
        # Written so that NaN fails every comparison and is rejected.
        if not (abs(roll) <= tol and abs(pitch) <= tol and abs(yaw) <= tol
                and -_CHANNEL_TOLERANCE <= throttle <= tol):
            self.stats.commands_bad_value += 1
            return
        verdict = self.watchdog.offer(usec_to_seconds(time_usec), t_s)
        if verdict is not Verdict.ACCEPTED:
            if verdict is Verdict.STALE:
                self.stats.commands_stale += 1
            elif verdict is Verdict.FUTURE:
                self.stats.commands_future += 1
            else:
                self.stats.commands_out_of_order += 1
            return
        self.stats.commands_accepted += 1
        e, a, r, thr = self.channels.to_surfaces(roll, pitch, yaw, throttle)
        c = self.commanded
        c[st.ELEVATOR], c[st.AILERON], c[st.RUDDER], c[st.THROTTLE] = e, a, r, thr
        self.controls_changed = True

    # -- references and parameters ----------------------------------------------

    def change_altitude(self, height_m: float, frame: float) -> int:
        """MAV_CMD_DO_CHANGE_ALTITUDE: height [m] MSL in MAV_FRAME_GLOBAL; the MAV_RESULT.

        In a formation frame it is the formation's height too (:attr:`formation`)."""
        if frame != _M.MAV_FRAME_GLOBAL:
            return _M.MAV_RESULT_UNSUPPORTED
        lo, hi = self.settings.height_range_m
        if self.formation is not None and lo <= height_m <= hi:
            self.formation.height(height_m)
            if "height" not in self.tracked:
                self.stats.reference_changes += 1
                return _M.MAV_RESULT_ACCEPTED
        if "height" not in self.tracked or not lo <= height_m <= hi:  # NaN fails
            return _M.MAV_RESULT_DENIED
        self.height_ref_m = float(height_m)
        self.params.update("XRAE_HREF", height_m)
        self.stats.reference_changes += 1
        return _M.MAV_RESULT_ACCEPTED

    def change_speed(self, speed_type: float, airspeed_mps: float) -> int:
        """MAV_CMD_DO_CHANGE_SPEED: SPEED_TYPE_AIRSPEED, airspeed [m/s] (-1: no change)."""
        if speed_type != _M.SPEED_TYPE_AIRSPEED:
            return _M.MAV_RESULT_UNSUPPORTED
        if airspeed_mps == -1.0:  # "no change" in the MAVLink spec
            return _M.MAV_RESULT_ACCEPTED
        lo, hi = self.settings.airspeed_range_mps
        if self.formation is not None and lo <= airspeed_mps <= hi:
            self.formation.airspeed(airspeed_mps)
            if "airspeed" not in self.tracked:
                self.stats.reference_changes += 1
                return _M.MAV_RESULT_ACCEPTED
        if "airspeed" not in self.tracked or not lo <= airspeed_mps <= hi:
            return _M.MAV_RESULT_DENIED
        self.airspeed_ref_mps = float(airspeed_mps)
        self.params.update("XRAE_VREF", airspeed_mps)
        self.stats.reference_changes += 1
        return _M.MAV_RESULT_ACCEPTED

    def condition_yaw(self, target_deg: float, rate_dps: float, direction: float,
                      relative: float) -> int:
        """MAV_CMD_CONDITION_YAW: the formation's heading (:mod:`.formation_service`); the
        MAV_RESULT (unsupported without a formation frame)."""
        if self.formation is None:
            return _M.MAV_RESULT_UNSUPPORTED
        result = self.formation.condition_yaw(target_deg, rate_dps, direction, relative)
        if result == _M.MAV_RESULT_ACCEPTED:
            self.stats.reference_changes += 1
        return result

    def slot_telemetry(self, t_s: float, slot: SlotReference) -> bytes:
        """DEBUG_FLOAT_ARRAY ``XRAE_SLOT``: the agent's slot in the formation frame at ``t_s``
        [s] (:func:`~.formation_service.slot_payload`), sent to the agent after ODOMETRY."""
        self.stats.frames_sent += 1
        return self.endpoint.frame(DFA, slot_payload(t_s, slot), t_s)

    def _parameters(self) -> ParameterTable:
        s = self.settings
        fs = s.failsafe
        extra = [] if self.formation is None else self.formation.parameters()
        return ParameterTable([
            Parameter("XRAE_CTRL_HZ", s.control_hz, description="control rate [Hz]"),
            Parameter("XRAE_FS_TOUT", fs.timeout_s, True, 0.05, 60.0,
                      "command-loss timeout before holding trim [s]"),
            Parameter("XRAE_FS_STALE", fs.staleness_s, True, 0.001, 10.0,
                      "oldest state stamp a command may carry [s]"),
            Parameter("XRAE_FS_FUTURE", fs.future_tolerance_s,
                      description="newest state stamp beyond the vehicle clock [s]"),
            Parameter("XRAE_ELEV_MIN", self.channels.elevator_rad[0],
                      description="elevator travel, lower limit [rad]"),
            Parameter("XRAE_ELEV_MAX", self.channels.elevator_rad[1],
                      description="elevator travel, upper limit [rad]"),
            Parameter("XRAE_HREF", self.height_ref_m,
                      description="height reference in force [m] (DO_CHANGE_ALTITUDE)"),
            Parameter("XRAE_VREF", self.airspeed_ref_mps,
                      description="airspeed reference in force [m/s] (DO_CHANGE_SPEED)"),
            Parameter("XRAE_AIL_MIN", self.channels.aileron_rad[0],
                      description="aileron travel, lower limit [rad] (positive rolls right)"),
            Parameter("XRAE_AIL_MAX", self.channels.aileron_rad[1],
                      description="aileron travel, upper limit [rad]"),
            Parameter("XRAE_RUD_MIN", self.channels.rudder_rad[0],
                      description="rudder travel, lower limit [rad] (positive: nose left)"),
            Parameter("XRAE_RUD_MAX", self.channels.rudder_rad[1],
                      description="rudder travel, upper limit [rad]"),
            *extra,
        ], self._on_param_set)

    def _on_param_set(self, name: str, value: float) -> None:
        if self.formation is not None and name in FORMATION_PARAMS:
            self.formation.on_param_set(name, value)
            if name == "XRAE_FORM_SHAPE":  # a named shape: its spacing may be set now
                self.params.get("XRAE_FORM_SPACE").writable = True
            return
        fs = self.watchdog.settings
        if name == "XRAE_FS_TOUT":
            fs = dataclasses.replace(fs, timeout_s=value)
        elif name == "XRAE_FS_STALE":
            fs = dataclasses.replace(fs, staleness_s=value)
        self.watchdog.settings = fs
        self.settings = dataclasses.replace(self.settings, failsafe=fs)

    # -- control output --------------------------------------------------------

    @property
    def unix_start_s(self) -> float:
        """Unix time of simulation time 0 [s]: the origin of SYSTEM_TIME.time_unix_usec
        (set it before the first frame: one clock for every vehicle of a run)."""
        return self._unix_start_s

    @unix_start_s.setter
    def unix_start_s(self, value: float) -> None:
        self._unix_start_s = float(value)

    def applied_controls(self) -> np.ndarray:
        """Controls (4,) the vehicle applies now: the last command, or trim in failsafe."""
        return self.trim_controls if self.watchdog.active else self.commanded

    def check_failsafe(self, t_s: float) -> list[bytes]:
        """Advance the command watchdog to ``t_s`` [s]; return STATUSTEXT frames for the GCS."""
        change = self.watchdog.update(t_s)
        if change is None:
            return []
        self.controls_changed = True
        if change:
            self.stats.failsafe_activations += 1
            text = (f"XRAE{self.sysid}: no valid command for "
                    f"{self.watchdog.settings.timeout_s:.2f} s, holding trim")
            self.faults.record(FAILSAFE_ENTRY, f"vehicle {self.sysid}", t_s, text)
            severity = _M.MAV_SEVERITY_WARNING
        else:
            text = f"XRAE{self.sysid}: commands resumed"
            severity = _M.MAV_SEVERITY_NOTICE
        return [self.status_text(t_s, severity, text)]

    def status_text(self, t_s: float, severity: int, text: str) -> bytes:
        """A STATUSTEXT frame for the ground station (at most 50 ASCII characters)."""
        self.stats.statustext_sent += 1
        self.stats.frames_sent += 1
        msg = _M.MAVLink_statustext_message(severity, text.encode("ascii")[:50], 0, 0)
        return self.endpoint.encode(msg, t_s, "gcs")
