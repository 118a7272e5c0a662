"""The ``xrae-jsbsim design`` reports: Theorem 4.1 on a graph, and its certificates.

:func:`design_report` is the paper's continuous-time design (Section V
weights, :func:`controllers.paper_weights`, R of the paper) and
:func:`discrete_report` Theorem 4.1 in discrete time
(:func:`controllers.discrete.design_realistic`), each on the paper's model
(3) or a plant's finite-difference linearization about trim at 30 m/s
(:func:`~xrae_jsbsim.sim.design.models.paper_condition_model`, the same
trim and linearization a scenario's run takes). Each returns plain
JSON-ready data: K, K12, P, the local gains, the closed-loop spectral
abscissa for the graph and for the graph with link 1-2 lost (M's diagonal
kept at a), the identity error of PAPER-NOTES.md section 5, the cost ratio
to the centralized LQR and, for the models of ``margins_on``, the
sampled-data spectral radii and delay margins (:func:`sampled_data`).

These are designs of a graph, not of a scenario: the rate, command delay
and actuator lags are the caller's (``--control-hz``, ``--delay-ms``,
``--actuator-lag-ms``), with no plant delay added. A scenario's design is
:func:`~xrae_jsbsim.sim.design.service.design`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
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
from controllers.graph import Graph
from controllers.integral import IntegralDesign
from controllers.margins import loop_margins, spectral_radii
from controllers.paper import INPUTS, R_PAPER, STATES
from controllers.sampled import FormationTiming
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.sim.design.models import model_linearization, paper_condition_model

__all__ = [
    "DESIGNS",
    "LINK_1_2",
    "MODELS",
    "DesignError",
    "DesignRequest",
    "design_report",
    "discrete_report",
    "lateral_report",
    "sampled_data",
]

#: The link whose loss the paper studies (Fig. 7).
LINK_1_2 = (1, 2)
#: The designs: the paper's continuous-time one, or Theorem 4.1 in discrete time.
DESIGNS: tuple[str, ...] = ("paper", "discrete")
#: Where the agent model comes from: the paper's (3) or a plant's linearization.
MODELS: tuple[str, ...] = ("paper", "native", "jsbsim")


class DesignError(XraeError):
    """The design could not be made (bad graph, weights or a, b); the message says why."""


def lateral_report(plants: tuple[str, ...]) -> dict[str, object]:
    """``{plant: {actuators: LateralRegulator.summary()}}``: wings-level designs at 30 m/s, 300 m.

    Each on the plant's linearization of :mod:`xrae_jsbsim.sim.design.models`
    (:mod:`xrae_jsbsim.analysis.lateral_design` designs and times the loop).
    """
    from xrae_jsbsim.analysis.lateral_design import design, loop_timing
    from xrae_jsbsim.analysis.trim import DEFAULT_AIRSPEED_MPS, DEFAULT_HEIGHT_M
    from xrae_jsbsim.plants.actuators import ACTUATOR_MODES

    out: dict[str, object] = {}
    for p in plants:
        lat = model_linearization(p, DEFAULT_AIRSPEED_MPS, DEFAULT_HEIGHT_M, "test_sphere").lateral
        out[p] = {mode: design(lat, loop_timing(p, actuators=mode)).summary()
                  for mode in ACTUATOR_MODES}
    return out


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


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
        A, B, _ = paper_condition_model(model)
        kwargs: dict[str, Any] = {"A": A, "B": B, "actuator_time_constants_s": actuator_lags_s,
                                  "lost_links": lost}
        entry = loop_margins(design, timing, **kwargs).as_dict()
        fresh = spectral_radii(design, FormationTiming(timing.control_hz, timing.delay_s, "fresh"),
                               **kwargs)
        entry["spectral_radius_fresh"], entry["spectral_radius_after_faults_fresh"] = fresh
        entry["stable_fresh"] = bool(max(fresh) < 1.0)
        out[model] = entry
    return out


@dataclass(frozen=True)
class DesignRequest:
    """What ``xrae-jsbsim design`` asks of a report: a graph, a design and where to certify it.

    Attributes
    ----------
    graph_spec
        The graph (:func:`controllers.parse_graph_spec`: paper, ring:N, ...).
    integral_outputs
        Outputs with integral action (height, airspeed); None: none.
    a, b
        M = aI - bA(G); a None = b d_max.
    model
        The agent model, one of :data:`MODELS`.
    timing
        Rate and command delay of the sampled-data figures (and of the discrete design).
    actuator_lags_s
        (elevator, throttle) first-order lags [s]; None: ideal actuators.
    margins_on
        Models the sampled-data figures are computed on; empty: none.
    """

    graph_spec: str
    integral_outputs: tuple[str, ...] | None = None
    a: float | None = None
    b: float = 1.0
    model: str = "paper"
    timing: FormationTiming = field(default_factory=lambda: FormationTiming(40.0))
    actuator_lags_s: tuple[float, ...] | None = None
    margins_on: tuple[str, ...] = ()


def design_report(request: DesignRequest) -> dict[str, object]:
    """The paper's design of ``request`` and its certificates, as plain JSON-ready data.

    ``sampled_data`` is filled for the models of ``margins_on`` at ``timing``
    (default 40 Hz, no delay); it is None when ``margins_on`` is empty.

    Raises
    ------
    DesignError
        Any :class:`controllers.ControllersError`, as a one-line message.
    """
    r = request
    model, timing, actuator_lags_s, margins_on = r.model, r.timing, r.actuator_lags_s, r.margins_on
    A, B, airspeed0_mps = paper_condition_model(model)
    try:
        graph = parse_graph_spec(r.graph_spec)
        made = _design(A, B, graph, r.integral_outputs, r.a, r.b, airspeed0_mps)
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


def discrete_report(request: DesignRequest) -> dict[str, object]:
    """The discrete design (:func:`controllers.discrete.design_realistic`) and its certificates.

    Designed for ``timing`` (rate and command delay) and ``actuator_lags_s``;
    ``spectral_abscissa`` is the equivalent ``ln(spectral radius) * control_hz``.

    Raises
    ------
    DesignError
        Any :class:`controllers.ControllersError`, as a one-line message.
    """
    r = request
    model, timing, actuator_lags_s = r.model, r.timing, r.actuator_lags_s
    A, B, _ = paper_condition_model(model)
    try:
        graph = parse_graph_spec(r.graph_spec)
        spec = DiscreteSpec(timing.control_hz, timing.delay_s,
                            (0.0, 0.0) if actuator_lags_s is None else actuator_lags_s)
        made = design_realistic(graph, spec, r.integral_outputs, A, B, r.a, r.b)
        cert = certify_discrete(made, [LINK_1_2])
        sampled = sampled_data(made, timing, None, r.margins_on) if r.margins_on else None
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
