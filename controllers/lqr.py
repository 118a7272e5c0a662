"""Continuous-time LQR on python-control, with checks that fail with typed errors.

Sign convention (written once here, used by the whole package): the control
is ``u = -K x`` with ``K = R^-1 B^T P`` and P the stabilizing solution of the
algebraic Riccati equation ``A^T P + P A - P B R^-1 B^T P + Q = 0``.

Before solving, :func:`check_lqr_problem` verifies what the ARE needs and
raises, naming the failing condition and what to do:

- :class:`~controllers.errors.WeightError`: Q not symmetric positive
  semidefinite, R not symmetric positive definite, or shapes that do not match.
- :class:`~controllers.errors.NotStabilizableError`: (A, B) has a mode with
  Re >= 0 that B cannot reach (PBH: rank [A - lambda I, B] < n).
- :class:`~controllers.errors.NotDetectableError`: (Q, A) has a mode with
  Re >= 0 the cost does not see (PBH: rank [A - lambda I; Q] < n).

python-control is imported inside the functions that solve (here, in
:mod:`controllers.discrete` and in :mod:`controllers.lateral`), not at the top of
the modules: importing it loads matplotlib.pyplot, scipy.signal and scipy.stats
(1.7 s of the 2.7 s an external agent spent importing), which a process that
only flies a law never needs (docs/performance.md, "The suite's time").

Examples
--------
A scalar integrator x' = u with cost q x^2 + r u^2 has K = sqrt(q / r):

>>> import numpy as np
>>> res = lqr(np.zeros((1, 1)), np.ones((1, 1)), 4.0 * np.eye(1), np.eye(1))
>>> round(float(res.K[0, 0]), 12)
2.0
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.errors import NotDetectableError, NotStabilizableError, WeightError

__all__ = [
    "LqrResult",
    "care",
    "check_lqr_problem",
    "check_weight",
    "is_detectable",
    "is_stabilizable",
    "lqr",
    "uncontrollable_modes",
    "unobservable_modes",
]

#: Relative tolerance of the symmetry and definiteness checks.
_SYM_RTOL = 1e-9
#: An eigenvalue with Re > -_MARGIN * max(1, |lambda|) counts as not asymptotically stable.
_MARGIN = 1e-9


@dataclass(frozen=True)
class LqrResult:
    """Solution of one LQR problem.

    Attributes
    ----------
    K
        Gain, ``u = -K x`` (m x n).
    P
        Stabilizing ARE solution (n x n, symmetric PSD).
    poles
        Eigenvalues of A - B K.
    """

    K: np.ndarray
    P: np.ndarray
    poles: np.ndarray


def _as_matrix(x: np.ndarray | float, name: str) -> np.ndarray:
    mat = np.atleast_2d(np.asarray(x, dtype=float))
    if mat.ndim != 2:
        raise WeightError(f"{name} must be a matrix, got shape {mat.shape}")
    if not np.all(np.isfinite(mat)):
        raise WeightError(f"{name} has non-finite entries: replace NaN/inf")
    return mat


def check_weight(W: np.ndarray, name: str, *, definite: bool) -> np.ndarray:
    """Return W as a float matrix after checking it is symmetric PSD (PD if ``definite``)."""
    W = _as_matrix(W, name)
    if W.shape[0] != W.shape[1]:
        raise WeightError(f"{name} must be square, got shape {W.shape}")
    scale = max(1.0, float(np.max(np.abs(W))))
    asym = float(np.max(np.abs(W - W.T)))
    if asym > _SYM_RTOL * scale:
        raise WeightError(
            f"{name} is not symmetric (max |{name} - {name}^T| = {asym:.3g}): "
            f"use ({name} + {name}^T) / 2"
        )
    low = float(np.min(np.linalg.eigvalsh((W + W.T) / 2.0)))
    if definite and low <= _SYM_RTOL * scale:
        raise WeightError(
            f"{name} is not positive definite (smallest eigenvalue {low:.3g}): "
            f"every input needs a positive weight"
        )
    if not definite and low < -_SYM_RTOL * scale:
        raise WeightError(
            f"{name} is not positive semidefinite (smallest eigenvalue {low:.3g}): "
            f"check the signs of the weights"
        )
    return (W + W.T) / 2.0


def _unstable_eigs(A: np.ndarray) -> np.ndarray:
    """Distinct eigenvalues with Re >= 0 (repeats, e.g. of N identical agents, merged)."""
    lam = np.linalg.eigvals(A)
    lam = lam[lam.real > -_MARGIN * np.maximum(1.0, np.abs(lam))]
    distinct: list[complex] = []
    for value in lam:  # a cluster within 1e-6 (a numerically split Jordan block) is one mode
        if not any(abs(value - d) <= 1e-6 * max(1.0, abs(d)) for d in distinct):
            distinct.append(complex(value))
    return np.array(distinct, dtype=complex)


def _rank_deficient(stack: np.ndarray) -> bool:
    s = np.linalg.svd(stack, compute_uv=False)
    n = min(stack.shape)
    return bool(s[n - 1] <= 1e-9 * max(1.0, s[0]))


def uncontrollable_modes(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Eigenvalues of A with Re >= 0 that fail the PBH test rank [A - lambda I, B] = n."""
    A, B = _as_matrix(A, "A"), _as_matrix(B, "B")
    n = A.shape[0]
    bad = [lam for lam in _unstable_eigs(A) if _rank_deficient(np.hstack([A - lam * np.eye(n), B]))]
    return np.array(bad, dtype=complex)


def unobservable_modes(Q: np.ndarray, A: np.ndarray) -> np.ndarray:
    """Eigenvalues of A with Re >= 0 that fail the PBH test rank [A - lambda I; Q] = n."""
    A, Q = _as_matrix(A, "A"), _as_matrix(Q, "Q")
    n = A.shape[0]
    bad = [lam for lam in _unstable_eigs(A) if _rank_deficient(np.vstack([A - lam * np.eye(n), Q]))]
    return np.array(bad, dtype=complex)


def is_stabilizable(A: np.ndarray, B: np.ndarray) -> bool:
    """True when every mode with Re >= 0 is controllable (PBH)."""
    return uncontrollable_modes(A, B).size == 0


def is_detectable(Q: np.ndarray, A: np.ndarray) -> bool:
    """True when every mode with Re >= 0 is seen by Q (PBH, same kernel as C with C^T C = Q)."""
    return unobservable_modes(Q, A).size == 0


def _fmt(modes: np.ndarray) -> str:
    return ", ".join(f"{complex(m):.4g}" for m in modes)


def check_lqr_problem(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Check shapes, weights, stabilizability and detectability; return float copies.

    Raises
    ------
    WeightError, NotStabilizableError, NotDetectableError
    """
    A, B = _as_matrix(A, "A"), _as_matrix(B, "B")
    n = A.shape[0]
    if A.shape != (n, n):
        raise WeightError(f"A must be square, got shape {A.shape}")
    if B.shape[0] != n:
        raise WeightError(f"B must have {n} rows like A, got shape {B.shape}")
    Q = check_weight(Q, "Q", definite=False)
    R = check_weight(R, "R", definite=True)
    if Q.shape != (n, n):
        raise WeightError(f"Q must be {n}x{n} like A, got shape {Q.shape}")
    if R.shape != (B.shape[1], B.shape[1]):
        raise WeightError(f"R must be {B.shape[1]}x{B.shape[1]} (one row per input), got {R.shape}")
    bad = uncontrollable_modes(A, B)
    if bad.size:
        raise NotStabilizableError(
            f"(A, B) is not stabilizable: mode(s) {_fmt(bad)} cannot be moved by any input; "
            "add an actuator that reaches them or remove those states from the model"
        )
    bad = unobservable_modes(Q, A)
    if bad.size:
        raise NotDetectableError(
            f"(Q, A) is not detectable: mode(s) {_fmt(bad)} carry no weight in Q; "
            "put a positive weight on those states or remove them from the model"
        )
    return A, B, Q, R


def care(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Stabilizing solution P of A^T P + P A - P B R^-1 B^T P + Q = 0 (checked, symmetrized)."""
    import control as ct  # here, not at the top (module docstring)

    A, B, Q, R = check_lqr_problem(A, B, Q, R)
    P, _, _ = ct.care(A, B, Q, R)
    P = np.asarray(P, dtype=float)
    return (P + P.T) / 2.0


def lqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> LqrResult:
    """Continuous LQR gain ``K`` for ``u = -K x`` (python-control ``lqr``) after the checks."""
    import control as ct  # here, not at the top (module docstring)

    A, B, Q, R = check_lqr_problem(A, B, Q, R)
    K, P, poles = ct.lqr(A, B, Q, R)
    P = np.asarray(P, dtype=float)
    return LqrResult(K=np.asarray(K, dtype=float), P=(P + P.T) / 2.0, poles=np.asarray(poles))
