"""``xrae-jsbsim design``: the distributed LQR design of Theorem 4.1 and its certificates.

Prints K, K12, each agent's local gains, the closed-loop spectral abscissa
for the graph and for the graph with link 1-2 lost (M's diagonal kept at a),
the identity error of PAPER-NOTES.md section 5 and the cost ratio to the
centralized LQR. ``--json`` prints the same as one JSON object. The model is
the paper's (3) (:mod:`controllers.paper`) or, with ``--model native|jsbsim``,
that plant's finite-difference linearization about trim at 30 m/s; the
weights are those of Section V (:func:`controllers.paper_weights`). The
designs and their certificates are made in the sim layer
(:mod:`xrae_jsbsim.sim.design.report`); this module parses and prints.

Sampled-data stability (``sampled_data`` in the JSON): the design flown by a
digital loop at ``--control-hz`` with a command delay ``--delay-ms`` and, with
``--actuator-lag-ms``, first-order actuators. For each model of ``--margins-on``
(the paper's (3) and each plant's own linearization, the same gains on each)
it gives the spectral radius at that delay (neighbour vectors one tick old, as
the simulation loop has them; and fresh) with the graph whole and without link
1-2, and the delay margins with fresh and with one-tick-old neighbour vectors
(:func:`controllers.margins.loop_margins`).

``--full-motion`` (issue 27): the distributed design on the full motion of
each aircraft with its slot errors (:mod:`controllers.formation3d`, the
``distributed_3d`` kind's), continuous with ``--design paper`` and discrete
with ``--design discrete``; ``--actuator-lag-ms`` then takes one value or
four (elevator, throttle, aileron, rudder); its certificates
(:mod:`xrae_jsbsim.sim.design.report3d`) scale to 1,000 agents.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from controllers import ControllersError
from controllers.graph import GRAPH_SPEC_FORMS
from controllers.paper import INPUTS
from controllers.sampled import FormationTiming
from xrae_jsbsim.commands._common import bounded_float
from xrae_jsbsim.sim.design.report import (
    DESIGNS,
    MODELS,
    DesignError,
    DesignRequest,
    design_report,
    discrete_report,
)
from xrae_jsbsim.sim.scenario import (
    LARGE_DESIGN_AGENTS,
    MAX_CONTROL_HZ,
    design_size_problem,
)

__all__ = [
    "DESIGNS",
    "MODELS",
    "DesignError",
    "register",
    "run",
]

#: Largest |command delay| the command accepts (the sign is checked with the design) [ms].
MAX_DELAY_MS = 10_000.0
#: Largest |a| or |b| the command accepts (past it the Riccati equation overflows).
MAX_GAIN = 1.0e6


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
    parser.add_argument("--full-motion", action="store_true",
                        help="the full-motion design of issue 27 (slot errors along, cross, "
                             "up; four inputs): kind distributed_3d")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--allow-large-runs", action="store_true",
                        help=f"design for more than {LARGE_DESIGN_AGENTS} agents (slow: the "
                        "certificate's cost grows as N^3)")
    parser.set_defaults(func=run)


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
    if len(values) not in (len(INPUTS), 4):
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
    request = DesignRequest(args.graph, outputs, args.a, args.b, args.model, timing,
                            _lags(args.actuator_lag_ms), _models(args.margins_on))
    if args.full_motion:
        from xrae_jsbsim.sim.design.report3d import full_motion_report

        report = full_motion_report(request, args.design == "discrete")
        print(json.dumps(report, indent=2) if args.json else _text_3d(report))
        return 0
    make = discrete_report if args.design == "discrete" else design_report
    report = make(request)
    print(json.dumps(report, indent=2) if args.json else _text(report))
    return 0


def _text_3d(report: dict[str, object]) -> str:
    cert = report["certificate"]
    assert isinstance(cert, dict)
    loop = cert.get("loop") or {}
    return "\n".join([
        f"full-motion design ({report['form']}) on model {report['model']}; graph "
        f"{report['graph']}; solved by {report['solved']} in {report['design_time_s']:.3f} s",
        f"identity |P_a11 + (N_min-1) P_a12 - P| / |P| = {report['identity_relative_error']:.3e}",
        f"spectral abscissa: {_fmt(report['spectral_abscissa'])} 1/s; link 1-2 lost: "
        f"{_fmt(report['spectral_abscissa_link_1_2_lost'])} 1/s; stable {report['stable']}",
        f"cost ratio to centralized LQR: {_fmt(report['cost_ratio_to_centralized'])}",
        f"sampled-data spectral radius {_fmt(loop.get('spectral_radius'))} (link 1-2 lost "
        f"{_fmt(loop.get('spectral_radius_after_faults'))}); delay margin "
        f"{_fmt(loop.get('delay_margin_s'), '.4f')} s",
    ])
