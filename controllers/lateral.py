"""Wings-level regulator designed for the sampled loop it runs in.

The regulator holds the aircraft's lateral state ``x = (v, p, r, phi)``
(deviations from trim [m/s, rad/s, rad/s, rad]; ``v`` the air-relative
lateral velocity V sin(beta) when the measurement has it, so that in a steady
crosswind the aircraft crabs with zero sideslip) at zero with the aileron
and rudder (``c``, deviations from trim [rad]). It is designed in discrete
time at the control rate on the lateral model ``x_dot = A x + B delta`` the
caller passes in, with what really lies between a command and the
aircraft (:class:`LoopTiming`):

- the command is computed from the state sampled at ``t_k`` and held (ZOH)
  over the control period ``T = 1 / control_hz``, which the plant integrates
  in ``N = physics_hz / control_hz`` physics steps of ``h = T / N``;
- the loop can hold a command ``command_delay_steps`` whole physics steps
  before the plant receives it (the scenario's ``controller.command_delay_s``);
- the plant can take a received command in a fraction ``delay_steps`` of a
  physics step late (0 on the native plant; on JSBSim, whose flight controls
  run after its integrator, half a step: the plant's effective delay,
  ``xrae_jsbsim.plants.actuators.COMMAND_DELAY_STEPS``): over each physics
  step the first ``delay_steps h`` are integrated with the previous step's
  surfaces, the rest with the new ones (exact zero-order-hold pieces);
- the surfaces can follow the command through first-order servos discretised
  as JSBSim's ``<actuator><lag>`` filter does (Tustin):
  ``a_n+1 = ca (c_n+1 + c_n) + cb a_n``, ``ca = h w / (2 + h w)``,
  ``cb = (2 - h w) / (2 + h w)`` for a lag of ``w`` [1/s].

The physics-step model (``c2d`` with zero-order hold at ``h``, python-control)
is composed over the N steps of a period into ``s_k+1 = Ad s_k + Bd c_k`` with
``s = (x, z)``: ``z`` are the loop's own states (the surfaces' positions and
the servos' last inputs, or the previous step's command, and the commands still
in flight). They depend only on the commands, so the regulator carries them
itself (:meth:`LateralRegulator.advance`), exactly in the linear range. The
gain comes from ``dlqr(Ad, Bd, Q, R)``, ``c = -K s``, with Bryson-rule weights
(:data:`DEFAULT_MAX_STATE`, :data:`DEFAULT_MAX_INPUT_RAD`) that give a bank
loop of about 7 1/s for the X-RAE1 at 30 m/s: slower than its open-loop roll
mode (-25.1 1/s), fast against the 40 Hz control rate.

Examples
--------
>>> import numpy as np
>>> A = np.array([[-0.9, -2.6, -29.9, 9.77], [-4.35, -26.0, 12.3, 0.0],
...               [0.88, -3.39, -1.38, 0.0], [0.0, 1.0, -0.086, 0.0]])
>>> B = np.array([[2.0, 5.1], [177.0, -2.4], [6.8, -33.6], [0.0, 0.0]])
>>> reg = LateralRegulator.design(A, B, LoopTiming(40.0, 120.0, delay_steps=0.5))
>>> bool(reg.spectral_radius < 1.0), reg.loop_states
(True, ('aileron_cmd_prev', 'rudder_cmd_prev'))
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from controllers.errors import LawError
from controllers.sampled import FormationTiming

__all__ = [
    "DEFAULT_MAX_INPUT_RAD",
    "DEFAULT_MAX_STATE",
    "LATERAL_INPUTS",
    "LATERAL_STATES",
    "LateralMeasurement",
    "LateralRegulator",
    "LoopTiming",
    "sampled_lateral_model",
    "tustin_lag_coefficients",
]

#: Lateral states and inputs of :class:`LateralRegulator`, in order.
LATERAL_STATES: tuple[str, ...] = ("v", "p", "r", "phi")
LATERAL_INPUTS: tuple[str, ...] = ("aileron", "rudder")

#: Bryson-rule state excursions of the default weights Q = diag(1 / x_max^2):
#: v 5 m/s (sideslip velocity: weak, the yaw damping and bank carry the loop), p 2 rad/s,
#: r 1 rad/s, phi 0.2 rad (11.5 deg).
DEFAULT_MAX_STATE: tuple[float, float, float, float] = (5.0, 2.0, 1.0, 0.2)
#: Bryson-rule input excursions of R = diag(1 / c_max^2) when no R is given [rad]:
#: 20 deg. The testbed passes the aircraft's surface limits instead
#: (xrae_jsbsim.analysis.lateral_design.design).
DEFAULT_MAX_INPUT_RAD: tuple[float, float] = (math.radians(20.0), math.radians(20.0))


class LateralMeasurement(Protocol):
    """What the regulator reads of a measurement (:class:`controllers.law.OwnMeasurement`)."""

    @property
    def lateral_v_mps(self) -> float: ...
    @property
    def p_rps(self) -> float: ...
    @property
    def r_rps(self) -> float: ...
    @property
    def phi_rad(self) -> float: ...


def tustin_lag_coefficients(lag_rps: float, dt_s: float) -> tuple[float, float]:
    """``(ca, cb)`` of JSBSim's actuator lag filter, lag ``lag_rps`` [1/s], step ``dt_s`` [s]."""
    denom = 2.0 + dt_s * lag_rps
    return dt_s * lag_rps / denom, (2.0 - dt_s * lag_rps) / denom


@dataclass(frozen=True)
class LoopTiming:
    """What lies between the regulator's command and the aircraft.

    Attributes
    ----------
    control_hz
        Control (sample) rate [Hz]; the command is held over a period.
    physics_hz
        Integration rate of the plant [Hz], a multiple of ``control_hz``.
    delay_steps
        The plant's own delay in taking a command [physics steps], 0 to 1: 0 (native)
        or 0.5 (JSBSim).
    servo_lag_rps
        First-order lag of the aileron and rudder servos [1/s]; None = ideal surfaces.
    command_delay_steps
        Whole physics steps the loop holds a command before the plant receives it.
    """

    control_hz: float
    physics_hz: float
    delay_steps: float = 0.0
    servo_lag_rps: tuple[float, float] | None = None
    command_delay_steps: int = 0

    def __post_init__(self) -> None:
        ratio = self.physics_hz / self.control_hz if self.control_hz > 0 else math.nan
        if not (ratio >= 1 and math.isclose(ratio, round(ratio))):
            raise LawError(f"physics rate {self.physics_hz:g} Hz must be a multiple of the "
                           f"control rate {self.control_hz:g} Hz")
        if not 0.0 <= self.delay_steps <= 1.0:
            raise LawError(f"delay_steps must be 0 to 1 physics step, got {self.delay_steps}")
        if not (isinstance(self.command_delay_steps, int) and self.command_delay_steps >= 0):
            raise LawError(f"command_delay_steps must be an integer >= 0, "
                           f"got {self.command_delay_steps!r}")
        if self.servo_lag_rps is not None and not all(w > 0 for w in self.servo_lag_rps):
            raise LawError(f"servo lags must be positive [1/s], got {self.servo_lag_rps}")

    @property
    def steps_per_period(self) -> int:
        """Physics steps per control period."""
        return round(self.physics_hz / self.control_hz)

    @property
    def delay_s(self) -> float:
        """Command delay from the state to the plant's effective response [s]: both parts."""
        return (self.command_delay_steps + self.delay_steps) / self.physics_hz

    def formation(self, neighbours: str = "one_tick_old") -> FormationTiming:
        """The same loop as :mod:`controllers.sampled` describes a formation's.

        :class:`FormationTiming` is the control rate and the whole delay in
        seconds, with the neighbour vectors' timing; this class adds what the
        physics-step model needs (the physics rate, the delay split into the
        loop's whole steps and the plant's fraction, the servos' Tustin lags).
        """
        return FormationTiming(self.control_hz, self.delay_s, neighbours)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return {"control_hz": self.control_hz, "physics_hz": self.physics_hz,
                "delay_steps": self.delay_steps,
                "command_delay_steps": self.command_delay_steps,
                "servo_lag_rps": None if self.servo_lag_rps is None else list(self.servo_lag_rps)}


def _zoh(A: np.ndarray, B: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order hold (Phi, Gamma) over ``dt_s`` [s] (python-control ``c2d``)."""
    import control as ct  # here, not at the top: see controllers/lqr.py

    if dt_s <= 0.0:
        return np.eye(A.shape[0]), np.zeros_like(B)
    sysd = ct.c2d(ct.ss(A, B, np.eye(A.shape[0]), np.zeros_like(B)), dt_s, "zoh")
    return np.asarray(sysd.A), np.asarray(sysd.B)


_Surfaces = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]


def _surfaces(timing: LoopTiming, h: float) -> _Surfaces:
    """Surface path of one physics step from the received command y.

    Returns (F, G, C, D, P, names): states za' = F za + G y, this step's
    surfaces a = C za + D y, the previous step's surfaces P za.
    """
    I2, Z2 = np.eye(2), np.zeros((2, 2))
    if timing.servo_lag_rps is None:
        if timing.delay_steps == 0.0:
            e = np.zeros((2, 0))
            return np.zeros((0, 0)), e.T, e, I2, e, ()
        return Z2, I2, Z2, I2, I2, ("aileron_cmd_prev", "rudder_cmd_prev")
    coef = [tustin_lag_coefficients(w, h) for w in timing.servo_lag_rps]
    ca, cb = np.diag([c[0] for c in coef]), np.diag([c[1] for c in coef])
    # Servo: a' = cb a + ca (y + y_prev); y_prev' = y. States (a, y_prev).
    return (np.block([[cb, ca], [Z2, Z2]]), np.vstack([ca, I2]), np.hstack([cb, ca]), ca,
            np.hstack([I2, Z2]),
            ("aileron_pos", "rudder_pos", "aileron_servo_in", "rudder_servo_in"))


def _physics_step(A: np.ndarray, B: np.ndarray, timing: LoopTiming
                  ) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """One physics step ``s' = M s + E c`` and the names of the loop states.

    ``s = (x, za, r)``: the surface path (:func:`_surfaces`) and the commands in
    flight ``r`` (``command_delay_steps`` of them, newest first). Over the step
    the first ``delay_steps h`` fly the previous surfaces, the rest the new ones.
    """
    h = 1.0 / timing.physics_hz
    frac, m = float(timing.delay_steps), timing.command_delay_steps
    Phi = _zoh(A, B, h)[0]
    Phi_late, Gam_late = _zoh(A, B, (1.0 - frac) * h)
    Gam_before = Phi_late @ _zoh(A, B, frac * h)[1]
    F, G, C, D, P, names = _surfaces(timing, h)
    # The commands in flight: r = (c_n-1, ..., c_n-m); the plant receives y = c_n-m.
    nr = 2 * m
    S, Er = np.eye(nr, k=-2), np.zeros((nr, 2))
    Cr, Dr = np.zeros((2, nr)), np.eye(2)
    if m:
        Er[:2], Cr[:, -2:], Dr = np.eye(2), np.eye(2), np.zeros((2, 2))
    na = F.shape[0]
    # x' = Phi x + Gam_before a_prev + Gam_late a;  a = C za + D (Cr r + Dr c)
    M = np.zeros((4 + na + nr, 4 + na + nr))
    M[:4, :4] = Phi
    M[:4, 4:4 + na] = Gam_before @ P + Gam_late @ C
    M[:4, 4 + na:] = Gam_late @ D @ Cr
    M[4:4 + na, 4:4 + na] = F
    M[4:4 + na, 4 + na:] = G @ Cr
    M[4 + na:, 4 + na:] = S
    E = np.vstack([Gam_late @ D @ Dr, G @ Dr, Er])
    sent = tuple(f"{s}_sent_{k}" for k in range(1, m + 1) for s in ("aileron", "rudder"))
    return M, E, names + sent


def sampled_lateral_model(A: np.ndarray, B: np.ndarray, timing: LoopTiming
                          ) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """The loop at the control rate: ``s_k+1 = Ad s_k + Bd c_k``, ``s = (x, z)``.

    Returns
    -------
    Ad, Bd, loop_states
        The sampled model and the names of the loop states ``z`` after
        ``v, p, r, phi`` (empty for ideal surfaces without delay).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if A.shape != (4, 4) or B.shape != (4, 2):
        raise LawError(
            f"lateral model must be 4x4 / 4x2 with states {LATERAL_STATES} and "
            f"inputs {LATERAL_INPUTS}, got {A.shape} / {B.shape}"
        )
    M, E, names = _physics_step(A, B, timing)
    Ad = np.eye(M.shape[0])
    Bd = np.zeros_like(E)
    for _ in range(timing.steps_per_period):
        Ad, Bd = M @ Ad, M @ Bd + E
    return Ad, Bd, names


@dataclass(frozen=True)
class LateralRegulator:
    """Sampled-data wings-level LQR: ``[aileron, rudder] = -K [x, z]`` (deviations from trim).

    Attributes
    ----------
    K
        Gain (2, 4 + nz) on ``(v, p, r, phi)`` and the loop states.
    Ad, Bd
        The sampled loop model it was designed on.
    timing
        The loop it was designed for.
    loop_states
        Names of ``z``.
    """

    K: np.ndarray
    Ad: np.ndarray = field(repr=False)
    Bd: np.ndarray = field(repr=False)
    timing: LoopTiming
    loop_states: tuple[str, ...] = ()

    @classmethod
    def design(
        cls,
        A_lat: np.ndarray,
        B_lat: np.ndarray,
        timing: LoopTiming,
        Q: np.ndarray | None = None,
        R: np.ndarray | None = None,
    ) -> LateralRegulator:
        """``dlqr`` on the sampled loop (module docstring).

        ``Q`` (4, 4) weighs ``v, p, r, phi`` (the loop states are not weighed),
        ``R`` (2, 2) the commands; defaults by Bryson's rule from
        :data:`DEFAULT_MAX_STATE` and :data:`DEFAULT_MAX_INPUT_RAD`.
        """
        Ad, Bd, names = sampled_lateral_model(A_lat, B_lat, timing)
        n = Ad.shape[0]
        q = (np.diag([1.0 / m**2 for m in DEFAULT_MAX_STATE]) if Q is None
             else np.asarray(Q, dtype=float))
        r = (np.diag([1.0 / m**2 for m in DEFAULT_MAX_INPUT_RAD]) if R is None
             else np.asarray(R, dtype=float))
        if q.shape != (4, 4) or r.shape != (2, 2):
            raise LawError(f"Q must be 4x4 and R 2x2, got {q.shape} and {r.shape}")
        Qa = np.zeros((n, n))
        Qa[:4, :4] = q
        import control as ct  # here, not at the top: see controllers/lqr.py

        try:
            K, _, _ = ct.dlqr(Ad, Bd, Qa, r)
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise LawError(f"discrete lateral LQR failed: {exc}; check that the lateral "
                           "model is stabilizable and the weights positive") from exc
        return cls(K=np.asarray(K, dtype=float), Ad=Ad, Bd=Bd, timing=timing, loop_states=names)

    # ------------------------------------------------------------- the loop
    @property
    def closed_loop_poles(self) -> np.ndarray:
        """Eigenvalues z of the sampled closed loop ``Ad - Bd K``, by decreasing |z|."""
        z = np.linalg.eigvals(self.Ad - self.Bd @ self.K)
        return z[np.argsort(-np.abs(z))]

    @property
    def spectral_radius(self) -> float:
        """Largest |z| of the sampled closed loop (stable below 1)."""
        return float(np.max(np.abs(self.closed_loop_poles)))

    @property
    def equivalent_abscissa(self) -> float:
        """Continuous-equivalent abscissa ``ln(spectral radius) * control_hz`` [1/s]."""
        return math.log(self.spectral_radius) * self.timing.control_hz

    def summary(self) -> dict[str, object]:
        """JSON-ready: timing, gain, poles (z and ln(z) control_hz), radius and abscissa."""
        z = self.closed_loop_poles
        s = np.log(z.astype(complex)) * self.timing.control_hz
        return {
            "timing": self.timing.as_dict(),
            "states": [*LATERAL_STATES, *self.loop_states],
            "inputs": list(LATERAL_INPUTS),
            "K": self.K.tolist(),
            "poles_z": [[float(p.real), float(p.imag)] for p in z],
            "poles_equivalent_1ps": [[float(p.real), float(p.imag)] for p in s],
            "spectral_radius": self.spectral_radius,
            "equivalent_abscissa_1ps": self.equivalent_abscissa,
        }

    # --------------------------------------------------------- in the law
    def initial_loop_state(self) -> np.ndarray:
        """Loop states at trim (zeros), for one agent."""
        return np.zeros(len(self.loop_states))

    def control(self, own: LateralMeasurement,
                loop_state: np.ndarray | None = None) -> np.ndarray:
        """Deviation ``[aileron, rudder]`` [rad] for the measured lateral state (trim: 0).

        ``own`` has ``lateral_v_mps`` (air-relative when measured: the loop
        holds sideslip, not the velocity over ground), ``p_rps, r_rps,
        phi_rad``; ``loop_state`` is the
        agent's ``z`` (:meth:`advance`), zeros when omitted.
        """
        x = np.array([own.lateral_v_mps, own.p_rps, own.r_rps, own.phi_rad])
        if self.loop_states:
            z = self.initial_loop_state() if loop_state is None else loop_state
            x = np.concatenate([x, z])
        return -self.K @ x

    def advance(self, loop_state: np.ndarray, command: np.ndarray) -> np.ndarray:
        """The loop states one period on, after ``command`` (deviation [rad], as applied)."""
        if not self.loop_states:
            return loop_state
        z = slice(4, None)
        return self.Ad[z, z] @ loop_state + self.Bd[z] @ np.asarray(command, dtype=float)
