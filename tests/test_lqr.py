"""LQR on python-control: closed forms and the typed errors of the checks."""

from __future__ import annotations

import numpy as np
import pytest

from controllers import (
    ControllersError,
    NotDetectableError,
    NotStabilizableError,
    WeightError,
    care,
    is_detectable,
    is_stabilizable,
    lqr,
)


@pytest.mark.parametrize(("q", "r"), [(1.0, 1.0), (4.0, 1.0), (0.3, 10.0), (1e-3, 1e3)])
def test_scalar_integrator_gain_is_sqrt_q_over_r(q, r):
    res = lqr(np.zeros((1, 1)), np.ones((1, 1)), q * np.eye(1), r * np.eye(1))
    # 1e-10: the Schur-based ARE solver loses a few digits when q / r spans 1e-6
    assert res.K[0, 0] == pytest.approx(np.sqrt(q / r), rel=1e-10)
    assert res.P[0, 0] == pytest.approx(np.sqrt(q * r), rel=1e-10)
    assert res.poles[0].real == pytest.approx(-np.sqrt(q / r), rel=1e-10)


def test_double_integrator_closed_form():
    # x'' = u, Q = I, R = 1: K = [1, sqrt(3)], P = [[sqrt 3, 1], [1, sqrt 3]]
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    res = lqr(A, B, np.eye(2), np.eye(1))
    np.testing.assert_allclose(res.K, [[1.0, np.sqrt(3.0)]], rtol=1e-12)
    np.testing.assert_allclose(res.P, [[np.sqrt(3.0), 1.0], [1.0, np.sqrt(3.0)]], rtol=1e-12)


def test_care_residual_is_zero_for_the_paper_model():
    from controllers.paper import A_PAPER, B_PAPER, R_PAPER

    Q = np.diag([0.1, 1.0, 0.05, 1.0])
    P = care(A_PAPER, B_PAPER, Q, R_PAPER)
    res = A_PAPER.T @ P + P @ A_PAPER - P @ B_PAPER @ np.linalg.solve(R_PAPER, B_PAPER.T @ P) + Q
    assert np.linalg.norm(res) / np.linalg.norm(P) < 1e-12  # relative ARE residual
    np.testing.assert_array_equal(P, P.T)  # symmetrized exactly


def test_unstabilizable_pair_is_named():
    A = np.diag([1.0, -1.0])
    B = np.array([[0.0], [1.0]])  # the unstable mode at +1 is unreachable
    assert not is_stabilizable(A, B)
    with pytest.raises(NotStabilizableError, match=r"not stabilizable: mode\(s\) 1\+0j"):
        lqr(A, B, np.eye(2), np.eye(1))


def test_stable_uncontrollable_mode_is_fine():
    A = np.diag([-1.0, 0.0])
    B = np.array([[0.0], [1.0]])
    assert is_stabilizable(A, B)
    res = lqr(A, B, np.eye(2), np.eye(1))
    assert np.max(res.poles.real) < 0.0


def test_undetectable_pair_is_named():
    A = np.diag([1.0, -1.0])
    Q = np.diag([0.0, 1.0])  # the unstable mode carries no weight
    assert not is_detectable(Q, A)
    with pytest.raises(NotDetectableError, match="not detectable"):
        lqr(A, np.eye(2), Q, np.eye(2))


def test_marginal_unobserved_mode_is_undetectable():
    # an integrator the cost does not see: ARE has no stabilizing solution
    with pytest.raises(NotDetectableError, match="put a positive weight"):
        lqr(np.zeros((1, 1)), np.ones((1, 1)), np.zeros((1, 1)), np.eye(1))


@pytest.mark.parametrize(
    ("Q", "R", "message"),
    [
        (np.diag([1.0, -0.1]), np.eye(1), "Q is not positive semidefinite"),
        (np.array([[1.0, 0.5], [0.0, 1.0]]), np.eye(1), "Q is not symmetric"),
        (np.eye(2), np.zeros((1, 1)), "R is not positive definite"),
        (np.eye(2), -np.eye(1), "R is not positive definite"),
        (np.eye(3), np.eye(1), "Q must be 2x2"),
        (np.eye(2), np.eye(2), "R must be 1x1"),
        (np.array([[np.nan, 0.0], [0.0, 1.0]]), np.eye(1), "non-finite"),
    ],
)
def test_bad_weights_are_named(Q, R, message):
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    with pytest.raises(WeightError, match=message):
        lqr(A, B, Q, R)


def test_errors_share_one_base():
    for cls in (WeightError, NotStabilizableError, NotDetectableError):
        assert issubclass(cls, ControllersError)
