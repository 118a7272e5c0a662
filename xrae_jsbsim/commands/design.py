"""``xrae-jsbsim design``: the distributed LQR design of Theorem 4.1 and its certificates.

Prints K, K12, each agent's local gains, the closed-loop spectral abscissa
for the graph and for the graph with link 1-2 lost (M's diagonal kept at a),
the identity error of PAPER-NOTES.md section 5 and the cost ratio to the
centralized LQR. ``--json`` prints the same as one JSON object. The model is
the paper's (3) (:mod:`controllers.paper`) or, with ``--model native|jsbsim``,
that plant's finite-difference linearization about trim at 30 m/s; the
weights are those of Section V (:func:`controllers.paper_weights`).

Sampled-data stability (``sampled_data`` in the JSON): the design flown by a
digital loop at ``--control-hz`` with a command delay ``--delay-ms`` and, with
``--actuator-lag-ms``, first-order actuators. For each model of ``--margins-on``
(the paper's (3) and each plant's own linearization, the same gains on each)
it gives the spectral radius at that delay (neighbour vectors one tick old, as
the simulation loop has them; and fresh) with the graph whole and without link
1-2, and the delay margins with fresh and with one-tick-old neighbour vectors
(:func:`controllers.margins.loop_margins`).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
from typing import Any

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
from controllers.discrete import (
    DiscreteDesign,
    DiscreteSpec,
    certify_discrete,
    design_realistic,
    spectral_radius_discrete,
)
from controllers.graph import GRAPH_SPEC_FORMS, Graph
from controllers.integral import IntegralDesign
from controllers.margins import loop_margins, spectral_radii
from controllers.paper import A_PAPER, AIRSPEED_TRIM_MPS, B_PAPER, INPUTS, R_PAPER, STATES
from controllers.sampled import FormationTiming
from xrae_jsbsim.commands._common import bounded_float
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.sim.scenario_checks import (
    LARGE_DESIGN_AGENTS,
    MAX_CONTROL_HZ,
    design_size_problem,
)

__all__ = [
    "DESIGNS",
    "MODELS",
    "DesignError",
    "design_report",
    "discrete_report",
    "register",
    "run",
    "sampled_data",
]

#: The link whose loss the paper studies (Fig. 7).
LINK_1_2 = (1, 2)
#: The designs: the paper's continuous-time one, or Theorem 4.1 in discrete time.
DESIGNS: tuple[str, ...] = ("paper", "discrete")
#: Largest |command delay| the command accepts (the sign is checked with the design) [ms].
MAX_DELAY_MS = 10_000.0
#: Largest |a| or |b| the command accepts (past it the Riccati equation overflows).
MAX_GAIN = 1.0e6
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
        "--a", type=bounded_float(-MAX_GAIN, MAX_GAIN), default=None,
        help="a of M = aI - bA(G) (default b d_max)",
    )
    parser.add_argument("--b", type=bounded_float(-MAX_GAIN, MAX_GAIN), default=1.0,
                        help="b of M = aI - bA(G) (default 1)")
    parser.add_argument(
        "--model",
        choices=MODELS,
        default="paper",
        help="agent model: the paper's (3) or a plant linearized about trim (default: paper)",
    )
    parser.add_argument("--design", choices=DESIGNS, default="paper",
                        help="paper: continuous-time Theorem 4.1 (Section V weights); discrete: "
                             "Theorem 4.1 in discrete time for --control-hz, --delay-ms and "
                             "--actuator-lag-ms, realistic weights (R = 50 I)")
    parser.add_argument("--control-hz", type=bounded_float(-MAX_CONTROL_HZ, MAX_CONTROL_HZ),
                        default=40.0,
                        help="control rate of the sampled-data figures [Hz] (default 40)")
    parser.add_argument("--delay-ms", type=bounded_float(-MAX_DELAY_MS, MAX_DELAY_MS), default=0.0,
                        help="command delay of the sampled-data figures [ms] (default 0)")
    parser.add_argument("--actuator-lag-ms", default=None,
                        help="first-order lag of elevator and throttle [ms], 'E,T' or one "
                             "value for both (default: ideal actuators)")
    parser.add_argument("--margins-on", default=",".join(MODELS),
                        help="models the sampled-data figures are computed on, comma "
                             f"separated from {', '.join(MODELS)} (default: all)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--allow-large-runs", action="store_true",
                        help=f"design for more than {LARGE_DESIGN_AGENTS} agents (slow: the "
                        "certificate's cost grows as N^3)")
    parser.set_defaults(func=run)


@functools.lru_cache(maxsize=8)
def _linearized(model: str) -> tuple[np.ndarray, np.ndarray, float]:
    """(A, B, trim airspeed) of a plant's longitudinal linearization (cached: read-only)."""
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


def agent_model(model: str) -> tuple[np.ndarray, np.ndarray, float]:
    """(A, B, trim airspeed [m/s]) of the longitudinal model named ``model`` (see MODELS)."""
    if model == "paper":
        return A_PAPER.copy(), B_PAPER.copy(), AIRSPEED_TRIM_MPS
    if model not in MODELS:
        raise DesignError(f"unknown model {model!r}; valid: {', '.join(MODELS)}")
    A, B, airspeed_mps = _linearized(model)
    return A.copy(), B.copy(), airspeed_mps


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def lateral_report(plants: tuple[str, ...]) -> dict[str, object]:
    """Sampled-data wings-level designs (:mod:`xrae_jsbsim.analysis.lateral_design`)."""
    from xrae_jsbsim.analysis.lateral_design import lateral_report as report

    return report(plants)


def _design(
    A: np.ndarray, B: np.ndarray, graph: Graph, integral_outputs: tuple[str, ...] | None,
    a: float | None, b: float, airspeed0_mps: float,
) -> DistributedDesign | IntegralDesign:
    q_ii, q_ij = paper_weights(graph.d_max)
    if integral_outputs is None:
        return design_distributed(A, B, q_ii, q_ij, R_PAPER, graph, a, b,
                                  states=STATES, inputs=INPUTS)
    spec = IntegralSpec(outputs=integral_outputs, airspeed0_mps=airspeed0_mps)
    return design_integral(A, B, q_ii, q_ij, graph, spec, a, b)


def _integral_part(idesign: IntegralDesign) -> dict[str, object]:
    spec = idesign.spec
    return {
        "outputs": list(spec.outputs),
        "gamma": spec.gamma,
        "rho": spec.rho,
        "theta0_rad": idesign.model.theta0_rad,
        "K_P": idesign.K_P.tolist(),
        "K_I": idesign.K_I.tolist(),
        "K12_P": idesign.K12_P.tolist(),
        "K12_I": idesign.K12_I.tolist(),
    }


def _graph_part(graph: Graph) -> dict[str, object]:
    return {
        "name": graph.name,
        "agents": list(graph.agents),
        "edges": [list(e) for e in graph.edges],
        "d_max": graph.d_max,
        "connected": graph.is_connected,
    }


def _gains_part(design: DistributedDesign) -> dict[str, object]:
    return {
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
    }


def sampled_data(
    design: DistributedDesign | IntegralDesign | DiscreteDesign,
    timing: FormationTiming,
    actuator_lags_s: tuple[float, ...] | None = None,
    margins_on: tuple[str, ...] = MODELS,
) -> dict[str, Any]:
    """Spectral radii and delay margins of ``design`` on each model of ``margins_on``.

    The same gains are evaluated on the paper's (3) and on each plant's own
    linearization; link 1-2 (when the graph has it) is the lost link.
    """
    graph = design.distributed.graph if isinstance(design, IntegralDesign) else design.graph
    lost = [LINK_1_2] if graph.has_link(*LINK_1_2) else []
    out: dict[str, Any] = {
        "control_hz": timing.control_hz,
        "command_delay_s": timing.delay_s,
        "actuator_time_constants_s": None if actuator_lags_s is None else list(actuator_lags_s),
        "timing": "ZOH at control_hz; the command of t_k acts over [t_k + d, t_{k+1} + d); "
                  "spectral radii with neighbour vectors one tick old (as the loop has "
                  "them) and, under *_fresh, fresh; delay margins for both",
        "integrators": "integrated by the law at the ticks (rectangle rule)",
    }
    for model in margins_on:
        A, B, _ = agent_model(model)
        kwargs: dict[str, Any] = {"A": A, "B": B, "actuator_time_constants_s": actuator_lags_s,
                                  "lost_links": lost}
        entry = loop_margins(design, timing, **kwargs).as_dict()
        fresh = spectral_radii(design, FormationTiming(timing.control_hz, timing.delay_s, "fresh"),
                               **kwargs)
        entry["spectral_radius_fresh"], entry["spectral_radius_after_faults_fresh"] = fresh
        entry["stable_fresh"] = bool(max(fresh) < 1.0)
        out[model] = entry
    return out


def design_report(
    graph_spec: str,
    integral_outputs: tuple[str, ...] | None = None,
    a: float | None = None,
    b: float = 1.0,
    model: str = "paper",
    timing: FormationTiming | None = None,
    actuator_lags_s: tuple[float, ...] | None = None,
    margins_on: tuple[str, ...] = (),
) -> dict[str, object]:
    """Design on ``graph_spec`` and return the report as plain JSON-ready data.

    ``sampled_data`` is filled for the models of ``margins_on`` at ``timing``
    (default 40 Hz, no delay); it is None when ``margins_on`` is empty.

    Raises
    ------
    DesignError
        Any :class:`controllers.ControllersError`, as a one-line message.
    """
    A, B, airspeed0_mps = agent_model(model)
    timing = FormationTiming(40.0) if timing is None else timing
    try:
        graph = parse_graph_spec(graph_spec)
        made = _design(A, B, graph, integral_outputs, a, b, airspeed0_mps)
        design = made.distributed if isinstance(made, IntegralDesign) else made
        cert = certify(design)
        lost = spectral_abscissa(design, [LINK_1_2]) if graph.has_link(*LINK_1_2) else None
        sampled = sampled_data(made, timing, actuator_lags_s, margins_on) if margins_on else None
    except ControllersError as exc:
        raise DesignError(str(exc)) from exc
    return {
        "model": model,
        "A": A.tolist(),
        "B": B.tolist(),
        "graph": _graph_part(graph),
        **_gains_part(design),
        "identity_relative_error": cert.identity_relative_error,
        "spectral_abscissa": cert.spectral_abscissa,
        "stable": cert.stable,
        "spectral_abscissa_link_1_2_lost": lost,
        "direct_spectral_abscissa": cert.direct_spectral_abscissa,
        "cost_distributed": _finite(cert.cost_distributed),
        "cost_centralized": _finite(cert.cost_centralized),
        "cost_ratio_to_centralized": _finite(cert.cost_ratio),
        "integral": _integral_part(made) if isinstance(made, IntegralDesign) else None,
        "sampled_data": sampled,
        # The wings-level loop (issue 15): the paper's (3) has no lateral model,
        # so it is designed on the aircraft's (native) linearization.
        "lateral": lateral_report(("jsbsim",) if model == "jsbsim" else ("native",)),
    }


def discrete_report(
    graph_spec: str,
    integral_outputs: tuple[str, ...] | None = None,
    a: float | None = None,
    b: float = 1.0,
    model: str = "paper",
    timing: FormationTiming | None = None,
    actuator_lags_s: tuple[float, ...] | None = None,
    margins_on: tuple[str, ...] = (),
) -> dict[str, object]:
    """The discrete design (:func:`controllers.discrete.design_realistic`) and its certificates.

    Designed for ``timing`` (rate and command delay) and ``actuator_lags_s``;
    ``spectral_abscissa`` is the equivalent ``ln(spectral radius) * control_hz``.
    """
    A, B, _ = agent_model(model)
    timing = FormationTiming(40.0) if timing is None else timing
    try:
        graph = parse_graph_spec(graph_spec)
        spec = DiscreteSpec(timing.control_hz, timing.delay_s,
                            (0.0, 0.0) if actuator_lags_s is None else actuator_lags_s)
        made = design_realistic(graph, spec, integral_outputs, A, B, a, b)
        cert = certify_discrete(made, [LINK_1_2])
        sampled = sampled_data(made, timing, None, margins_on) if margins_on else None
    except ControllersError as exc:
        raise DesignError(str(exc)) from exc
    d = made.distributed
    lost = (math.log(spectral_radius_discrete(made, [LINK_1_2])) * timing.control_hz
            if graph.has_link(*LINK_1_2) else None)
    return {
        "model": model, "design": "discrete", "A": A.tolist(), "B": B.tolist(),
        "graph": _graph_part(graph), **_gains_part(d),
        "identity_relative_error": cert.identity_relative_error,
        "spectral_abscissa": math.log(cert.spectral_radius) * timing.control_hz,
        "stable": cert.stable,
        "spectral_abscissa_link_1_2_lost": lost,
        "cost_ratio_to_centralized": _finite(cert.cost_ratio),
        "discrete": {
            "control_hz": spec.control_hz, "delay_s": spec.delay_s,
            "actuator_time_constants_s": list(spec.actuator_time_constants_s),
            "R": d.R.tolist(), "internal_states": list(made.internal.states),
            "gain_identity_relative_error": cert.gain_identity_relative_error,
            "eigenvalue_match_error": cert.eigenvalue_match_error,
            "spectral_radius": cert.spectral_radius,
            "spectral_radius_link_1_2_lost": cert.spectral_radius_after_faults,
            "cost_distributed": _finite(cert.cost_distributed),
            "cost_centralized": _finite(cert.cost_centralized),
        },
        "sampled_data": sampled,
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
    sampled = report.get("sampled_data")
    if isinstance(sampled, dict):
        lines.append(f"sampled at {sampled['control_hz']:g} Hz, command delay "
                     f"{1e3 * sampled['command_delay_s']:.2f} ms:")
        for model in MODELS:
            m = sampled.get(model)
            if m is None:
                continue
            lines.append(
                f"  on {model}: spectral radius {m['spectral_radius']:.6f} (neighbours one tick "
                f"old), {m['spectral_radius_fresh']:.6f} (fresh); delay margin "
                f"{1e3 * m['delay_margin_one_tick_old_s']:.2f} ms (one tick old), "
                f"{1e3 * m['delay_margin_fresh_s']:.2f} ms (fresh)")
    return "\n".join(lines)


def _lags(text: str | None) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        values = [float(v) * 1e-3 for v in str(text).split(",") if v.strip()]
    except ValueError:
        raise DesignError(f"--actuator-lag-ms takes 'E,T' or one value in ms, got {text!r}"
                          ) from None
    if len(values) == 1:
        values *= len(INPUTS)
    if len(values) != len(INPUTS):
        raise DesignError(f"--actuator-lag-ms takes 'E,T' or one value in ms, got {text!r}")
    return tuple(values)


def _models(text: str) -> tuple[str, ...]:
    names = tuple(v.strip() for v in str(text).split(",") if v.strip())
    bad = [n for n in names if n not in MODELS]
    if bad:
        raise DesignError(f"--margins-on: unknown model(s) {bad}; valid: {', '.join(MODELS)}")
    return names


def run(args: argparse.Namespace) -> int:
    """Run the subcommand; returns the exit code (0)."""
    problem = design_size_problem(args.graph, args.allow_large_runs)
    if problem is not None:
        raise DesignError(problem)
    outputs = None
    if args.integral:
        outputs = tuple(o.strip() for o in str(args.outputs).split(",") if o.strip())
    try:
        timing = FormationTiming(args.control_hz, args.delay_ms * 1e-3, "one_tick_old")
    except ControllersError as exc:
        raise DesignError(str(exc)) from exc
    make = discrete_report if args.design == "discrete" else design_report
    report = make(args.graph, outputs, args.a, args.b, args.model, timing,
                  _lags(args.actuator_lag_ms), _models(args.margins_on))
    print(json.dumps(report, indent=2) if args.json else _text(report))
    return 0
