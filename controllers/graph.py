"""Communication graphs of a formation, on networkx.

A :class:`Graph` is an undirected graph over integer agent ids with an
*explicit agent order*: row ``k`` of :meth:`Graph.adjacency` is agent
``graph.agents[k]``. Graphs are immutable; :meth:`Graph.remove_links` and
:meth:`Graph.restore_links` return new graphs that remember which of the
original links are down, so a link loss and its repair are two calls.

Families (agent ids start at 1, as in the paper): :func:`paper_graph`
(Fig. 2 / eq. (20)), :func:`ring`, :func:`path`, :func:`grid`,
:func:`complete`, :func:`star`, :func:`random_geometric`. The regular
families know their adjacency spectrum in closed form, so
:meth:`Graph.adjacency_eigenvalues` costs O(N) for them at any size;
other graphs use a dense symmetric eigensolver.

Examples
--------
>>> g = paper_graph()
>>> g.agents, g.d_max, g.is_connected
((1, 2, 3, 4), 2, True)
>>> g.adjacency().astype(int).tolist()
[[0, 1, 1, 0], [1, 0, 0, 1], [1, 0, 0, 1], [0, 1, 1, 0]]
>>> g.remove_links([(1, 2)]).neighbours(1)
(3,)
>>> parse_graph_spec("grid:2x3").n_agents
6
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

import networkx as nx
import numpy as np
import scipy.sparse as sp

from controllers.errors import GraphError, GraphSpecError
from controllers.paper import PAPER_EDGES

__all__ = [
    "GRAPH_SPEC_FORMS",
    "Graph",
    "Link",
    "complete",
    "grid",
    "paper_graph",
    "parse_graph_spec",
    "path",
    "random_geometric",
    "ring",
    "star",
]

Link = tuple[int, int]
Spectrum = Callable[[], np.ndarray]

#: The textual graph specifications :func:`parse_graph_spec` accepts.
GRAPH_SPEC_FORMS: tuple[str, ...] = (
    "paper",
    "ring:N",
    "path:N",
    "grid:RxC",
    "complete:N",
    "star:N",
    "rgg:N:RADIUS:SEED",
)


def _link(i: int, j: int) -> Link:
    return (i, j) if i <= j else (j, i)


class Graph:
    """An undirected communication graph over agents with a fixed order.

    Parameters
    ----------
    agents
        Agent ids, in the order used by every matrix of the design.
    edges
        Undirected links ``(i, j)``; both directions are implied.
    name
        A label for reports (``"ring:8"``).
    removed
        Links of the original graph that are currently down (used by
        :meth:`restore_links`); normally left empty.
    _spectrum
        Private: closed-form adjacency spectrum of the family the graph came
        from, used only while no link is down.
    """

    def __init__(
        self,
        agents: Sequence[int],
        edges: Iterable[tuple[int, int]],
        name: str = "custom",
        *,
        removed: Iterable[tuple[int, int]] = (),
        _spectrum: Spectrum | None = None,
    ) -> None:
        ids = tuple(int(a) for a in agents)
        if not ids:
            raise GraphError("a graph needs at least one agent")
        if len(set(ids)) != len(ids):
            raise GraphError(f"agent ids must be unique, got {ids}")
        known = set(ids)
        links: list[Link] = []
        for i, j in edges:
            i, j = int(i), int(j)
            if i == j:
                raise GraphError(
                    f"self-loop on agent {i}: remove it (an agent is not its own neighbour)"
                )
            if i not in known or j not in known:
                raise GraphError(f"link {i}-{j} names an agent not in {ids}")
            link = _link(i, j)
            if link not in links:
                links.append(link)
        self._agents = ids
        self._edges = tuple(sorted(links))
        self._removed = tuple(sorted({_link(i, j) for i, j in removed} - set(self._edges)))
        self._index = {a: k for k, a in enumerate(ids)}
        self.name = name
        self._spectrum = _spectrum
        self._nx = nx.Graph()
        self._nx.add_nodes_from(ids)
        self._nx.add_edges_from(self._edges)
        self._degrees = np.zeros(len(ids), dtype=int)
        for i, j in self._edges:
            self._degrees[self._index[i]] += 1
            self._degrees[self._index[j]] += 1

    # ------------------------------------------------------------------ structure
    @property
    def agents(self) -> tuple[int, ...]:
        """Agent ids in matrix order."""
        return self._agents

    @property
    def edges(self) -> tuple[Link, ...]:
        """Links that are up, each as ``(smaller id, larger id)``, sorted."""
        return self._edges

    @property
    def removed_links(self) -> tuple[Link, ...]:
        """Links of the original graph that are down."""
        return self._removed

    @property
    def n_agents(self) -> int:
        return len(self._agents)

    def index(self, agent: int) -> int:
        """Row of ``agent`` in every matrix of the design."""
        try:
            return self._index[agent]
        except KeyError:
            raise GraphError(f"agent {agent} is not in the graph {self._agents}") from None

    def neighbours(self, agent: int) -> tuple[int, ...]:
        """Neighbours of ``agent``, in agent order."""
        self.index(agent)
        return tuple(a for a in self._agents if self._nx.has_edge(agent, a))

    def has_link(self, i: int, j: int) -> bool:
        return bool(self._nx.has_edge(i, j))

    def degrees(self) -> np.ndarray:
        """Degree of each agent, in agent order (int)."""
        return self._degrees.copy()

    @property
    def d_max(self) -> int:
        """Maximum vertex degree d_max(G)."""
        return int(self._degrees.max())

    @property
    def is_connected(self) -> bool:
        return bool(nx.is_connected(self._nx))

    def to_networkx(self) -> nx.Graph:
        """A copy of the graph as a :class:`networkx.Graph`."""
        return self._nx.copy()

    def adjacency(self, sparse: bool = False) -> np.ndarray | sp.csr_array:
        """Adjacency matrix A(G) in agent order (float; CSR when ``sparse``)."""
        n = self.n_agents
        rows = [self._index[i] for i, _ in self._edges] + [self._index[j] for _, j in self._edges]
        cols = [self._index[j] for _, j in self._edges] + [self._index[i] for i, _ in self._edges]
        mat = sp.csr_array((np.ones(len(rows)), (rows, cols)), shape=(n, n))
        return mat if sparse else mat.toarray()

    def laplacian(self, sparse: bool = False) -> np.ndarray | sp.csr_array:
        """Graph Laplacian D - A(G) in agent order."""
        adj = sp.csr_array(self.adjacency(sparse=True))
        lap = sp.csr_array(sp.diags_array(self.degrees().astype(float))) - adj
        return lap if sparse else lap.toarray()

    def adjacency_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A(G), ascending: closed form for the families, else dense."""
        if self._spectrum is not None and not self._removed:
            return np.sort(self._spectrum())
        return np.linalg.eigvalsh(np.asarray(self.adjacency()))

    # ----------------------------------------------------------- link loss / repair
    def remove_links(self, links: Iterable[tuple[int, int]]) -> Graph:
        """The graph with ``links`` down (both directions); each must be up now."""
        down = [_link(int(i), int(j)) for i, j in links]
        for i, j in down:
            if not self.has_link(i, j):
                raise GraphError(
                    f"cannot remove link {i}-{j}: it is not in {self.name} (up: {self._edges})"
                )
        edges = [e for e in self._edges if e not in down]
        return Graph(
            self._agents,
            edges,
            self.name,
            removed=(*self._removed, *down),
            _spectrum=self._spectrum,
        )

    def restore_links(self, links: Iterable[tuple[int, int]]) -> Graph:
        """The graph with previously removed ``links`` up again."""
        up = [_link(int(i), int(j)) for i, j in links]
        for i, j in up:
            if (i, j) not in self._removed:
                raise GraphError(
                    f"cannot restore link {i}-{j}: it was not removed (down: {self._removed})"
                )
        removed = [e for e in self._removed if e not in up]
        return Graph(
            self._agents, (*self._edges, *up), self.name, removed=removed, _spectrum=self._spectrum
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Graph):
            return NotImplemented
        return self._agents == other._agents and self._edges == other._edges

    def __hash__(self) -> int:
        return hash((self._agents, self._edges))

    def __repr__(self) -> str:
        return f"Graph({self.name!r}, agents={self.n_agents}, edges={len(self._edges)})"


# ---------------------------------------------------------------------- families
def _ids(n: int) -> tuple[int, ...]:
    return tuple(range(1, n + 1))


def _need(n: int, least: int, family: str) -> None:
    if n < least:
        raise GraphError(f"a {family} needs at least {least} agents, got {n}")


def _path_spectrum(n: int) -> np.ndarray:
    return 2.0 * np.cos(np.pi * np.arange(1, n + 1) / (n + 1))


def paper_graph() -> Graph:
    """The 4-agent formation of Fig. 2 / eq. (20): links 1-2, 1-3, 2-4, 3-4 (a 4-cycle)."""
    return Graph(_ids(4), PAPER_EDGES, "paper", _spectrum=lambda: np.array([-2.0, 0.0, 0.0, 2.0]))


def ring(n: int) -> Graph:
    """Cycle 1-2-...-n-1 (n >= 3); spectrum 2 cos(2 pi k / n)."""
    _need(n, 3, "ring")
    edges = [(k, k % n + 1) for k in range(1, n + 1)]
    return Graph(
        _ids(n), edges, f"ring:{n}", _spectrum=lambda: 2.0 * np.cos(2.0 * np.pi * np.arange(n) / n)
    )


def path(n: int) -> Graph:
    """Path 1-2-...-n (n >= 2); spectrum 2 cos(pi k / (n + 1))."""
    _need(n, 2, "path")
    return Graph(
        _ids(n), [(k, k + 1) for k in range(1, n)], f"path:{n}", _spectrum=lambda: _path_spectrum(n)
    )


def grid(rows: int, cols: int) -> Graph:
    """Rows x cols lattice (4-neighbour); agent ``r * cols + c + 1`` sits at row r, column c."""
    if rows < 1 or cols < 1 or rows * cols < 2:
        raise GraphError(f"a grid needs at least 2 agents, got {rows}x{cols}")
    edges = []
    for r in range(rows):
        for c in range(cols):
            k = r * cols + c + 1
            if c + 1 < cols:
                edges.append((k, k + 1))
            if r + 1 < rows:
                edges.append((k, k + cols))

    def spectrum() -> np.ndarray:
        # Cartesian product of two paths: eigenvalues add (a 1-path contributes 0).
        pr = _path_spectrum(rows) if rows > 1 else np.zeros(1)
        pc = _path_spectrum(cols) if cols > 1 else np.zeros(1)
        return np.add.outer(pr, pc).ravel()

    return Graph(_ids(rows * cols), edges, f"grid:{rows}x{cols}", _spectrum=spectrum)


def complete(n: int) -> Graph:
    """Every agent linked to every other (n >= 2); spectrum {n-1, -1 (n-1 times)}."""
    _need(n, 2, "complete graph")
    edges = [(i, j) for i in range(1, n + 1) for j in range(i + 1, n + 1)]
    return Graph(
        _ids(n),
        edges,
        f"complete:{n}",
        _spectrum=lambda: np.concatenate([[n - 1.0], -np.ones(n - 1)]),
    )


def star(n: int) -> Graph:
    """Agent 1 linked to agents 2..n (n >= 2); spectrum {+-sqrt(n-1), 0 (n-2 times)}."""
    _need(n, 2, "star")
    root = np.sqrt(n - 1.0)
    return Graph(
        _ids(n),
        [(1, k) for k in range(2, n + 1)],
        f"star:{n}",
        _spectrum=lambda: np.concatenate([[-root, root], np.zeros(n - 2)]),
    )


def random_geometric(n: int, radius: float, seed: int) -> Graph:
    """Random geometric graph: n agents uniform in the unit square, linked within ``radius``.

    The same ``seed`` gives the same graph. The graph may be disconnected;
    check :attr:`Graph.is_connected`.
    """
    _need(n, 1, "random geometric graph")
    if not radius > 0.0:
        raise GraphError(f"radius must be positive, got {radius}")
    g = nx.random_geometric_graph(n, radius, seed=seed)
    return Graph(_ids(n), [(i + 1, j + 1) for i, j in g.edges], f"rgg:{n}:{radius:g}:{seed}")


def parse_graph_spec(spec: str) -> Graph:
    """Build a graph from ``"paper"``, ``"ring:N"``, ``"grid:RxC"``, ... (see GRAPH_SPEC_FORMS).

    Raises
    ------
    GraphSpecError
        The text matches none of the forms; the message lists them.
    """
    text = spec.strip().lower()
    parts = text.split(":")
    kind, args = parts[0], parts[1:]
    valid = ", ".join(GRAPH_SPEC_FORMS)
    try:
        if kind == "paper" and not args:
            return paper_graph()
        if kind in ("ring", "path", "complete", "star") and len(args) == 1:
            family = {"ring": ring, "path": path, "complete": complete, "star": star}[kind]
            return family(int(args[0]))
        if kind == "grid" and len(args) == 1:
            rows, cols = args[0].split("x")
            return grid(int(rows), int(cols))
        if kind == "rgg" and len(args) == 3:
            return random_geometric(int(args[0]), float(args[1]), int(args[2]))
    except (ValueError, GraphError) as exc:
        raise GraphSpecError(f"bad graph spec {spec!r} ({exc}); valid forms: {valid}") from None
    raise GraphSpecError(f"unknown graph spec {spec!r}; valid forms: {valid}")
