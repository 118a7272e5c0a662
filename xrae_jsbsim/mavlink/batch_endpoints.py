"""The hot frames of many vehicles and agents framed together, byte for byte as one by one.

At every control tick each vehicle sends its agent ODOMETRY and VFR_HUD
(:meth:`~.vehicle.Vehicle.controller_telemetry`) and each agent that ran sends
SET_ACTUATOR_CONTROL_TARGET to its vehicle and DEBUG_FLOAT_ARRAY to its
neighbours (:meth:`~.agent.AgentController.step`). Here the payloads of all
of them are filled as columns of one structured array and framed by
:class:`~.batch_codec.BatchEncoder`: the same values, sequence numbers
(each endpoint's own, per link), signing timestamps and counters as the
per-endpoint methods, so the frames are the same bytes
(tests/test_mavlink_batch_endpoints.py); they still leave one per link through
the network, so every per-link fault, counter, signature and failsafe keeps
its meaning.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.mavlink.agent import AgentController, Decision
from xrae_jsbsim.mavlink.batch_codec import BatchEncoder
from xrae_jsbsim.mavlink.protocol import (
    DFA,
    ODOMETRY,
    SACT,
    SHARED_VECTOR_NAME,
    VEHICLE_COMPID,
    VFR_HUD,
    Endpoint,
    mavlink2,
)
from xrae_jsbsim.mavlink.vehicle import Vehicle

__all__ = ["AgentFrames", "VehicleTelemetry"]

_M = mavlink2
_NAN21 = np.array([math.nan] + [0.0] * 20)
#: Bytes of ODOMETRY's payload before the covariances (time_usec .. yawspeed).
_ODOMETRY_HEAD_BYTES = 8 + 13 * 4


def _frames(encoder: BatchEncoder, payloads: np.ndarray, endpoints: Sequence[Endpoint],
            seq: np.ndarray, t_s: Sequence[float] | None) -> list[bytes]:
    """Frame k of ``payloads[k]`` from ``endpoints[k]`` with sequence number ``seq[k]``,
    signed if the endpoint signs (its signing clock moved to ``t_s[k]`` first; None: the
    second frame of a pair, on the clock of the first, as ``Endpoint.frame_pair``)."""
    mavs = [ep.mav for ep in endpoints]
    signed = [m.signing.sign_outgoing for m in mavs]
    sysid = np.fromiter((m.srcSystem for m in mavs), np.int64, len(mavs))
    compid = np.fromiter((m.srcComponent for m in mavs), np.int64, len(mavs))
    if not any(signed):
        return encoder.frames(payloads, seq, sysid, compid)
    if all(signed):
        for m, t in zip(mavs, t_s or (), strict=False):
            m.advance_signing_clock(t)
        return encoder.frames(payloads, seq, sysid, compid, [m.signing for m in mavs])
    out: list[bytes] = [b""] * len(mavs)  # a mixed batch: each group on its own
    for group in (False, True):
        idx = [k for k, s in enumerate(signed) if s is group]
        sub = _frames(encoder, payloads[idx], [endpoints[k] for k in idx], seq[idx],
                      None if t_s is None else [t_s[k] for k in idx])
        for k, frame in zip(idx, sub, strict=True):
            out[k] = frame
    return out


class VehicleTelemetry:
    """ODOMETRY and VFR_HUD of many vehicles at one tick, as each vehicle's
    :meth:`~.vehicle.Vehicle.controller_telemetry` would send them."""

    def __init__(self, vehicles: Sequence[Vehicle]) -> None:
        self.vehicles = list(vehicles)
        n = len(self.vehicles)
        self._odometry = BatchEncoder(ODOMETRY.cls)
        self._hud = BatchEncoder(VFR_HUD.cls)
        od = self._odometry.empty(n)
        od["pose_covariance"] = _NAN21  # "covariance unknown" (first element NaN)
        od["velocity_covariance"] = _NAN21
        od["frame_id"] = _M.MAV_FRAME_LOCAL_NED
        od["child_frame_id"] = _M.MAV_FRAME_BODY_FRD
        od["estimator_type"] = _M.MAV_ESTIMATOR_TYPE_NAIVE
        od["quality"] = 100
        self._truth_tail = od.view(np.uint8).reshape(n, -1)[:, _ODOMETRY_HEAD_BYTES:].copy()
        self._od = od
        self._hud_payload = self._hud.empty(n)
        self._endpoints = [v.endpoint for v in self.vehicles]

    def frames(self, t_s: float, states: np.ndarray, airspeeds_mps: np.ndarray,
               tails: Sequence[bytes | None] | None = None) -> tuple[list[bytes], list[bytes]]:
        """The ODOMETRY and the VFR_HUD frame of every vehicle at ``t_s`` [s] of the true
        ``states`` (N, 12) and ``airspeeds_mps`` (N,), or with ``tails[k]``
        (:func:`~.vehicle.odometry_tail`) vehicle k's estimate."""
        vehicles = self.vehicles
        rows = states.tolist()
        throttle = np.empty(len(vehicles))
        for k, (v, row, va) in enumerate(zip(vehicles, rows, airspeeds_mps.tolist(),
                                             strict=True)):
            v.took_state(row, va)
            throttle[k] = v.applied_controls()[st.THROTTLE]
        x = states
        phi, theta, psi = x[:, st.PHI], x[:, st.THETA], x[:, st.PSI]
        od = self._od
        od["time_usec"] = round(t_s * 1e6)
        od["x"], od["y"], od["z"] = x[:, st.NORTH], x[:, st.EAST], -x[:, st.HEIGHT]
        od["q"] = _quaternions(phi, theta, psi)
        od["vx"], od["vy"], od["vz"] = x[:, st.U], x[:, st.V], x[:, st.W]
        od["rollspeed"], od["pitchspeed"], od["yawspeed"] = x[:, st.P], x[:, st.Q], x[:, st.R]
        tail = od.view(np.uint8).reshape(len(vehicles), -1)[:, _ODOMETRY_HEAD_BYTES:]
        tail[:] = self._truth_tail
        for k, t in enumerate(tails or ()):
            if t is not None:
                tail[k] = np.frombuffer(t, np.uint8)
        vn, ve, vd = _body_to_ned(x)
        hud = self._hud_payload
        hud["airspeed"] = airspeeds_mps
        hud["groundspeed"] = [math.hypot(a, b) for a, b in zip(vn.tolist(), ve.tolist(),
                                                                strict=True)]
        hud["alt"] = x[:, st.HEIGHT]
        hud["climb"] = -vd
        hud["heading"] = (np.degrees(psi) % 360.0).astype(np.int64)
        hud["throttle"] = np.clip(np.round(100.0 * throttle), 0, 100)
        eps = self._endpoints
        seq = np.fromiter((ep.mav.seq for ep in eps), np.int64, len(eps))
        odometry = _frames(self._odometry, od, eps, seq, [t_s] * len(eps))
        vfr_hud = _frames(self._hud, hud, eps, seq + 1, None)
        for ep, s in zip(eps, ((seq + 2) & 0xFF).tolist(), strict=True):
            ep.mav.seq = s
        return odometry, vfr_hud


def _quaternions(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """(N, 4) :func:`~xrae_jsbsim.frames.euler_to_quaternion` of N angle triples, the same
    operations in the same order."""
    cr, sr = np.cos(0.5 * phi), np.sin(0.5 * phi)
    cp, sp = np.cos(0.5 * theta), np.sin(0.5 * theta)
    cy, sy = np.cos(0.5 * psi), np.sin(0.5 * psi)
    return np.stack([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy], axis=1)


def _body_to_ned(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`~.messages.body_to_ned` of N state rows, the same operations in order."""
    cphi, sphi = np.cos(x[:, st.PHI]), np.sin(x[:, st.PHI])
    cth, sth = np.cos(x[:, st.THETA]), np.sin(x[:, st.THETA])
    cpsi, spsi = np.cos(x[:, st.PSI]), np.sin(x[:, st.PSI])
    u, v, w = x[:, st.U], x[:, st.V], x[:, st.W]
    vn = (cth * cpsi * u + (sphi * sth * cpsi - cphi * spsi) * v
          + (cphi * sth * cpsi + sphi * spsi) * w)
    ve = (cth * spsi * u + (sphi * sth * spsi + cphi * cpsi) * v
          + (cphi * sth * spsi - sphi * cpsi) * w)
    vd = -sth * u + sphi * cth * v + cphi * cth * w
    return vn, ve, vd


class AgentFrames:
    """SET_ACTUATOR_CONTROL_TARGET and DEBUG_FLOAT_ARRAY of many agents' decisions, as
    each agent's :meth:`~.agent.AgentController.frames_of` would send them."""

    def __init__(self) -> None:
        self._sact = BatchEncoder(SACT.cls)
        self._dfa = BatchEncoder(DFA.cls)
        self._name = SHARED_VECTOR_NAME.encode("ascii")

    def frames(self, agents: Sequence[AgentController], decisions: Sequence[Decision]
               ) -> list[tuple[bytes, bytes]]:
        """(command frame, shared-vector frame) of ``decisions[k]`` by ``agents[k]``."""
        n = len(agents)
        if n == 0:
            return []
        stamps = np.fromiter((d.time_usec for d in decisions), np.int64, n)
        sact = self._sact.empty(n)
        sact["time_usec"] = stamps
        sact["controls"][:, :4] = [d.channels for d in decisions]
        sact["target_system"] = [a.sysid for a in agents]
        sact["target_component"] = VEHICLE_COMPID
        dfa = self._dfa.empty(n)
        dfa["time_usec"] = stamps
        dfa["name"] = self._name
        sizes = [len(d.vector) for d in decisions]
        dfa["array_id"] = sizes
        if len(set(sizes)) == 1:
            dfa["data"][:, :sizes[0]] = np.stack([d.vector for d in decisions])
        else:
            for k, d in enumerate(decisions):
                dfa["data"][k, :sizes[k]] = d.vector
        eps = [a.endpoint for a in agents]
        t_s = (stamps * 1e-6).tolist()
        seq = np.fromiter((ep.mav.seq for ep in eps), np.int64, n)
        commands = _frames(self._sact, sact, eps, seq, t_s)
        for ep, s in zip(eps, ((seq + 1) & 0xFF).tolist(), strict=True):
            ep.mav.seq = s
        radio = np.fromiter((ep.link_seq.get("neighbour", 0) for ep in eps), np.int64, n)
        shared = _frames(self._dfa, dfa, eps, radio, None)
        for ep, s in zip(eps, ((radio + 1) & 0xFF).tolist(), strict=True):
            ep.link_seq["neighbour"] = s
        return list(zip(commands, shared, strict=True))
