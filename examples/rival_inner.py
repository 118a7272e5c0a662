"""The inner loops both rival formation rules fly on, built from the public controllers package.

The rival plug-ins (examples/plane_follow.py, examples/paparazzi_formation.py)
are *formation rules*: each turns what it knows of its neighbours into a
guidance demand (a course with an optional feedforward turn rate, a height
and an airspeed, :class:`Guidance`). ArduPlane's GUIDED mode and Paparazzi's
fixed-wing guidance turn such demands into surface commands; here one set of
inner loops does it for both rules, so that a comparison of the two is a
comparison of the rules, not of their autopilots. Nothing here imports
``xrae_jsbsim``: only numpy, python-control and ``controllers``.

The loops, designed once per agent from its :class:`~controllers.interface.DesignContext`:

- **Height and airspeed** (elevator, throttle): a discrete LQR at the control
  rate (zero-order hold, python-control ``c2d`` and ``dlqr``) on the context's
  longitudinal model augmented with the height deviation and two integrators
  (``z_h' = h - h_c``, ``z_V' = V - V_c``), about a feedforward steady state:
  the trim of the linear model at the demanded airspeed (level flight,
  :meth:`InnerLoops.longitudinal_steady_state`). Bryson weights
  (:data:`LONGITUDINAL_MAX_STATE`, :data:`LONGITUDINAL_MAX_INPUT`). Conditional
  anti-windup: an integrator whose step drives a saturated control further
  out is frozen. The extra lift of a banked turn is left to the height
  integrator (no load-factor feedforward).
- **Bank** (aileron, rudder): a discrete LQR on the lateral model (v, p, r,
  phi) about the coordinated steady turn of the linear model at the
  demanded bank (zero sideslip, :meth:`InnerLoops.lateral_steady_state`);
  weights as examples/consensus_pi.py's wings-level loop. Without a lateral
  model (the linear plant) aileron and rudder stay at trim and the course
  loop has nothing to turn.
- **Course** to bank: ``course_rate = turn_rate_ff + k_course wrap(course_c -
  course)``, ``bank_c = atan(V course_rate / g)`` limited to ``bank_max_deg``:
  a first-order course loop (time constant 1 / k_course) with the demanded
  turn rate as feedforward. The course is the ground track, from the body
  velocities over ground rotated by the attitude (:func:`ground_velocity`).

The shared vector both rules send (:data:`SHARED_FIELDS`, :func:`shared_state`)
is the agent's state as its neighbours need it: position, ground velocity,
roll and roll rate, heading, course, airspeed, and its slot's offsets.

Parameters (``[controller.params]``, defaults in :data:`DEFAULT_INNER`) are the
same for both rules: ``bank_max_deg`` (45, ArduPlane's ROLL_LIMIT_DEG
default), ``k_course_rps`` (0.4 1/s), ``airspeed_min_mps`` and
``airspeed_max_mps`` (24 and 36 m/s: 30 m/s trim +- 20 %, an assumption, the
X-RAE1's envelope is not published).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import control as ct
import numpy as np

from controllers.interface import (
    ControlCommand,
    ControlLimits,
    ControlOutput,
    DesignContext,
    LinearModel,
    OwnMeasurement,
    SlotReference,
    Tick,
)

__all__ = [
    "DEFAULT_INNER",
    "G_MPS2",
    "LONGITUDINAL_MAX_INPUT",
    "LONGITUDINAL_MAX_STATE",
    "SHARED_FIELDS",
    "SLOT_ALONG_GAIN_PER_S",
    "SLOT_LOOKAHEAD_M",
    "FormationError",
    "Guidance",
    "InnerLoops",
    "NeighbourState",
    "OwnSlot",
    "fly_slot",
    "ground_velocity",
    "hops_to",
    "own_slot",
    "shared_state",
    "wrap_pi",
]

#: Standard gravity [m/s^2] (the applet's 9.80665).
G_MPS2: float = 9.80665

#: Inner-loop parameters shared by both rules (module docstring).
DEFAULT_INNER: dict[str, float] = {
    "bank_max_deg": 45.0, "k_course_rps": 0.4,
    "airspeed_min_mps": 24.0, "airspeed_max_mps": 36.0,
}

#: Bryson excursions of the longitudinal states (u, w, q, theta, h, z_h, z_V)
#: [m/s, m/s, rad/s, rad, m, m s, m].
LONGITUDINAL_MAX_STATE: tuple[float, ...] = (1.0, 1.0, 0.2, 0.1, 1.0, 4.0, 4.0)
#: Bryson excursions of (elevator [rad], throttle [0..1]).
LONGITUDINAL_MAX_INPUT: tuple[float, float] = (0.1, 0.3)

#: Entries of the shared vector, in order (units in the names).
SHARED_FIELDS: tuple[str, ...] = (
    "north_m", "east_m", "height_m", "velocity_north_mps", "velocity_east_mps",
    "velocity_up_mps", "roll_rad", "roll_rate_rps", "heading_rad", "course_rad",
    "airspeed_mps", "slot_along_m", "slot_cross_m", "slot_up_m",
)


def wrap_pi(angle_rad: float) -> float:
    """``angle_rad`` wrapped to [-pi, pi) [rad].

    >>> round(wrap_pi(3.0 * math.pi / 2.0), 12)
    -1.570796326795
    """
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def ground_velocity(own: OwnMeasurement) -> tuple[float, float, float]:
    """(north, east, up) ground velocity [m/s] from the body velocities and the attitude.

    >>> m = OwnMeasurement(30.0, 0.0, 0.0, 0.0, 100.0, 30.0, psi_rad=math.pi / 2)
    >>> tuple(round(x, 9) for x in ground_velocity(m))
    (0.0, 30.0, -0.0)
    """
    u, v, w = own.u_mps, own.v_mps, own.w_mps
    sf, cf = math.sin(own.phi_rad), math.cos(own.phi_rad)
    st, ct_ = math.sin(own.theta_rad), math.cos(own.theta_rad)
    sp, cp = math.sin(own.psi_rad), math.cos(own.psi_rad)
    vn = u * ct_ * cp + v * (sf * st * cp - cf * sp) + w * (cf * st * cp + sf * sp)
    ve = u * ct_ * sp + v * (sf * st * sp + cf * cp) + w * (cf * st * sp - sf * cp)
    vd = -u * st + v * sf * ct_ + w * cf * ct_
    return vn, ve, -vd


def shared_state(own: OwnMeasurement, slot: SlotReference | None) -> np.ndarray:
    """The vector an agent shares (:data:`SHARED_FIELDS`); slot offsets 0 without a slot."""
    vn, ve, vu = ground_velocity(own)
    along, cross, up = (0.0, 0.0, 0.0) if slot is None else (slot.along_m, slot.cross_m,
                                                             slot.up_m)
    return np.array([own.north_m, own.east_m, own.height_m, vn, ve, vu, own.phi_rad,
                     own.p_rps, own.psi_rad, math.atan2(ve, vn), own.airspeed_mps,
                     along, cross, up])


@dataclass(frozen=True)
class NeighbourState:
    """A neighbour's shared vector read back (:data:`SHARED_FIELDS`), with its age [s]."""

    north_m: float
    east_m: float
    height_m: float
    velocity_north_mps: float
    velocity_east_mps: float
    velocity_up_mps: float
    roll_rad: float
    roll_rate_rps: float
    heading_rad: float
    course_rad: float
    airspeed_mps: float
    slot_along_m: float
    slot_cross_m: float
    slot_up_m: float
    age_s: float

    @classmethod
    def read(cls, vector: np.ndarray, age_s: float) -> NeighbourState:
        """From a shared vector of :data:`SHARED_FIELDS` and its age [s]."""
        values = [float(x) for x in np.asarray(vector, dtype=float)[:len(SHARED_FIELDS)]]
        return cls(*values, age_s=max(age_s, 0.0))

    @property
    def groundspeed_mps(self) -> float:
        """Horizontal ground speed [m/s]."""
        return math.hypot(self.velocity_north_mps, self.velocity_east_mps)

    def extrapolated(self, dt_s: float) -> tuple[float, float, float]:
        """Position (north, east, height) [m] ``dt_s`` after its stamp, at its velocity."""
        return (self.north_m + self.velocity_north_mps * dt_s,
                self.east_m + self.velocity_east_mps * dt_s,
                self.height_m + self.velocity_up_mps * dt_s)


def hops_to(context: DesignContext, target: int) -> dict[int, int]:
    """Hops from each agent of the context's graph to ``target`` (unreachable: absent)."""
    import networkx as nx

    graph = context.graph.to_networkx()
    if target not in graph:
        return {}
    return dict(nx.single_source_shortest_path_length(graph, target))


@dataclass(frozen=True)
class Guidance:
    """What a formation rule asks of the inner loops.

    Attributes
    ----------
    course_rad
        Ground course to fly [rad], from north, clockwise positive.
    height_m
        Height [m].
    airspeed_mps
        True airspeed [m/s] (limited to the rule's airspeed limits by the loops).
    turn_rate_rps
        Feedforward course rate [rad/s] (positive right), 0 when the rule has none.
    """

    course_rad: float
    height_m: float
    airspeed_mps: float
    turn_rate_rps: float = 0.0


def _dlqr(A: np.ndarray, B: np.ndarray, dt_s: float, Q: np.ndarray, R: np.ndarray
          ) -> np.ndarray:
    """Discrete LQR gain of (A, B) sampled with zero-order hold at ``dt_s`` [s]."""
    n = A.shape[0]
    sampled = ct.c2d(ct.ss(A, B, np.eye(n), np.zeros((n, B.shape[1]))), dt_s, "zoh")
    K, _, _ = ct.dlqr(sampled.A, sampled.B, Q, R)
    return np.asarray(K)


def _bryson(limits: tuple[float, ...]) -> np.ndarray:
    """diag(1 / limit^2)."""
    return np.diag([1.0 / x**2 for x in limits])


class InnerLoops:
    """Height, airspeed, bank and course loops of one aircraft (module docstring)."""

    def __init__(self, context: DesignContext, params: Mapping[str, float]) -> None:
        self.p = {**DEFAULT_INNER, **{k: float(v) for k, v in params.items()
                                      if k in DEFAULT_INNER}}
        self.trim, self.limits = context.trim, context.limits
        self.dt_s = 1.0 / context.control_hz
        self._long_design(context.model)
        lat = context.lateral_model
        self.lateral = lat
        self.k_lat = None if lat is None else _dlqr(
            lat.A, lat.B, self.dt_s, np.diag([0.25, 4.0, 4.0, 25.0]), np.diag([8.0, 8.0]))
        self.z_h = 0.0
        self.z_v = 0.0
        self.t_last: float | None = None

    def _long_design(self, model: LinearModel) -> None:
        tr = self.trim
        th0, u0, w0 = tr.theta0_rad, tr.u0_mps, tr.w0_mps
        v0 = math.hypot(u0, w0)
        self.h_row = np.array([math.sin(th0), -math.cos(th0), 0.0,
                               u0 * math.cos(th0) + w0 * math.sin(th0)])
        self.v_row = np.array([u0 / v0, w0 / v0, 0.0, 0.0])
        A = np.zeros((7, 7))
        A[:4, :4], A[4, :4], A[5, 4], A[6, :4] = model.A, self.h_row, 1.0, self.v_row
        B = np.zeros((7, 2))
        B[:4, :] = model.B
        self.model = model
        self.k_long = _dlqr(A, B, self.dt_s, _bryson(LONGITUDINAL_MAX_STATE),
                            _bryson(LONGITUDINAL_MAX_INPUT))

    def longitudinal_steady_state(self, d_airspeed_mps: float) -> tuple[np.ndarray, np.ndarray]:
        """Level trim of the linear model ``d_airspeed_mps`` faster.

        Returns (x (u, w, q, theta), u (elevator, throttle)) deviations, from
        u', w', q' = 0, q = 0, h' = 0 and dV = d_airspeed_mps.
        """
        A, B = self.model.A, self.model.B
        # unknowns (du, dw, dtheta, de, dt); q = 0
        M = np.zeros((5, 5))
        M[:3, [0, 1, 2]] = A[:3][:, [0, 1, 3]]
        M[:3, 3:] = B[:3]
        M[3, :3] = self.h_row[[0, 1, 3]]
        M[4, :3] = self.v_row[[0, 1, 3]]
        rhs = np.array([0.0, 0.0, 0.0, 0.0, d_airspeed_mps])
        sol = np.linalg.solve(M, rhs)
        return np.array([sol[0], sol[1], 0.0, sol[2]]), sol[3:]

    def lateral_steady_state(self, bank_rad: float) -> tuple[np.ndarray, np.ndarray]:
        """The linear model's coordinated steady turn at ``bank_rad``: (x (v, p, r, phi), u
        (aileron, rudder)) with v = 0, from v', p', r', phi' = 0; zeros without a model."""
        lat = self.lateral
        if lat is None or bank_rad == 0.0:
            return np.array([0.0, 0.0, 0.0, bank_rad]), np.zeros(2)
        M = np.hstack([lat.A[:, [1, 2]], lat.B])
        sol = np.linalg.solve(M, -lat.A[:, 3] * bank_rad)
        return np.array([0.0, sol[0], sol[1], bank_rad]), sol[2:]

    def bank_demand(self, own: OwnMeasurement, guidance: Guidance) -> float:
        """The course loop's bank [rad] (module docstring), within +-bank_max_deg."""
        vn, ve, _ = ground_velocity(own)
        course = math.atan2(ve, vn) if math.hypot(vn, ve) > 1.0 else own.psi_rad
        rate = guidance.turn_rate_rps + self.p["k_course_rps"] * wrap_pi(
            guidance.course_rad - course)
        limit = math.radians(self.p["bank_max_deg"])
        bank = math.atan(max(own.airspeed_mps, 1.0) * rate / G_MPS2)
        return min(max(bank, -limit), limit)

    def airspeed_limited(self, airspeed_mps: float) -> float:
        """``airspeed_mps`` within the rule's airspeed limits [m/s]."""
        return min(max(airspeed_mps, self.p["airspeed_min_mps"]), self.p["airspeed_max_mps"])

    def command(self, t_s: float, own: OwnMeasurement, guidance: Guidance
                ) -> tuple[ControlCommand, float]:
        """Surface commands for ``guidance`` at ``t_s`` [s], and the bank demanded [rad]."""
        elevator, throttle = self._longitudinal(t_s, own, guidance)
        bank = self.bank_demand(own, guidance)
        aileron, rudder = self.trim.aileron0_rad, self.trim.rudder0_rad
        if self.k_lat is not None:
            x_ss, u_ss = self.lateral_steady_state(bank)
            x = np.array([own.lateral_v_mps, own.p_rps, own.r_rps, own.phi_rad])
            lat = u_ss - self.k_lat @ (x - x_ss)
            aileron, rudder = aileron + float(lat[0]), rudder + float(lat[1])
        lim = self.limits
        return ControlCommand(
            elevator_rad=min(max(elevator, lim.elevator_min_rad), lim.elevator_max_rad),
            throttle=min(max(throttle, lim.throttle_min), lim.throttle_max),
            aileron_rad=min(max(aileron, lim.aileron_min_rad), lim.aileron_max_rad),
            rudder_rad=min(max(rudder, lim.rudder_min_rad), lim.rudder_max_rad),
        ), bank

    def _longitudinal(self, t_s: float, own: OwnMeasurement, guidance: Guidance
                      ) -> tuple[float, float]:
        """Elevator and throttle [rad, 0..1], unsaturated; integrators advanced."""
        tr, lim = self.trim, self.limits
        v_c = self.airspeed_limited(guidance.airspeed_mps)
        x_ss, u_ss = self.longitudinal_steady_state(v_c - tr.airspeed0_mps)
        x = np.array([own.u_mps - tr.u0_mps, own.w_mps - tr.w0_mps, own.q_rps,
                      own.theta_rad - tr.theta0_rad])
        e_h = own.height_m - guidance.height_m
        e_v = own.airspeed_mps - v_c
        dt = 0.0 if self.t_last is None else max(t_s - self.t_last, 0.0)
        self.t_last = t_s

        def controls(z_h: float, z_v: float) -> np.ndarray:
            state = np.concatenate([x - x_ss, [e_h, z_h, z_v]])
            return np.array([tr.elevator0_rad, tr.throttle0]) + u_ss - self.k_long @ state

        held = controls(self.z_h, self.z_v)
        out = (held[0] > lim.elevator_max_rad or held[0] < lim.elevator_min_rad,
               held[1] > lim.throttle_max or held[1] < lim.throttle_min)
        grad_h = self.k_long[:, 5] * e_h  # how a step of z_h would move the controls (sign)
        grad_v = self.k_long[:, 6] * e_v
        if not _pushes_out(held, grad_h, out, lim):
            self.z_h += e_h * dt
        if not _pushes_out(held, grad_v, out, lim):
            self.z_v += e_v * dt
        result = controls(self.z_h, self.z_v)
        return float(result[0]), float(result[1])


def _pushes_out(held: np.ndarray, gradient: np.ndarray, out: tuple[bool, bool],
                lim: ControlLimits) -> bool:
    """True when integrating would drive a control that is beyond its limit further out.

    ``gradient`` is the integrator's effect on (elevator, throttle) per step, times
    the error: the control moves by ``-gradient``.
    """
    highs = (held[0] > lim.elevator_max_rad, held[1] > lim.throttle_max)
    return any(beyond and (-gradient[k] > 0.0) == highs[k] for k, beyond in enumerate(out))


#: Look-ahead distance of :func:`fly_slot`'s cross-track steering [m], and its
#: along-track airspeed gain [1/s].
SLOT_LOOKAHEAD_M: float = 60.0
SLOT_ALONG_GAIN_PER_S: float = 0.2


def fly_slot(slot: SlotReference, own: OwnMeasurement) -> Guidance:
    """Guidance that flies the formation's slot itself (the leader's 'flight plan').

    Course: the slot's course steered back onto its track, ``course - atan(cross /
    SLOT_LOOKAHEAD_M)``, with the slot's turn rate as feedforward; airspeed: the
    slot's feedforward airspeed less ``SLOT_ALONG_GAIN_PER_S`` times the along-track
    error; height: the slot's.

    >>> s = SlotReference(0.0, 0.0, 100.0, 30.0, 0.0, 0.0, 0.0, 30.0, 0.0, 0.0, 0.0, 0.0)
    >>> g = fly_slot(s, OwnMeasurement(30.0, 0.0, 0.0, 0.0, 100.0, 30.0, north_m=-5.0))
    >>> round(g.airspeed_mps, 6), g.course_rad
    (31.0, 0.0)
    """
    along, cross, _ = slot.errors_m(own.north_m, own.east_m, own.height_m)
    return Guidance(course_rad=slot.course_rad - math.atan(cross / SLOT_LOOKAHEAD_M),
                    height_m=slot.height_m,
                    airspeed_mps=slot.airspeed_mps - SLOT_ALONG_GAIN_PER_S * along,
                    turn_rate_rps=slot.turn_rate_rps)


class FormationError(ValueError):
    """A rival rule was flown without what it needs (a slot, a reachable leader)."""


class OwnSlot:
    """A reference, not a rule: every aircraft flies its own slot (:func:`fly_slot`) on
    these inner loops and listens to no one (``rival_inner:own_slot`` as a plug-in)."""

    shared_size = 1
    tracked = frozenset({"height", "airspeed"})

    def __init__(self, context: DesignContext) -> None:
        self.agent_id = context.agent_id
        self.neighbours: tuple[int, ...] = ()
        self.inner = InnerLoops(context, context.params)

    def step(self, tick: Tick) -> ControlOutput:
        """Its slot, every tick."""
        if tick.slot is None:
            raise FormationError("own_slot flies a formation in three dimensions: give the "
                                 "scenario's [formation] a shape or offsets")
        command, _ = self.inner.command(tick.t_s, tick.own, fly_slot(tick.slot, tick.own))
        return ControlOutput(command, np.zeros(1))


def own_slot(context: DesignContext) -> OwnSlot:
    """The :class:`OwnSlot` reference of ``context.agent_id``."""
    return OwnSlot(context)
