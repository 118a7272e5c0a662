"""Integral action for height and airspeed tracking (Section IV-C), with anti-windup.

One agent's longitudinal model (states ``u, w, q, theta``, PAPER-NOTES.md
section 1 order) is augmented with

- the height deviation ``h`` [m], ``h_dot = sin(theta0) u - cos(theta0) w + V0 theta``
  (only when height is tracked: with no height integrator h would be an
  unobservable pole at 0 and the ARE would have no stabilizing solution), and
- one integrator per tracked output, in the order of :attr:`IntegralSpec.outputs`:
  ``z_h_dot = h - h_ref`` [m s] and ``z_V_dot = dV - dV_ref`` [m], where the
  airspeed deviation is ``dV = cos(theta0) u + sin(theta0) w`` (alpha0 = theta0
  in level trim).

Weights (the paper's Q~_I = blockdiag(Q~, gamma I), R~_I = rho I, with the
height state given no weight of its own): the own block of the N_min-agent
weight is ``blockdiag(Q~_ii, 0 on h, gamma I_p)``, the cross block
``blockdiag(Q~_ij, 0, 0)``: agents are coupled through their plant states only,
each integrator is weighted on its own agent. ``R~_I = rho I_m``.

The distributed gain is designed with the same routine as without integral
action (:func:`controllers.distributed.design_distributed`) on the augmented
agent; :class:`IntegralDesign` splits it into ``K_P`` (columns of x and h) and
``K_I`` (columns of the integrators), ``u = -K_P [x; h] - K_I z``.

Anti-windup: *conditional integration* (clamping), :func:`conditional_integration`.
While an input is at a limit, an integrator does not integrate in the
direction that would push that input further into the limit.

Examples
--------
>>> import numpy as np
>>> from controllers.paper import A_PAPER
>>> round(float(np.degrees(trim_pitch_from_model(A_PAPER))), 2)
-4.9
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from controllers.distributed import DistributedDesign, LocalGains, design_distributed, paper_weights
from controllers.errors import IntegralSpecError
from controllers.graph import Graph
from controllers.paper import (
    A_PAPER,
    AIRSPEED_TRIM_MPS,
    B_PAPER,
    B_WEIGHT,
    GAMMA_INTEGRAL_PAPER,
    INPUTS,
    RHO_INTEGRAL_PAPER,
    STATES,
)

__all__ = [
    "INTEGRAL_OUTPUTS",
    "AugmentedModel",
    "IntegralDesign",
    "IntegralSpec",
    "augment",
    "augmented_weights",
    "conditional_integration",
    "design_integral",
    "design_paper_integral",
    "trim_pitch_from_model",
]

#: Outputs that can carry an integrator, and the name of each integrator state.
INTEGRAL_OUTPUTS: dict[str, str] = {"height": "z_h", "airspeed": "z_V"}


@dataclass(frozen=True)
class IntegralSpec:
    """Which outputs are integrated and how they are weighted.

    Attributes
    ----------
    outputs
        Subset of ``("height", "airspeed")``, in integrator order (paper choice: both).
    gamma
        Weight on each integrator state (paper: 1).
    rho
        Input weight, R~_I = rho I (paper: 10).
    airspeed0_mps
        Trim airspeed V0 [m/s] of the h_dot row.
    theta0_rad
        Trim pitch [rad]; None reads it from A's gravity column (:func:`trim_pitch_from_model`).
    """

    outputs: tuple[str, ...] = ("height", "airspeed")
    gamma: float = GAMMA_INTEGRAL_PAPER
    rho: float = RHO_INTEGRAL_PAPER
    airspeed0_mps: float = AIRSPEED_TRIM_MPS
    theta0_rad: float | None = None

    def __post_init__(self) -> None:
        outs = tuple(self.outputs)
        object.__setattr__(self, "outputs", outs)
        bad = [o for o in outs if o not in INTEGRAL_OUTPUTS]
        if bad or not outs or len(set(outs)) != len(outs):
            raise IntegralSpecError(
                f"integral outputs must be distinct names from {tuple(INTEGRAL_OUTPUTS)}, "
                f"got {outs}"
            )
        if not self.gamma > 0.0 or not self.rho > 0.0:
            raise IntegralSpecError(
                f"gamma and rho must be positive, got gamma = {self.gamma}, rho = {self.rho}"
            )
        if not self.airspeed0_mps > 0.0:
            raise IntegralSpecError(f"trim airspeed must be positive, got {self.airspeed0_mps} m/s")

    @property
    def tracks_height(self) -> bool:
        return "height" in self.outputs

    @property
    def integrator_names(self) -> tuple[str, ...]:
        return tuple(INTEGRAL_OUTPUTS[o] for o in self.outputs)


def trim_pitch_from_model(A: np.ndarray) -> float:
    """Trim pitch theta0 [rad] from the gravity column: atan2(-A[1,3], -A[0,3]).

    X_theta = -g cos(theta0), Z_theta = -g sin(theta0) (PAPER-NOTES.md section 2);
    the paper's model (3) gives about -4.9 deg.
    """
    A = np.asarray(A, dtype=float)
    return float(np.arctan2(-A[1, 3], -A[0, 3]))


@dataclass(frozen=True)
class AugmentedModel:
    """One agent with height and integrators.

    Attributes
    ----------
    A, B
        Augmented matrices (states :attr:`states`).
    C
        Rows of the integrated outputs (p x n_aug): ``z_dot = C x_aug - reference``.
    states, inputs
        Names: ``u, w, q, theta[, h], z_...``.
    n_plant
        Number of plant states (4) ; columns ``n_plant:n_proportional`` hold h.
    n_proportional
        Columns that K_P acts on (plant states and h).
    theta0_rad, airspeed0_mps
        Trim values used in the h_dot and dV rows.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    n_plant: int
    n_proportional: int
    theta0_rad: float
    airspeed0_mps: float


def augment(A: np.ndarray, B: np.ndarray, spec: IntegralSpec) -> AugmentedModel:
    """Append h (if height is tracked) and one integrator per output to the (u, w, q, theta) model.

    The rows are those of the module docstring; the plant states must be in the order of (3).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if A.shape != (4, 4) or B.shape[0] != 4:
        raise IntegralSpecError(
            f"integral action needs the longitudinal model with states {STATES}, got A {A.shape}"
        )
    theta0 = trim_pitch_from_model(A) if spec.theta0_rad is None else float(spec.theta0_rad)
    v0 = float(spec.airspeed0_mps)
    s, c = np.sin(theta0), np.cos(theta0)
    rows = {
        "height": np.array([0.0, 0.0, 0.0, 0.0, 1.0]),  # picks h
        "airspeed": np.array([c, s, 0.0, 0.0, 0.0]),  # dV = cos(theta0) u + sin(theta0) w
    }
    n_prop = 5 if spec.tracks_height else 4
    p = len(spec.outputs)
    n_aug = n_prop + p
    A_aug = np.zeros((n_aug, n_aug))
    A_aug[:4, :4] = A
    if spec.tracks_height:
        A_aug[4, :4] = [s, -c, 0.0, v0]
    C = np.zeros((p, n_aug))
    for k, out in enumerate(spec.outputs):
        C[k, :n_prop] = rows[out][:n_prop]
    A_aug[n_prop:, :] = C
    B_aug = np.zeros((n_aug, B.shape[1]))
    B_aug[:4] = B
    states = (*STATES, *(("h",) if spec.tracks_height else ()), *spec.integrator_names)
    return AugmentedModel(
        A=A_aug,
        B=B_aug,
        C=C,
        states=states,
        inputs=INPUTS,
        n_plant=4,
        n_proportional=n_prop,
        theta0_rad=theta0,
        airspeed0_mps=v0,
    )


def augmented_weights(
    Q_ii: np.ndarray, Q_ij: np.ndarray, model: AugmentedModel, spec: IntegralSpec
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(blockdiag(Q_ii, 0 on h, gamma I), blockdiag(Q_ij, 0, 0), rho I)`` for ``model``."""
    n_h = model.n_proportional - model.n_plant
    p = len(spec.outputs)
    own = sla.block_diag(
        np.asarray(Q_ii, dtype=float), np.zeros((n_h, n_h)), spec.gamma * np.eye(p)
    )
    cross = sla.block_diag(np.asarray(Q_ij, dtype=float), np.zeros((n_h + p, n_h + p)))
    return own, cross, spec.rho * np.eye(model.B.shape[1])


@dataclass(frozen=True)
class IntegralDesign:
    """Distributed design on the augmented agent, with the K_P / K_I split.

    Attributes
    ----------
    distributed
        The design on the augmented model (K, K12, certificates as without integral action).
    model
        The augmented agent.
    spec
        Outputs and weights used.
    """

    distributed: DistributedDesign
    model: AugmentedModel
    spec: IntegralSpec

    def _split(self, gain: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = self.model.n_proportional
        return gain[:, :k], gain[:, k:]

    @property
    def K_P(self) -> np.ndarray:  # noqa: N802 (control notation)
        """Columns of K on x and h (m x n_proportional)."""
        return self._split(self.distributed.K)[0]

    @property
    def K_I(self) -> np.ndarray:  # noqa: N802 (control notation)
        """Columns of K on the integrators (m x p)."""
        return self._split(self.distributed.K)[1]

    @property
    def K12_P(self) -> np.ndarray:  # noqa: N802 (control notation)
        return self._split(self.distributed.K12)[0]

    @property
    def K12_I(self) -> np.ndarray:  # noqa: N802 (control notation)
        return self._split(self.distributed.K12)[1]

    def local_gains(self, agent_id: int) -> LocalGains:
        """Own and neighbour gains on the augmented state (:attr:`AugmentedModel.states`)."""
        return self.distributed.local_gains(agent_id)


def design_integral(
    A: np.ndarray,
    B: np.ndarray,
    Q_ii: np.ndarray,
    Q_ij: np.ndarray,
    graph: Graph,
    spec: IntegralSpec | None = None,
    a: float | None = None,
    b: float = B_WEIGHT,
) -> IntegralDesign:
    """Distributed LQR with integral action on ``graph`` (weights: module docstring)."""
    spec = IntegralSpec() if spec is None else spec
    model = augment(A, B, spec)
    own, cross, r = augmented_weights(Q_ii, Q_ij, model, spec)
    dist = design_distributed(
        model.A, model.B, own, cross, r, graph, a, b, states=model.states, inputs=model.inputs
    )
    return IntegralDesign(distributed=dist, model=model, spec=spec)


def design_paper_integral(
    graph: Graph, spec: IntegralSpec | None = None, a: float | None = None, b: float = B_WEIGHT
) -> IntegralDesign:
    """Section V with integral action: model (3), paper weights (gamma = 1, rho = 10)."""
    q_ii, q_ij = paper_weights(graph.d_max)
    return design_integral(A_PAPER, B_PAPER, q_ii, q_ij, graph, spec, a, b)


def conditional_integration(
    z: np.ndarray,
    error: np.ndarray,
    dt_s: float,
    integrator_gain: np.ndarray,
    at_upper: Sequence[bool],
    at_lower: Sequence[bool],
) -> np.ndarray:
    """Integrate ``z += error dt`` except where that pushes a saturated input further out.

    Parameters
    ----------
    z
        Integrator states (p,).
    error
        Output minus reference (p,).
    dt_s
        Step [s].
    integrator_gain
        The own gain's integrator columns (m x p); the input moves by
        ``-integrator_gain @ dz`` (sign convention u = -K x).
    at_upper, at_lower
        Per input (m,): the unsaturated command is above the upper / below the lower limit.

    Returns
    -------
    numpy.ndarray
        New integrator states; component k is frozen when, for some saturated
        input j, ``-integrator_gain[j, k] * error[k]`` points out of the limit.
    """
    z = np.asarray(z, dtype=float)
    dz = np.asarray(error, dtype=float) * float(dt_s)
    effect = -np.asarray(integrator_gain, dtype=float) * dz[None, :]  # (m, p)
    up = np.asarray(at_upper, dtype=bool)[:, None]
    low = np.asarray(at_lower, dtype=bool)[:, None]
    freeze = np.any((up & (effect > 0.0)) | (low & (effect < 0.0)), axis=0)
    return z + np.where(freeze, 0.0, dz)
