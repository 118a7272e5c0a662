"""The ground-station messages of a vehicle, built from its state and status.

Pure functions: SI state in, pymavlink message out, unit conversions at this
boundary (docs/mavlink.md gives every field). The vehicle sends them as
periodic telemetry and on MAV_CMD_REQUEST_MESSAGE.

Modes: the vehicle names its mode the way MAVSDK decodes a generic
autopilot's ``custom_mode`` (PX4's layout: main mode in bits 16-23). Flown by
its agent (a companion computer) it is in OFFBOARD; holding trim in failsafe
it is in MANUAL (fixed surface positions, no stabilisation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from xrae_jsbsim import states as st
from xrae_jsbsim.mavlink.protocol import mavlink2

__all__ = [
    "CAPABILITIES",
    "CUSTOM_MODE_FAILSAFE",
    "CUSTOM_MODE_NORMAL",
    "SENSORS",
    "Geodesy",
    "attitude",
    "autopilot_version",
    "body_to_ned",
    "extended_sys_state",
    "global_position_int",
    "heartbeat",
    "home_position",
    "sys_status",
    "system_time",
    "vfr_hud",
]

_M = mavlink2
_EARTH_RADIUS_M = 6_378_137.0
_DEG_E7 = 1e7  # latitude/longitude unit [1e-7 deg]
_MM_PER_M = 1000.0
_CM_PER_M = 100.0
_CDEG_PER_RAD = 18000.0 / math.pi
_MS_PER_S = 1000.0
_US_PER_S = 1_000_000

_PX4_MAIN_MODE_MANUAL = 1
_PX4_MAIN_MODE_OFFBOARD = 6
#: custom_mode while the agent flies the aircraft (PX4 layout: OFFBOARD).
CUSTOM_MODE_NORMAL: int = _PX4_MAIN_MODE_OFFBOARD << 16
#: custom_mode while the vehicle holds trim for lack of commands (PX4 layout: MANUAL).
CUSTOM_MODE_FAILSAFE: int = _PX4_MAIN_MODE_MANUAL << 16
_BASE_MODE = (_M.MAV_MODE_FLAG_SAFETY_ARMED | _M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
              | _M.MAV_MODE_FLAG_GUIDED_ENABLED | _M.MAV_MODE_FLAG_STABILIZE_ENABLED)
_BASE_MODE_FAILSAFE = _M.MAV_MODE_FLAG_SAFETY_ARMED | _M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED

#: What AUTOPILOT_VERSION claims, each bit true of this vehicle: MAVLink 2, float
#: parameters, COMMAND_INT. Not claimed: missions, fences and rally points (answered,
#: always empty), FTP, attitude or position targets, terrain, flight termination.
CAPABILITIES: int = (_M.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | _M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                     | _M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT)
#: Simulated sensors (ideal: read from the plant state) and the vehicle's control outputs.
SENSORS: int = (_M.MAV_SYS_STATUS_SENSOR_3D_GYRO | _M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                | _M.MAV_SYS_STATUS_SENSOR_3D_MAG | _M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
                | _M.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE | _M.MAV_SYS_STATUS_SENSOR_GPS
                | _M.MAV_SYS_STATUS_AHRS | _M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
                | _M.MAV_SYS_STATUS_PREARM_CHECK)
#: The agent's control loops: healthy only while it commands (not in failsafe).
_CONTROL = (_M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
            | _M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
            | _M.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL)


@dataclass(frozen=True)
class Geodesy:
    """Flat Earth around the NED origin.

    Attributes
    ----------
    origin_lat_deg, origin_lon_deg
        Geodetic position of the NED origin [deg].
    home_height_m
        Height of home (GLOBAL_POSITION_INT.relative_alt is measured from it) [m].
    """

    origin_lat_deg: float
    origin_lon_deg: float
    home_height_m: float

    def lat_lon_e7(self, north_m: float, east_m: float) -> tuple[int, int]:
        """Latitude and longitude [1e-7 deg] of a NED position."""
        lat = self.origin_lat_deg + math.degrees(north_m / _EARTH_RADIUS_M)
        cos_lat0 = math.cos(math.radians(self.origin_lat_deg))
        lon = self.origin_lon_deg + math.degrees(east_m / (_EARTH_RADIUS_M * cos_lat0))
        return _clamp_i32(lat * _DEG_E7), _clamp_i32(lon * _DEG_E7)


def heartbeat(failsafe: bool) -> mavlink2.MAVLink_heartbeat_message:
    """HEARTBEAT: fixed wing, generic autopilot, armed, OFFBOARD (MANUAL in failsafe)."""
    return _M.MAVLink_heartbeat_message(
        _M.MAV_TYPE_FIXED_WING, _M.MAV_AUTOPILOT_GENERIC,
        _BASE_MODE_FAILSAFE if failsafe else _BASE_MODE,
        CUSTOM_MODE_FAILSAFE if failsafe else CUSTOM_MODE_NORMAL,
        _M.MAV_STATE_CRITICAL if failsafe else _M.MAV_STATE_ACTIVE, 3,
    )


def sys_status(
    failsafe: bool, comm_errors: int, errors: tuple[int, int, int, int]
) -> mavlink2.MAVLink_sys_status_message:
    """SYS_STATUS: sensor bits, ``errors_comm`` and ``errors_count1..4`` [counts]."""
    present = SENSORS | _CONTROL
    # GEOFENCE healthy: no fence, so no breach (ArduPilot's convention; MAVProxy
    # otherwise reports "fence breach"); neither present nor enabled.
    healthy = (SENSORS if failsafe else present) | _M.MAV_SYS_STATUS_GEOFENCE
    c = [min(e, 0xFFFF) for e in errors]
    return _M.MAVLink_sys_status_message(
        present, present, healthy, 0, 0xFFFF, -1, -1, 0, min(comm_errors, 0xFFFF), *c,
    )


def extended_sys_state() -> mavlink2.MAVLink_extended_sys_state_message:
    """EXTENDED_SYS_STATE: not a VTOL, in the air (the simulated aircraft always flies)."""
    return _M.MAVLink_extended_sys_state_message(_M.MAV_VTOL_STATE_UNDEFINED,
                                                 _M.MAV_LANDED_STATE_IN_AIR)


def system_time(t_s: float, unix_start_s: float) -> mavlink2.MAVLink_system_time_message:
    """SYSTEM_TIME: the vehicle's clock (Unix time at its start + simulation time) [us, ms]."""
    return _M.MAVLink_system_time_message(
        round((unix_start_s + t_s) * _US_PER_S), int(t_s * _MS_PER_S) & 0xFFFFFFFF)


def attitude(t_s: float, x: list[float]) -> mavlink2.MAVLink_attitude_message:
    """ATTITUDE of a state row: Euler angles [rad] and body rates [rad/s]."""
    return _M.MAVLink_attitude_message(
        int(t_s * _MS_PER_S) & 0xFFFFFFFF, x[st.PHI], x[st.THETA], x[st.PSI],
        x[st.P], x[st.Q], x[st.R])


def global_position_int(
    t_s: float, x: list[float], geo: Geodesy
) -> mavlink2.MAVLink_global_position_int_message:
    """GLOBAL_POSITION_INT of a state row (flat Earth; mm, cm/s, cdeg)."""
    lat, lon = geo.lat_lon_e7(x[st.NORTH], x[st.EAST])
    vn, ve, vd = body_to_ned(x)
    return _M.MAVLink_global_position_int_message(
        int(t_s * _MS_PER_S) & 0xFFFFFFFF, lat, lon,
        _clamp_i32(x[st.HEIGHT] * _MM_PER_M),
        _clamp_i32((x[st.HEIGHT] - geo.home_height_m) * _MM_PER_M),
        _clamp_i16(vn * _CM_PER_M), _clamp_i16(ve * _CM_PER_M), _clamp_i16(vd * _CM_PER_M),
        int(x[st.PSI] * _CDEG_PER_RAD) % 36000,
    )


def vfr_hud(
    x: list[float], airspeed_mps: float, throttle: float
) -> mavlink2.MAVLink_vfr_hud_message:
    """VFR_HUD: airspeed and ground speed [m/s], height [m], climb [m/s], heading, throttle [%]."""
    vn, ve, vd = body_to_ned(x)
    return _M.MAVLink_vfr_hud_message(
        airspeed_mps, math.hypot(vn, ve), int(math.degrees(x[st.PSI]) % 360.0),
        max(0, min(100, round(100.0 * throttle))), x[st.HEIGHT], -vd)


def home_position(t_s: float, geo: Geodesy) -> mavlink2.MAVLink_home_position_message:
    """HOME_POSITION: the NED origin at ``home_height_m`` (local z = -home height)."""
    lat, lon = geo.lat_lon_e7(0.0, 0.0)
    return _M.MAVLink_home_position_message(
        lat, lon, _clamp_i32(geo.home_height_m * _MM_PER_M), 0.0, 0.0, -geo.home_height_m,
        [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, round(t_s * _US_PER_S))


def autopilot_version(sysid: int, version: tuple[int, int, int]) -> mavlink2.MAVLink_message:
    """AUTOPILOT_VERSION: :data:`CAPABILITIES`, the package version, uid = system id."""
    major, minor, patch = version
    sw = (major << 24) | (minor << 16) | (patch << 8) | _M.FIRMWARE_VERSION_TYPE_DEV
    return _M.MAVLink_autopilot_version_message(
        CAPABILITIES, sw, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, sysid, [0] * 18)


def body_to_ned(x: list[float]) -> tuple[float, float, float]:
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

