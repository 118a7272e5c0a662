"""Communication graphs: structure, closed-form spectra, link loss, spec parsing."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from controllers import (
    Graph,
    GraphError,
    GraphSpecError,
    complete,
    grid,
    paper_graph,
    parse_graph_spec,
    path,
    random_geometric,
    ring,
    star,
)
from controllers.paper import PAPER_EDGES


def test_paper_graph_is_eq_20():
    g = paper_graph()
    expected = np.array([[0, 1, 1, 0], [1, 0, 0, 1], [1, 0, 0, 1], [0, 1, 1, 0]])
    np.testing.assert_array_equal(g.adjacency(), expected)  # exact integers
    assert g.edges == PAPER_EDGES
    assert g.d_max == 2
    assert g.is_connected
    np.testing.assert_array_equal(g.degrees(), [2, 2, 2, 2])


def test_agent_order_is_explicit():
    g = Graph([3, 1, 2], [(1, 3), (3, 2)])
    # row k belongs to agents[k]: agent 3 (row 0) is linked to 1 (row 1) and 2 (row 2)
    np.testing.assert_array_equal(g.adjacency(), [[0, 1, 1], [1, 0, 0], [1, 0, 0]])
    assert g.index(2) == 2
    assert g.neighbours(3) == (1, 2)


@pytest.mark.parametrize(
    "graph",
    [paper_graph(), ring(7), path(5), grid(3, 4), grid(1, 5), complete(5), star(6), ring(3)],
    ids=lambda g: g.name,
)
def test_closed_form_spectrum_matches_dense(graph):
    dense = np.linalg.eigvalsh(graph.adjacency())
    np.testing.assert_allclose(graph.adjacency_eigenvalues(), dense, atol=1e-12)


@pytest.mark.parametrize(
    ("graph", "n", "n_edges", "d_max"),
    [
        (ring(10), 10, 10, 2),
        (path(4), 4, 3, 2),
        (grid(3, 4), 12, 17, 4),
        (complete(5), 5, 10, 4),
        (star(6), 6, 5, 5),
    ],
    ids=lambda x: getattr(x, "name", str(x)),
)
def test_family_sizes(graph, n, n_edges, d_max):
    assert (graph.n_agents, len(graph.edges), graph.d_max) == (n, n_edges, d_max)
    assert graph.is_connected
    np.testing.assert_array_equal(graph.adjacency(sparse=True).toarray(), graph.adjacency())


def test_laplacian_rows_sum_to_zero():
    lap = grid(3, 3).laplacian()
    np.testing.assert_allclose(lap.sum(axis=1), 0.0, atol=0.0)  # exact
    assert lap[4, 4] == 4.0  # the centre of a 3x3 grid has 4 neighbours


def test_link_loss_and_restore():
    g = paper_graph()
    lost = g.remove_links([(2, 1)])
    assert not lost.has_link(1, 2)
    assert not lost.has_link(2, 1)
    assert lost.is_connected  # the paper's Fig. 7 case stays connected
    assert lost.removed_links == ((1, 2),)
    assert lost.d_max == 2
    # path 2-4-3-1: adjacency spectrum 2 cos(pi k / 5)
    expected = np.sort(2.0 * np.cos(np.pi * np.arange(1, 5) / 5.0))
    np.testing.assert_allclose(lost.adjacency_eigenvalues(), expected, atol=1e-12)
    back = lost.restore_links([(1, 2)])
    assert back == g
    np.testing.assert_allclose(back.adjacency_eigenvalues(), [-2, 0, 0, 2], atol=1e-12)


def test_link_errors():
    g = paper_graph()
    with pytest.raises(GraphError, match="not in paper"):
        g.remove_links([(1, 4)])
    with pytest.raises(GraphError, match="was not removed"):
        g.restore_links([(1, 2)])
    with pytest.raises(GraphError, match="self-loop"):
        Graph([1, 2], [(1, 1)])
    with pytest.raises(GraphError, match="not in"):
        Graph([1, 2], [(1, 3)])
    with pytest.raises(GraphError, match="unique"):
        Graph([1, 1], [])


def test_random_geometric_is_seeded():
    first, second = random_geometric(30, 0.3, 7), random_geometric(30, 0.3, 7)
    assert first == second
    assert first != random_geometric(30, 0.3, 8)
    # agents k + 1 sit at networkx's seeded positions: linked iff closer than the radius
    pos = nx.get_node_attributes(nx.random_geometric_graph(30, 0.3, seed=7), "pos")
    for i in range(30):
        for j in range(i + 1, 30):
            dist = float(np.hypot(pos[i][0] - pos[j][0], pos[i][1] - pos[j][1]))
            assert first.has_link(i + 1, j + 1) == (dist <= 0.3)


@pytest.mark.parametrize(
    ("spec", "n_agents", "n_edges"),
    [
        ("paper", 4, 4),
        ("ring:5", 5, 5),
        ("path:3", 3, 2),
        ("grid:2x3", 6, 7),
        ("complete:4", 4, 6),
        ("star:5", 5, 4),
        ("RING:4", 4, 4),
    ],
)
def test_parse_graph_spec(spec, n_agents, n_edges):
    g = parse_graph_spec(spec)
    assert (g.n_agents, len(g.edges)) == (n_agents, n_edges)


def test_parse_rgg_matches_constructor():
    assert parse_graph_spec("rgg:20:0.4:3") == random_geometric(20, 0.4, 3)


@pytest.mark.parametrize(
    "spec", ["", "ring", "ring:x", "ring:2", "grid:3", "grid:axb", "tree:4", "rgg:5:0.3", "paper:4"]
)
def test_bad_specs_list_the_valid_forms(spec):
    with pytest.raises(GraphSpecError, match=r"valid forms: paper, ring:N, path:N, grid:RxC"):
        parse_graph_spec(spec)
