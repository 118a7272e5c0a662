"""Distributed LQR (Theorem 4.1): identities, sparsity, spectra, closed forms, cost."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers import (
    DesignParameterError,
    Graph,
    WeightError,
    centralized_cost,
    certify,
    closed_loop_eigenvalues,
    closed_loop_matrix,
    complete,
    cost_ratio,
    design_distributed,
    design_paper,
    direct_closed_loop_eigenvalues,
    distributed_cost,
    eigenvalue_set_distance,
    global_weight,
    grid,
    paper_graph,
    paper_weights,
    path,
    ring,
    spectral_abscissa,
    star,
)
from controllers.paper import A_PAPER, A_WEIGHT, B_PAPER, B_WEIGHT, Q_II_PAPER, Q_IJ_PAPER, R_PAPER


@pytest.fixture(scope="module")
def paper():
    return design_paper(paper_graph())


def test_paper_design_uses_section_v_parameters(paper):
    assert (paper.a, paper.b, paper.n_min) == (A_WEIGHT, B_WEIGHT, 3)
    np.testing.assert_array_equal(paper.Q_ii, Q_II_PAPER)  # exact: d_max = 2 is the paper's case
    np.testing.assert_array_equal(paper.Q_ij, Q_IJ_PAPER)


def test_paper_identities_hold_to_1e8(paper):
    cert = certify(paper)
    assert cert.identity_relative_error < 1e-8  # P_a11 + 2 P_a12 = P of ARE (9), Q1 = Q_ii + 2 Q_ij
    assert cert.disagreement_identity_relative_error < 1e-8  # P_a11 - P_a12 = ARE with Q_ii - Q_ij
    assert cert.structure_relative_error < 1e-8  # P_a has the block structure (18)
    np.testing.assert_allclose(paper.P, paper.P_single, rtol=1e-8)


def test_q1_is_the_paper_value(paper):
    q1 = paper.Q_ii + (paper.n_min - 1) * paper.Q_ij
    np.testing.assert_allclose(np.diag(q1), [0.1, 1.0, 0.05, 1.0], atol=1e-15)


def test_gains_are_r_inverse_bt_p(paper):
    np.testing.assert_allclose(paper.K, np.linalg.solve(R_PAPER, B_PAPER.T @ paper.P), rtol=1e-14)
    np.testing.assert_allclose(paper.K12, B_PAPER.T @ paper.P_a12 / 10.0, rtol=1e-14)
    np.testing.assert_allclose(paper.own_gain, paper.K - 2.0 * paper.K12, rtol=1e-14)
    np.testing.assert_allclose(paper.neighbour_gain, paper.K12, rtol=1e-14)


@pytest.mark.parametrize("graph", [paper_graph(), grid(3, 3), star(5)], ids=lambda g: g.name)
def test_gain_has_the_sparsity_of_the_graph(graph):
    design = design_paper(graph)
    kt = design.gain_matrix()
    m, n = design.n_inputs, design.n_states
    dense = kt.toarray()
    for i, ai in enumerate(graph.agents):
        for j, aj in enumerate(graph.agents):
            block = dense[i * m : (i + 1) * m, j * n : (j + 1) * n]
            linked = i == j or graph.has_link(ai, aj)
            assert bool(np.any(block != 0.0)) == linked, (ai, aj)
    # every entry of K - a K12 and of K12 is non-zero here, so nnz counts the blocks exactly
    assert kt.nnz == (graph.n_agents + 2 * len(graph.edges)) * m * n


def test_local_gains_rebuild_the_global_gain(paper):
    kt = paper.gain_matrix().toarray()
    for i, agent in enumerate(paper.graph.agents):
        local = paper.local_gains(agent)
        assert local.neighbours == paper.graph.neighbours(agent)
        rows = kt[2 * i : 2 * i + 2]
        np.testing.assert_allclose(rows[:, 4 * i : 4 * i + 4], local.own, rtol=1e-14)
        for j, other in enumerate(paper.graph.agents):
            expected = local.neighbour if other in local.neighbours else 0.0 * local.neighbour
            if j != i:
                np.testing.assert_allclose(rows[:, 4 * j : 4 * j + 4], expected, rtol=1e-14)
    # LocalGains.control is the row block of -K~ x
    x = np.random.default_rng(1).normal(size=(4, 4))
    local = paper.local_gains(1)
    u1 = local.control(x[0], [x[1], x[2]])  # neighbours of agent 1: agents 2 and 3
    np.testing.assert_allclose(u1, -(kt @ x.ravel())[:2], rtol=1e-12)


def test_paper_closed_loop_is_stable_with_and_without_link_1_2(paper):
    alpha = spectral_abscissa(paper)
    alpha_lost = spectral_abscissa(paper, [(1, 2)])
    assert alpha == pytest.approx(-0.346228, abs=1e-6)  # measured, printed by `design`
    assert alpha_lost == pytest.approx(-0.347182, abs=1e-6)
    assert alpha < 0.0
    assert alpha_lost < 0.0


def test_link_1_2_loss_moves_m_eigenvalues_as_in_notes(paper):
    np.testing.assert_allclose(paper.m_eigenvalues(), [0.0, 2.0, 2.0, 4.0], atol=1e-12)
    expected = 2.0 - 2.0 * np.cos(np.pi * np.arange(1, 5) / 5.0)  # {0.382, 1.382, 2.618, 3.618}
    np.testing.assert_allclose(paper.m_eigenvalues([(1, 2)]), np.sort(expected), atol=1e-12)
    np.testing.assert_allclose(
        paper.m_eigenvalues([(1, 2)]), [0.382, 1.382, 2.618, 3.618], atol=5e-4
    )  # the values PAPER-NOTES section 5 prints


@pytest.mark.parametrize("lost", [(), ((1, 2),), ((1, 2), (3, 4))])
def test_union_of_block_spectra_matches_direct(paper, lost):
    union = closed_loop_eigenvalues(paper, lost)
    direct = direct_closed_loop_eigenvalues(paper, lost)
    assert union.shape == direct.shape == (16,)
    assert eigenvalue_set_distance(direct, union) < 1e-9  # relative Hausdorff distance


@pytest.mark.parametrize("graph", [ring(12), grid(3, 4), path(6), star(7)], ids=lambda g: g.name)
def test_certificate_on_families(graph):
    cert = certify(design_paper(graph))
    assert cert.identity_relative_error < 1e-8
    assert cert.stable
    assert cert.direct_spectral_abscissa == pytest.approx(cert.spectral_abscissa, abs=1e-9)
    assert cert.eigenvalue_match_error < 1e-9
    assert cert.cost_ratio >= 1.0 - 1e-9
    assert cert.cost_ratio < 1.2  # measured: ring 1.00008, path 1.003, grid 1.0096, star 1.14


@pytest.mark.slow
def test_large_ring_is_cheap_and_matches_small_ring():
    # eig(M) for a ring is a - b 2cos(2 pi k / N): a 10,000-agent certificate is O(N)
    big = design_paper(ring(10_000))
    assert big.gain_matrix().nnz == 10_000 * 3 * 8
    assert spectral_abscissa(big) == pytest.approx(
        spectral_abscissa(design_paper(ring(4))), abs=1e-12
    )  # both contain lambda = 0


def test_two_scalar_integrators_one_edge_by_hand():
    # x_i' = u_i, r = 1, Q_ii = 5, Q_ij = -3 (own weight 2, pairwise weight 3), graph 1-2.
    # Consensus mode weight 2, disagreement mode weight 8: p = sqrt(q r) for each.
    design = design_distributed(
        np.zeros((1, 1)),
        np.ones((1, 1)),
        5.0 * np.eye(1),
        -3.0 * np.eye(1),
        np.eye(1),
        path(2),
        a=1.0,
        b=1.0,
    )
    s2 = np.sqrt(2.0)
    assert design.n_min == 2
    assert design.P_a11[0, 0] == pytest.approx(1.5 * s2, rel=1e-10)  # (sqrt 2 + sqrt 8) / 2
    assert design.P_a12[0, 0] == pytest.approx(-0.5 * s2, rel=1e-10)  # (sqrt 2 - sqrt 8) / 2
    assert design.K[0, 0] == pytest.approx(s2, rel=1e-10)
    assert design.K12[0, 0] == pytest.approx(-0.5 * s2, rel=1e-10)
    np.testing.assert_allclose(
        design.gain_matrix().toarray(), [[1.5 * s2, -0.5 * s2], [-0.5 * s2, 1.5 * s2]], rtol=1e-10
    )
    # closed-loop poles -(K - lambda K12), lambda in eig(M) = {0, 2}: -sqrt 2 and -2 sqrt 2
    np.testing.assert_allclose(
        np.sort(closed_loop_eigenvalues(design).real), [-2 * s2, -s2], rtol=1e-10
    )
    np.testing.assert_allclose(
        global_weight(design).toarray(), [[5.0, -3.0], [-3.0, 5.0]], atol=1e-15
    )
    # graph = complete N_min graph and a = d_max: the distributed law is the optimum
    assert cost_ratio(design) == pytest.approx(1.0, abs=1e-10)
    # cost trace(P X0): X0 = I gives 2 P_a11 = 3 sqrt 2; x0 = (1, 1) gives 2 (P_a11 + P_a12)
    assert distributed_cost(design) == pytest.approx(3.0 * s2, rel=1e-10)
    assert distributed_cost(design, np.ones((2, 2))) == pytest.approx(2.0 * s2, rel=1e-10)
    assert centralized_cost(design, np.ones((2, 2))) == pytest.approx(2.0 * s2, rel=1e-10)


def test_complete_graph_with_a_equal_d_max_is_optimal():
    design = design_paper(complete(3))
    assert cost_ratio(design) == pytest.approx(1.0, abs=1e-9)


def test_global_weight_is_own_plus_laplacian(paper):
    q = global_weight(paper).toarray()
    w = -Q_IJ_PAPER
    q_own = Q_II_PAPER + 2.0 * Q_IJ_PAPER
    np.testing.assert_allclose(q[:4, :4], q_own + 2.0 * w, atol=1e-15)  # degree 2
    np.testing.assert_allclose(q[:4, 4:8], -w, atol=1e-15)  # edge 1-2
    np.testing.assert_allclose(q[:4, 12:16], 0.0, atol=0.0)  # no edge 1-4


def test_paper_cost_ratio(paper):
    assert certify(paper).cost_ratio == pytest.approx(1.000115, abs=1e-6)  # measured


def test_paper_weights_generalize_to_degree_4():
    q_ii, q_ij = paper_weights(4)
    np.testing.assert_allclose(np.diag(q_ii), [0.5, 5.0, 0.25, 5.0], atol=1e-15)
    np.testing.assert_allclose(q_ij, Q_IJ_PAPER, atol=0.0)
    np.testing.assert_allclose(q_ii + 4 * q_ij, Q_II_PAPER + 2 * Q_IJ_PAPER, atol=1e-15)


def test_refuses_negative_b_and_small_a():
    with pytest.raises(DesignParameterError, match="b = -1 < 0"):
        design_paper(paper_graph(), a=2.0, b=-1.0)
    with pytest.raises(DesignParameterError, match=r"a - b d_max = 1 - 1 \* 2 = -1 < 0.*a >= 2"):
        design_paper(paper_graph(), a=1.0, b=1.0)


def test_paper_blocks_on_degree_4_graph_are_refused_with_the_fix():
    with pytest.raises(WeightError, match="Q_own \\+ d_max W"):
        design_distributed(A_PAPER, B_PAPER, Q_II_PAPER, Q_IJ_PAPER, R_PAPER, grid(3, 3))


def test_closed_loop_matrix_is_sparse_and_consistent(paper):
    acl = closed_loop_matrix(paper)
    eye = np.eye(4)
    expected = np.kron(eye, A_PAPER) - np.kron(eye, B_PAPER) @ paper.gain_matrix().toarray()
    np.testing.assert_allclose(acl.toarray(), expected, atol=1e-14)


def test_edgeless_graph_is_decoupled_lqr():
    design = design_paper(Graph([1, 2], []))
    assert design.n_min == 1
    np.testing.assert_array_equal(design.K12, np.zeros((2, 4)))
    np.testing.assert_allclose(
        design.K, np.linalg.solve(R_PAPER, B_PAPER.T @ design.P_single), rtol=1e-12
    )


@st.composite
def _problem(draw):
    n_agents = draw(st.integers(2, 6))
    pairs = [(i, j) for i in range(1, n_agents + 1) for j in range(i + 1, n_agents + 1)]
    chosen = draw(st.lists(st.sampled_from(pairs), min_size=1, max_size=len(pairs), unique=True))
    graph = Graph(range(1, n_agents + 1), chosen)
    own = np.diag(draw(st.lists(st.floats(0.01, 5.0), min_size=4, max_size=4)))
    pair = np.diag(draw(st.lists(st.floats(0.0, 5.0), min_size=4, max_size=4)))
    r = np.diag(draw(st.lists(st.floats(0.1, 20.0), min_size=2, max_size=2)))
    b = draw(st.floats(0.0, 2.0))
    a = b * graph.d_max + draw(st.floats(0.0, 2.0))
    return graph, own + graph.d_max * pair, -pair, r, a, b


@pytest.mark.slow
@settings(max_examples=50, deadline=None)
@given(_problem())
def test_distributed_cost_is_never_below_centralized(problem):
    graph, q_ii, q_ij, r, a, b = problem
    design = design_distributed(A_PAPER, B_PAPER, q_ii, q_ij, r, graph, a, b)
    # centralized LQR is optimal over all linear state feedback: ratio >= 1 (inf if unstable)
    assert cost_ratio(design) >= 1.0 - 1e-9
