"""The formation's communication graph: its size read from the spec, then built once.

A graph spec (``ring:8``, ``grid:10x10``, ``complete:5000``) is sized by
:func:`graph_size` without building anything, so that a typo asking for
millions of links is refused at once; :func:`formation_graph` builds the
:class:`controllers.Graph` (networkx and scipy are imported then, not when
the scenario layer is).
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING, Protocol

from xrae_jsbsim.sim.scenario.limits import LARGE_DESIGN_AGENTS, MAX_AGENTS, MAX_LINKS

if TYPE_CHECKING:
    from controllers import Graph

__all__ = ["FormationLike", "design_size_problem", "formation_graph", "graph_size",
           "size_problem"]


class FormationLike(Protocol):
    """What :func:`formation_graph` reads of a ``[formation]`` table (a ``FormationSpec``)."""

    @property
    def graph(self) -> str: ...

    @property
    def agents(self) -> int: ...

    @property
    def edges(self) -> tuple[tuple[int, int], ...]: ...


def graph_size(spec: str) -> tuple[int, int] | None:
    """(agents, links) a graph spec asks for, without building it; None when not a known form.

    ``rgg:N:RADIUS:SEED`` gives the expected number of links.

    >>> graph_size("complete:5000"), graph_size("grid:10x10"), graph_size("paper")
    ((5000, 12497500), (100, 180), (4, 4))
    """
    kind, *args = spec.strip().lower().split(":")  # as controllers.parse_graph_spec reads it
    if kind == "paper" and not args:
        return 4, 4
    families = {
        "ring": lambda n: n,
        "path": lambda n: n - 1,
        "star": lambda n: n - 1,
        "complete": lambda n: n * (n - 1) // 2,
    }
    if kind in families and len(args) == 1 and (n := _count(args[0])) is not None:
        return n, max(0, families[kind](n))
    if kind == "grid" and len(args) == 1 and len(rc := args[0].split("x")) == 2:
        r, c = _count(rc[0]), _count(rc[1])
        if r is not None and c is not None:
            return r * c, r * max(0, c - 1) + c * max(0, r - 1)
    if kind == "rgg" and len(args) == 3 and (n := _count(args[0])) is not None:
        try:
            area = min(1.0, math.pi * float(args[1]) ** 2)
        except (ValueError, OverflowError):
            return None
        return n, int(n * (n - 1) / 2 * area) if math.isfinite(area) else 0
    return None


def _count(text: str) -> int | None:
    """A count as ``int()`` reads it (``+5``, ``5_000``); None when it is not one.

    Absurdly long ones stay absurd without building a 4300-digit int.
    """
    text = text.strip()
    if len(text) > 30:
        return 10**18 if text.lstrip("+-").replace("_", "").isdigit() else None
    try:
        return max(0, int(text))
    except ValueError:
        return None


def size_problem(agents: int, links: int) -> str | None:
    """Why a formation of this size is refused (None when it is not): the hard limits."""
    if agents > MAX_AGENTS:
        return f"{agents} agents; at most {MAX_AGENTS} are supported"
    if links > MAX_LINKS:
        return f"{links} links; at most {MAX_LINKS} are supported"
    return None


def design_size_problem(spec: str, allow_large: bool) -> str | None:
    """Why ``xrae-jsbsim design --graph spec`` is refused before it starts (None when it runs)."""
    size = graph_size(spec)
    if size is None:
        return None
    problem = size_problem(*size)
    if problem is None and size[0] > LARGE_DESIGN_AGENTS and not allow_large:
        problem = (f"{size[0]} agents: the design's certificate solves a {4 * size[0]}-state "
                   f"centralized LQR (cost grows as N^3; 100 agents take about 10 s); more "
                   f"than {LARGE_DESIGN_AGENTS} agents needs --allow-large-runs")
    return None if problem is None else f"--graph {spec!r} has {problem}"


@functools.lru_cache(maxsize=64)
def formation_graph(f: FormationLike) -> Graph:
    """The :class:`controllers.Graph` of a formation (size checked before it is built).

    Raises
    ------
    controllers.GraphError
        A malformed graph, or one past :data:`MAX_AGENTS` / :data:`MAX_LINKS`.
    """
    from controllers import Graph, GraphSpecError, parse_graph_spec

    if f.edges:
        n = f.agents or max(max(e) for e in f.edges)
        return Graph(range(1, n + 1), f.edges, name="custom")
    size = graph_size(f.graph)
    problem = None if size is None else size_problem(*size)
    if problem is not None:
        raise GraphSpecError(f"{f.graph!r} has {problem}")
    return parse_graph_spec(f.graph)
