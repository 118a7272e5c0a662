"""The MAVLink 2 boundary: ids, unit conversions, channel mapping and a counting endpoint.

Every frame of the testbed is a real MAVLink 2 frame of the common dialect,
encoded and parsed by pymavlink. This module is the one place where SI units
become MAVLink units (``MM = 1e-3`` m, ``CDEG`` = 0.01 deg, ``US`` = 1e-6 s,
1e-7 deg for latitude) and where normalized actuator channels become surface
angles. docs/mavlink.md is the contract these constants implement.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from pymavlink.dialects.v20 import common as mavlink2

from controllers.law import ControlLimits as LawLimits
from xrae_jsbsim.frames import euler_to_quaternion, quaternion_to_euler
from xrae_jsbsim.mavlink.codec import FrameDecoder, FrameEncoder, HotFrame
from xrae_jsbsim.mavlink.counters import Counters
from xrae_jsbsim.mavlink.signing import SigningMAVLink, SigningStats
from xrae_jsbsim.vehicle_limits import GCS_SYSID

__all__ = [
    "AGENT_COMPID",
    "DFA",
    "GCS_COMPID",
    "GCS_SYSID",
    "HOT_DECODER",
    "ODOMETRY",
    "SACT",
    "SHARED_VECTOR_NAME",
    "SLOT_SIZE",
    "SLOT_VECTOR_NAME",
    "VEHICLE_COMPID",
    "VFR_HUD",
    "WIND_COV",
    "ChannelMap",
    "Endpoint",
    "ParseStats",
    "Reply",
    "euler_to_quaternion",
    "mavlink2",
    "quaternion_to_euler",
    "seconds_to_usec",
    "usec_to_seconds",
]

#: Component id of a vehicle (the simulated autopilot).
VEHICLE_COMPID: int = mavlink2.MAV_COMP_ID_AUTOPILOT1
#: Component id of an agent controller (the companion computer of vehicle i).
AGENT_COMPID: int = mavlink2.MAV_COMP_ID_ONBOARD_COMPUTER
#: System and component id the in-process ground station uses (MAVProxy's default too);
#: the system id lives in :mod:`xrae_jsbsim.vehicle_limits`, where scenarios read it.
GCS_COMPID: int = mavlink2.MAV_COMP_ID_MISSIONPLANNER
#: ``name`` field of the DEBUG_FLOAT_ARRAY that carries an agent's shared vector.
SHARED_VECTOR_NAME: str = "XRAE_X"
#: DEBUG_FLOAT_ARRAY name of the slot a vehicle sends its agent in a formation frame.
SLOT_VECTOR_NAME: str = "XRAE_SLOT"
#: Entries of the slot frame (its array_id): the fields of controllers.interface.SlotReference.
SLOT_SIZE: int = 12

_US_PER_S = 1_000_000

# The five messages of the control loop, encoded from and decoded to wire-order
# tuples (:mod:`.codec`); every other message goes through pymavlink objects.
#: ODOMETRY encoder; wire order time_usec, x, y, z, q[4], vx, vy, vz, rates[3], covariances...
ODOMETRY = FrameEncoder(mavlink2.MAVLink_odometry_message)
#: VFR_HUD encoder; wire order airspeed, groundspeed, alt, climb, heading, throttle.
VFR_HUD = FrameEncoder(mavlink2.MAVLink_vfr_hud_message)
#: SET_ACTUATOR_CONTROL_TARGET encoder; wire order time_usec, controls[8], group, targets.
SACT = FrameEncoder(mavlink2.MAVLink_set_actuator_control_target_message)
#: DEBUG_FLOAT_ARRAY encoder; wire order time_usec, array_id, name[10], data[58].
DFA = FrameEncoder(mavlink2.MAVLink_debug_float_array_message)
#: WIND_COV encoder (the vehicle's wind estimate for its agent, in wind); wire order
#: time_usec, wind_x, wind_y, wind_z, var_horiz, var_vert, wind_alt, accuracies.
WIND_COV = FrameEncoder(mavlink2.MAVLink_wind_cov_message)
#: Decoder of those five to value tuples.
#: ODOMETRY is decoded up to yawspeed (what an agent uses), the covariances are not.
HOT_DECODER = FrameDecoder(tuple(e.cls for e in (ODOMETRY, VFR_HUD, SACT, DFA, WIND_COV)),
                           heads={ODOMETRY.msg_id: "pose_covariance"})
_MARKER_V2 = mavlink2.PROTOCOL_MARKER_V2
_SIG_LEN = mavlink2.MAVLINK_SIGNATURE_BLOCK_LEN


def seconds_to_usec(t_s: float) -> int:
    """Simulation time [s] to a MAVLink ``time_usec`` [us], rounded to the microsecond."""
    return round(t_s * _US_PER_S)


def usec_to_seconds(t_us: int) -> float:
    """MAVLink ``time_usec`` [us] to simulation time [s]."""
    return t_us / _US_PER_S


@dataclass(frozen=True)
class ChannelMap:
    """Surface travel that the normalized actuator channels map onto.

    Channel convention (SET_ACTUATOR_CONTROL_TARGET group 0, PX4 style):
    roll, pitch, yaw in -1..1 and throttle in 0..1. Positive pitch is nose up,
    which is *negative* elevator (trailing edge up); positive yaw is nose right,
    which is *negative* rudder; positive roll is right aileron. Each sign of a
    channel maps linearly onto its side of the travel, so -1, 0 and +1 land
    exactly on the lower limit, zero and the upper limit.

    Attributes
    ----------
    elevator_rad, aileron_rad, rudder_rad
        (min, max) travel [rad]; min < 0 < max.
    """

    elevator_rad: tuple[float, float] = (-0.349, 0.349)
    aileron_rad: tuple[float, float] = (-0.349, 0.349)
    rudder_rad: tuple[float, float] = (-0.349, 0.349)

    def __post_init__(self) -> None:
        for name in ("elevator_rad", "aileron_rad", "rudder_rad"):
            lo, hi = getattr(self, name)
            if not lo < 0.0 < hi:
                raise ValueError(f"{name} limits must satisfy min < 0 < max, got {(lo, hi)}")

    def to_surfaces(
        self, roll: float, pitch: float, yaw: float, throttle: float
    ) -> tuple[float, float, float, float]:
        """Normalized channels to (elevator [rad], aileron [rad], rudder [rad], throttle).

        Channels are clipped to their range first; NaN must be rejected by the caller.
        """
        pitch = min(1.0, max(-1.0, pitch))
        roll = min(1.0, max(-1.0, roll))
        yaw = min(1.0, max(-1.0, yaw))
        lo, hi = self.elevator_rad
        elevator = -pitch * (-lo if pitch > 0.0 else hi)
        lo, hi = self.aileron_rad
        aileron = roll * (hi if roll > 0.0 else -lo)
        lo, hi = self.rudder_rad
        rudder = -yaw * (-lo if yaw > 0.0 else hi)
        return elevator, aileron, rudder, min(1.0, max(0.0, throttle))

    @classmethod
    def from_limits(cls, limits: LawLimits) -> ChannelMap:
        """The channel map of a control law's actuator limits."""
        return cls(
            elevator_rad=(limits.elevator_min_rad, limits.elevator_max_rad),
            aileron_rad=(limits.aileron_min_rad, limits.aileron_max_rad),
            rudder_rad=(limits.rudder_min_rad, limits.rudder_max_rad),
        )

    def to_channels(
        self, elevator_rad: float, aileron_rad: float, rudder_rad: float, throttle: float
    ) -> tuple[float, float, float, float]:
        """Surfaces to normalized (roll, pitch, yaw, throttle), clipped to the channel ranges."""
        e_lo, e_hi = self.elevator_rad
        pitch = -elevator_rad / e_hi if elevator_rad > 0.0 else elevator_rad / e_lo
        a_lo, a_hi = self.aileron_rad
        roll = aileron_rad / a_hi if aileron_rad > 0.0 else -aileron_rad / a_lo
        r_lo, r_hi = self.rudder_rad
        yaw = -rudder_rad / r_hi if rudder_rad > 0.0 else rudder_rad / r_lo
        return (
            -1.0 if roll < -1.0 else (1.0 if roll > 1.0 else roll),
            -1.0 if pitch < -1.0 else (1.0 if pitch > 1.0 else pitch),
            -1.0 if yaw < -1.0 else (1.0 if yaw > 1.0 else yaw),
            0.0 if throttle < 0.0 else (1.0 if throttle > 1.0 else throttle),
        )


@dataclass
class ParseStats(Counters):
    """What an endpoint's parser saw, frame by frame [counts]."""

    frames_ok: int = 0
    bad_prefix: int = 0
    bad_crc: int = 0
    bad_length: int = 0
    bad_flags: int = 0
    bad_signature: int = 0
    unknown_msgid: int = 0
    truncated: int = 0
    other_errors: int = 0
    bytes_in: int = 0


#: (link kind, frame): a frame to send back on the kind of link a request came from.
Reply = tuple[str, bytes]


@dataclass
class Endpoint:
    """One MAVLink 2 endpoint (system id, component id) with its pymavlink state.

    Frames arrive as datagrams (whole packets, the unit the network and UDP
    carry). Bytes left over at the end of a datagram (a truncated frame) are
    discarded and counted, so a broken frame never swallows the next packet.

    Sequence numbers are kept per link (channel), as autopilots keep one per
    channel: a receiver on one link sees 0, 1, 2, ... without gaps left by the
    frames sent on other links. ``mav.seq`` is the sequence of ``primary_link``
    (the hot path's); the others live in :attr:`link_seq` and are swapped in
    for the frames of their link.
    """

    sysid: int
    compid: int
    signing_key: bytes | None = None
    primary_link: str = "onboard"
    parse_stats: ParseStats = field(default_factory=ParseStats)
    mav: SigningMAVLink = field(init=False)
    #: Next sequence number of every link but the primary one.
    link_seq: dict[str, int] = field(default_factory=dict, init=False)

    def __post_init__(self) -> None:
        self.mav = SigningMAVLink(None, self.sysid, self.compid)
        self.mav.robust_parsing = True
        if self.signing_key is not None:
            self.mav.enable_signing(self.signing_key)

    @property
    def signing_stats(self) -> SigningStats:
        """Signature counters (all zero without a key)."""
        return self.mav.stats

    def counters_with(self, stats: Counters) -> dict[str, int]:
        """``stats`` (its owner's counters) with this endpoint's parse and signing counters,
        prefixed ``parse_`` and ``signing_``: the names :data:`~.counters.REJECTION_KINDS`
        sums."""
        return {**stats.as_dict(),
                **{"parse_" + k: v for k, v in self.parse_stats.as_dict().items()},
                **{"signing_" + k: v for k, v in self.signing_stats.as_dict().items()}}

    def frame(
        self, encoder: FrameEncoder, payload: bytes, t_s: float, link: str | None = None
    ) -> bytes:
        """Frame of a payload packed in wire order (hot messages), at ``t_s`` [s], on ``link``."""
        mav = self.mav
        if link is not None and link != self.primary_link:
            own = mav.seq
            mav.seq = self.link_seq.get(link, 0)
            buf = self.frame(encoder, payload, t_s)
            self.link_seq[link], mav.seq = mav.seq, own
            return buf
        if mav.signing.sign_outgoing:
            mav.advance_signing_clock(t_s)
            return encoder.frame(mav, payload)
        return encoder.frame_unsigned(mav, payload)

    def frame_pair(
        self, first: FrameEncoder, first_payload: bytes, second: FrameEncoder,
        second_payload: bytes, t_s: float, second_link: str | None = None,
    ) -> tuple[bytes, bytes]:
        """Two frames, as two calls of :meth:`frame`; the first on the primary link."""
        mav = self.mav
        signed = mav.signing.sign_outgoing
        if signed:
            mav.advance_signing_clock(t_s)
        a = first.frame(mav, first_payload) if signed else first.frame_unsigned(mav, first_payload)
        if second_link is None or second_link == self.primary_link:
            return a, (second.frame(mav, second_payload) if signed
                       else second.frame_unsigned(mav, second_payload))
        own = mav.seq
        mav.seq = self.link_seq.get(second_link, 0)
        b = second.frame(mav, second_payload) if signed else second.frame_unsigned(
            mav, second_payload)
        self.link_seq[second_link], mav.seq = mav.seq, own
        return a, b

    def parse_hot(self, data: bytes) -> HotFrame | Literal[False] | None:
        """Decode a hot message to (id, src system, src component, values) without objects.

        Returns False for a frame rejected for its signature (counted), None when
        the datagram must go through :meth:`parse` instead.
        """
        return HOT_DECODER.decode(self.mav, data, self.parse_stats)

    def encode(self, msg: mavlink2.MAVLink_message, t_s: float, link: str | None = None) -> bytes:
        """Pack ``msg`` as the next frame of this endpoint on ``link`` (default: primary)."""
        mav = self.mav
        if mav.signing.sign_outgoing:
            mav.advance_signing_clock(t_s)
        if link is not None and link != self.primary_link:
            own = mav.seq
            mav.seq = self.link_seq.get(link, 0)
            buf = msg.pack(mav)
            self.link_seq[link], mav.seq = (mav.seq + 1) & 0xFF, own
            return buf
        buf = msg.pack(mav)
        mav.seq = (mav.seq + 1) & 0xFF
        return buf

    def parse(self, data: bytes) -> list[mavlink2.MAVLink_message]:
        """Return the valid messages in one datagram; count everything else."""
        stats = self.parse_stats
        stats.bytes_in += len(data)
        mav = self.mav
        out: list[mavlink2.MAVLink_message] = []
        n = len(data)
        # Fast path: a datagram that is exactly one MAVLink 2 frame (the normal case)
        # goes straight to the decoder; the stream parser would find the same frame.
        if (n >= 12 and data[0] == _MARKER_V2 and mav.buf_len() == 0
                and n == 12 + data[1] + (_SIG_LEN if data[2] & 1 else 0)):
            if data[2] & ~1:
                stats.bad_flags += 1
                return out
            try:
                m = mav.decode(bytearray(data))
            except mavlink2.MAVError as err:
                m = mavlink2.MAVLink_bad_data(data, err.message)
            except Exception:
                stats.other_errors += 1
                return out
            self._sort(m, out)
            return out
        try:
            m = mav.parse_char(data)
            while m is not None:
                self._sort(m, out)
                m = mav.parse_char(b"")
        except Exception:  # pymavlink must never take the vehicle down
            stats.other_errors += 1
            self._reset_parser()
            return out
        if mav.buf_len() > 0:
            stats.truncated += 1
            self._reset_parser()
        return out

    def _reset_parser(self) -> None:
        mav = self.mav
        mav.buf = bytearray()
        mav.buf_index = 0
        mav.expected_length = mavlink2.HEADER_LEN_V1 + 2
        mav.have_prefix_error = False

    def _sort(self, m: mavlink2.MAVLink_message, out: list[mavlink2.MAVLink_message]) -> None:
        stats = self.parse_stats
        mtype = m._type
        if mtype == "BAD_DATA":
            reason = m.reason
            if reason.startswith("Bad prefix"):
                stats.bad_prefix += 1
            elif "CRC" in reason:
                stats.bad_crc += 1
            elif "signature" in reason:
                stats.bad_signature += 1
            elif "length" in reason:
                stats.bad_length += 1
            elif "incompat" in reason:
                stats.bad_flags += 1
            else:
                stats.other_errors += 1
        elif mtype == "UNKNOWN" or mtype.startswith("UNKNOWN"):
            stats.unknown_msgid += 1
        else:
            stats.frames_ok += 1
            out.append(m)
