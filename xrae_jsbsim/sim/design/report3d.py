"""``xrae-jsbsim design --full-motion``: Theorem 4.1 on the full motion and its certificates.

:func:`full_motion_report` makes :func:`controllers.formation3d.design_3d` on a
graph (continuous with ``--design paper``, discrete with ``--design
discrete`` for ``--control-hz``, ``--delay-ms`` and the four actuators'
``--actuator-lag-ms``) on the full-motion model of ``--model`` (``paper``:
model (3) with the native lateral block and the kinematics in closed form;
``native``, ``jsbsim``: the plant's own finite differences) at 30 m/s, and
certifies it (:func:`controllers.formation3d.certify_3d`): the identities of
PAPER-NOTES.md section 5, the closed-loop spectrum as the union of the
per-eigenvalue blocks (checked against the dense formation up to 400
states), the cost ratio to the centralized LQR (same limit), the sampled-data
spectral radius at the loop's rate and delay and the delay margins (up to
:data:`LOOP_MAX_AGENTS` agents; null above), with the graph whole and with
link 1-2 lost. Plain JSON-ready data.
"""

from __future__ import annotations

import math
from typing import Any

from controllers import ControllersError, parse_graph_spec
from controllers.discrete import DiscreteSpec
from controllers.formation3d import DEFAULT_WEIGHTS_3D, certify_3d, design_3d
from controllers.full_motion import FULL_INPUTS
from controllers.sampled import FormationTiming
from xrae_jsbsim.sim.design.models import full_motion_plant_model, turn_feedforward
from xrae_jsbsim.sim.design.report import LINK_1_2, DesignError, DesignRequest

__all__ = ["LOOP_MAX_AGENTS", "full_motion_report"]

#: Most agents for which the sampled-data figures (``certificate.loop``) are computed: the
#: delay-margin scan evaluates every distinct graph eigenvalue at some 400 delays.
LOOP_MAX_AGENTS = 200
#: Where the 3D design's model is made: model (3)'s full motion (the linear plant's) or a plant's.
_SOURCES = {"paper": "linear", "native": "native", "jsbsim": "jsbsim"}


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def _lags(request: DesignRequest) -> tuple[float, ...]:
    lags = request.actuator_lags_s
    if lags is None:
        return (0.0,) * len(FULL_INPUTS)
    if len(lags) == 1:
        return tuple(lags) * len(FULL_INPUTS)
    if len(lags) != len(FULL_INPUTS):
        raise DesignError(f"--full-motion takes one --actuator-lag-ms or four "
                          f"({', '.join(FULL_INPUTS)}), got {len(lags)}")
    return tuple(lags)


def full_motion_report(request: DesignRequest, discrete: bool) -> dict[str, object]:
    """The full-motion design of ``request`` and its certificates (module docstring).

    Raises
    ------
    DesignError
        Any :class:`controllers.ControllersError`, as a one-line message.
    """
    from xrae_jsbsim.analysis.trim import DEFAULT_AIRSPEED_MPS, DEFAULT_HEIGHT_M

    r = request
    source = _SOURCES[r.model]
    model = full_motion_plant_model(source, DEFAULT_AIRSPEED_MPS, DEFAULT_HEIGHT_M)
    lags = _lags(r)
    try:
        graph = parse_graph_spec(r.graph_spec)
        spec = DiscreteSpec(r.timing.control_hz, r.timing.delay_s, lags) if discrete else None
        made = design_3d(model, graph, DEFAULT_WEIGHTS_3D, spec, r.a, r.b)
        lost = [LINK_1_2] if graph.has_link(*LINK_1_2) else []
        timing = (FormationTiming(r.timing.control_hz, r.timing.delay_s, "one_tick_old")
                  if graph.n_agents <= LOOP_MAX_AGENTS else None)
        cert = certify_3d(made, lost, timing, lags)
    except ControllersError as exc:
        raise DesignError(str(exc)) from exc
    d = made.distributed
    to_abscissa = ((lambda rho: math.log(rho) * r.timing.control_hz) if discrete
                   else (lambda x: x))
    ff = turn_feedforward(source, DEFAULT_AIRSPEED_MPS, DEFAULT_HEIGHT_M)
    out: dict[str, Any] = {
        "model": r.model, "design": "full_motion", "form": "discrete" if discrete else
        "continuous", "A": model.A.tolist(), "B": model.B.tolist(),
        "graph": {"name": graph.name, "agents": graph.n_agents, "links": len(graph.edges),
                  "d_max": graph.d_max, "connected": graph.is_connected},
        "a": d.a, "b": d.b, "n_min": d.n_min, "solved": made.solved,
        "design_time_s": made.design_time_s,
        "states": list(d.states), "inputs": list(d.inputs),
        "K": d.K.tolist(), "K12": d.K12.tolist(), "own_gain": d.own_gain.tolist(),
        "neighbour_gain": d.neighbour_gain.tolist(),
        "weights": {"q_own": list(DEFAULT_WEIGHTS_3D.q_own),
                    "w_slot": list(DEFAULT_WEIGHTS_3D.w_slot),
                    "gamma": list(DEFAULT_WEIGHTS_3D.gamma), "r": list(DEFAULT_WEIGHTS_3D.r)},
        "actuator_time_constants_s": list(lags),
        "identity_relative_error": cert.identity_relative_error,
        "spectral_abscissa": _finite(to_abscissa(cert.spectral_bound)),
        "spectral_abscissa_link_1_2_lost": _finite(to_abscissa(
            cert.spectral_bound_after_faults)) if lost else None,
        "stable": cert.stable,
        "cost_ratio_to_centralized": _finite(cert.cost_ratio),
        "certificate": cert.as_dict(),
        "turn_feedforward": {k: list(getattr(ff, k)) for k in (
            "banks_rad", "theta_rad", "elevator_rad", "throttle", "aileron_rad", "rudder_rad")},
    }
    return out
