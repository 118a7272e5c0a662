"""controllers.sampled: delayed ZOH, lifted agent, formation blocks, delay margin, time domain."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from controllers import design_paper, paper_graph
from controllers.errors import DesignParameterError
from controllers.sampled import (
    FormationTiming,
    block_transition,
    delay_margin,
    delayed_zoh,
    expm_small,
    formation_transition,
    sampled_agent,
    simulate_delayed_formation,
    spectral_radius,
    with_actuators,
)

ONE = np.ones((1, 1))
ZERO = np.zeros((1, 1))


def test_expm_small_matches_scipy():
    rng = np.random.default_rng(3)
    for scale in (1e-3, 1.0, 30.0):
        M = rng.standard_normal((8, 8)) * scale
        ref = sla.expm(M)
        # scaling and squaring of an 18-term Taylor series: ~1e-12 relative at norm 100
        assert np.linalg.norm(expm_small(M) - ref) <= 1e-11 * np.linalg.norm(ref)


def test_delayed_zoh_of_an_integrator_splits_the_period():
    # x' = u: the command of t_{k-l} acts over the last T - tau of the period, the older one before
    z = delayed_zoh(ZERO, ONE, 0.1, 0.23)
    assert z.whole_ticks == 2
    assert z.fraction_s == pytest.approx(0.03, abs=1e-15)
    assert z.Gamma_after[0, 0] == pytest.approx(0.07, abs=1e-14)
    assert z.Gamma_before[0, 0] == pytest.approx(0.03, abs=1e-14)


def test_delayed_zoh_without_delay_is_c2d():
    A, B = design_paper(paper_graph()).A, design_paper(paper_graph()).B
    z = delayed_zoh(A, B, 0.025, 0.0)
    Phi = sla.expm(A * 0.025)
    Gamma = np.linalg.solve(A, (Phi - np.eye(4)) @ B)  # A invertible for (3)
    np.testing.assert_allclose(z.Phi, Phi, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(z.Gamma_after, Gamma, rtol=1e-10, atol=1e-13)
    assert not z.Gamma_before.any()


def test_scalar_integrator_with_one_tick_delay_has_radius_sqrt_kT():
    # x_{k+1} = x_k - kT x_{k-1}: roots of z^2 - z + kT, complex for kT > 1/4 with |z| = sqrt(kT)
    for kT in (0.5, 0.9, 1.2):
        timing = FormationTiming(10.0, 0.1, "fresh")
        agent = sampled_agent(ZERO, ONE, timing)
        rho = spectral_radius(agent, np.array([[kT / 0.1]]), ZERO, np.zeros(1))
        assert rho == pytest.approx(np.sqrt(kT), rel=1e-12)


def test_scalar_integrator_delay_margin_closed_form():
    # d = tau < T: z^2 - (1 - k (T - tau)) z + k tau; |z| = 1 first at k tau = 1 (complex pair)
    # when k T = 1.5: tau = 1/k = T / 1.5
    T, k = 0.1, 15.0
    m = delay_margin(ZERO, ONE, np.array([[k]]), ZERO, np.zeros(1), FormationTiming(10.0))
    assert m.found
    assert m.delay_margin_s == pytest.approx(1.0 / k, abs=1e-6 * T)


def test_actuator_lag_keeps_dc_gain_and_adds_its_pole():
    A, B = design_paper(paper_graph()).A, design_paper(paper_graph()).B
    A_a, B_a = with_actuators(A, B, (0.04, 0.0))
    assert A_a.shape == (5, 5)
    assert np.min(np.abs(np.linalg.eigvals(A_a) + 25.0)) < 1e-9  # -1 / 0.04
    dc = -np.linalg.solve(A, B)
    dc_a = -np.linalg.solve(A_a, B_a)[:4]
    np.testing.assert_allclose(dc_a, dc, rtol=1e-10, atol=1e-12)
    with pytest.raises(DesignParameterError, match="one actuator time constant"):
        with_actuators(A, B, (0.04,))


@pytest.mark.parametrize("neighbours", ["fresh", "one_tick_old"])
@pytest.mark.parametrize("delay_s", [0.0, 0.004, 0.031])
def test_blocks_reproduce_the_dense_formation(neighbours, delay_s):
    d = design_paper(paper_graph())
    graph = d.graph.remove_links([(1, 2)])
    agent = sampled_agent(d.A, d.B, FormationTiming(40.0, delay_s, neighbours))
    dense = np.linalg.eigvals(formation_transition(agent, d.own_gain, d.neighbour_gain,
                                                   graph.adjacency()))
    blocks = np.concatenate([
        np.linalg.eigvals(block_transition(agent, d.own_gain, d.neighbour_gain, mu))
        for mu in graph.adjacency_eigenvalues()])
    assert dense.size == blocks.size
    # same spectrum: each dense eigenvalue within 1e-8 of a block eigenvalue
    assert np.max(np.min(np.abs(dense[:, None] - blocks[None, :]), axis=1)) < 1e-8
    assert spectral_radius(agent, d.own_gain, d.neighbour_gain, graph.adjacency_eigenvalues()
                           ) == pytest.approx(np.max(np.abs(dense)), rel=1e-9)


def test_timing_is_validated():
    with pytest.raises(DesignParameterError, match="neighbour timing"):
        FormationTiming(40.0, 0.0, "stale")
    with pytest.raises(DesignParameterError, match=">= 0"):
        FormationTiming(40.0, -1e-3)


def _kick_growth(delay_s: float, neighbours: str, duration_s: float = 8.0) -> float:
    d = design_paper(paper_graph())
    x0 = np.zeros((4, 4))
    x0[0, 1] = 1.0  # unit kick on agent 1's w [m/s]
    timing = FormationTiming(40.0, delay_s, neighbours)
    _, x = simulate_delayed_formation(d.A, d.B, d.own_gain, d.neighbour_gain,
                                      d.graph.adjacency(), timing, x0, duration_s)
    norms = np.linalg.norm(x.reshape(x.shape[0], -1), axis=1)
    return float(norms[-40:].max() / norms[0])  # largest over the last second


@pytest.mark.slow
def test_time_domain_agrees_with_the_margin_fresh():
    m = delay_margin(*_paper_args(), FormationTiming(40.0, 0.0, "fresh"))
    assert _kick_growth(m.delay_margin_s - 0.3e-3, "fresh") < 0.1  # decays: stable below
    assert _kick_growth(m.delay_margin_s + 0.3e-3, "fresh") > 5.0  # grows: unstable above
    assert _kick_growth(10.5e-3, "fresh") > 1000.0  # the figure: > 1000x in 8 s


@pytest.mark.slow
def test_time_domain_agrees_with_the_margin_one_tick_old():
    m = delay_margin(*_paper_args(), FormationTiming(40.0, 0.0, "one_tick_old"))
    assert _kick_growth(m.delay_margin_s - 0.3e-3, "one_tick_old") < 0.1
    assert _kick_growth(m.delay_margin_s + 0.3e-3, "one_tick_old") > 5.0


def _paper_args() -> tuple[np.ndarray, ...]:
    d = design_paper(paper_graph())
    return d.A, d.B, d.own_gain, d.neighbour_gain, d.graph.adjacency_eigenvalues()
