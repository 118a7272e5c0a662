"""Design time of the distributed LQR against the centralized LQR, side by side in one run.

For rings and grids of N = 4, 100 and 10,000 agents, prints (best of
``--repeat`` runs, seconds):

- ``design``: the N_min = d_max + 1 agent ARE, the single-agent ARE of the
  identity check and the gains K, K12 (depends on d_max, not on N);
- ``K~``: building the sparse formation gain I (x) K - M (x) K12 (O(N));
- ``abscissa``: the closed-loop spectral abscissa from the graph spectrum (O(N));
- ``central``: the centralized LQR (ARE on N n states, with its PBH checks) where
  feasible (N <= 100).

Graph construction (networkx) is not timed. The machine's load matters: run
it alone for figures to quote.

Run: ``python benchmarks/bench_design.py [--repeat 3] [--integral]``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from controllers import (
    DistributedDesign,
    Graph,
    care,
    design_paper,
    design_paper_integral,
    global_weight,
    grid,
    ring,
    spectral_abscissa,
)

CENTRAL_MAX_AGENTS = 100


def best_of(repeat: int, fn: Callable[[], object]) -> tuple[float, object]:
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def centralized(design: DistributedDesign) -> np.ndarray:
    eye = np.eye(design.graph.n_agents)
    return care(
        np.kron(eye, design.A),
        np.kron(eye, design.B),
        global_weight(design).toarray(),
        np.kron(eye, design.R),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--integral", action="store_true", help="augmented agent (7 states)")
    args = parser.parse_args()
    graphs: list[Graph] = [
        ring(4),
        ring(100),
        ring(10_000),
        grid(2, 2),
        grid(10, 10),
        grid(100, 100),
    ]

    def make(g: Graph) -> DistributedDesign:
        return design_paper_integral(g).distributed if args.integral else design_paper(g)

    make(ring(4))  # warm-up: first calls pay for imports and caches

    print(
        f"{'graph':>14} {'N':>6} {'d_max':>5} {'design':>9} {'K~':>9} {'abscissa':>9} "
        f"{'central':>9} {'central/design':>14}"
    )
    for g in graphs:
        t_design, design = best_of(args.repeat, lambda g=g: make(g))
        assert isinstance(design, DistributedDesign)
        t_gain, _ = best_of(args.repeat, design.gain_matrix)
        t_alpha, _ = best_of(args.repeat, lambda d=design: spectral_abscissa(d))
        if g.n_agents <= CENTRAL_MAX_AGENTS:
            t_central, _ = best_of(
                1 if g.n_agents > 10 else args.repeat, lambda d=design: centralized(d)
            )
            central, ratio = f"{t_central:9.4f}", f"{t_central / t_design:14.1f}"
        else:
            central, ratio = f"{'n/a':>9}", f"{'n/a':>14}"
        print(
            f"{g.name:>14} {g.n_agents:>6} {g.d_max:>5} {t_design:9.4f} {t_gain:9.4f} "
            f"{t_alpha:9.4f} {central} {ratio}"
        )


if __name__ == "__main__":
    main()
