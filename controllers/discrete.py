"""Theorem 4.1 in discrete time, on the agent model with actuator lags and the command delay.

Borrelli & Keviczky's construction holds for any identical decoupled
subsystems, so it also holds for the agent *as the digital loop sees it*:
the continuous aircraft (model (3), or a plant's linearization) with
first-order actuators ``delta' = (u - delta) / tau_j`` in front of its
inputs, sampled with ZOH at ``control_hz``, each command landing ``delay_s``
after the state it was computed from (:func:`controllers.sampled.sampled_agent`),
and, with integral action, the law's own integrators. The agent's vector is

    v = [u, w, q, theta, (h), z..., delta..., u_{k-1}, ..., u_{k-L}]

The plant states are measured. z is integrated by the law. The actuator
positions delta and the commands still in flight are the law's
:class:`~controllers.sampled.InternalModel`: the law propagates them itself
from its own commands.

Per tick the agent is ``v_{k+1} = Phi v_k + Gamma u_k``. The design then runs
the steps of :mod:`controllers.distributed` with the discrete ARE:

1. ``N_min = d_max + 1`` agents, ``Q~ = I (x) Q~_ii + (J - I) (x) Q~_ij``, ``R~ = I (x) R``;
   ``P_a`` solves the DARE, ``K_a = (R~ + Gamma~' P_a Gamma~)^-1 Gamma~' P_a Phi~``.
2. ``P = P_a11 + (N_min - 1) P_a12`` solves the single-agent DARE with
   ``Q1 = Q~_ii + (N_min - 1) Q~_ij``. The same holds for the gains:
   ``K = K_a11 + (N_min - 1) K_a12`` is that DARE's gain. Both are certified.
3. ``K12 = K_a12``, ``M = a I - b A(G)``, ``K~ = I (x) K - M (x) K12``. Agent i applies
   ``u_i = -(K - a K12) v_i - b K12 sum_j v_j``. On the complete N_min graph with
   a = N_min - 1, b = 1, K~ is K_a itself, as in continuous time.

Weights are per tick on v: Q~_ii and Q~_ij on u, w, q, theta; gamma on each
integrator (own agent only); 0 on h, the actuators and the commands in
flight; R (or rho I with integral action). Scaling every weight by T changes
no gain. :func:`design_realistic` holds the project's choice for the realistic
aircraft (the ``REALISTIC_*`` weights).

Certificates (:func:`certify_discrete`):

- the identity (P and K);
- the closed-loop spectrum (fresh neighbour vectors, as the theorem has them)
  equals the union over eig(M) of eig(Phi - Gamma (K - lambda K12)), checked
  against the dense formation matrix;
- the spectral radius before and after a link loss;
- the cost of the distributed law (discrete Lyapunov equation) over the
  centralized discrete LQR optimum for the same global cost.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from controllers.distributed import (
    DistributedDesign,
    LocalGains,
    _check_ab,
    check_agent_weights,
    eigenvalue_set_distance,
)
from controllers.errors import DesignParameterError, NotStabilizableError
from controllers.graph import Graph, Link
from controllers.integral import IntegralSpec, augment
from controllers.lqr import check_weight
from controllers.margins import SampledLaw
from controllers.paper import A_PAPER, B_PAPER, B_WEIGHT, INPUTS, STATES
from controllers.sampled import FormationTiming, InternalModel, sampled_agent, with_actuators

__all__ = [
    "REALISTIC_GAMMA",
    "REALISTIC_Q_OWN",
    "REALISTIC_R",
    "REALISTIC_RHO",
    "REALISTIC_W",
    "DiscreteCertificate",
    "DiscreteDesign",
    "DiscreteSpec",
    "certify_discrete",
    "dare",
    "design_discrete",
    "design_realistic",
    "law_coordinates",
    "realistic_weights",
    "spectral_radius_discrete",
]



@dataclass(frozen=True)
class DiscreteSpec:
    """The loop the discrete design is made for.

    Attributes
    ----------
    control_hz
        Control rate [Hz].
    delay_s
        Command delay d [s] (the command of t_k acts over [t_k + d, t_{k+1} + d)).
    actuator_time_constants_s
        First-order lag per input [s] (elevator servo, throttle motor); 0 = ideal.
    """

    control_hz: float = 40.0
    delay_s: float = 0.025
    actuator_time_constants_s: tuple[float, ...] = (0.04, 0.04)

    @property
    def timing(self) -> FormationTiming:
        """The loop, with fresh neighbour vectors (what Theorem 4.1 assumes)."""
        return FormationTiming(self.control_hz, self.delay_s, "fresh")


def dare(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Stabilizing solution of the discrete ARE (python-control ``dare``), symmetrized.

    Raises
    ------
    NotStabilizableError
        python-control finds no stabilizing solution (a mode on or outside
        the unit circle that the input cannot move or the cost does not see).
    """
    import control as ct  # here, not at the top: see controllers/lqr.py

    try:
        P, _, _ = ct.dare(A, B, Q, R)
    except (ValueError, np.linalg.LinAlgError, ct.ControlArgument) as exc:
        raise NotStabilizableError(
            f"the discrete ARE has no stabilizing solution ({exc}); check that every mode "
            "with |z| >= 1 is reachable by the inputs and weighted in Q"
        ) from None
    P = np.asarray(P, dtype=float)
    return (P + P.T) / 2.0


def _gain(A: np.ndarray, B: np.ndarray, P: np.ndarray, R: np.ndarray) -> np.ndarray:
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


@dataclass(frozen=True)
class DiscreteDesign:
    """Result of :func:`design_discrete`.

    Attributes
    ----------
    distributed
        The design in the law's coordinates. Its ``A`` and ``B`` are the
        per-tick Phi and Gamma of the agent, so :meth:`local_gains` and
        ``gain_matrix`` apply unchanged. The continuous-time functions of
        :mod:`controllers.distributed` (abscissa, certify) do not apply.
    K_single
        Gain of the single-agent DARE with Q1 (the identity's other side).
    spec
        Rate, delay and actuator lags designed for.
    integral
        Integral action, or None.
    A_plant, B_plant
        The continuous 4-state aircraft model designed on.
    internal
        The law's internal model (actuator estimates and commands in flight).
    n_measured
        Leading states of v the law measures (u, w, q, theta and h).
    """

    distributed: DistributedDesign
    K_single: np.ndarray
    spec: DiscreteSpec
    integral: IntegralSpec | None
    A_plant: np.ndarray
    B_plant: np.ndarray
    internal: InternalModel
    n_measured: int

    @property
    def graph(self) -> Graph:
        return self.distributed.graph

    def local_gains(self, agent_id: int) -> LocalGains:
        """Own and neighbour gains on the law's vector v (module docstring)."""
        return self.distributed.local_gains(agent_id)

    def sampled_law(
        self, A: np.ndarray | None = None, B: np.ndarray | None = None,
        actuator_time_constants_s: Sequence[float] | None = None,
    ) -> SampledLaw:
        """This law on the aircraft (A, B) with actuators (defaults: what it was designed for).

        The law's actuator estimates and commands in flight stay those of its
        own model; the real actuators and delay are those of the loop.
        """
        A = self.A_plant if A is None else np.asarray(A, dtype=float)
        B = self.B_plant if B is None else np.asarray(B, dtype=float)
        taus = (self.spec.actuator_time_constants_s if actuator_time_constants_s is None
                else tuple(actuator_time_constants_s))
        A_s, B_s, C = _measured_model(A, B, self.integral)
        A_a, B_a = with_actuators(A_s, B_s, taus)
        rows = None if C is None else np.hstack([C, np.zeros((C.shape[0], A_a.shape[0]
                                                                 - A_s.shape[0]))])
        d = self.distributed
        return SampledLaw(A_a, B_a, self.n_measured, rows, d.own_gain, d.neighbour_gain,
                          d.graph, self.internal, tuple(float(t) for t in taus),
                          self.spec.delay_s)


def _measured_model(
    A: np.ndarray, B: np.ndarray, integral: IntegralSpec | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(A, B) of the measured states (u, w, q, theta[, h]) and the integrators' rows C."""
    if integral is None:
        return np.asarray(A, dtype=float), np.asarray(B, dtype=float), None
    model = augment(A, B, integral)
    k = model.n_proportional
    return model.A[:k, :k], model.B[:k], model.C[:, :k]


def _law_coordinates(
    A: np.ndarray, B: np.ndarray, spec: DiscreteSpec, integral: IntegralSpec | None
) -> tuple[np.ndarray, np.ndarray, int, int, int]:
    """Per-tick (Phi, Gamma) on v = [x(, h), z, delta, u in flight]; sizes (n_meas, p, q)."""
    A_s, B_s, C = _measured_model(A, B, integral)
    return law_coordinates(A_s, B_s, C, spec)


def law_coordinates(
    A_s: np.ndarray, B_s: np.ndarray, C: np.ndarray | None, spec: DiscreteSpec
) -> tuple[np.ndarray, np.ndarray, int, int, int]:
    """Per-tick (Phi, Gamma) of any measured agent (A_s, B_s) with the law's integrators
    ``z_k = z_{k-1} + T C s_k`` (C None: none) on v = [s, z, delta, u in flight]; sizes
    (n_meas, p, q): measured states, integrators, actuator and in-flight states."""
    n_meas = A_s.shape[0]
    A_a, B_a = with_actuators(A_s, B_s, spec.actuator_time_constants_s)
    n_s = A_a.shape[0]
    rows = None if C is None else np.hstack([C, np.zeros((C.shape[0], n_s - n_meas))])
    agent = sampled_agent(A_a, B_a, spec.timing, integrator_rows=rows)
    p = agent.n_integrators
    size = agent.n_states
    # xi = [x(, h), delta, zeta, u in flight] -> v = [x(, h), z, delta, u in flight]
    S = np.zeros((size, size))
    S[:n_meas, :n_meas] = np.eye(n_meas)
    if rows is not None:
        S[n_meas : n_meas + p, :n_s] = agent.timing.period_s * rows
    S[n_meas : n_meas + p, n_s : n_s + p] = np.eye(p)
    S[n_meas + p : n_s + p, n_meas:n_s] = np.eye(n_s - n_meas)
    S[n_s + p :, n_s + p :] = np.eye(size - n_s - p)
    S_inv = np.linalg.inv(S)
    return S @ agent.Phi @ S_inv, S @ agent.Gamma, n_meas, p, size - n_meas - p


def _internal(Phi: np.ndarray, Gamma: np.ndarray, first: int, names: tuple[str, ...]
              ) -> InternalModel:
    """The rows of the actuator states and commands in flight: they see only themselves."""
    leak = float(np.max(np.abs(Phi[first:, :first]), initial=0.0))
    if leak > 1e-12 * max(1.0, float(np.max(np.abs(Phi)))):
        raise DesignParameterError(
            f"the actuator and command states depend on the airframe states ({leak:.3g}): "
            "actuators must be driven by the commands only"
        )
    return InternalModel(Phi[first:, first:].copy(), Gamma[first:].copy(), names)


def _state_names(integral: IntegralSpec | None, taus: Sequence[float], n_flight: int
                 ) -> tuple[str, ...]:
    measured = (*STATES, *(("h",) if integral and integral.tracks_height else ()))
    z = integral.integrator_names if integral else ()
    lags = tuple(f"{INPUTS[j]}_actuator" for j, t in enumerate(taus) if t > 0.0)
    m = len(INPUTS)
    flight = tuple(f"{INPUTS[j]}_sent_{k + 1}" for k in range(n_flight // m) for j in range(m))
    return (*measured, *z, *lags, *flight)


def design_discrete(
    A: np.ndarray,
    B: np.ndarray,
    Q_ii: np.ndarray,
    Q_ij: np.ndarray,
    R: np.ndarray,
    graph: Graph,
    spec: DiscreteSpec | None = None,
    integral: IntegralSpec | None = None,
    a: float | None = None,
    b: float = B_WEIGHT,
) -> DiscreteDesign:
    """Distributed LQR of Theorem 4.1 in discrete time (module docstring).

    Parameters
    ----------
    A, B
        Continuous 4-state aircraft model ``u, w, q, theta`` -> ``elevator, throttle``.
    Q_ii, Q_ij
        Own and cross weights on the 4 plant states (N_min-agent blocks).
    R
        Input weight (replaced by ``integral.rho I`` with integral action).
    graph
        Communication graph; ``a`` defaults to ``b d_max``.
    spec
        Rate, delay and actuators designed for (default :class:`DiscreteSpec`).
    integral
        Integral action (outputs, gamma, rho), or None.
    """
    spec = DiscreteSpec() if spec is None else spec
    b = float(b)
    a = float(b * graph.d_max if a is None else a)
    _check_ab(a, b, graph)
    Phi, Gamma, n_meas, p, q = _law_coordinates(A, B, spec, integral)
    size, m = Gamma.shape
    n_min = graph.d_max + 1
    own = np.zeros((size, size))
    cross = np.zeros((size, size))
    own[:4, :4], cross[:4, :4] = check_agent_weights(Q_ii, Q_ij, 4, n_min)
    if integral is not None:
        own[n_meas : n_meas + p, n_meas : n_meas + p] = integral.gamma * np.eye(p)
        R = integral.rho * np.eye(m)
    R = check_weight(R, "R", definite=True)
    eye = np.eye(n_min)
    q_tilde = np.kron(eye, own) + np.kron(np.ones((n_min, n_min)) - eye, cross)
    big_phi, big_gamma, big_r = np.kron(eye, Phi), np.kron(eye, Gamma), np.kron(eye, R)
    P_a = dare(big_phi, big_gamma, q_tilde, big_r)
    K_a = _gain(big_phi, big_gamma, P_a, big_r)
    P_a11, K_a11 = P_a[:size, :size].copy(), K_a[:, :size].copy()
    has_cross = n_min > 1
    P_a12 = P_a[:size, size : 2 * size].copy() if has_cross else np.zeros_like(P_a11)
    K12 = K_a[:m, size : 2 * size].copy() if has_cross else np.zeros_like(K_a11)
    P_single = dare(Phi, Gamma, own + (n_min - 1) * cross, R)
    names = _state_names(integral, spec.actuator_time_constants_s,
                         q - sum(t > 0.0 for t in spec.actuator_time_constants_s))
    dist = DistributedDesign(
        A=Phi, B=Gamma, Q_ii=own, Q_ij=cross, R=R, graph=graph, a=a, b=b, n_min=n_min,
        P_a=P_a, P_a11=P_a11, P_a12=P_a12, P=P_a11 + (n_min - 1) * P_a12, P_single=P_single,
        K=K_a11[:m] + (n_min - 1) * K12, K12=K12, states=names, inputs=INPUTS,
    )
    return DiscreteDesign(
        distributed=dist,
        K_single=_gain(Phi, Gamma, P_single, R),
        spec=spec,
        integral=integral,
        A_plant=np.asarray(A, dtype=float),
        B_plant=np.asarray(B, dtype=float),
        internal=_internal(Phi, Gamma, n_meas + p, names[n_meas + p :]),
        n_measured=n_meas,
    )


#: Weights of the realistic-aircraft design, per tick: the paper's own and pairwise
#: weights on u, w, q, theta (Section V), and five times the paper's input weights
#: (R = 50 I; with integral action gamma = 1, rho = 50). With the paper's R = 10 I the
#: design is stable only with the actuators it was designed for; with R = 50 I it stays
#: stable from ideal actuators to lags of 80 ms (servo) and 200 ms (motor), and the delay
#: margin exceeds 4 ticks (docs/controllers.md).
REALISTIC_Q_OWN: tuple[float, ...] = (0.1, 1.0, 0.05, 1.0)
REALISTIC_W: tuple[float, ...] = (0.1, 1.0, 0.05, 1.0)
REALISTIC_R: tuple[float, ...] = (50.0, 50.0)
REALISTIC_GAMMA: float = 1.0
REALISTIC_RHO: float = 50.0


def realistic_weights(d_max: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Q~_ii, Q~_ij, R) of the realistic design for a graph of maximum degree ``d_max``.

    Q~_ii = Q_own + d_max W and Q~_ij = -W, as :func:`controllers.paper_weights` builds them.
    """
    q_ii = np.diag(np.add(REALISTIC_Q_OWN, np.multiply(d_max, REALISTIC_W)))
    return q_ii, -np.diag(REALISTIC_W), np.diag(REALISTIC_R)


def design_realistic(
    graph: Graph,
    spec: DiscreteSpec | None = None,
    integral_outputs: tuple[str, ...] | None = None,
    A: np.ndarray = A_PAPER,
    B: np.ndarray = B_PAPER,
    a: float | None = None,
    b: float = B_WEIGHT,
) -> DiscreteDesign:
    """The realistic-aircraft design: :func:`design_discrete` with the REALISTIC_* weights.

    ``integral_outputs`` (e.g. ``("height", "airspeed")``) adds integral action
    with gamma = 1, rho = 50; the trim pitch comes from A's gravity column.
    """
    q_ii, q_ij, R = realistic_weights(graph.d_max)
    integral = None if integral_outputs is None else IntegralSpec(
        outputs=integral_outputs, gamma=REALISTIC_GAMMA, rho=REALISTIC_RHO)
    return design_discrete(A, B, q_ii, q_ij, R, graph, spec, integral, a, b)


# ------------------------------------------------------------------ certificate
@dataclass(frozen=True)
class DiscreteCertificate:
    """Checks of a discrete design (see :func:`certify_discrete`).

    Attributes
    ----------
    identity_relative_error
        ``|P_a11 + (N_min-1) P_a12 - P_single|_F / |P_single|_F``.
    gain_identity_relative_error
        ``|K - K_single|_F / |K_single|_F``.
    spectral_radius, spectral_radius_after_faults
        Of the union over eig(M) of eig(Phi - Gamma (K - lambda K12)); graph whole / lost links.
    eigenvalue_match_error
        Distance of that union to the dense formation's eigenvalues (relative).
    stable
        Both radii < 1.
    cost_distributed, cost_centralized, cost_ratio
        trace(P X0) of the distributed law and of the centralized discrete LQR (X0 = I).
    """

    identity_relative_error: float
    gain_identity_relative_error: float
    spectral_radius: float
    spectral_radius_after_faults: float
    eigenvalue_match_error: float
    stable: bool
    cost_distributed: float
    cost_centralized: float
    cost_ratio: float


def _union(design: DistributedDesign, lost: Sequence[Link]) -> np.ndarray:
    lam = design.m_eigenvalues(lost)
    blocks = [design.A - design.B @ (design.K - x * design.K12) for x in np.unique(
        np.round(lam, 12))]
    counts = np.unique(np.round(lam, 12), return_counts=True)[1]
    return np.concatenate([np.repeat(np.linalg.eigvals(blk), c) for blk, c in
                           zip(blocks, counts, strict=True)])


def spectral_radius_discrete(design: DiscreteDesign, lost_links: Iterable[Link] = ()) -> float:
    """Spectral radius of the design's own loop (fresh neighbour vectors), O(N) blocks."""
    d = design.distributed
    lost = [e for e in lost_links if d.graph.has_link(*e)]
    return float(np.max(np.abs(_union(d, lost))))


def _global_weight(design: DistributedDesign) -> np.ndarray:
    q_own = design.Q_ii + (design.n_min - 1) * design.Q_ij
    g = design.graph
    return np.kron(np.eye(g.n_agents), q_own) + np.kron(g.laplacian(), -design.Q_ij)


def certify_discrete(design: DiscreteDesign, lost_links: Iterable[Link] = ((1, 2),)
                     ) -> DiscreteCertificate:
    """Identity, spectrum and cost checks of ``design`` (fresh neighbour vectors)."""
    d = design.distributed
    lost = [e for e in lost_links if d.graph.has_link(*e)]
    union, union_lost = _union(d, []), _union(d, lost)
    n = d.graph.n_agents
    eye = np.eye(n)
    acl = np.kron(eye, d.A) - np.kron(eye, d.B) @ d.gain_matrix().toarray()
    match = eigenvalue_set_distance(np.linalg.eigvals(acl), union)
    rho, rho_lost = float(np.max(np.abs(union))), float(np.max(np.abs(union_lost)))
    q_g = _global_weight(d)
    kt = d.gain_matrix().toarray()
    r_big = np.kron(eye, d.R)
    if rho < 1.0:
        p_dist = sla.solve_discrete_lyapunov(acl.T, q_g + kt.T @ r_big @ kt)
        c_dist = float(np.trace(p_dist))
    else:
        c_dist = float("inf")
    c_cent = float(np.trace(dare(np.kron(eye, d.A), np.kron(eye, d.B), q_g, r_big)))
    return DiscreteCertificate(
        identity_relative_error=_rel(d.P, d.P_single),
        gain_identity_relative_error=_rel(d.K, design.K_single),
        spectral_radius=rho,
        spectral_radius_after_faults=rho_lost,
        eigenvalue_match_error=match,
        stable=bool(rho < 1.0 and rho_lost < 1.0),
        cost_distributed=c_dist,
        cost_centralized=c_cent,
        cost_ratio=c_dist / c_cent,
    )


def _rel(x: np.ndarray, ref: np.ndarray) -> float:
    return float(np.linalg.norm(x - ref)) / max(float(np.linalg.norm(ref)), 1e-300)
