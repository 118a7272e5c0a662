"""controllers.discrete: Theorem 4.1 in discrete time with actuator lags and a command delay."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from controllers import complete, design_paper, paper_graph, paper_weights
from controllers.discrete import (
    DiscreteSpec,
    certify_discrete,
    dare,
    design_discrete,
    design_realistic,
)
from controllers.errors import NotStabilizableError
from controllers.margins import loop_margins
from controllers.paper import A_PAPER, B_PAPER, R_PAPER
from controllers.sampled import FormationTiming

INTEGRAL = ("height", "airspeed")


@pytest.fixture(scope="module", params=[None, INTEGRAL], ids=["lqr", "integral"])
def realistic(request):
    return design_realistic(paper_graph(), DiscreteSpec(40.0, 0.025, (0.04, 0.04)), request.param)


def test_certificates_hold_in_discrete_time(realistic):
    c = certify_discrete(realistic)
    # identity of P and of K (measured 1e-12 to 1e-11; DARE accuracy)
    assert c.identity_relative_error < 1e-10
    assert c.gain_identity_relative_error < 1e-10
    # union over eig(M) of the blocks = dense formation spectrum (measured 7e-15)
    assert c.eigenvalue_match_error < 1e-10
    # stable before and after the Fig. 7 link loss (graph without 1-2)
    assert c.spectral_radius < 1.0 and c.spectral_radius_after_faults < 1.0 and c.stable
    # cost against the centralized discrete LQR (measured 1.0001 and 1.0007)
    assert 1.0 <= c.cost_ratio < 1.005


def test_state_vector_of_the_law(realistic):
    states = realistic.distributed.states
    assert states[:4] == ("u", "w", "q", "theta")
    assert states[-4:] == ("elevator_actuator", "throttle_actuator", "elevator_sent_1",
                           "throttle_sent_1")  # one tick of delay: one command in flight
    assert realistic.internal.states == states[-4:]
    if realistic.integral is not None:
        assert states[4:7] == ("h", "z_h", "z_V")
    # the first-order lag of 40 ms sampled at 40 Hz: exp(-0.025 / 0.04) on the diagonal
    assert realistic.internal.Phi[0, 0] == pytest.approx(np.exp(-0.625), rel=1e-12)


@pytest.mark.slow
def test_delay_margin_of_at_least_one_tick(realistic):
    # flown with 40 ms servos and one tick of delay, neighbour vectors one tick old:
    # stable from 0 to at least 25 ms beyond the tick it was designed for
    for taus in ((0.03, 0.03), (0.05, 0.05)):
        m = loop_margins(realistic, FormationTiming(40.0, 0.025, "one_tick_old"),
                         actuator_time_constants_s=taus, lost_links=[(1, 2)])
        assert m.stable
        assert m.min_stable_delay_s == 0.0
        assert m.delay_margin_one_tick_old_s >= 0.05 and m.delay_margin_fresh_s >= 0.05
        assert m.delay_margin_after_faults_s >= 0.05


def test_complete_graph_gives_the_centralized_gain():
    # on K_{N_min} with a = N_min - 1, b = 1 the distributed gain is the N_min-agent optimum
    g = complete(3)
    q_ii, q_ij = paper_weights(g.d_max)
    d = design_discrete(A_PAPER, B_PAPER, q_ii, q_ij, R_PAPER, g, DiscreteSpec(40.0, 0.0, (0, 0)))
    dd = d.distributed
    eye = np.eye(3)
    big_a, big_b, big_r = np.kron(eye, dd.A), np.kron(eye, dd.B), np.kron(eye, dd.R)
    q = np.kron(eye, dd.Q_ii) + np.kron(np.ones((3, 3)) - eye, dd.Q_ij)
    k_opt, _, _ = ct.dlqr(big_a, big_b, q, big_r)
    np.testing.assert_allclose(dd.gain_matrix().toarray(), k_opt, rtol=1e-8, atol=1e-10)


def test_no_delay_no_lag_is_the_zoh_model():
    q_ii, q_ij = paper_weights(2)
    d = design_discrete(A_PAPER, B_PAPER, q_ii, q_ij, R_PAPER, paper_graph(),
                        DiscreteSpec(40.0, 0.0, (0.0, 0.0)))
    sysd = ct.c2d(ct.ss(A_PAPER, B_PAPER, np.eye(4), 0), 0.025, method="zoh")
    np.testing.assert_allclose(d.distributed.A, sysd.A, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(d.distributed.B, sysd.B, rtol=1e-11, atol=1e-14)
    assert d.internal.n_states == 0
    # single-agent identity side: python-control dlqr with Q1 gives the same K
    k1, _, _ = ct.dlqr(sysd.A, sysd.B, q_ii + 2 * q_ij, R_PAPER)
    np.testing.assert_allclose(d.distributed.K, k1, rtol=1e-9, atol=1e-12)


def test_paper_design_cannot_stand_the_realistic_loop():
    # what the realistic design answers: the continuous paper gains with 40 ms servos
    # and one tick of delay are unstable
    m = loop_margins(design_paper(paper_graph()), FormationTiming(40.0, 0.025, "one_tick_old"),
                     actuator_time_constants_s=(0.04, 0.04))
    assert m.spectral_radius > 1.0 and not m.stable


def test_dare_refuses_an_unstabilizable_pair():
    with pytest.raises(NotStabilizableError, match="no stabilizing solution"):
        dare(np.array([[1.5]]), np.zeros((1, 1)), np.eye(1), np.eye(1))
