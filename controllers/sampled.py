"""Sampled-data closed loop of a formation with a command delay: spectral radius, delay margin.

The loop flown is digital: at ``t_k = k T`` (``T = 1 / control_hz``) every
agent computes its command from the state it measures at ``t_k`` and from its
neighbours' shared vectors; the command is applied, held (zero-order hold),
over ``[t_k + d, t_{k+1} + d)``, where ``d >= 0`` is the command delay (it
may exceed one period). With ``d = l T + tau``, ``0 <= tau < T``, the
continuous plant ``s' = A s + B u`` sampled at the ticks is exactly
(the fractional-delay discretisation of Astrom & Wittenmark)::

    s_{k+1} = Phi s_k + Gamma_after u_{k-l} + Gamma_before u_{k-l-1}

    Phi = e^{A T},  Gamma_after = int_0^{T - tau} e^{A r} dr B,
    Gamma_before = e^{A (T - tau)} int_0^{tau} e^{A r} dr B

(``Gamma_before`` is the part of the period before the new command lands,
:func:`delayed_zoh`). The agent's lifted discrete state is
``xi = [s; zeta; u_{k-1}; ...; u_{k-L}]``: the plant states (with optional
first-order actuator states, :func:`with_actuators`), the law's own
integrators when they are integrated by the law (``zeta_k = z_{k-1}``,
rectangle rule ``z_k = z_{k-1} + T C s_k`` as :class:`controllers.law.AgentLaw`
does) and the commands still in flight (``L = l + (tau > 0)``).

Neighbour timing (:data:`NEIGHBOUR_TIMINGS`): ``"fresh"`` uses the
neighbours' vectors of ``t_k``; ``"one_tick_old"`` those of ``t_{k-1}``, as the
simulation loop has them (vectors sent at ``t_{k-1}`` arrive for tick k).

Distributed gains act as ``u_i = -G_own v_i - G_nbr sum_{j in N(i)} v_j`` on the
law's vector v (:class:`controllers.distributed.LocalGains`). On identical
agents coupled through a symmetric adjacency A(G) the formation splits into
one block per eigenvalue mu of A(G) (``u = -G_own v_k - mu G_nbr v_{k-delta}``),
so its spectral radius is the largest over the distinct mu
(:func:`spectral_radius`); :func:`formation_transition` builds the dense
formation matrix to check that.

The delay margin (:func:`delay_margin`) is the smallest command delay above
the design's own (0 for a continuous-time design) at which the spectral
radius reaches 1 (scanned, then bisected): the loop is stable for every delay
between that and the lower end of the interval (0 unless the design assumed
a delay).

Examples
--------
>>> import numpy as np
>>> zoh = delayed_zoh(np.zeros((1, 1)), np.ones((1, 1)), 0.1, 0.03)
>>> round(float(zoh.Gamma_after[0, 0]), 12), round(float(zoh.Gamma_before[0, 0]), 12)
(0.07, 0.03)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from controllers.errors import DesignParameterError

__all__ = [
    "INTEGRATOR_MODES",
    "NEIGHBOUR_TIMINGS",
    "DelayMargin",
    "DelayedZoh",
    "FormationTiming",
    "InternalModel",
    "SampledAgent",
    "block_transition",
    "delay_margin",
    "delayed_zoh",
    "expm_small",
    "formation_transition",
    "sampled_agent",
    "simulate_delayed_formation",
    "spectral_radius",
    "with_actuators",
]

#: How the neighbours' vectors used at tick k were sampled.
NEIGHBOUR_TIMINGS: tuple[str, ...] = ("fresh", "one_tick_old")
#: How integrator states of a law vector are modelled: integrated by the law at
#: the ticks (rectangle rule, as the flown law) or as continuous plant states.
INTEGRATOR_MODES: tuple[str, ...] = ("law", "continuous")
#: Relative tolerance of the delay-margin bisection.
_MARGIN_RTOL = 1e-6


@dataclass(frozen=True)
class FormationTiming:
    """Rate, command delay and neighbour timing of a digital formation loop.

    Attributes
    ----------
    control_hz
        Control rate [Hz].
    delay_s
        Command delay d [s]: the command of ``t_k`` acts over ``[t_k + d, t_{k+1} + d)``.
    neighbours
        ``"fresh"`` or ``"one_tick_old"`` (:data:`NEIGHBOUR_TIMINGS`).
    """

    control_hz: float
    delay_s: float = 0.0
    neighbours: str = "one_tick_old"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.control_hz) and self.control_hz > 0.0):
            raise DesignParameterError(f"control rate must be positive, got {self.control_hz} Hz")
        if not (np.isfinite(self.delay_s) and self.delay_s >= 0.0):
            raise DesignParameterError(
                f"command delay must be finite and >= 0, got {self.delay_s} s"
            )
        if self.neighbours not in NEIGHBOUR_TIMINGS:
            raise DesignParameterError(
                f"unknown neighbour timing {self.neighbours!r}; choose one of {NEIGHBOUR_TIMINGS}"
            )

    @property
    def period_s(self) -> float:
        """Control period T [s]."""
        return 1.0 / float(self.control_hz)

    def with_delay(self, delay_s: float) -> FormationTiming:
        return FormationTiming(self.control_hz, float(delay_s), self.neighbours)


def with_actuators(
    A: np.ndarray, B: np.ndarray, time_constants_s: Sequence[float] | None
) -> tuple[np.ndarray, np.ndarray]:
    """Plant with a first-order lag ``delta' = (u - delta) / tau_j`` in front of each input j.

    ``tau_j = 0`` (or ``None`` for all) leaves input j ideal. The lag states are
    appended after the plant states in input order; B then drives them only.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if time_constants_s is None:
        return A.copy(), B.copy()
    taus = [float(t) for t in time_constants_s]
    m = B.shape[1]
    if len(taus) != m or any(not (np.isfinite(t) and t >= 0.0) for t in taus):
        raise DesignParameterError(
            f"give one actuator time constant >= 0 s per input ({m}), got {taus}"
        )
    lagged = [j for j, t in enumerate(taus) if t > 0.0]
    n, q = A.shape[0], len(lagged)
    A_a = np.zeros((n + q, n + q))
    B_a = np.zeros((n + q, m))
    A_a[:n, :n] = A
    B_a[:n] = B
    for k, j in enumerate(lagged):
        A_a[:n, n + k] = B[:, j]
        B_a[:n, j] = 0.0
        A_a[n + k, n + k] = -1.0 / taus[j]
        B_a[n + k, j] = 1.0 / taus[j]
    return A_a, B_a


@dataclass(frozen=True)
class DelayedZoh:
    """Exact sampling of ``s' = A s + B u`` with a held, delayed command (module docstring).

    Attributes
    ----------
    Phi
        ``e^{A T}``.
    Gamma_after, Gamma_before
        Input matrices of ``u_{k-l}`` and ``u_{k-l-1}``.
    whole_ticks
        l, the whole periods in the delay.
    fraction_s
        tau, the rest of the delay [s].
    """

    Phi: np.ndarray
    Gamma_after: np.ndarray
    Gamma_before: np.ndarray
    whole_ticks: int
    fraction_s: float


#: Taylor terms of :func:`expm_small` after scaling to a 1-norm <= 1/2 (error < 1e-17 per term).
_TAYLOR_TERMS = 18


def expm_small(M: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small matrix by scaling and squaring of a Taylor series.

    Agrees with :func:`scipy.linalg.expm` to ~1e-14 relative on the loop's
    matrices. It exists for speed: the margin search takes thousands of 6x6 to
    20x20 exponentials, and scipy's Pade routine (BLAS calls) costs 4-10 ms
    each on a loaded multi-threaded BLAS where this costs ~0.05 ms.
    """
    M = np.asarray(M, dtype=float)
    norm = float(np.max(np.sum(np.abs(M), axis=0), initial=0.0))
    squarings = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0.5 else 0
    X = M / 2.0**squarings
    term = np.eye(M.shape[0])
    total = term.copy()
    for k in range(1, _TAYLOR_TERMS + 1):
        term = term @ X / k
        total = total + term
    for _ in range(squarings):
        total = total @ total
    return total


def _zoh(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = A * h
    block[:n, n:] = B * h
    e = expm_small(block)
    return e[:n, :n], e[:n, n:]


def delayed_zoh(A: np.ndarray, B: np.ndarray, period_s: float, delay_s: float) -> DelayedZoh:
    """Fractional-delay discretisation of (A, B) at period T with command delay d."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    T = float(period_s)
    ticks = int(np.floor(delay_s / T + 1e-12))
    tau = max(0.0, float(delay_s) - ticks * T)
    if tau < 1e-12 * T:
        tau = 0.0
    phi_late, gamma_after = _zoh(A, B, T - tau)
    phi_early, gamma_early = _zoh(A, B, tau)
    return DelayedZoh(
        Phi=phi_late @ phi_early,
        Gamma_after=gamma_after,
        Gamma_before=phi_late @ gamma_early,
        whole_ticks=ticks,
        fraction_s=tau,
    )


@dataclass(frozen=True)
class InternalModel:
    """States a law propagates itself from its own commands: ``eta_{k+1} = Phi eta_k + Gamma du_k``.

    For a design on a model with actuator lags and a command delay, eta holds
    the law's estimate of the actuator positions and the commands still in
    flight (they are not measured); ``du_k`` is the command deviation the law
    sent at tick k. The law appends eta to its vector (after its integrators).

    Attributes
    ----------
    Phi, Gamma
        Transition (q x q) and input (q x m) matrices, per control period.
    states
        Names of the q states.
    """

    Phi: np.ndarray
    Gamma: np.ndarray
    states: tuple[str, ...]

    def __post_init__(self) -> None:
        q = len(self.states)
        if np.shape(self.Phi) != (q, q) or np.shape(self.Gamma)[0] != q:
            raise DesignParameterError(
                f"internal model needs Phi {q}x{q} and Gamma {q}xm for states {self.states}, "
                f"got {np.shape(self.Phi)} and {np.shape(self.Gamma)}"
            )

    @property
    def n_states(self) -> int:
        return len(self.states)


@dataclass(frozen=True)
class SampledAgent:
    """One agent's lifted discrete model ``xi_{k+1} = Phi xi_k + Gamma u_k``.

    Attributes
    ----------
    Phi, Gamma
        Lifted transition and input matrices;
        ``xi = [s; zeta; eta; u_{k-1}; ...; u_{k-L}]`` (eta: the law's :class:`InternalModel`).
    S
        The law's vector from the lifted state, ``v_k = S xi_k = [s_law; z; eta]``.
    n_plant
        Continuous states s (plant, h, continuous integrators, actuator lags).
    n_integrators
        Law integrators zeta.
    n_buffer
        Commands in flight, L (inputs each).
    timing
        The loop it samples.
    """

    Phi: np.ndarray
    Gamma: np.ndarray
    S: np.ndarray
    n_plant: int
    n_integrators: int
    n_buffer: int
    timing: FormationTiming

    @property
    def n_states(self) -> int:
        return self.Phi.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.Gamma.shape[1]


def sampled_agent(
    A: np.ndarray,
    B: np.ndarray,
    timing: FormationTiming,
    *,
    law_states: int | None = None,
    integrator_rows: np.ndarray | None = None,
    internal: InternalModel | None = None,
) -> SampledAgent:
    """Lift the continuous agent (A, B) into the loop of ``timing``.

    Parameters
    ----------
    A, B
        Continuous model of the states s (plant, actuators, continuous integrators).
    timing
        Rate, command delay and neighbour timing.
    law_states
        How many leading states of s the law's vector carries (default all).
    integrator_rows
        C (p x n_s): the law integrates ``z_k = z_{k-1} + T C s_k`` and appends z
        to its vector (None: no law integrators).
    internal
        States the law propagates from its own commands (appended after z).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n, m = B.shape
    T = timing.period_s
    zoh = delayed_zoh(A, B, T, timing.delay_s)
    C = np.zeros((0, n)) if integrator_rows is None else np.atleast_2d(integrator_rows)
    p = C.shape[0]
    q = 0 if internal is None else internal.n_states
    L = zoh.whole_ticks + (1 if zoh.fraction_s > 0.0 else 0)
    buf = n + p + q  # first column of the commands in flight
    size = buf + L * m
    Phi = np.zeros((size, size))
    Gamma = np.zeros((size, m))
    Phi[:n, :n] = zoh.Phi
    Phi[n : n + p, :n] = T * C
    Phi[n : n + p, n : n + p] = np.eye(p)
    if internal is not None:
        Phi[n + p : buf, n + p : buf] = internal.Phi
        Gamma[n + p : buf] = internal.Gamma
    l = zoh.whole_ticks  # noqa: E741 (the delay's whole ticks, as in the docstring)

    def put(lag: int, gamma: np.ndarray) -> None:  # gamma multiplies u_{k-lag}
        if lag == 0:
            Gamma[:n] += gamma
        else:
            Phi[:n, buf + (lag - 1) * m : buf + lag * m] += gamma

    put(l, zoh.Gamma_after)
    if zoh.fraction_s > 0.0:
        put(l + 1, zoh.Gamma_before)
    if L:
        Gamma[buf : buf + m] = np.eye(m)
        for j in range(1, L):
            Phi[buf + j * m : buf + (j + 1) * m, buf + (j - 1) * m : buf + j * m] = np.eye(m)
    n_law = n if law_states is None else int(law_states)
    S = np.zeros((n_law + p + q, size))
    S[:n_law, :n_law] = np.eye(n_law)
    S[n_law : n_law + p, :n] = T * C  # z_k = zeta_k + T C s_k
    S[n_law : n_law + p, n : n + p] = np.eye(p)
    S[n_law + p :, n + p : buf] = np.eye(q)
    return SampledAgent(Phi, Gamma, S, n, p, L, timing)


def block_transition(
    agent: SampledAgent, own_gain: np.ndarray, neighbour_gain: np.ndarray, mu: float
) -> np.ndarray:
    """Transition matrix of the formation's block for adjacency eigenvalue ``mu``.

    ``u_k = -own_gain v_k - mu neighbour_gain v_{k-delta}`` with delta 0 (fresh) or
    1 (one tick old, the state then carries ``w_k = v_{k-1}``).
    """
    Phi, Gamma, S = agent.Phi, agent.Gamma, agent.S
    own = np.asarray(own_gain, dtype=float) @ S
    nbr = float(mu) * np.asarray(neighbour_gain, dtype=float)
    if agent.timing.neighbours == "fresh":
        return Phi - Gamma @ (own + nbr @ S)
    n, nv = agent.n_states, S.shape[0]
    F = np.zeros((n + nv, n + nv))
    F[:n, :n] = Phi - Gamma @ own
    F[:n, n:] = -Gamma @ nbr
    F[n:, :n] = S
    return F


def _distinct(values: np.ndarray) -> np.ndarray:
    return np.unique(np.round(np.asarray(values, dtype=float), 12))


def spectral_radius(
    agent: SampledAgent,
    own_gain: np.ndarray,
    neighbour_gain: np.ndarray,
    adjacency_eigenvalues: np.ndarray,
) -> float:
    """Largest |eigenvalue| of the sampled formation (< 1: asymptotically stable)."""
    return max(
        float(np.max(np.abs(np.linalg.eigvals(block_transition(agent, own_gain,
                                                                neighbour_gain, mu)))))
        for mu in _distinct(adjacency_eigenvalues)
    )


def formation_transition(
    agent: SampledAgent,
    own_gain: np.ndarray,
    neighbour_gain: np.ndarray,
    adjacency: np.ndarray,
) -> np.ndarray:
    """Dense transition matrix of the whole formation (for moderate N; checks the blocks)."""
    adj = np.asarray(adjacency, dtype=float)
    eye = np.eye(adj.shape[0])
    Phi = np.kron(eye, agent.Phi)
    Gamma = np.kron(eye, agent.Gamma)
    S = np.kron(eye, agent.S)
    own = np.kron(eye, np.asarray(own_gain, dtype=float)) @ S
    nbr = np.kron(adj, np.asarray(neighbour_gain, dtype=float))
    if agent.timing.neighbours == "fresh":
        return Phi - Gamma @ (own + nbr @ S)
    n, nv = Phi.shape[0], S.shape[0]
    F = np.zeros((n + nv, n + nv))
    F[:n, :n] = Phi - Gamma @ own
    F[:n, n:] = -Gamma @ nbr
    F[n:, :n] = S
    return F


@dataclass(frozen=True)
class DelayMargin:
    """Result of :func:`delay_margin`.

    Attributes
    ----------
    delay_margin_s
        Upper end of the interval of stable delays around the reference delay
        [s]: the smallest delay above it with spectral radius >= 1. 0 when the
        loop is unstable at the reference delay; ``max_delay_s`` when no loss
        of stability was found below it.
    min_stable_delay_s
        Lower end of that interval [s] (0 when the loop is stable down to no delay).
    found
        Whether the upper end is a loss of stability (not the search limit).
    spectral_radius_reference
        Spectral radius at the reference delay.
    """

    delay_margin_s: float
    min_stable_delay_s: float
    found: bool
    spectral_radius_reference: float


def _crossing(rho: Callable[[float], float], start: float, stop: float, step: float,
              tol: float) -> float | None:
    """First delay from ``start`` towards ``stop`` with rho >= 1, bisected; None if none."""
    direction = 1.0 if stop > start else -1.0
    inside = start
    n_steps = int(np.ceil(abs(stop - start) / step - 1e-9))
    for k in range(1, n_steps + 1):
        probe = start + direction * min(k * step, abs(stop - start))
        if rho(probe) >= 1.0:
            outside = probe
            while abs(outside - inside) > tol:
                mid = 0.5 * (inside + outside)
                inside, outside = (mid, outside) if rho(mid) < 1.0 else (inside, mid)
            return inside
        inside = probe
    return None


def delay_margin(
    A: np.ndarray,
    B: np.ndarray,
    own_gain: np.ndarray,
    neighbour_gain: np.ndarray,
    adjacency_eigenvalues: np.ndarray,
    timing: FormationTiming,
    *,
    law_states: int | None = None,
    integrator_rows: np.ndarray | None = None,
    internal: InternalModel | None = None,
    reference_delay_s: float = 0.0,
    max_delay_s: float | None = None,
    scan_step_s: float | None = None,
) -> DelayMargin:
    """Interval of command delays around ``reference_delay_s`` that keep the formation stable.

    ``timing.delay_s`` is ignored (the delay is what is searched). The
    reference is the delay a design assumed (0 for a continuous-time design).
    The scan runs up to ``reference + max_delay_s`` (default 4 T) and down to 0
    in steps of ``scan_step_s`` (default T / 50), and bisects each first crossing
    of 1 to 1e-6 T.
    """
    T = timing.period_s
    top = float(reference_delay_s) + (4.0 * T if max_delay_s is None else float(max_delay_s))
    step = T / 50.0 if scan_step_s is None else float(scan_step_s)

    def rho(d: float) -> float:
        agent = sampled_agent(A, B, timing.with_delay(d), law_states=law_states,
                              integrator_rows=integrator_rows, internal=internal)
        return spectral_radius(agent, own_gain, neighbour_gain, adjacency_eigenvalues)

    ref = float(reference_delay_s)
    rho_ref = rho(ref)
    if rho_ref >= 1.0:
        return DelayMargin(0.0, ref, True, rho_ref)
    tol = _MARGIN_RTOL * T
    upper = _crossing(rho, ref, top, step, tol)
    lower = _crossing(rho, ref, 0.0, step, tol) if ref > 0.0 else None
    return DelayMargin(top if upper is None else upper, 0.0 if lower is None else lower,
                       upper is not None, rho_ref)


def simulate_delayed_formation(
    A: np.ndarray,
    B: np.ndarray,
    own_gain: np.ndarray,
    neighbour_gain: np.ndarray,
    adjacency: np.ndarray,
    timing: FormationTiming,
    x0: np.ndarray,
    duration_s: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Time-domain simulation of the delayed digital formation, independent of the lifting.

    The continuous formation ``x_i' = A x_i + B u_i`` is integrated with an
    adaptive Runge-Kutta method (rtol 1e-10) between the instants where a
    command is computed (the ticks) or lands (a tick plus d); each agent
    computes ``u_i = -own_gain x_i - neighbour_gain sum_j x_j`` from its
    state at the tick and its neighbours' states at the tick (fresh) or at
    the tick before (one tick old). Commands are zero before the first lands.

    Returns
    -------
    tuple of numpy.ndarray
        Tick times (K,) [s] and the states at the ticks (K, N, n).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    adj = np.asarray(adjacency, dtype=float)
    own, nbr = np.asarray(own_gain, dtype=float), np.asarray(neighbour_gain, dtype=float)
    N, n, m = adj.shape[0], A.shape[0], B.shape[1]
    T, d = timing.period_s, timing.delay_s
    x = np.array(x0, dtype=float).reshape(N, n)
    u_now = np.zeros((N, m))
    pending: list[tuple[float, np.ndarray]] = []
    previous = x.copy()
    n_ticks = round(duration_s / T)
    times, out = [], []

    def rhs(_t: float, y: np.ndarray, u: np.ndarray) -> np.ndarray:
        return (y.reshape(N, n) @ A.T + u @ B.T).ravel()

    for k in range(n_ticks + 1):
        t_k = k * T
        times.append(t_k)
        out.append(x.copy())
        shared = x if timing.neighbours == "fresh" else previous
        pending.append((t_k + d, -x @ own.T - (adj @ shared) @ nbr.T))
        previous = x.copy()
        t, t_next = t_k, t_k + T
        while True:
            while pending and pending[0][0] <= t + 1e-12 * T:
                u_now = pending.pop(0)[1]
            stop = min(t_next, pending[0][0]) if pending else t_next
            if stop > t:
                sol = solve_ivp(rhs, (t, stop), x.ravel(), args=(u_now,), rtol=1e-10,
                                atol=1e-12, method="RK45")
                x = sol.y[:, -1].reshape(N, n)
                t = stop
            if t >= t_next - 1e-12 * T:
                break
    return np.array(times), np.array(out)
