"""No import cycle between files, beside the layer contracts of tests/test_layers.py.

The layer contracts forbid an import upwards between layers; within a layer
two modules could still import each other (scenario <-> its checks, runner <->
summary were such pairs). A cycle means neither module can be read, tested or
moved without the other: one concept split in two files, or a piece that
belongs below both. Imports under ``typing.TYPE_CHECKING`` count too: a type
that two modules need of each other is the same tie, only hidden from the
interpreter (declare a protocol below both instead).
"""

from __future__ import annotations

import grimp
import networkx as nx


def _module_graph() -> nx.DiGraph:
    graph = grimp.build_graph("xrae_jsbsim", "controllers", include_external_packages=False,
                              exclude_type_checking_imports=False)
    out = nx.DiGraph()
    out.add_nodes_from(graph.modules)
    for module in graph.modules:
        for imported in graph.find_modules_directly_imported_by(module):
            out.add_edge(module, imported)
    return out


def test_no_import_cycle_between_modules() -> None:
    graph = _module_graph()
    assert len(graph) > 90  # the whole of both packages was read, not an empty graph
    cycles = sorted(sorted(c) for c in nx.strongly_connected_components(graph) if len(c) > 1)
    assert cycles == [], f"modules that import each other: {cycles}"
