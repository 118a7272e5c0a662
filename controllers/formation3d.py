"""Theorem 4.1 on the full motion: coupling on relative slot errors, integral action on them.

The agent is :class:`controllers.full_motion.FullMotionModel` (12 states,
4 inputs) with the law's three integrators of the slot errors,
``z' = (along, cross, up)``. The cost of the formation is

    sum_i x_i' Q_own x_i + z_i' Gamma z_i + u_i' R u_i
      + sum_{(i,j) in E} (e_i - e_j)' W (e_i - e_j)

with ``e = (along, cross, up)`` and ``W = diag(w_slot)``: neighbours are coupled
*only* through their relative slot errors. As in :func:`controllers.paper_weights`,
the N_min-agent blocks are ``Q~_ii = Q_own + d_max W`` and ``Q~_ij = -W`` (W on the
slot-error states, zero elsewhere), and the gain is Borrelli & Keviczky's
(:mod:`controllers.distributed`):

- **continuous** (the paper's form): on (x, z), ``z' = e``;
- **discrete** (the default of the testbed): on the law's vector
  ``v = (x, z, actuators, commands in flight)`` per tick at the control rate,
  with first-order actuators on the four inputs and the command delay
  (:func:`controllers.discrete.law_coordinates`), by the discrete ARE.

Two ways to the same gain (``solve``): ``"n_min"`` solves the N_min-agent
ARE (7) as the theorem states it; ``"blocks"`` solves the two single-agent
AREs its structure splits into, ``P_s`` (weight ``Q~_ii + (N_min - 1) Q~_ij``)
and ``P_d`` (weight ``Q~_ii - Q~_ij``), and sets ``P_a = I (x) P_d + (J / N_min) (x)
(P_s - P_d)`` (PAPER-NOTES.md section 5: P_a11 + (N_min - 1) P_a12 = P_s and
P_a11 - P_a12 = P_d). The second costs two n-state AREs whatever d_max and N:
the design time of a 1,000-agent formation is that of a 4-agent one.
``"auto"`` takes ``"n_min"`` while N_min n <= :data:`N_MIN_SOLVE_MAX_STATES`.

Certificates (:func:`certify_3d`): the identities, the closed-loop spectrum as
the union over eig(M) of the blocks (checked against the dense formation for
moderate N n), the cost ratio to the centralized LQR, the sampled-data
spectral radius at the loop's rate and delay and the delay margin
(:func:`controllers.margins.loop_margins`), with the graph whole and after
a link loss.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from controllers.discrete import DiscreteSpec, dare, law_coordinates
from controllers.distributed import (
    DistributedDesign,
    LocalGains,
    _check_ab,
    check_agent_weights,
    closed_loop_eigenvalues,
    closed_loop_matrix,
    eigenvalue_set_distance,
)
from controllers.errors import DesignParameterError
from controllers.full_motion import (
    FULL_INPUTS,
    FULL_STATES,
    SLOT_ERRORS,
    SLOT_INTEGRATORS,
    FullMotionModel,
)
from controllers.graph import Graph, Link
from controllers.lqr import care, check_weight
from controllers.margins import LoopMargins, SampledLaw, loop_margins
from controllers.paper import B_WEIGHT
from controllers.sampled import FormationTiming, InternalModel, with_actuators

__all__ = [
    "DEFAULT_WEIGHTS_3D",
    "DENSE_MAX_STATES",
    "N_MIN_SOLVE_MAX_STATES",
    "Certificate3D",
    "Design3D",
    "Weights3D",
    "certify_3d",
    "design_3d",
    "weight_blocks",
]

#: Largest N_min n for which ``solve = "auto"`` solves the N_min-agent ARE itself.
N_MIN_SOLVE_MAX_STATES: int = 80
#: Largest N n for which the certificate builds the dense formation (eigenvalues, costs).
DENSE_MAX_STATES: int = 400


@dataclass(frozen=True)
class Weights3D:
    """Weights of the full-motion cost (module docstring), per tick in the discrete form.

    Attributes
    ----------
    q_own
        Own weight per state of :data:`~controllers.full_motion.FULL_STATES` (12).
    w_slot
        Pairwise weight on the relative slot errors (along, cross, up) [1/m^2].
    gamma
        Weight on each slot-error integrator [1/(m s)^2].
    r
        Input weight per input (elevator, throttle, aileron, rudder).
    """

    q_own: tuple[float, ...]
    w_slot: tuple[float, float, float]
    gamma: tuple[float, float, float]
    r: tuple[float, float, float, float]

    def __post_init__(self) -> None:
        sizes = {"q_own": (self.q_own, len(FULL_STATES)), "w_slot": (self.w_slot, 3),
                 "gamma": (self.gamma, 3), "r": (self.r, len(FULL_INPUTS))}
        for name, (values, n) in sizes.items():
            vals = tuple(float(v) for v in values)
            if len(vals) != n or not all(np.isfinite(vals)) or min(vals) < 0.0:
                raise DesignParameterError(f"{name} needs {n} finite weights >= 0, got {values}")
            object.__setattr__(self, name, vals)
        if min(self.r) <= 0.0 or min(self.gamma) <= 0.0:
            raise DesignParameterError(f"r and gamma must be > 0 (R positive definite, every "
                                       f"integrator weighted), got r = {self.r}, "
                                       f"gamma = {self.gamma}")


#: The testbed's full-motion weights (docs/controllers.md): the realistic design's
#: longitudinal weights (0.1, 1, 0.05, 1) and R = 50 on elevator and throttle; Bryson-like
#: lateral weights (v 0.04, p 0.25, r 1, phi 5, psi 5) with R = 50 on aileron and rudder;
#: own slot weights 0.2 / m^2, pairwise 0.1 / m^2 and integrators 0.02 / (m s)^2.
DEFAULT_WEIGHTS_3D = Weights3D(
    q_own=(0.1, 1.0, 0.05, 1.0, 0.04, 0.25, 1.0, 5.0, 5.0, 0.2, 0.2, 0.2),
    w_slot=(0.1, 0.1, 0.1),
    gamma=(0.02, 0.02, 0.02),
    r=(50.0, 50.0, 50.0, 50.0),
)


def weight_blocks(weights: Weights3D, d_max: int, size: int
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Q~_ii, Q~_ij, R) on a vector of ``size`` >= 15 states that starts (x, z).

    ``Q~_ii = Q_own + d_max W`` and ``Q~_ij = -W`` with W on the slot errors;
    zero on the actuator and in-flight states beyond (x, z).
    """
    own = np.zeros((size, size))
    cross = np.zeros((size, size))
    n = len(FULL_STATES)
    own[:n, :n] = np.diag(weights.q_own)
    own[n : n + 3, n : n + 3] = np.diag(weights.gamma)
    for k, name in enumerate(SLOT_ERRORS):
        j = FULL_STATES.index(name)
        own[j, j] += d_max * weights.w_slot[k]
        cross[j, j] = -weights.w_slot[k]
    return own, cross, np.diag(weights.r)


@dataclass(frozen=True)
class Design3D:
    """Result of :func:`design_3d`.

    Attributes
    ----------
    distributed
        The gain in the design's coordinates (continuous: A, B on (x, z); discrete: the
        per-tick Phi, Gamma on v); :meth:`local_gains` and the closed-loop functions of
        :mod:`controllers.distributed` apply to it (for a discrete design its
        eigenvalues are z, not s).
    model
        The agent designed on.
    weights
        The cost's weights.
    spec
        Rate, delay and the four actuators' lags of a discrete design; None if continuous.
    internal
        States the law propagates itself (actuators, commands in flight); None if none.
    K_single, P_disagreement
        The single-agent gain of Q1 and the ARE solution of ``Q~_ii - Q~_ij`` (identities).
    solved
        ``"n_min"`` or ``"blocks"`` (module docstring).
    design_time_s
        Wall-clock time of the design [s].
    """

    distributed: DistributedDesign
    model: FullMotionModel
    weights: Weights3D
    spec: DiscreteSpec | None
    internal: InternalModel | None
    K_single: np.ndarray
    P_disagreement: np.ndarray
    solved: str
    design_time_s: float

    @property
    def graph(self) -> Graph:
        return self.distributed.graph

    @property
    def discrete(self) -> bool:
        return self.spec is not None

    @property
    def n_measured(self) -> int:
        """Leading states of the law's vector it measures (the 12 of the model)."""
        return len(FULL_STATES)

    @property
    def shared_size(self) -> int:
        """Length of the vector an agent shares: the whole design vector."""
        return self.distributed.n_states

    def local_gains(self, agent_id: int) -> LocalGains:
        """Own and neighbour gains of ``agent_id`` on the design's vector."""
        return self.distributed.local_gains(agent_id)

    def sampled_law(self, A: np.ndarray | None = None, B: np.ndarray | None = None,
                    actuator_time_constants_s: Sequence[float] | None = None) -> SampledLaw:
        """The law on the aircraft (A, B) (12 states; default the model) with actuators.

        Lags default to the design's (none for a continuous design). The law
        integrates its slot errors at the ticks; a discrete design's actuator
        estimates and commands in flight stay those of its own model.
        """
        A = self.model.A if A is None else np.asarray(A, dtype=float)
        B = self.model.B if B is None else np.asarray(B, dtype=float)
        default = None if self.spec is None else self.spec.actuator_time_constants_s
        taus = default if actuator_time_constants_s is None else tuple(
            actuator_time_constants_s)
        A_a, B_a = with_actuators(A, B, taus)
        C = self.model.slot_rows
        rows = np.hstack([C, np.zeros((3, A_a.shape[0] - A.shape[0]))])
        d = self.distributed
        return SampledLaw(A_a, B_a, self.n_measured, rows, d.own_gain, d.neighbour_gain,
                          d.graph, self.internal,
                          None if taus is None else tuple(float(t) for t in taus),
                          0.0 if self.spec is None else self.spec.delay_s)


def _names(spec: DiscreteSpec | None, n_flight: int) -> tuple[str, ...]:
    base = (*FULL_STATES, *SLOT_INTEGRATORS)
    if spec is None:
        return base
    lags = tuple(f"{FULL_INPUTS[j]}_actuator" for j, t in
                 enumerate(spec.actuator_time_constants_s) if t > 0.0)
    m = len(FULL_INPUTS)
    flight = tuple(f"{FULL_INPUTS[j]}_sent_{k + 1}" for k in range(n_flight // m)
                   for j in range(m))
    return (*base, *lags, *flight)


def _agent(model: FullMotionModel, spec: DiscreteSpec | None
           ) -> tuple[np.ndarray, np.ndarray, int, int]:
    """(A or Phi, Gamma) of one agent on (x, z[, ...]); (first internal state, in flight)."""
    if spec is None:
        n = len(FULL_STATES)
        A = np.zeros((n + 3, n + 3))
        A[:n, :n] = model.A
        A[n:, :n] = model.slot_rows
        B = np.vstack([model.B, np.zeros((3, len(FULL_INPUTS)))])
        return A, B, n + 3, 0
    if len(spec.actuator_time_constants_s) != len(FULL_INPUTS):
        raise DesignParameterError(
            f"the full-motion design needs one actuator time constant per input "
            f"{FULL_INPUTS}, got {spec.actuator_time_constants_s}")
    Phi, Gamma, n_meas, p, q = law_coordinates(model.A, model.B, model.slot_rows, spec)
    lagged = sum(t > 0.0 for t in spec.actuator_time_constants_s)
    return Phi, Gamma, n_meas + p, q - lagged


def _riccati(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, discrete: bool
             ) -> tuple[np.ndarray, np.ndarray]:
    """(P, K) of the continuous or discrete ARE (u = -K x)."""
    if discrete:
        P = dare(A, B, Q, R)
        return P, np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    P = care(A, B, Q, R)
    return P, np.linalg.solve(R, B.T @ P)


def _solve(A: np.ndarray, B: np.ndarray, own: np.ndarray, cross: np.ndarray, R: np.ndarray,
           n_min: int, how: str, discrete: bool) -> dict[str, np.ndarray]:
    """P_a, its blocks, K, K12, P_single, K_single and P_d by the N_min ARE or by blocks."""
    n = A.shape[0]
    P_s, K_s = _riccati(A, B, own + (n_min - 1) * cross, R, discrete)
    P_d, K_d = _riccati(A, B, own - cross, R, discrete) if n_min > 1 else (P_s, K_s)
    if how == "blocks":
        P12, K12 = (P_s - P_d) / n_min, (K_s - K_d) / n_min
        P_a = np.kron(np.eye(n_min), P_d) + np.kron(np.ones((n_min, n_min)), P12)
        return {"P_a": P_a, "P_a11": P_d + P12, "P_a12": P12, "K": K_s, "K12": K12,
                "P_single": P_s, "K_single": K_s, "P_d": P_d}
    eye = np.eye(n_min)
    q_t = np.kron(eye, own) + np.kron(np.ones((n_min, n_min)) - eye, cross)
    P_a, K_a = _riccati(np.kron(eye, A), np.kron(eye, B), q_t, np.kron(eye, R), discrete)
    m = B.shape[1]
    P12 = P_a[:n, n : 2 * n].copy() if n_min > 1 else np.zeros((n, n))
    K12 = K_a[:m, n : 2 * n].copy() if n_min > 1 else np.zeros((m, n))
    return {"P_a": P_a, "P_a11": P_a[:n, :n].copy(), "P_a12": P12,
            "K": K_a[:m, :n] + (n_min - 1) * K12, "K12": K12, "P_single": P_s,
            "K_single": K_s, "P_d": P_d}


def design_3d(model: FullMotionModel, graph: Graph, weights: Weights3D = DEFAULT_WEIGHTS_3D,
              spec: DiscreteSpec | None = None, a: float | None = None, b: float = B_WEIGHT,
              solve: str = "auto") -> Design3D:
    """Theorem 4.1 on the full motion (module docstring).

    Parameters
    ----------
    model
        The agent (:func:`controllers.full_motion.full_motion_model`).
    graph
        Communication graph; ``a`` defaults to ``b d_max``.
    weights
        The cost (:data:`DEFAULT_WEIGHTS_3D`).
    spec
        The digital loop (rate, delay, four actuator lags) for the discrete form;
        None for the continuous form.
    solve
        ``"n_min"``, ``"blocks"`` or ``"auto"``.

    Raises
    ------
    DesignParameterError
        a, b outside the theorem, a bad ``solve``, lags not one per input.
    WeightError, NotStabilizableError
        From the AREs.
    """
    start = time.perf_counter()
    b = float(b)
    a = float(b * graph.d_max if a is None else a)
    _check_ab(a, b, graph)
    A, B, first_internal, n_flight = _agent(model, spec)
    size = A.shape[0]
    n_min = graph.d_max + 1
    how = ("n_min" if n_min * size <= N_MIN_SOLVE_MAX_STATES else "blocks") if (
        solve == "auto") else solve
    if how not in ("n_min", "blocks"):
        raise DesignParameterError(f"solve must be 'n_min', 'blocks' or 'auto', got {solve!r}")
    own, cross, R = weight_blocks(weights, graph.d_max, size)
    own, cross = check_agent_weights(own, cross, size, n_min)
    R = check_weight(R, "R", definite=True)
    s = _solve(A, B, own, cross, R, n_min, how, spec is not None)
    names = _names(spec, n_flight)
    dist = DistributedDesign(
        A=A, B=B, Q_ii=own, Q_ij=cross, R=R, graph=graph, a=a, b=b, n_min=n_min, P_a=s["P_a"],
        P_a11=s["P_a11"], P_a12=s["P_a12"], P=s["P_a11"] + (n_min - 1) * s["P_a12"],
        P_single=s["P_single"], K=s["K"], K12=s["K12"], states=names, inputs=FULL_INPUTS)
    internal = None
    if first_internal < size:
        internal = InternalModel(A[first_internal:, first_internal:].copy(),
                                 B[first_internal:].copy(), names[first_internal:])
    return Design3D(dist, model, weights, spec, internal, s["K_single"], s["P_d"], how,
                    time.perf_counter() - start)


# ------------------------------------------------------------------ certificate
@dataclass(frozen=True)
class Certificate3D:
    """Checks of one :class:`Design3D` (:func:`certify_3d`).

    Attributes
    ----------
    discrete
        Whether the spectrum is of z (per tick) or of s.
    n_agents, n_states, n_min, solved
        The formation, the agent's vector length, d_max + 1, how the ARE was solved.
    identity_relative_error, disagreement_identity_relative_error, gain_identity_relative_error
        ``|P_a11 + (N_min-1) P_a12 - P_s| / |P_s|``, ``|P_a11 - P_a12 - P_d| / |P_d|``,
        ``|K - K_s| / |K_s|`` (Frobenius): PAPER-NOTES.md section 5.
    spectral_bound, spectral_bound_after_faults
        The union over eig(M) of the blocks' eigenvalues: its abscissa [1/s]
        (continuous) or spectral radius (discrete), graph whole and with ``lost_links``.
    stable
        Both bounds stable (abscissa < 0, radius < 1).
    eigenvalue_match_error
        Distance of the union to the dense formation's eigenvalues (relative); None above
        :data:`DENSE_MAX_STATES` states.
    cost_distributed, cost_centralized, cost_ratio
        trace(P X0), X0 = I, of the distributed law and the centralized LQR; None likewise.
    loop
        Sampled-data radius and delay margins at the loop's timing (None when not asked).
    lost_links
        Links removed for the ``after_faults`` figures.
    certify_time_s
        Wall-clock time of the certificate (without ``loop``) [s].
    """

    discrete: bool
    n_agents: int
    n_states: int
    n_min: int
    solved: str
    identity_relative_error: float
    disagreement_identity_relative_error: float
    gain_identity_relative_error: float
    spectral_bound: float
    spectral_bound_after_faults: float
    stable: bool
    eigenvalue_match_error: float | None
    cost_distributed: float | None
    cost_centralized: float | None
    cost_ratio: float | None
    loop: LoopMargins | None
    lost_links: tuple[Link, ...]
    certify_time_s: float

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "loop"}
        out["lost_links"] = [list(e) for e in self.lost_links]
        out["loop"] = None if self.loop is None else self.loop.as_dict()
        return out


def _rel(x: np.ndarray, ref: np.ndarray) -> float:
    return float(np.linalg.norm(x - ref)) / max(float(np.linalg.norm(ref)), 1e-300)


def _bound(eigs: np.ndarray, discrete: bool) -> float:
    return float(np.max(np.abs(eigs)) if discrete else np.max(eigs.real))


def _costs(design: Design3D) -> tuple[float, float]:
    """trace(P~) of the distributed law and of the centralized LQR, X0 = I."""
    d = design.distributed
    n = d.graph.n_agents
    eye = np.eye(n)
    acl = closed_loop_matrix(d).toarray()
    q_g = (np.kron(eye, d.Q_ii + (d.n_min - 1) * d.Q_ij)
           + np.kron(d.graph.laplacian(), -d.Q_ij))
    kt = d.gain_matrix().toarray()
    rhs = q_g + kt.T @ np.kron(eye, d.R) @ kt
    big_a, big_b, big_r = np.kron(eye, d.A), np.kron(eye, d.B), np.kron(eye, d.R)
    if design.discrete:
        stable = float(np.max(np.abs(np.linalg.eigvals(acl)))) < 1.0
        dist = sla.solve_discrete_lyapunov(acl.T, rhs) if stable else None
        cent = dare(big_a, big_b, q_g, big_r)
    else:
        stable = float(np.max(np.linalg.eigvals(acl).real)) < 0.0
        dist = sla.solve_continuous_lyapunov(acl.T, -rhs) if stable else None
        cent = care(big_a, big_b, q_g, big_r)
    c_dist = float("inf") if dist is None else float(np.trace(dist))
    return c_dist, float(np.trace(cent))


def certify_3d(design: Design3D, lost_links: Iterable[Link] = ((1, 2),),
               timing: FormationTiming | None = None,
               actuator_time_constants_s: Sequence[float] | None = None) -> Certificate3D:
    """Identities, spectrum, cost ratio and (with ``timing``) the sampled-data figures.

    The union is O(N) blocks of the agent's size from the graph's adjacency
    eigenvalues; the dense checks run only up to :data:`DENSE_MAX_STATES` states.
    ``timing`` is the loop flown (rate, delay, neighbour timing) and
    ``actuator_time_constants_s`` its actuators (default the design's).
    """
    start = time.perf_counter()
    d = design.distributed
    lost = tuple(sorted({(min(i, j), max(i, j)) for i, j in lost_links
                         if d.graph.has_link(i, j)}))
    union = closed_loop_eigenvalues(d)
    bound, bound_lost = _bound(union, design.discrete), _bound(
        closed_loop_eigenvalues(d, lost), design.discrete)
    stable = (max(bound, bound_lost) < 1.0) if design.discrete else max(bound, bound_lost) < 0.0
    match = c_dist = c_cent = ratio = None
    if d.graph.n_agents * d.n_states <= DENSE_MAX_STATES:
        dense = np.linalg.eigvals(closed_loop_matrix(d).toarray())
        match = eigenvalue_set_distance(dense, union)
        c_dist, c_cent = _costs(design)
        ratio = c_dist / c_cent
    elapsed = time.perf_counter() - start
    loop = None if timing is None else loop_margins(
        design, timing, actuator_time_constants_s=actuator_time_constants_s, lost_links=lost)
    return Certificate3D(
        discrete=design.discrete, n_agents=d.graph.n_agents, n_states=d.n_states,
        n_min=d.n_min, solved=design.solved,
        identity_relative_error=_rel(d.P, d.P_single),
        disagreement_identity_relative_error=_rel(d.P_a11 - d.P_a12, design.P_disagreement),
        gain_identity_relative_error=_rel(d.K, design.K_single),
        spectral_bound=bound, spectral_bound_after_faults=bound_lost, stable=bool(stable),
        eigenvalue_match_error=match, cost_distributed=c_dist, cost_centralized=c_cent,
        cost_ratio=ratio, loop=loop, lost_links=lost, certify_time_s=elapsed)
