"""Distributed LQR design for identical decoupled agents (Theorem 4.1 of the paper).

The construction is Borrelli & Keviczky's (IEEE TAC 2008) as PAPER-NOTES.md
section 5 fixes it:

1. N_min = d_max(G) + 1 agents. Their weight is
   ``Q~ = I (x) Q~_ii + (J - I) (x) Q~_ij`` (J all ones), ``R~ = I (x) R``;
   solve the N_min-agent ARE (7). P_a has the structure (8): diagonal blocks
   P_a11, off-diagonal blocks P_a12.
2. ``P = P_a11 + (N_min - 1) P_a12``; it equals the solution of the
   single-agent ARE (9) with ``Q1 = Q~_ii + (N_min - 1) Q~_ij`` (checked by
   :func:`certify`).
3. ``K = R^-1 B^T P``, ``K12 = R^-1 B^T P_a12``, ``M = a I - b A(G)``
   (b >= 0, a - b d_max >= 0) and the gain of the whole formation
   ``K~ = I_N (x) K - M (x) K12`` (sparse, block pattern of the graph).

Sign convention: ``u = -K~ x``; the closed loop is ``I (x) A - (I (x) B) K~``
(the sign of (13) in the paper is a typo, PAPER-NOTES.md section 4). Agent i
applies ``u_i = -(K - a K12) x_i - b K12 sum_{j in N(i)} x_j``:
:meth:`DistributedDesign.local_gains`.

Certificates (:func:`certify`): the identity of step 2; the closed-loop
eigenvalues as the union over eig(M) of eig(A - B (K - lambda K12)), cheap at
any N because eig(M) = a - b eig(A(G)) comes from the graph spectrum, checked
against a dense eigen-decomposition for moderate N; and the cost of the
distributed law (Lyapunov equation (14)) against the centralized LQR optimum
for the same global cost (:func:`global_weight`).

Examples
--------
>>> from controllers.graph import paper_graph
>>> d = design_paper(paper_graph())
>>> d.n_min, d.a, d.b
(3, 2.0, 1.0)
>>> bool(spectral_abscissa(d) < 0.0)
True
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from controllers.errors import DesignParameterError, WeightError
from controllers.graph import Graph, Link
from controllers.lqr import care, check_weight
from controllers.paper import (
    A_PAPER,
    B_PAPER,
    B_WEIGHT,
    INPUTS,
    Q_II_PAPER,
    Q_IJ_PAPER,
    R_PAPER,
    STATES,
)

__all__ = [
    "Certificate",
    "DistributedDesign",
    "LocalGains",
    "centralized_cost",
    "certify",
    "check_agent_weights",
    "closed_loop_eigenvalues",
    "closed_loop_matrix",
    "cost_ratio",
    "design_distributed",
    "design_paper",
    "direct_closed_loop_eigenvalues",
    "distributed_cost",
    "eigenvalue_set_distance",
    "global_weight",
    "paper_weights",
    "spectral_abscissa",
]



@dataclass(frozen=True)
class LocalGains:
    """What agent ``agent_id`` needs at run time: ``u_i = -own x_i - neighbour sum_j x_j``.

    Attributes
    ----------
    agent_id
        The agent these gains belong to.
    own
        Gain on the agent's own deviation state, ``K - a K12`` (m x n).
    neighbour
        Gain on the *sum* of its neighbours' deviation states, ``b K12`` (m x n).
    neighbours
        Ids of the agents whose states enter the sum (graph order).
    states, inputs
        Names of the columns and rows of the gains.
    """

    agent_id: int
    own: np.ndarray
    neighbour: np.ndarray
    neighbours: tuple[int, ...]
    states: tuple[str, ...]
    inputs: tuple[str, ...]

    def control(self, own_state: np.ndarray, neighbour_states: Iterable[np.ndarray]) -> np.ndarray:
        """Input deviation ``-own x_i - neighbour sum_j x_j`` for the states given."""
        total = np.zeros(len(self.states))
        for x in neighbour_states:
            total += np.asarray(x, dtype=float)
        return -self.own @ np.asarray(own_state, dtype=float) - self.neighbour @ total


@dataclass(frozen=True)
class DistributedDesign:
    """Result of :func:`design_distributed`; all matrices float64.

    Attributes
    ----------
    A, B
        Agent model (n x n, n x m).
    Q_ii, Q_ij, R
        Design weights: own block, cross block (i != j) of the N_min-agent Q~, input weight.
    graph
        Communication graph; agent order fixes the order of K~ and M.
    a, b
        M = a I - b A(G).
    n_min
        d_max + 1, the size of the solved ARE.
    P_a
        Solution of the N_min-agent ARE (7) (N_min n square).
    P_a11, P_a12
        Its diagonal and off-diagonal blocks (block (0, 0) and (0, 1)).
    P
        ``P_a11 + (N_min - 1) P_a12`` (the paper's P of (19)).
    P_single
        Solution of the single-agent ARE (9) with Q1 = Q_ii + (N_min - 1) Q_ij.
    K, K12
        ``R^-1 B^T P`` and ``R^-1 B^T P_a12`` (m x n).
    """

    A: np.ndarray
    B: np.ndarray
    Q_ii: np.ndarray
    Q_ij: np.ndarray
    R: np.ndarray
    graph: Graph
    a: float
    b: float
    n_min: int
    P_a: np.ndarray
    P_a11: np.ndarray
    P_a12: np.ndarray
    P: np.ndarray
    P_single: np.ndarray
    K: np.ndarray
    K12: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.B.shape[1]

    @property
    def own_gain(self) -> np.ndarray:
        """``K - a K12``: every agent's gain on its own state (M's diagonal is a)."""
        return self.K - self.a * self.K12

    @property
    def neighbour_gain(self) -> np.ndarray:
        """``b K12``: every agent's gain on the sum of its neighbours' states."""
        return self.b * self.K12

    def graph_without(self, lost_links: Iterable[Link] = ()) -> Graph:
        lost = list(lost_links)
        return self.graph.remove_links(lost) if lost else self.graph

    def m_matrix(self, lost_links: Iterable[Link] = ()) -> sp.csr_array:
        """``M = a I - b A(G')`` with ``lost_links`` removed from G (diagonal kept at a)."""
        g = self.graph_without(lost_links)
        eye = sp.identity(g.n_agents, format="csr")
        return sp.csr_array(self.a * eye - self.b * sp.csr_array(g.adjacency(sparse=True)))

    def m_eigenvalues(self, lost_links: Iterable[Link] = ()) -> np.ndarray:
        """eig(M) = a - b eig(A(G')), ascending; closed form for graph families."""
        g = self.graph_without(lost_links)
        return np.sort(self.a - self.b * g.adjacency_eigenvalues())

    def gain_matrix(self, lost_links: Iterable[Link] = ()) -> sp.csr_array:
        """``K~ = I (x) K - M (x) K12`` (sparse, (N m) x (N n))."""
        n_agents = self.graph.n_agents
        eye = sp.identity(n_agents, format="csr")
        kt = sp.kron(eye, sp.csr_array(self.K)) - sp.kron(
            self.m_matrix(lost_links), sp.csr_array(self.K12)
        )
        kt = sp.csr_array(kt)
        kt.eliminate_zeros()
        return kt

    def local_gains(self, agent_id: int) -> LocalGains:
        """Own and neighbour gains of one agent, with its neighbours in the graph."""
        return LocalGains(
            agent_id=agent_id,
            own=self.own_gain.copy(),
            neighbour=self.neighbour_gain.copy(),
            neighbours=self.graph.neighbours(agent_id),
            states=self.states,
            inputs=self.inputs,
        )


def _names(given: Sequence[str] | None, count: int, prefix: str) -> tuple[str, ...]:
    if given is None:
        return tuple(f"{prefix}{k + 1}" for k in range(count))
    names = tuple(given)
    if len(names) != count:
        raise WeightError(f"{count} names needed for the {prefix} vector, got {names}")
    return names


def _check_ab(a: float, b: float, graph: Graph) -> None:
    if not np.isfinite(a) or not np.isfinite(b):
        raise DesignParameterError(f"a and b must be finite, got a = {a}, b = {b}")
    if b < 0.0:
        raise DesignParameterError(
            f"b = {b:g} < 0: Theorem 4.1 needs b >= 0 in M = aI - bA(G); use b >= 0"
        )
    if a - b * graph.d_max < 0.0:
        raise DesignParameterError(
            f"a - b d_max = {a:g} - {b:g} * {graph.d_max} = {a - b * graph.d_max:g} < 0: "
            f"Theorem 4.1 needs M = aI - bA(G) diagonally dominant (gain margin of the design); "
            f"use a >= {b * graph.d_max:g} for this graph"
        )


def check_agent_weights(
    Q_ii: np.ndarray, Q_ij: np.ndarray, n: int, n_min: int
) -> tuple[np.ndarray, np.ndarray]:
    """Float copies of the N_min-agent weight blocks after checking them.

    Both must be n x n and symmetric, and Q~ of N_min agents PSD: its
    eigenvalues are those of ``Q_ii + (N_min - 1) Q_ij`` and ``Q_ii - Q_ij``.

    Raises
    ------
    WeightError
        A block of the wrong shape, not symmetric, or Q~ indefinite (with what to do).
    """
    Q_ii = np.array(Q_ii, dtype=float)
    Q_ij = np.array(Q_ij, dtype=float)
    for name, W in (("Q_ii", Q_ii), ("Q_ij", Q_ij)):
        if W.shape != (n, n):
            raise WeightError(f"{name} must be {n}x{n} like A, got shape {W.shape}")
        if np.max(np.abs(W - W.T), initial=0.0) > 1e-9 * max(1.0, float(np.max(np.abs(W)))):
            raise WeightError(f"{name} is not symmetric: use ({name} + {name}^T) / 2")
    blocks = [("Q_ii + (N_min - 1) Q_ij", Q_ii + (n_min - 1) * Q_ij)]
    if n_min > 1:
        blocks.append(("Q_ii - Q_ij", Q_ii - Q_ij))
    for name, W in blocks:
        low = float(np.min(np.linalg.eigvalsh((W + W.T) / 2.0)))
        if low < -1e-9 * max(1.0, float(np.max(np.abs(W)))):
            raise WeightError(
                f"the {n_min}-agent weight Q~ is not PSD: {name} has eigenvalue {low:.3g} < 0 "
                f"(N_min = d_max + 1 = {n_min}); Q_ii is the own block for N_min agents: "
                "build it as Q_own + d_max W with Q_ij = -W (see paper_weights)"
            )
    return Q_ii, Q_ij


def design_distributed(
    A: np.ndarray,
    B: np.ndarray,
    Q_ii: np.ndarray,
    Q_ij: np.ndarray,
    R: np.ndarray,
    graph: Graph,
    a: float | None = None,
    b: float = B_WEIGHT,
    *,
    states: Sequence[str] | None = None,
    inputs: Sequence[str] | None = None,
) -> DistributedDesign:
    """Distributed LQR gain of Theorem 4.1 for ``graph``.

    Parameters
    ----------
    A, B
        Model of one agent (n x n, n x m), deviations from trim.
    Q_ii, Q_ij
        Own and cross blocks of the N_min-agent state weight (Section V:
        diag(0.3, 3, 0.15, 3) and diag(-0.1, -1, -0.05, -1)).
    R
        Input weight of one agent (m x m, PD).
    graph
        Communication graph; d_max fixes N_min = d_max + 1.
    a, b
        M = a I - b A(G). ``a`` defaults to ``b * d_max`` (the paper's a = 2,
        b = 1 for d_max = 2: M is then the Laplacian on regular graphs).
    states, inputs
        Names carried into the local gains (default ``x1..``, ``u1..``).

    Raises
    ------
    DesignParameterError
        b < 0 or a - b d_max < 0.
    WeightError, NotStabilizableError, NotDetectableError
        From the N_min-agent ARE (the N_min-agent Q~ must be PSD).
    """
    A = np.array(A, dtype=float)
    B = np.array(B, dtype=float)
    n, m = A.shape[0], B.shape[1]
    b = float(b)
    a = float(b * graph.d_max if a is None else a)
    _check_ab(a, b, graph)
    n_min = graph.d_max + 1
    Q_ii, Q_ij = check_agent_weights(Q_ii, Q_ij, n, n_min)
    eye = np.eye(n_min)
    q_tilde = np.kron(eye, Q_ii) + np.kron(np.ones((n_min, n_min)) - eye, Q_ij)
    P_a = care(np.kron(eye, A), np.kron(eye, B), q_tilde, np.kron(eye, R))
    P_a11 = P_a[:n, :n].copy()
    P_a12 = P_a[:n, n : 2 * n].copy() if n_min > 1 else np.zeros((n, n))
    P = P_a11 + (n_min - 1) * P_a12
    P_single = care(A, B, Q_ii + (n_min - 1) * Q_ij, R)
    R = check_weight(R, "R", definite=True)
    K = np.linalg.solve(R, B.T @ P)
    K12 = np.linalg.solve(R, B.T @ P_a12)
    return DistributedDesign(
        A=A,
        B=B,
        Q_ii=Q_ii,
        Q_ij=Q_ij,
        R=R,
        graph=graph,
        a=a,
        b=b,
        n_min=n_min,
        P_a=P_a,
        P_a11=P_a11,
        P_a12=P_a12,
        P=P,
        P_single=P_single,
        K=K,
        K12=K12,
        states=_names(states, n, "x"),
        inputs=_names(inputs, m, "u"),
    )


def paper_weights(d_max: int) -> tuple[np.ndarray, np.ndarray]:
    """Q~_ii and Q~_ij of Section V generalized to a graph of maximum degree ``d_max``.

    The paper's blocks are for N_min = 3. Read as the cost (5), they are an own
    weight ``Q_own = Q~_ii + 2 Q~_ij = diag(0.1, 1, 0.05, 1)`` and a pairwise
    weight ``W = -Q~_ij = diag(0.1, 1, 0.05, 1)``.
    For N_min = d_max + 1 agents the own block is the sum of the weights on
    an agent, ``Q~_ii = Q_own + d_max W``, and the cross block stays ``-W``.
    For d_max = 2 this returns the paper's blocks unchanged.

    Examples
    --------
    >>> q_ii, q_ij = paper_weights(4)
    >>> np.diag(q_ii).round(3).tolist()
    [0.5, 5.0, 0.25, 5.0]
    """
    w = -np.asarray(Q_IJ_PAPER)
    q_own = np.asarray(Q_II_PAPER) + 2.0 * np.asarray(Q_IJ_PAPER)
    return q_own + d_max * w, -w


def design_paper(graph: Graph, a: float | None = None, b: float = B_WEIGHT) -> DistributedDesign:
    """Section V design (model (3), :func:`paper_weights`) on ``graph``.

    ``a`` defaults to ``b d_max``: a = 2, b = 1 on the paper's graph.
    """
    q_ii, q_ij = paper_weights(graph.d_max)
    return design_distributed(
        A_PAPER, B_PAPER, q_ii, q_ij, R_PAPER, graph, a, b, states=STATES, inputs=INPUTS
    )


# ------------------------------------------------------------------ closed loop
def closed_loop_matrix(design: DistributedDesign, lost_links: Iterable[Link] = ()) -> sp.csr_array:
    """``I (x) A - (I (x) B) K~'`` with K~' built on G minus ``lost_links``, M's diagonal kept at a.

    This is exactly the formation when every agent drops the neighbour term
    of a lost link (the ``DROP`` policy of :mod:`controllers.law`).
    """
    n_agents = design.graph.n_agents
    eye = sp.identity(n_agents, format="csr")
    acl = sp.kron(eye, sp.csr_array(design.A)) - sp.kron(
        eye, sp.csr_array(design.B)
    ) @ design.gain_matrix(lost_links)
    return sp.csr_array(acl)


def closed_loop_eigenvalues(
    design: DistributedDesign, lost_links: Iterable[Link] = ()
) -> np.ndarray:
    """Closed-loop eigenvalues as the union over lambda in eig(M) of eig(A - B (K - lambda K12)).

    Returns N n values (with multiplicity); cost O(N) blocks of size n for the
    graph families, plus a dense graph eigensolve otherwise.
    """
    lam = design.m_eigenvalues(lost_links)
    uniq, counts = np.unique(np.round(lam, 12), return_counts=True)
    blocks = design.A[None] - design.B[None] @ (
        design.K[None] - uniq[:, None, None] * design.K12[None]
    )
    eigs = np.linalg.eigvals(blocks)
    return np.repeat(eigs, counts, axis=0).ravel()


def spectral_abscissa(design: DistributedDesign, lost_links: Iterable[Link] = ()) -> float:
    """Largest real part of the closed-loop eigenvalues (negative: asymptotically stable)."""
    return float(np.max(closed_loop_eigenvalues(design, lost_links).real))


def direct_closed_loop_eigenvalues(
    design: DistributedDesign, lost_links: Iterable[Link] = ()
) -> np.ndarray:
    """Eigenvalues of the dense closed-loop matrix (for moderate N: cost O((N n)^3))."""
    return np.linalg.eigvals(closed_loop_matrix(design, lost_links).toarray())


def eigenvalue_set_distance(first: np.ndarray, second: np.ndarray) -> float:
    """Hausdorff distance between two eigenvalue sets, relative to max(1, max |lambda|)."""
    first, second = np.asarray(first).ravel(), np.asarray(second).ravel()
    dist = np.abs(first[:, None] - second[None, :])
    hausdorff = max(float(dist.min(axis=1).max()), float(dist.min(axis=0).max()))
    return hausdorff / max(1.0, float(np.max(np.abs(first))))


# ------------------------------------------------------------------------- cost
def global_weight(design: DistributedDesign) -> sp.csr_array:
    """State weight of the global cost on the N agents of the graph (eqs. (5)/(6)).

    The cost is ``sum_i x_i^T Q_own x_i + sum_{(i,j) in E} (x_i - x_j)^T W (x_i - x_j)``
    with the pairwise weight ``W = -Q_ij`` and the own weight
    ``Q_own = Q_ii + (N_min - 1) Q_ij`` (= Q1 of the single-agent ARE), read off
    the N_min-agent problem, whose complete graph it reproduces exactly. As a
    matrix: ``I (x) Q_own + L(G) (x) W``: diagonal block i is
    ``Q_own + d_i W`` (the sum of the weights on agent i, (6)), block (i, j)
    is ``-W = Q_ij`` for each edge and 0 otherwise. The input weight is I (x) R.
    """
    q_own = design.Q_ii + (design.n_min - 1) * design.Q_ij
    w = -design.Q_ij
    g = design.graph
    q = sp.kron(sp.identity(g.n_agents, format="csr"), sp.csr_array(q_own)) + sp.kron(
        sp.csr_array(g.laplacian(sparse=True)), sp.csr_array(w)
    )
    return sp.csr_array(q)


def _covariance(design: DistributedDesign, X0: np.ndarray | None) -> np.ndarray:
    size = design.graph.n_agents * design.n_states
    if X0 is None:
        return np.eye(size)
    X0 = check_weight(X0, "X0", definite=False)
    if X0.shape != (size, size):
        raise WeightError(f"X0 must be {size}x{size} (N n), got shape {X0.shape}")
    return X0


def distributed_cost(design: DistributedDesign, X0: np.ndarray | None = None) -> float:
    """``trace(P~ X0)`` with P~ from Lyapunov (14); ``inf`` when the closed loop is not stable.

    X0 is the covariance of the initial state (default I: the expected cost
    for unit-variance independent initial deviations).
    """
    X0 = _covariance(design, X0)
    acl = closed_loop_matrix(design).toarray()
    if np.max(np.linalg.eigvals(acl).real) >= 0.0:
        return float("inf")
    kt = design.gain_matrix().toarray()
    r_big = np.kron(np.eye(design.graph.n_agents), design.R)
    rhs = global_weight(design).toarray() + kt.T @ r_big @ kt
    p_tilde = sla.solve_continuous_lyapunov(acl.T, -rhs)
    return float(np.trace(p_tilde @ X0))


def centralized_cost(design: DistributedDesign, X0: np.ndarray | None = None) -> float:
    """``trace(P_c X0)`` of the centralized LQR optimum for the cost of :func:`global_weight`."""
    X0 = _covariance(design, X0)
    eye = np.eye(design.graph.n_agents)
    p_c = care(
        np.kron(eye, design.A),
        np.kron(eye, design.B),
        global_weight(design).toarray(),
        np.kron(eye, design.R),
    )
    return float(np.trace(p_c @ X0))


def cost_ratio(design: DistributedDesign, X0: np.ndarray | None = None) -> float:
    """Distributed cost over centralized optimum (>= 1; ``inf`` if the law does not stabilize)."""
    return _ratio(distributed_cost(design, X0), centralized_cost(design, X0))


def _ratio(dist: float, cent: float) -> float:
    if cent <= 1e-300:
        return 1.0 if dist <= 1e-300 else float("inf")
    return dist / cent


# ------------------------------------------------------------------ certificate
@dataclass(frozen=True)
class Certificate:
    """Checks of one design (see :func:`certify`).

    Attributes
    ----------
    identity_relative_error
        ``|P_a11 + (N_min-1) P_a12 - P_single|_F / |P_single|_F``.
    disagreement_identity_relative_error
        ``|P_a11 - P_a12 - P_d|_F / |P_d|_F``, P_d the ARE solution with Q_ii - Q_ij.
    structure_relative_error
        Largest deviation of a block of P_a from the structure (8), over |P_a|_F.
    spectral_abscissa
        Max real part of the union over eig(M) of eig(A - B (K - lambda K12)).
    stable
        ``spectral_abscissa < 0``.
    direct_spectral_abscissa, eigenvalue_match_error
        From the dense closed loop (None above ``direct_max_states``).
    cost_distributed, cost_centralized, cost_ratio
        trace(P X0) of both laws and their ratio (None above ``cost_max_states``).
    """

    identity_relative_error: float
    disagreement_identity_relative_error: float
    structure_relative_error: float
    spectral_abscissa: float
    stable: bool
    direct_spectral_abscissa: float | None
    eigenvalue_match_error: float | None
    cost_distributed: float | None
    cost_centralized: float | None
    cost_ratio: float | None


def _rel(x: np.ndarray, ref: np.ndarray) -> float:
    return float(np.linalg.norm(x - ref)) / max(float(np.linalg.norm(ref)), 1e-300)


def _structure_error(design: DistributedDesign) -> float:
    n, worst = design.n_states, 0.0
    for i in range(design.n_min):
        for j in range(design.n_min):
            block = design.P_a[i * n : (i + 1) * n, j * n : (j + 1) * n]
            ref = design.P_a11 if i == j else design.P_a12
            worst = max(worst, float(np.linalg.norm(block - ref)))
    return worst / max(float(np.linalg.norm(design.P_a)), 1e-300)


def certify(
    design: DistributedDesign,
    X0: np.ndarray | None = None,
    *,
    direct_max_states: int = 400,
    cost_max_states: int = 400,
) -> Certificate:
    """Identity, stability and cost checks of ``design``.

    The dense eigen-decomposition is done when N n <= ``direct_max_states``,
    the costs when N n <= ``cost_max_states`` (both are O((N n)^3)).
    """
    size = design.graph.n_agents * design.n_states
    p_d = (
        care(design.A, design.B, design.Q_ii - design.Q_ij, design.R)
        if design.n_min > 1
        else design.P_a11
    )
    union = closed_loop_eigenvalues(design)
    alpha = float(np.max(union.real))
    direct_alpha = match = None
    if size <= direct_max_states:
        direct = direct_closed_loop_eigenvalues(design)
        direct_alpha = float(np.max(direct.real))
        match = eigenvalue_set_distance(direct, union)
    c_dist = c_cent = ratio = None
    if size <= cost_max_states:
        c_dist = distributed_cost(design, X0)
        c_cent = centralized_cost(design, X0)
        ratio = _ratio(c_dist, c_cent)
    return Certificate(
        identity_relative_error=_rel(design.P, design.P_single),
        disagreement_identity_relative_error=_rel(design.P_a11 - design.P_a12, p_d),
        structure_relative_error=_structure_error(design),
        spectral_abscissa=alpha,
        stable=alpha < 0.0,
        direct_spectral_abscissa=direct_alpha,
        eigenvalue_match_error=match,
        cost_distributed=c_dist,
        cost_centralized=c_cent,
        cost_ratio=ratio,
    )
