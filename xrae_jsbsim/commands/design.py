"""``xrae-jsbsim design``: the distributed LQR design of Theorem 4.1 and its certificates.

Prints K, K12, each agent's local gains, the closed-loop spectral abscissa
for the graph and for the graph with link 1-2 lost (M's diagonal kept at a),
the identity error of PAPER-NOTES.md section 5 and the cost ratio to the
centralized LQR. ``--json`` prints the same as one JSON object. The model is
the paper's (3) (:mod:`controllers.paper`) or, with ``--model native|jsbsim``,
that plant's finite-difference linearization about trim at 30 m/s; the
weights are those of Section V (:func:`controllers.paper_weights`).
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from controllers import (
    ControllersError,
    DistributedDesign,
    IntegralSpec,
    certify,
    design_distributed,
    design_integral,
    paper_weights,
    parse_graph_spec,
    spectral_abscissa,
)
from controllers.graph import GRAPH_SPEC_FORMS
from controllers.paper import A_PAPER, AIRSPEED_TRIM_MPS, B_PAPER, INPUTS, R_PAPER, STATES
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.sim.scenario_checks import LARGE_DESIGN_AGENTS, design_size_problem

__all__ = ["MODELS", "DesignError", "design_report", "register", "run"]

#: The link whose loss the paper studies (Fig. 7).
LINK_1_2 = (1, 2)
#: Where the agent model comes from: the paper's (3) or a plant's linearization.
MODELS: tuple[str, ...] = ("paper", "native", "jsbsim")


class DesignError(XraeError):
    """The design could not be made (bad graph, weights or a, b); the message says why."""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``design`` subcommand."""
    parser = subparsers.add_parser(
        "design",
        help="distributed LQR gains (Theorem 4.1) and their certificates",
        description=__doc__.split("\n\n")[0],
    )
    parser.add_argument(
        "--graph",
        default="paper",
        help=f"communication graph: {', '.join(GRAPH_SPEC_FORMS)} (default: paper)",
    )
    parser.add_argument(
        "--integral", action="store_true", help="add integral action (height and airspeed)"
    )
    parser.add_argument(
        "--outputs",
        default="height,airspeed",
        help="with --integral: integrated outputs, comma separated (default: height,airspeed)",
    )
    parser.add_argument(
        "--a", type=float, default=None, help="a of M = aI - bA(G) (default b d_max)"
    )
    parser.add_argument("--b", type=float, default=1.0, help="b of M = aI - bA(G) (default 1)")
    parser.add_argument(
        "--model",
        choices=MODELS,
        default="paper",
        help="agent model: the paper's (3) or a plant linearized about trim (default: paper)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--allow-large-runs", action="store_true",
                        help=f"design for more than {LARGE_DESIGN_AGENTS} agents (slow: the "
                        "certificate's cost grows as N^3)")
    parser.set_defaults(func=run)


def agent_model(model: str) -> tuple[np.ndarray, np.ndarray, float]:
    """(A, B, trim airspeed [m/s]) of the longitudinal model named ``model`` (see MODELS)."""
    if model == "paper":
        return A_PAPER.copy(), B_PAPER.copy(), AIRSPEED_TRIM_MPS
    if model not in MODELS:
        raise DesignError(f"unknown model {model!r}; valid: {', '.join(MODELS)}")
    # imported here: only these models need a plant (JSBSim loads an aircraft)
    from xrae_jsbsim.analysis.linearize import linearize
    from xrae_jsbsim.analysis.trim import trim
    from xrae_jsbsim.plants.registry import derivative_model

    plant = derivative_model(model)
    op = trim(plant, AIRSPEED_TRIM_MPS)
    lon = linearize(plant, op).longitudinal
    if lon.states != STATES or lon.inputs != INPUTS:
        raise DesignError(
            f"the {model} linearization has states {lon.states} and inputs "
            f"{lon.inputs}; the design needs {STATES} and {INPUTS}"
        )
    return np.asarray(lon.A, dtype=float), np.asarray(lon.B, dtype=float), op.airspeed_mps


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def design_report(
    graph_spec: str,
    integral_outputs: tuple[str, ...] | None = None,
    a: float | None = None,
    b: float = 1.0,
    model: str = "paper",
) -> dict[str, object]:
    """Design on ``graph_spec`` and return the report as plain JSON-ready data.

    Raises
    ------
    DesignError
        Any :class:`controllers.ControllersError`, as a one-line message.
    """
    A, B, airspeed0_mps = agent_model(model)
    try:
        graph = parse_graph_spec(graph_spec)
        q_ii, q_ij = paper_weights(graph.d_max)
        integral_part: dict[str, object] | None = None
        if integral_outputs is None:
            design: DistributedDesign = design_distributed(
                A, B, q_ii, q_ij, R_PAPER, graph, a, b, states=STATES, inputs=INPUTS
            )
        else:
            spec = IntegralSpec(outputs=integral_outputs, airspeed0_mps=airspeed0_mps)
            idesign = design_integral(A, B, q_ii, q_ij, graph, spec, a, b)
            design = idesign.distributed
            integral_part = {
                "outputs": list(spec.outputs),
                "gamma": spec.gamma,
                "rho": spec.rho,
                "theta0_rad": idesign.model.theta0_rad,
                "K_P": idesign.K_P.tolist(),
                "K_I": idesign.K_I.tolist(),
                "K12_P": idesign.K12_P.tolist(),
                "K12_I": idesign.K12_I.tolist(),
            }
        cert = certify(design)
        lost = spectral_abscissa(design, [LINK_1_2]) if graph.has_link(*LINK_1_2) else None
    except ControllersError as exc:
        raise DesignError(str(exc)) from exc
    return {
        "model": model,
        "A": A.tolist(),
        "B": B.tolist(),
        "graph": {
            "name": graph.name,
            "agents": list(graph.agents),
            "edges": [list(e) for e in graph.edges],
            "d_max": graph.d_max,
            "connected": graph.is_connected,
        },
        "a": design.a,
        "b": design.b,
        "n_min": design.n_min,
        "states": list(design.states),
        "inputs": list(design.inputs),
        "K": design.K.tolist(),
        "K12": design.K12.tolist(),
        "P": design.P.tolist(),
        "P_a11": design.P_a11.tolist(),
        "P_a12": design.P_a12.tolist(),
        "own_gain": design.own_gain.tolist(),
        "neighbour_gain": design.neighbour_gain.tolist(),
        "identity_relative_error": cert.identity_relative_error,
        "spectral_abscissa": cert.spectral_abscissa,
        "stable": cert.stable,
        "spectral_abscissa_link_1_2_lost": lost,
        "direct_spectral_abscissa": cert.direct_spectral_abscissa,
        "cost_distributed": _finite(cert.cost_distributed),
        "cost_centralized": _finite(cert.cost_centralized),
        "cost_ratio_to_centralized": _finite(cert.cost_ratio),
        "integral": integral_part,
    }


def _matrix(name: str, rows: object, states: list[str]) -> str:
    mat = np.asarray(rows, dtype=float)
    head = f"{name} (columns {', '.join(states)}):"
    body = "\n".join("  " + " ".join(f"{v:11.4e}" for v in row) for row in mat)
    return f"{head}\n{body}"


def _fmt(value: object, spec: str = ".6f") -> str:
    return "n/a" if value is None else format(value, spec)


def _text(report: dict[str, object]) -> str:
    graph = report["graph"]
    assert isinstance(graph, dict)
    states = list(report["states"])  # type: ignore[call-overload]
    lines = [
        f"model {report['model']}; graph {graph['name']}: {len(graph['agents'])} agents, "
        f"{len(graph['edges'])} links, "
        f"d_max {graph['d_max']}, N_min {report['n_min']}, a = {report['a']:g}, "
        f"b = {report['b']:g}",
        _matrix("K = R^-1 B^T P", report["K"], states),
        _matrix("K12 = R^-1 B^T P_a12", report["K12"], states),
        _matrix("own gain K - a K12", report["own_gain"], states),
        _matrix("neighbour gain b K12", report["neighbour_gain"], states),
        "local law: u_i = -(K - a K12) x_i - b K12 sum_{j in N(i)} x_j",
        f"identity |P_a11 + (N_min-1) P_a12 - P| / |P| = {report['identity_relative_error']:.3e}",
        f"spectral abscissa: {report['spectral_abscissa']:.6f} 1/s",
        f"spectral abscissa, link 1-2 lost: {_fmt(report['spectral_abscissa_link_1_2_lost'])} 1/s",
        f"cost ratio to centralized LQR: {_fmt(report['cost_ratio_to_centralized'], '.6f')}",
    ]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand; returns the exit code (0)."""
    problem = design_size_problem(args.graph, args.allow_large_runs)
    if problem is not None:
        raise DesignError(problem)
    outputs = None
    if args.integral:
        outputs = tuple(o.strip() for o in str(args.outputs).split(",") if o.strip())
    report = design_report(args.graph, outputs, args.a, args.b, args.model)
    print(json.dumps(report, indent=2) if args.json else _text(report))
    return 0
