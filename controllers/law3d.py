"""The per-agent law of the full-motion design: fly a slot of a moving formation frame.

A :class:`SlotLaw` flies the gains of :func:`controllers.formation3d.design_3d`
(continuous or discrete) about straight flight, with the slot's turn entering
as a reference with feedforward. At each tick, from ``tick.slot``
(:class:`~controllers.interface.SlotReference`) it forms the deviation state

    x = (u - u_ref, w - w_ref, q - q_ff, theta - theta_ff,
         v, p - p_ff, r - r_ff, phi - phi_ff, psi - course,
         along, cross, up)

- the slot errors in the frame's axes (:meth:`SlotReference.errors_m`), the
  heading against the slot's course (wrapped to +-pi);
- the airspeed against the slot's feedforward airspeed: ``u_ref, w_ref,
  theta_ref`` and the elevator and throttle are moved by ``(V_slot - V0)``
  times the model's level steady state per m/s
  (:func:`controllers.full_motion.speed_steady_state`);
- the steady turn at the slot's bank ``phi_ff`` and turn rate ``Omega``:
  ``p_ff = -Omega sin(theta_ff)``, ``q_ff = Omega sin(phi_ff) cos(theta_ff)``,
  ``r_ff = Omega cos(phi_ff) cos(theta_ff)``, with the pitch, body velocities
  and control increments of a steady coordinated turn at that bank
  (:class:`TurnFeedforward`, from the plant's trimmed turns; none:
  straight-flight trim).

It integrates the three slot errors (rectangle rule at the ticks, conditional
integration against windup on all four inputs:
:func:`controllers.integral.conditional_integration`), propagates a discrete
design's actuator estimates and commands in flight (:class:`~controllers.
sampled.InternalModel`) from what it sent, shares its whole design vector
``v = (x, z, eta)`` and uses its neighbours' by the height law's policy
(:func:`controllers.law.neighbour_sum`: drop or hold then drop): a lost link
leaves each aircraft flying its slot on what it still receives.

    u = trim + feedforward(phi_ff) - own v_i - neighbour sum_j v_j
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.distributed import LocalGains
from controllers.errors import LawError
from controllers.full_motion import FULL_INPUTS, FULL_STATES, SLOT_INTEGRATORS
from controllers.integral import conditional_integration
from controllers.interface import (
    ControlCommand,
    ControlLimits,
    ControlOutput,
    NeighbourSample,
    OwnMeasurement,
    SlotReference,
    Tick,
    TrimPoint,
)
from controllers.law import Command, NeighbourPolicy, neighbour_sum
from controllers.sampled import InternalModel

__all__ = ["SlotLaw", "TurnFeedforward"]


@dataclass(frozen=True)
class TurnFeedforward:
    """Steady coordinated turns at the trim airspeed, as increments on wings-level trim.

    Attributes
    ----------
    banks_rad
        Bank angles, ascending from 0 [rad] (turns to the right).
    theta_rad, elevator_rad, throttle, aileron_rad, rudder_rad
        Pitch and controls of each turn minus the wings-level trim's [rad, 1].
        A left turn has the same pitch, elevator and throttle and the opposite
        aileron and rudder (the aircraft is symmetric).
    u_mps, v_mps, w_mps
        Body velocities of each turn minus the trim's [m/s] (v odd in the bank);
        empty: zeros.
    """

    banks_rad: tuple[float, ...]
    theta_rad: tuple[float, ...]
    elevator_rad: tuple[float, ...]
    throttle: tuple[float, ...]
    aileron_rad: tuple[float, ...]
    rudder_rad: tuple[float, ...]
    u_mps: tuple[float, ...] = ()
    v_mps: tuple[float, ...] = ()
    w_mps: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.banks_rad)
        for name in ("u_mps", "v_mps", "w_mps"):
            if not getattr(self, name):
                object.__setattr__(self, name, (0.0,) * n)
        cols = (self.theta_rad, self.elevator_rad, self.throttle, self.aileron_rad,
                self.rudder_rad, self.u_mps, self.v_mps, self.w_mps)
        if n < 2 or any(len(c) != n for c in cols) or self.banks_rad[0] != 0.0 or any(
                b2 <= b1 for b1, b2 in zip(self.banks_rad, self.banks_rad[1:], strict=False)):
            raise LawError("turn feedforward needs >= 2 ascending banks from 0 rad with one "
                           "value of each increment per bank")

    def at(self, bank_rad: float) -> tuple[float, np.ndarray]:
        """(pitch increment [rad], control increments in FULL_INPUTS order) at ``bank_rad``.

        Interpolated linearly in |bank|, held beyond the last bank tabulated.
        """
        return self.state_at(bank_rad)[0], self.state_at(bank_rad)[2]

    def state_at(self, bank_rad: float) -> tuple[float, np.ndarray, np.ndarray]:
        """(pitch increment [rad], (du, dv, dw) [m/s], control increments) at ``bank_rad``."""
        b = abs(float(bank_rad))
        sign = 1.0 if bank_rad >= 0.0 else -1.0

        def f(col: tuple[float, ...]) -> float:
            return float(np.interp(b, self.banks_rad, col))

        du = np.array([f(self.elevator_rad), f(self.throttle), sign * f(self.aileron_rad),
                       sign * f(self.rudder_rad)])
        dvel = np.array([f(self.u_mps), sign * f(self.v_mps), f(self.w_mps)])
        return f(self.theta_rad), dvel, du


def _slot_course_rad(slot: SlotReference) -> float:
    """The slot's ground course [rad]: its velocity's direction, or the frame's when still."""
    vn, ve = slot.velocity_north_mps, slot.velocity_east_mps
    return math.atan2(ve, vn) if vn * vn + ve * ve > 1e-6 else slot.course_rad


def _wrap(angle_rad: float) -> float:
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def _limits(lim: ControlLimits) -> tuple[np.ndarray, np.ndarray]:
    low = np.array([lim.elevator_min_rad, lim.throttle_min, lim.aileron_min_rad,
                    lim.rudder_min_rad])
    high = np.array([lim.elevator_max_rad, lim.throttle_max, lim.aileron_max_rad,
                     lim.rudder_max_rad])
    return low, high


class SlotLaw:
    """One agent's full-motion law (module docstring); a :class:`~controllers.interface.
    AgentControl`.

    Parameters
    ----------
    agent_id
        Must equal ``gains.agent_id``.
    gains
        Own and neighbour gains on ``(x, z[, eta])`` (:meth:`controllers.formation3d.
        Design3D.local_gains`).
    trim, limits
        Absolute wings-level trim and the actuator limits.
    neighbour_policy
        What to do with missing or stale neighbour vectors.
    internal
        The discrete design's actuator and in-flight states, or None.
    feedforward
        Steady-turn increments, or None (straight-flight trim in a turn).
    speed_per_mps
        Level flight per m/s faster than trim: (du, dw, dtheta, d_elevator,
        d_throttle) (:func:`controllers.full_motion.speed_steady_state`); None:
        the trim's velocity direction scaled, ``(cos(theta0), sin(theta0), 0, 0, 0)``.
    accel_per_mps2
        The elevator and throttle of level flight gaining speed at 1 m/s^2
        (the last two of :func:`controllers.full_motion.acceleration_steady_state`),
        times the slot's airspeed rate (differenced over the ticks); None: none.

    The law tracks no height or airspeed reference of its own (``tracked`` is
    empty): both come with the slot, which the formation frame moves.
    """

    tracked: frozenset[str] = frozenset()

    def __init__(self, agent_id: int, gains: LocalGains, trim: TrimPoint,
                 limits: ControlLimits, neighbour_policy: NeighbourPolicy,
                 internal: InternalModel | None = None,
                 feedforward: TurnFeedforward | None = None,
                 speed_per_mps: np.ndarray | None = None,
                 accel_per_mps2: np.ndarray | None = None) -> None:
        expected = (*FULL_STATES, *SLOT_INTEGRATORS,
                    *(() if internal is None else internal.states))
        if gains.agent_id != agent_id:
            raise LawError(f"gains are for agent {gains.agent_id}, not agent {agent_id}")
        if tuple(gains.states) != expected or tuple(gains.inputs) != FULL_INPUTS:
            raise LawError(f"gains are for states {gains.states} and inputs {gains.inputs}; "
                           f"the slot law needs {expected} and {FULL_INPUTS}: design them "
                           "with controllers.formation3d.design_3d")
        self.agent_id = agent_id
        self.gains = gains
        self.trim = trim
        self.limits = limits
        self.policy = neighbour_policy
        self.internal = internal
        self.feedforward = feedforward
        self._speed = (np.array([math.cos(trim.theta0_rad), math.sin(trim.theta0_rad), 0.0,
                                 0.0, 0.0]) if speed_per_mps is None
                       else np.asarray(speed_per_mps, dtype=float).reshape(5))
        self._n = len(expected)
        self._low, self._high = _limits(limits)
        self._trim_u = np.array([trim.elevator0_rad, trim.throttle0, trim.aileron0_rad,
                                 trim.rudder0_rad])
        k = len(FULL_STATES)
        self._integrator_gain = gains.own[:, k : k + len(SLOT_INTEGRATORS)]
        self._z = np.zeros(len(SLOT_INTEGRATORS))
        self._eta = np.zeros(0 if internal is None else internal.n_states)
        self._memory: dict[int, NeighbourSample] = {}
        self._t_last: float | None = None
        self._accel = (np.zeros(2) if accel_per_mps2 is None
                       else np.asarray(accel_per_mps2, dtype=float).reshape(-1)[-2:])
        self._slot_airspeed_last: float | None = None
        self._shared = np.zeros(self._n)

    @property
    def neighbours(self) -> tuple[int, ...]:
        return self.gains.neighbours

    @property
    def shared_size(self) -> int:
        """Length of the shared vector (x, z, eta)."""
        return self._n

    @property
    def integrators(self) -> np.ndarray:
        """The slot-error integrators (along, cross, up) [m s]."""
        return self._z.copy()

    def deviation(self, own: OwnMeasurement, slot: SlotReference) -> tuple[np.ndarray,
                                                                           np.ndarray]:
        """(x of the module docstring (12,), the feedforward control increments (4,))."""
        tr = self.trim
        theta_ff, vel_ff, du_ff = (0.0, np.zeros(3), np.zeros(4)) if (
            self.feedforward is None) else self.feedforward.state_at(slot.bank_rad)
        dv = slot.airspeed_mps - tr.airspeed0_mps
        speed = self._speed * dv
        theta_ref = tr.theta0_rad + theta_ff + speed[2]
        du_ff = du_ff + np.array([speed[3], speed[4], 0.0, 0.0])
        om, phi = slot.turn_rate_rps, slot.bank_rad
        ct = math.cos(theta_ref)
        # The slot's own ground course (a slot off the frame's centre line moves across
        # the frame in a turn: (V - w y, w x)), and the errors along and across it.
        course = _slot_course_rad(slot)
        along, cross, up = slot.errors_m(own.north_m, own.east_m, own.height_m, course)
        x = np.array([
            own.u_mps - tr.u0_mps - speed[0] - vel_ff[0],
            own.w_mps - tr.w0_mps - speed[1] - vel_ff[2],
            own.q_rps - om * math.sin(phi) * ct, own.theta_rad - theta_ref,
            own.lateral_v_mps - vel_ff[1], own.p_rps + om * math.sin(theta_ref),
            own.r_rps - om * math.cos(phi) * ct, own.phi_rad - phi,
            _wrap(own.psi_rad - course), along, cross, up])
        return x, du_ff

    def step(self, tick: Tick) -> ControlOutput:
        """The interface call: command and shared vector at this tick (module docstring).

        Raises
        ------
        LawError
            No slot in the tick (the scenario flies heights only), time going
            back, a non-finite measurement or a neighbour vector of the wrong size.
        """
        if tick.slot is None:
            raise LawError(f"agent {self.agent_id}: the slot law flies a slot of a moving "
                           "formation frame and the tick has none: give the scenario a "
                           "[formation] with a shape or offsets, or use kind "
                           "'distributed_integral' for the paper's heights")
        t_s = self._checked_time(tick.t_s, tick.own)
        dt = 0.0 if self._t_last is None else t_s - self._t_last
        total, used, held, dropped = neighbour_sum(self.policy, self.gains, self._memory,
                                                   t_s, tick.neighbours)
        x, du_ff = self.deviation(tick.own, tick.slot)
        v_slot = tick.slot.airspeed_mps
        if dt > 0.0 and self._slot_airspeed_last is not None:
            # the slot's speed ramps while a turn rolls in and out: push (or hold back) with
            # the elevator and throttle of that acceleration in level flight
            rate = (v_slot - self._slot_airspeed_last) / dt
            du_ff = du_ff + np.array([self._accel[0] * rate, self._accel[1] * rate, 0.0, 0.0])
        self._slot_airspeed_last = v_slot
        base = self._trim_u + du_ff

        def command(z: np.ndarray) -> np.ndarray:
            v = np.concatenate([x, z, self._eta])
            return base - self.gains.own @ v - self.gains.neighbour @ total

        raw = command(self._z)
        self._z = conditional_integration(self._z, x[9:12], dt, self._integrator_gain,
                                          list(raw > self._high), list(raw < self._low))
        raw = command(self._z)
        sat = np.clip(raw, self._low, self._high)
        self._shared = np.concatenate([x, self._z, self._eta])
        self._t_last = t_s
        if self.internal is not None:
            self._eta = self.internal.Phi @ self._eta + self.internal.Gamma @ (sat - base)
        clipped = sat != raw
        detail = Command(
            elevator_rad=float(sat[0]), throttle=float(sat[1]), aileron_rad=float(sat[2]),
            rudder_rad=float(sat[3]), elevator_unsaturated_rad=float(raw[0]),
            throttle_unsaturated=float(raw[1]), elevator_saturated=bool(clipped[0]),
            throttle_saturated=bool(clipped[1]), aileron_saturated=bool(clipped[2]),
            rudder_saturated=bool(clipped[3]), neighbours_used=used, neighbours_held=held,
            neighbours_dropped=dropped)
        return ControlOutput(ControlCommand(float(sat[0]), float(sat[1]), float(sat[2]),
                                            float(sat[3])), self._shared.copy(), detail)

    def _checked_time(self, t_s: float, own: OwnMeasurement) -> float:
        t_s = float(t_s)
        if self._t_last is not None and t_s < self._t_last:
            raise LawError(f"time went back from {self._t_last} s to {t_s} s: pass a "
                           "monotonic clock")
        values: Sequence[float | None] = (own.u_mps, own.w_mps, own.q_rps, own.theta_rad,
                                          own.height_m, own.v_mps, own.p_rps, own.r_rps,
                                          own.phi_rad, own.north_m, own.east_m, own.psi_rad)
        if not math.isfinite(t_s) or not all(v is None or math.isfinite(v) for v in values):
            raise LawError(f"non-finite input to agent {self.agent_id}'s slot law: check "
                           "the state estimate")
        return t_s

