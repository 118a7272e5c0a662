"""The vehicle endpoint: one simulated aircraft as a MAVLink 2 autopilot.

Vehicle i is system i, component 1 (MAV_COMP_ID_AUTOPILOT1). It

- sends its controller ODOMETRY and VFR_HUD at every control tick,
- sends ground stations HEARTBEAT and SYS_STATUS at 1 Hz and ATTITUDE,
  GLOBAL_POSITION_INT and VFR_HUD at ``gcs_telemetry_hz``,
- accepts SET_ACTUATOR_CONTROL_TARGET (group 0) from any link and applies it
  from its next physics step, when fresh (see :mod:`.failsafe`),
- accepts COMMAND_LONG MAV_CMD_DO_CHANGE_ALTITUDE / MAV_CMD_DO_CHANGE_SPEED,
  answers COMMAND_ACK, and forwards the new reference to its agent,
- answers PARAM_REQUEST_LIST / PARAM_REQUEST_READ with its read-only parameters,
- holds trim controls and says so in a STATUSTEXT when commands stop.

It never raises on input and never commands a surface past its limits;
every rejected frame is counted in :class:`VehicleStats`. docs/mavlink.md is
the contract.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.mavlink.codec import wire_index
from xrae_jsbsim.mavlink.counters import Counters
from xrae_jsbsim.mavlink.failsafe import CommandWatchdog, FailsafeSettings, Verdict
from xrae_jsbsim.mavlink.protocol import (
    AGENT_COMPID,
    HOT_DECODER,
    ODOMETRY,
    SACT,
    VEHICLE_COMPID,
    VFR_HUD,
    ChannelMap,
    Endpoint,
    euler_to_quaternion,
    mavlink2,
    usec_to_seconds,
)

__all__ = [
    "AIRSPEED_RANGE_MPS", "HEIGHT_RANGE_M", "Reply", "Vehicle", "VehicleSettings", "VehicleStats",
]

_M = mavlink2
_EARTH_RADIUS_M = 6_378_137.0
_DEG_E7 = 1e7  # latitude/longitude unit of GLOBAL_POSITION_INT [1e-7 deg]
_MM_PER_M = 1000.0
_CM_PER_M = 100.0
_CDEG_PER_RAD = 18000.0 / math.pi
_MS_PER_S = 1000.0
_CHANNEL_TOLERANCE = 1e-6  # float32 slack on the normalized channel ranges
_NAN21 = [math.nan] + [0.0] * 20  # "covariance unknown" (first element NaN, MAVLink spec)
# ODOMETRY payload = head (time_usec, x, y, z, q[4], vx, vy, vz, rates[3]) + constant tail.
_ODOMETRY_HEAD = struct.Struct("<Q13f")
_ODOMETRY_TAIL = struct.Struct("<21f21fBBBBb").pack(
    *_NAN21, *_NAN21, _M.MAV_FRAME_LOCAL_NED, _M.MAV_FRAME_BODY_FRD, 0,
    _M.MAV_ESTIMATOR_TYPE_NAIVE, 100,
)
assert _ODOMETRY_HEAD.size + len(_ODOMETRY_TAIL) == ODOMETRY.unpacker.size
_SACT_CLS = _M.MAVLink_set_actuator_control_target_message
_SACT_ID = SACT.msg_id
_SACT_TIME = wire_index(_SACT_CLS, "time_usec")
_SACT_CONTROLS = wire_index(_SACT_CLS, "controls")
_SACT_GROUP = wire_index(_SACT_CLS, "group_mlx")
_SACT_TARGET_SYS = wire_index(_SACT_CLS, "target_system")
_SACT_TARGET_COMP = wire_index(_SACT_CLS, "target_component")

#: (link kind, frame): a frame to send back on the kind of link a request came from.
Reply = tuple[str, bytes]


#: Heights DO_CHANGE_ALTITUDE accepts by default (MSL) [m]; scenarios are checked against it.
HEIGHT_RANGE_M: tuple[float, float] = (10.0, 3000.0)
#: Airspeeds DO_CHANGE_SPEED accepts by default [m/s]; scenarios are checked against it.
AIRSPEED_RANGE_MPS: tuple[float, float] = (18.0, 45.0)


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


@dataclass
class VehicleStats(Counters):
    """What a vehicle did with its input [counts]."""

    commands_accepted: int = 0
    commands_stale: int = 0
    commands_out_of_order: int = 0
    commands_bad_value: int = 0
    commands_wrong_group: int = 0
    wrong_target: int = 0
    command_long_accepted: int = 0
    command_long_denied: int = 0
    command_long_unsupported: int = 0
    param_requests: int = 0
    ignored_messages: int = 0
    handler_errors: int = 0
    failsafe_activations: int = 0
    statustext_sent: int = 0
    frames_sent: int = 0


class Vehicle:
    """MAVLink vehicle endpoint of aircraft ``sysid``.

    Parameters
    ----------
    sysid
        System id, 1..N.
    trim_controls
        Controls (4,) held in failsafe, ``CONTROL_NAMES`` order.
    channels
        Surface travel the normalized actuator channels map onto.
    settings
        Rates, ranges, failsafe.
    height_ref_m, airspeed_ref_mps
        Initial references [m, m/s] (reported in parameters; changed by COMMAND_LONG).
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
        self.controls_changed = True
        self._gcs_every = max(1, round(settings.control_hz / settings.gcs_telemetry_hz))
        self._hb_every = max(1, round(settings.control_hz))
        self._tick = 0
        self._cos_lat0 = math.cos(math.radians(settings.origin_lat_deg))
        self._params = self._parameters()

    # -- telemetry -----------------------------------------------------------

    def controller_telemetry(
        self, t_s: float, state: np.ndarray, airspeed_mps: float
    ) -> tuple[bytes, bytes]:
        """ODOMETRY and VFR_HUD frames of ``state`` (12,) at ``t_s`` [s] for the agent."""
        x = state.tolist()
        q = euler_to_quaternion(x[st.PHI], x[st.THETA], x[st.PSI])
        odometry = _ODOMETRY_HEAD.pack(
            round(t_s * 1e6), x[st.NORTH], x[st.EAST], -x[st.HEIGHT], *q,
            x[st.U], x[st.V], x[st.W], x[st.P], x[st.Q], x[st.R],
        ) + _ODOMETRY_TAIL
        vn, ve, vd = _body_to_ned(x)
        hud = VFR_HUD.unpacker.pack(
            airspeed_mps, math.hypot(vn, ve), x[st.HEIGHT], -vd,
            int(math.degrees(x[st.PSI]) % 360.0),
            max(0, min(100, round(100.0 * float(self.applied_controls()[st.THROTTLE])))),
        )
        ep = self.endpoint
        self.stats.frames_sent += 2
        return ep.frame_pair(ODOMETRY, odometry, VFR_HUD, hud, t_s)

    def gcs_telemetry(
        self, t_s: float, state: np.ndarray, hud_frame: bytes
    ) -> list[bytes]:
        """Ground-station frames due at this control tick (call once per tick)."""
        tick = self._tick
        self._tick += 1
        out: list[bytes] = []
        ep = self.endpoint
        if tick % self._hb_every == 0:
            out.append(ep.encode(self._heartbeat(), t_s))
            out.append(ep.encode(self._sys_status(), t_s))
        if tick % self._gcs_every == 0:
            x = state.tolist()
            boot_ms = int(t_s * _MS_PER_S) & 0xFFFFFFFF
            out.append(ep.encode(_M.MAVLink_attitude_message(
                boot_ms, x[st.PHI], x[st.THETA], x[st.PSI], x[st.P], x[st.Q], x[st.R]), t_s))
            out.append(ep.encode(self._global_position(boot_ms, x), t_s))
            out.append(hud_frame)
        self.stats.frames_sent += len(out)
        return out

    def _heartbeat(self) -> mavlink2.MAVLink_heartbeat_message:
        status = _M.MAV_STATE_CRITICAL if self.watchdog.active else _M.MAV_STATE_ACTIVE
        return _M.MAVLink_heartbeat_message(
            _M.MAV_TYPE_FIXED_WING, _M.MAV_AUTOPILOT_GENERIC,
            _M.MAV_MODE_FLAG_SAFETY_ARMED | _M.MAV_MODE_FLAG_AUTO_ENABLED, 0, status, 3,
        )

    def _sys_status(self) -> mavlink2.MAVLink_sys_status_message:
        ps = self.endpoint.parse_stats
        errors = (ps.bad_prefix + ps.bad_crc + ps.bad_length + ps.bad_signature
                  + ps.truncated + ps.other_errors)
        return _M.MAVLink_sys_status_message(
            0, 0, 0, 0, 0xFFFF, -1, -1, 0, min(errors, 0xFFFF),
            min(self.stats.commands_stale, 0xFFFF),
            min(self.stats.commands_bad_value, 0xFFFF),
            min(self.stats.wrong_target, 0xFFFF),
            min(self.watchdog.activations, 0xFFFF),
        )

    def _global_position(self, boot_ms: int, x: list[float]) -> mavlink2.MAVLink_message:
        s = self.settings
        lat = s.origin_lat_deg + math.degrees(x[st.NORTH] / _EARTH_RADIUS_M)
        lon = s.origin_lon_deg + math.degrees(x[st.EAST] / (_EARTH_RADIUS_M * self._cos_lat0))
        vn, ve, vd = _body_to_ned(x)
        return _M.MAVLink_global_position_int_message(
            boot_ms,
            _clamp_i32(lat * _DEG_E7),
            _clamp_i32(lon * _DEG_E7),
            _clamp_i32(x[st.HEIGHT] * _MM_PER_M),
            _clamp_i32((x[st.HEIGHT] - s.home_height_m) * _MM_PER_M),
            _clamp_i16(vn * _CM_PER_M),
            _clamp_i16(ve * _CM_PER_M),
            _clamp_i16(vd * _CM_PER_M),
            int(x[st.PSI] * _CDEG_PER_RAD) % 36000,
        )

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
            if hot is not False:
                msg_id, _, _, v = hot
                if msg_id == _SACT_ID:
                    self._on_actuators(t_s, v[_SACT_TARGET_SYS], v[_SACT_TARGET_COMP],
                                       v[_SACT_GROUP], v[_SACT_CONTROLS:_SACT_CONTROLS + 4],
                                       v[_SACT_TIME])
                else:
                    self.stats.ignored_messages += 1
            return replies
        for msg in self.endpoint.parse(frame):
            mtype = msg._type
            try:
                if mtype == "SET_ACTUATOR_CONTROL_TARGET":
                    self._on_actuators(t_s, msg.target_system, msg.target_component,
                                       msg.group_mlx, msg.controls[:4], msg.time_usec)
                elif mtype == "COMMAND_LONG":
                    self._on_command(t_s, msg, link, replies)
                elif mtype in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
                    self._on_param(t_s, msg, link, replies)
                else:
                    self.stats.ignored_messages += 1
            except Exception:  # a handler bug must not take the aircraft down
                self.stats.handler_errors += 1
        self.stats.frames_sent += len(replies)
        return replies

    def _for_me(self, target_system: int, target_component: int) -> bool:
        if target_system in (0, self.sysid) and target_component in (0, VEHICLE_COMPID):
            return True
        self.stats.wrong_target += 1
        return False

    def _on_actuators(
        self, t_s: float, target_system: int, target_component: int, group: int,
        channels: Sequence[float], time_usec: int,
    ) -> None:
        if ((target_system != self.sysid and target_system != 0)
                or (target_component != VEHICLE_COMPID and target_component != 0)):
            self.stats.wrong_target += 1  # self._for_me, inlined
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
        if verdict is Verdict.STALE:
            self.stats.commands_stale += 1
            return
        if verdict is Verdict.OUT_OF_ORDER:
            self.stats.commands_out_of_order += 1
            return
        self.stats.commands_accepted += 1
        e, a, r, thr = self.channels.to_surfaces(roll, pitch, yaw, throttle)
        c = self.commanded
        c[st.ELEVATOR], c[st.AILERON], c[st.RUDDER], c[st.THROTTLE] = e, a, r, thr
        self.controls_changed = True

    def _on_command(
        self, t_s: float, msg: mavlink2.MAVLink_message, link: str, replies: list[Reply]
    ) -> None:
        if not self._for_me(msg.target_system, msg.target_component):
            return
        result = self._execute(msg)
        if result == _M.MAV_RESULT_ACCEPTED:
            self.stats.command_long_accepted += 1
            forward = _M.MAVLink_command_long_message(
                self.sysid, AGENT_COMPID, msg.command, 0, msg.param1, msg.param2,
                msg.param3, msg.param4, msg.param5, msg.param6, msg.param7,
            )
            replies.append(("onboard", self.endpoint.encode(forward, t_s)))
        elif result == _M.MAV_RESULT_UNSUPPORTED:
            self.stats.command_long_unsupported += 1
        else:
            self.stats.command_long_denied += 1
        ack = _M.MAVLink_command_ack_message(
            msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        )
        replies.append((link, self.endpoint.encode(ack, t_s)))

    def _execute(self, msg: mavlink2.MAVLink_message) -> int:
        """Apply a COMMAND_LONG; return its MAV_RESULT."""
        if msg.command == _M.MAV_CMD_DO_CHANGE_ALTITUDE:
            if msg.param2 != _M.MAV_FRAME_GLOBAL:
                return _M.MAV_RESULT_UNSUPPORTED
            lo, hi = self.settings.height_range_m
            if "height" not in self.tracked or not lo <= msg.param1 <= hi:  # NaN fails
                return _M.MAV_RESULT_DENIED
            self.height_ref_m = float(msg.param1)
            return _M.MAV_RESULT_ACCEPTED
        if msg.command == _M.MAV_CMD_DO_CHANGE_SPEED:
            if msg.param1 != _M.SPEED_TYPE_AIRSPEED:
                return _M.MAV_RESULT_UNSUPPORTED
            if msg.param2 == -1.0:  # "no change" in the MAVLink spec
                return _M.MAV_RESULT_ACCEPTED
            lo, hi = self.settings.airspeed_range_mps
            if "airspeed" not in self.tracked or not lo <= msg.param2 <= hi:
                return _M.MAV_RESULT_DENIED
            self.airspeed_ref_mps = float(msg.param2)
            return _M.MAV_RESULT_ACCEPTED
        return _M.MAV_RESULT_UNSUPPORTED

    def _parameters(self) -> list[tuple[str, float]]:
        s = self.settings
        return [
            ("XRAE_CTRL_HZ", s.control_hz),
            ("XRAE_FS_TOUT", s.failsafe.timeout_s),
            ("XRAE_FS_STALE", s.failsafe.staleness_s),
            ("XRAE_ELEV_MIN", self.channels.elevator_rad[0]),
            ("XRAE_ELEV_MAX", self.channels.elevator_rad[1]),
        ]

    def _on_param(
        self, t_s: float, msg: mavlink2.MAVLink_message, link: str, replies: list[Reply]
    ) -> None:
        if not self._for_me(msg.target_system, msg.target_component):
            return
        self.stats.param_requests += 1
        params = self._params
        if msg._type == "PARAM_REQUEST_LIST":
            wanted = list(range(len(params)))
        else:  # READ by index or name; SET is refused by echoing the current value
            name = msg.param_id  # pymavlink decodes char[16] as str
            index = getattr(msg, "param_index", -1)  # PARAM_SET has none
            wanted = [k for k, (pid, _) in enumerate(params) if pid == name or k == index]
        for k in wanted:
            pid, value = params[k]
            pv = _M.MAVLink_param_value_message(
                pid.encode("ascii"), value, _M.MAV_PARAM_TYPE_REAL32, len(params), k
            )
            replies.append((link, self.endpoint.encode(pv, t_s)))

    # -- control output --------------------------------------------------------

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
                    f"{self.settings.failsafe.timeout_s:.2f} s, holding trim")
            severity = _M.MAV_SEVERITY_WARNING
        else:
            text = f"XRAE{self.sysid}: commands resumed"
            severity = _M.MAV_SEVERITY_NOTICE
        self.stats.statustext_sent += 1
        self.stats.frames_sent += 1
        msg = _M.MAVLink_statustext_message(severity, text.encode("ascii")[:50], 0, 0)
        return [self.endpoint.encode(msg, t_s)]


def _body_to_ned(x: list[float]) -> tuple[float, float, float]:
    """NED velocity [m/s] from the body velocity and 3-2-1 Euler angles of a state row."""
    cphi, sphi = math.cos(x[st.PHI]), math.sin(x[st.PHI])
    cth, sth = math.cos(x[st.THETA]), math.sin(x[st.THETA])
    cpsi, spsi = math.cos(x[st.PSI]), math.sin(x[st.PSI])
    u, v, w = x[st.U], x[st.V], x[st.W]
    vn = (cth * cpsi * u + (sphi * sth * cpsi - cphi * spsi) * v
          + (cphi * sth * cpsi + sphi * spsi) * w)
    ve = (cth * spsi * u + (sphi * sth * spsi + cphi * cpsi) * v
          + (cphi * sth * spsi - sphi * cpsi) * w)
    vd = -sth * u + sphi * cth * v + cphi * cth * w
    return vn, ve, vd


def _clamp_i32(value: float) -> int:
    if not math.isfinite(value):
        return 0
    return max(-(2**31), min(2**31 - 1, int(value)))


def _clamp_i16(value: float) -> int:
    if not math.isfinite(value):
        return 0
    return max(-32768, min(32767, int(value)))
