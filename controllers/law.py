"""The per-agent control law: what each aircraft runs at every control step.

An :class:`AgentLaw` holds one agent's local gains (from
:meth:`controllers.distributed.DistributedDesign.local_gains` or
:meth:`controllers.integral.IntegralDesign.local_gains`), its trim point,
actuator limits, integrator states and references. At each call of
:meth:`AgentLaw.update` it forms its deviation state (the *shared vector* its
neighbours need), takes whatever neighbour vectors it currently has, and
returns absolute, saturated controls::

    u_i = u_trim - own @ x_i - neighbour @ sum_{j usable} x_j      (u = -K x)

Neighbour data policy (:class:`NeighbourPolicy`). A sample carries the time
``stamp_s`` of the state in it; its *age* at a call is ``t_s - stamp_s``
(a negative age, from clock offsets, counts as 0). A sample is *stale* when
its age exceeds ``stale_after_s``.

- ``DROP``: a neighbour whose sample is missing or stale contributes nothing
  (the paper's link loss).
- ``HOLD_THEN_DROP``: the newest sample ever received from that neighbour is
  used while its age is at most ``hold_s`` (>= ``stale_after_s``); then the
  term is dropped.

Because M keeps its diagonal at a, dropping the terms of a lost link is
*exactly* the closed loop with that edge removed from A(G) and M's diagonal
unchanged: :func:`controllers.distributed.closed_loop_matrix` with
``lost_links`` (re-exported here as :func:`link_loss_closed_loop`).

Integral action: the law integrates ``z_dot = y - y_ref`` itself, with dt
from successive ``t_s``, by a rectangle rule on the error at the current
call, with conditional integration against windup
(:func:`controllers.integral.conditional_integration`): the command is first
formed with the integrators held; an input beyond a limit freezes every
integrator whose step would push that input further out. The command can
therefore pass a limit by at most one step's worth of integration.

An optional :class:`~controllers.lateral.LateralRegulator` (sampled-data LQR
on a lateral model ``v, p, r, phi`` -> ``aileron, rudder`` the caller passes
in, designed for the loop's rate, delay and servos) holds wings level on
nonlinear plants; each law carries its own copy of the regulator's loop
states; without it aileron and rudder stay at trim.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from controllers.distributed import LocalGains
from controllers.distributed import closed_loop_matrix as link_loss_closed_loop
from controllers.errors import LawError
from controllers.integral import IntegralSpec, conditional_integration
from controllers.interface import (
    ControlCommand,
    ControlLimits,
    ControlOutput,
    NeighbourSample,
    OwnMeasurement,
    Tick,
    TrimPoint,
)
from controllers.lateral import LATERAL_INPUTS, LATERAL_STATES, LateralRegulator
from controllers.paper import INPUTS, STATES
from controllers.sampled import InternalModel

__all__ = [
    "LATERAL_INPUTS",
    "LATERAL_STATES",
    "AgentLaw",
    "Command",
    "ControlLimits",
    "LateralRegulator",
    "NeighbourPolicy",
    "NeighbourSample",
    "OwnMeasurement",
    "PolicyKind",
    "TrimPoint",
    "link_loss_closed_loop",
    "neighbour_sum",
]



class PolicyKind(enum.Enum):
    """What to do with a missing or stale neighbour sample."""

    DROP = "drop"
    HOLD_THEN_DROP = "hold_then_drop"


@dataclass(frozen=True)
class NeighbourPolicy:
    """Neighbour data policy (module docstring); build with :meth:`drop` or :meth:`hold_then_drop`.

    Attributes
    ----------
    kind
        DROP or HOLD_THEN_DROP.
    stale_after_s
        A sample older than this [s] is stale.
    hold_s
        HOLD_THEN_DROP: the last sample is used up to this age [s], then dropped.
    """

    kind: PolicyKind
    stale_after_s: float = 0.25
    hold_s: float = 0.25

    def __post_init__(self) -> None:
        if not self.stale_after_s >= 0.0:
            raise LawError(f"stale_after_s must be >= 0, got {self.stale_after_s}")
        if self.kind is PolicyKind.HOLD_THEN_DROP and not self.hold_s >= self.stale_after_s:
            raise LawError(
                f"hold_s ({self.hold_s} s) must be >= stale_after_s "
                f"({self.stale_after_s} s): a held value is older than a fresh one"
            )

    @classmethod
    def drop(cls, stale_after_s: float = 0.25) -> NeighbourPolicy:
        """DROP: missing or stale data -> neighbour term dropped (the paper's link loss)."""
        return cls(PolicyKind.DROP, stale_after_s, stale_after_s)

    @classmethod
    def hold_then_drop(cls, hold_s: float, stale_after_s: float = 0.25) -> NeighbourPolicy:
        """HOLD_THEN_DROP(hold_s): use the last value up to ``hold_s`` old, then drop."""
        return cls(PolicyKind.HOLD_THEN_DROP, stale_after_s, hold_s)


@dataclass(frozen=True)
class Command:
    """Absolute controls from one :meth:`AgentLaw.update`.

    Attributes
    ----------
    elevator_rad, throttle, aileron_rad, rudder_rad
        Saturated at the limits [rad, 0..1, rad, rad].
    elevator_unsaturated_rad, throttle_unsaturated
        What the linear law asked for.
    elevator_saturated, throttle_saturated, aileron_saturated, rudder_saturated
        True when the command was clipped.
    neighbours_used, neighbours_held, neighbours_dropped
        Neighbour ids with a fresh sample, a held sample, no usable sample.
    """

    elevator_rad: float
    throttle: float
    aileron_rad: float
    rudder_rad: float
    elevator_unsaturated_rad: float
    throttle_unsaturated: float
    elevator_saturated: bool
    throttle_saturated: bool
    aileron_saturated: bool
    rudder_saturated: bool
    neighbours_used: tuple[int, ...]
    neighbours_held: tuple[int, ...]
    neighbours_dropped: tuple[int, ...]


def neighbour_sum(
    policy: NeighbourPolicy, gains: LocalGains, memory: dict[int, NeighbourSample],
    t_s: float, samples: Mapping[int, NeighbourSample],
) -> tuple[np.ndarray, tuple[int, ...], tuple[int, ...], tuple[int, ...]]:
    """The sum of the usable neighbour vectors under ``policy`` and who was used, held, dropped.

    ``memory`` keeps the newest sample of each neighbour (HOLD_THEN_DROP) and is
    updated in place; a vector of the wrong length is a :class:`LawError`.
    """
    n = len(gains.states)
    total = np.zeros(n)
    used: list[int] = []
    held: list[int] = []
    dropped: list[int] = []
    hold = policy.kind is PolicyKind.HOLD_THEN_DROP
    for j in gains.neighbours:
        sample = samples.get(j)
        if sample is not None:
            vec = np.asarray(sample.vector, dtype=float)
            if vec.shape != (n,):
                raise LawError(
                    f"agent {j}'s vector has shape {vec.shape}, expected ({n},) "
                    f"for states {gains.states}"
                )
            if hold:
                last = memory.get(j)
                if last is None or sample.stamp_s >= last.stamp_s:
                    memory[j] = NeighbourSample(float(sample.stamp_s), vec.copy())
        if hold:
            sample = memory.get(j)
        if sample is None:
            dropped.append(j)
            continue
        age = max(0.0, t_s - float(sample.stamp_s))
        if age <= policy.stale_after_s:
            used.append(j)
        elif hold and age <= policy.hold_s:
            held.append(j)
        else:
            dropped.append(j)
            continue
        total += np.asarray(sample.vector, dtype=float)
    return total, tuple(used), tuple(held), tuple(dropped)


def _clip(value: float, low: float, high: float) -> tuple[float, bool]:
    clipped = min(max(value, low), high)
    return clipped, clipped != value


class AgentLaw:
    """One agent's distributed LQR law (module docstring).

    Implements :class:`controllers.interface.AgentControl`: :meth:`step` is the
    interface call; :meth:`update` is the same law with the references held here.

    Parameters
    ----------
    agent_id
        Must equal ``gains.agent_id``.
    gains
        Own and neighbour gains; states ``u, w, q, theta`` or, with integral
        action, ``u, w, q, theta[, h], z_...`` as the spec implies.
    trim
        Absolute trim values.
    limits
        Actuator limits.
    neighbour_policy
        What to do with missing or stale neighbour data.
    integral
        The :class:`~controllers.integral.IntegralSpec` the gains were designed with, or None.
    lateral
        Optional wings-level regulator.
    internal
        States the law propagates itself from the commands it sends (the
        actuator positions and commands in flight of a design made for a
        lagged, delayed loop, :class:`controllers.discrete.DiscreteDesign`),
        appended to its vector after the integrators; None for the paper's laws.
    """

    def __init__(
        self,
        agent_id: int,
        gains: LocalGains,
        trim: TrimPoint,
        limits: ControlLimits,
        neighbour_policy: NeighbourPolicy,
        integral: IntegralSpec | None = None,
        lateral: LateralRegulator | None = None,
        internal: InternalModel | None = None,
    ) -> None:
        if gains.agent_id != agent_id:
            raise LawError(f"gains are for agent {gains.agent_id}, not agent {agent_id}")
        if tuple(gains.inputs) != INPUTS:
            raise LawError(f"gains must act on inputs {INPUTS}, got {gains.inputs}")
        expected = STATES
        if integral is not None:
            expected = (
                *STATES,
                *(("h",) if integral.tracks_height else ()),
                *integral.integrator_names,
            )
        if internal is not None:
            expected = (*expected, *internal.states)
        if tuple(gains.states) != expected:
            raise LawError(
                f"gains are for states {gains.states} but the integral spec and internal "
                f"model imply {expected}: design the gains with the same IntegralSpec"
            )
        self.agent_id = agent_id
        self.gains = gains
        self.trim = trim
        self.limits = limits
        self.policy = neighbour_policy
        self.integral = integral
        self.lateral = lateral
        self._lat_z = None if lateral is None else lateral.initial_loop_state()
        self._n = len(expected)
        self._p = 0 if integral is None else len(integral.outputs)
        self.internal = internal
        self._eta = np.zeros(0 if internal is None else internal.n_states)
        end = self._n - self._eta.size  # integrators sit just before the internal states
        self._own_integrator_gain = gains.own[:, end - self._p : end]
        self._z = np.zeros(self._p)
        self._refs = {"height": trim.height0_m, "airspeed": trim.airspeed0_mps}
        self._t_last: float | None = None
        self._shared = np.zeros(self._n)
        self._memory: dict[int, NeighbourSample] = {}

    # ------------------------------------------------------------------ state
    @property
    def neighbours(self) -> tuple[int, ...]:
        return self.gains.neighbours

    @property
    def shared_size(self) -> int:
        """Length of the shared vector: the number of gain states."""
        return self._n

    @property
    def tracked(self) -> frozenset[str]:
        """References the law integrates ("height", "airspeed"); empty without integral action."""
        return frozenset(() if self.integral is None else self.integral.outputs)

    @property
    def integrators(self) -> np.ndarray:
        """Integrator states, in the order of the spec's outputs [m s, m]."""
        return self._z.copy()

    @property
    def references(self) -> tuple[float, float]:
        """(height [m], airspeed [m/s]) references."""
        return self._refs["height"], self._refs["airspeed"]

    def set_reference(
        self, height_m: float | None = None, airspeed_mps: float | None = None
    ) -> None:
        """Set absolute references; None leaves one unchanged.

        Raises
        ------
        LawError
            A reference for an output this law does not integrate.
        """
        outputs = () if self.integral is None else self.integral.outputs
        for name, value in (("height", height_m), ("airspeed", airspeed_mps)):
            if value is None:
                continue
            if name not in outputs:
                raise LawError(
                    f"this law has no {name} integrator: design with "
                    f"IntegralSpec(outputs=(..., {name!r})) to track {name}"
                )
            self._refs[name] = float(value)

    def shared_vector(self) -> np.ndarray:
        """The augmented deviation state at the last update (what neighbours need), float64."""
        return self._shared.copy()

    # ------------------------------------------------------------ neighbours
    def _neighbour_sum(
        self, t_s: float, samples: Mapping[int, NeighbourSample]
    ) -> tuple[np.ndarray, tuple[int, ...], tuple[int, ...], tuple[int, ...]]:
        return neighbour_sum(self.policy, self.gains, self._memory, t_s, samples)

    # --------------------------------------------------------------- update
    def step(self, tick: Tick) -> ControlOutput:
        """The interface call: :meth:`update` with the tick's references.

        The references of outputs the law does not integrate are ignored. The
        output's ``detail`` is the :class:`Command` (saturation, neighbour use).
        """
        refs = self._refs
        if self._p:
            for name in self.integral.outputs:  # type: ignore[union-attr]
                refs[name] = float(tick.references[0 if name == "height" else 1])
        cmd = self.update(tick.t_s, tick.own, tick.neighbours)
        return ControlOutput(
            ControlCommand(cmd.elevator_rad, cmd.throttle, cmd.aileron_rad, cmd.rudder_rad),
            self._shared, cmd)

    def _state(self, own: OwnMeasurement, z: np.ndarray) -> np.ndarray:
        tr = self.trim
        x = [own.u_mps - tr.u0_mps, own.w_mps - tr.w0_mps, own.q_rps, own.theta_rad - tr.theta0_rad]
        if self.integral is not None and self.integral.tracks_height:
            x.append(own.height_m - tr.height0_m)
        return np.concatenate([np.array(x, dtype=float), z, self._eta])

    def _errors(self, own: OwnMeasurement) -> np.ndarray:
        if self.integral is None:
            return np.zeros(0)
        measured = {"height": own.height_m, "airspeed": own.airspeed_mps}
        return np.array([measured[o] - self._refs[o] for o in self.integral.outputs])

    def _absolute(self, delta: np.ndarray) -> tuple[float, float]:
        return self.trim.elevator0_rad + float(delta[0]), self.trim.throttle0 + float(delta[1])

    def _checked_time(self, t_s: float, own: OwnMeasurement) -> float:
        """``t_s`` as a float after checking the clock and the measurement (LawError)."""
        t_s = float(t_s)
        if self._t_last is not None and t_s < self._t_last:
            raise LawError(
                f"time went back from {self._t_last} s to {t_s} s: "
                "pass a monotonic clock to update()"
            )
        values = ((f.name, getattr(own, f.name)) for f in fields(own))
        bad = [name for name, v in values if v is not None and not math.isfinite(v)]
        if bad or not math.isfinite(t_s):
            raise LawError(
                f"non-finite input to agent {self.agent_id}'s law ({', '.join(bad) or 't_s'}): "
                "check the state estimate before calling update()"
            )
        return t_s

    def update(
        self, t_s: float, own: OwnMeasurement, neighbours: Mapping[int, NeighbourSample]
    ) -> Command:
        """Controls at time ``t_s`` [s] from the own measurement and the neighbour samples at hand.

        Samples from agents that are not neighbours in the graph are ignored.

        Raises
        ------
        LawError
            ``t_s`` earlier than the previous call, a non-finite measurement,
            or a neighbour vector of the wrong size.
        """
        t_s = self._checked_time(t_s, own)
        dt = 0.0 if self._t_last is None else t_s - self._t_last
        total, used, held, dropped = self._neighbour_sum(t_s, neighbours)
        lim = self.limits
        errors = self._errors(own)

        def command(z: np.ndarray) -> tuple[np.ndarray, float, float]:
            x = self._state(own, z)
            delta = -self.gains.own @ x - self.gains.neighbour @ total
            return (x, *self._absolute(delta))

        z = self._z
        if self._p:
            _, elev, thr = command(z)  # what the actuators get if z is held
            at_upper = (elev > lim.elevator_max_rad, thr > lim.throttle_max)
            at_lower = (elev < lim.elevator_min_rad, thr < lim.throttle_min)
            z = conditional_integration(
                z, errors, dt, self._own_integrator_gain, at_upper, at_lower
            )
        x, elev, thr = command(z)
        elev_sat, elev_clip = _clip(elev, lim.elevator_min_rad, lim.elevator_max_rad)
        thr_sat, thr_clip = _clip(thr, lim.throttle_min, lim.throttle_max)
        lat = np.zeros(2) if self.lateral is None else self.lateral.control(own, self._lat_z)
        ail, ail_clip = _clip(
            self.trim.aileron0_rad + float(lat[0]), lim.aileron_min_rad, lim.aileron_max_rad
        )
        rud, rud_clip = _clip(
            self.trim.rudder0_rad + float(lat[1]), lim.rudder_min_rad, lim.rudder_max_rad
        )
        if self.lateral is not None and self._lat_z is not None:
            self._lat_z = self.lateral.advance(self._lat_z, np.array(
                [ail - self.trim.aileron0_rad, rud - self.trim.rudder0_rad]))
        self._z = z
        self._shared = x
        self._t_last = t_s
        if self.internal is not None:  # what the actuators were sent, as deviations
            sent = np.array([elev_sat - self.trim.elevator0_rad, thr_sat - self.trim.throttle0])
            self._eta = self.internal.Phi @ self._eta + self.internal.Gamma @ sent
        return Command(
            elevator_rad=elev_sat,
            throttle=thr_sat,
            aileron_rad=ail,
            rudder_rad=rud,
            elevator_unsaturated_rad=elev,
            throttle_unsaturated=thr,
            elevator_saturated=elev_clip,
            throttle_saturated=thr_clip,
            aileron_saturated=ail_clip,
            rudder_saturated=rud_clip,
            neighbours_used=used,
            neighbours_held=held,
            neighbours_dropped=dropped,
        )
