"""One design service: a scenario's controller on one plant, designed once per key.

:func:`design` ``(scenario, plant)`` returns a frozen :class:`Design`: the
operating point, the linear models (longitudinal designed on and flown,
lateral), the gains, what the laws are built from, and the certificates the
run reports (spectral abscissa, sampled-data spectral radius and delay
margins). ``run`` (:mod:`xrae_jsbsim.sim.runner`), campaigns (through the
runner) and ``xrae-jsbsim agent`` take their design from here; the
``design`` subcommand's reports (:mod:`xrae_jsbsim.sim.design.report`) use the
same trim and linearization (:mod:`xrae_jsbsim.sim.design.models`).

The cache is keyed on :class:`DesignKey`, everything that decides the design:
plant, planet, trim airspeed and height, the actuators and their lags, the
control and physics rates, the command delay (flown and designed for:
:class:`~xrae_jsbsim.sim.command_delay.CommandDelay`), the whole
``[controller]`` table (kind, design, weights, a and b, integral action,
neighbour policy, lateral loop, plug-in parameters) and the graph. Two
scenarios that differ only in what the design does not read (duration,
events, links cut, wind, transport) share one design.

A :class:`Design` is shared: the laws, which hold state, are built afresh by
:meth:`Design.laws` for every run.

Figures only of what flew: a run's :class:`Controller` reports the design's
figures (abscissa, sampled-data certificate, wings-level loop) only when the
testbed's own laws fly; a plug-in's abscissa comes from its optional
``closed_loop`` (:class:`controllers.interface.CertifiedControl`), and
external agents (``--agents external``) fly laws the testbed does not know.
Every figure left null has its reason in :attr:`Controller.figure_reasons`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controllers import (
    AgentLaw,
    ControllersError,
    ControlLimits,
    DistributedDesign,
    Graph,
    IntegralSpec,
    LateralRegulator,
    LocalGains,
    LoopTiming,
    NeighbourPolicy,
    design_distributed,
    design_integral,
    lqr,
    paper_weights,
    spectral_abscissa,
)
from controllers.interface import ControllerFaultError, LinearModel, closed_loop_of
from controllers.law3d import SlotLaw, TurnFeedforward
from controllers.paper import INPUTS, STATES
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.sim.command_delay import CommandDelay, command_delay
from xrae_jsbsim.sim.design.models import (
    RunError,
    longitudinal_model,
    model_linearization,
    trim_operating_point,
)
from xrae_jsbsim.sim.laws import (
    aircraft_law_limits,
    design_contexts,
    linear_model,
    plugin_laws,
    trim_point,
)
from xrae_jsbsim.sim.scenario import CONTROLLER_KINDS, ControllerSpec, Scenario

__all__ = [
    "DISTRIBUTED_3D",
    "EXTERNAL_AGENTS_REASON",
    "PLUGIN_NO_CERTIFICATE_REASON",
    "PLUGIN_NO_CLOSED_LOOP_REASON",
    "Controller",
    "Design",
    "DesignKey",
    "design",
    "design_key",
    "lateral_timing",
]

#: The full-motion kind (issue 27): :mod:`controllers.formation3d` and its slot law.
DISTRIBUTED_3D = "distributed_3d"
#: Why the design figures of an ``--agents external`` run are null.
EXTERNAL_AGENTS_REASON = ("external agents fly their own laws: the testbed knows no linear "
                          "closed loop of them")
#: Why a plug-in's abscissa and stable_design are null (no ``closed_loop`` method, or None).
PLUGIN_NO_CLOSED_LOOP_REASON = "plug-in controller supplies no linear closed loop"
#: Why a plug-in's sampled-data certificate is null (the testbed builds it for its own laws).
PLUGIN_NO_CERTIFICATE_REASON = ("plug-in controller: the sampled-data certificate is computed "
                                "for the built-in laws only")


@dataclass(frozen=True)
class DesignKey:
    """Everything that decides a scenario's design on one plant (the cache key).

    Attributes
    ----------
    plant
        Plant name.
    planet
        ``aircraft.planet``: the derivative model trimmed and linearized.
    airspeed_mps, height_m
        Trim condition [m/s, m].
    actuators
        ``aircraft.actuators`` ("ideal" or "realistic").
    actuator_time_constants_s
        (elevator, throttle) first-order lags [s] of the loop (0 when ideal).
    surface_lag_rps
        The servos' lag [1/s] the wings-level loop uses when realistic.
    control_hz, physics_hz
        Rates [Hz].
    delay
        The command delay: flown (plant's and loop's) and designed for.
    controller
        The scenario's ``[controller]`` table.
    graph
        The communication graph (agents and links).
    plugin_folder
        Where a plug-in factory is looked for first (the scenario's folder); None otherwise.
    """

    plant: str
    planet: str
    airspeed_mps: float
    height_m: float
    actuators: str
    actuator_time_constants_s: tuple[float, float]
    surface_lag_rps: float
    control_hz: float
    physics_hz: float
    delay: CommandDelay
    controller: ControllerSpec
    graph: Graph
    plugin_folder: str | None = None


def design_key(scenario: Scenario, plant: str) -> DesignKey:
    """The :class:`DesignKey` of ``scenario`` on ``plant``."""
    from xrae_jsbsim.sim.discrete_design import actuator_time_constants_s, scenario_actuators

    ac, c = scenario.aircraft, scenario.controller
    folder = None
    if c.kind not in CONTROLLER_KINDS:
        source = Path(scenario.source)
        folder = str(source.parent) if source.is_file() else None
    return DesignKey(
        plant, ac.planet, float(ac.airspeed_mps), float(ac.height_m), ac.actuators,
        actuator_time_constants_s(ac), float(scenario_actuators(ac).surface_lag_rps),
        scenario.control_hz, scenario.physics_hz, command_delay(scenario, plant),
        c, scenario.graph(), folder)


@dataclass(frozen=True, eq=False)
class Design:
    """A scenario's controller on one plant, and what certifies it.

    Attributes
    ----------
    key
        What decided it.
    operating_point
        The trim it is designed about.
    model
        The longitudinal model designed on: model (3) or the plant's linearization.
    plant_model
        The plant's own longitudinal model (model (3) for the linear plant):
        what the sampled-data certificates evaluate the gains on (with the
        actuators' lags: :attr:`actuated_plant_model`).
    lateral_model
        The plant's lateral linearization (None on the linear plant).
    timing
        The wings-level loop (:class:`controllers.LoopTiming`).
    limits
        The aircraft's control limits as the laws see them.
    gains
        Local gains per agent, agents 1..N (empty for a plug-in).
    distributed
        The distributed design (augmented with integrators for integral action);
        None for plain LQR and plug-ins.
    flown
        What the sampled-data certificates take: the integral or discrete design
        (with its integrator split and internal states) or the distributed one;
        None for plain LQR (its own gain is in :attr:`gains`) and plug-ins.
    integral
        The integral-action specification of the laws (None without).
    lateral
        The wings-level regulator (None when off or on the linear plant).
    Q_own, W, R
        Weights of the measured cost: own and pairwise weights on u, w, q,
        theta, and the input weight (rho I with integral action).
    source
        The scenario file it was designed for (named in errors).
    feedforward
        ``distributed_3d``: the steady-turn increments its slot laws fly in a
        turn (:func:`~xrae_jsbsim.sim.design.models.turn_feedforward`); else None.
    """

    key: DesignKey
    operating_point: OperatingPoint
    model: LinearModel
    plant_model: LinearModel
    lateral_model: LinearModel | None
    timing: LoopTiming
    limits: ControlLimits
    gains: tuple[LocalGains, ...]
    distributed: DistributedDesign | None
    flown: Any
    integral: IntegralSpec | None
    lateral: LateralRegulator | None
    Q_own: np.ndarray
    W: np.ndarray
    R: np.ndarray
    source: str = ""
    feedforward: TurnFeedforward | None = None

    @property
    def delay(self) -> CommandDelay:
        """The command delay: what the plant flies, what the design assumes."""
        return self.key.delay

    @property
    def actuated_plant_model(self) -> LinearModel:
        """:attr:`plant_model` with a lag state per lagged input, as the certificates fly it.

        The states are ``(u, w, q, theta, *lagged inputs)``, each lag state
        named as its input (its position) and driven by its command through
        the first-order lag of :attr:`DesignKey.actuator_time_constants_s`; with
        ideal actuators it is :attr:`plant_model` itself.
        """
        from controllers.sampled import with_actuators

        taus = self.key.actuator_time_constants_s
        A, B = with_actuators(self.plant_model.A, self.plant_model.B, taus)
        lagged = tuple(u for u, tau in zip(INPUTS, taus, strict=True) if tau > 0.0)
        return linear_model(A, B, (*STATES, *lagged), INPUTS)

    @property
    def is_plugin(self) -> bool:
        """Whether the laws come from a plug-in factory (gains unknown here)."""
        return self.key.controller.kind not in CONTROLLER_KINDS

    def laws(self) -> list[Any]:
        """Fresh laws, one per agent 1..N (they hold state: one set per run).

        Raises
        ------
        ControllerLoadError
            A plug-in factory could not be loaded or built.
        RunError
            A built-in law refused its gains (the message says why).
        """
        c = self.key.controller
        if self.is_plugin:
            return _plugin_laws(self)
        policy = (NeighbourPolicy.drop(c.stale_after_s) if c.neighbour_policy == "drop"
                  else NeighbourPolicy.hold_then_drop(c.hold_s, c.stale_after_s))
        trim = trim_point(self.operating_point)
        internal = getattr(self.flown, "internal", None)
        if c.kind == DISTRIBUTED_3D:
            from controllers.full_motion import acceleration_steady_state, speed_steady_state

            speed = speed_steady_state(self.flown.model)
            accel = acceleration_steady_state(self.flown.model)
            return [SlotLaw(i, g, trim, self.limits, policy, internal, self.feedforward, speed,
                            accel)
                    for i, g in zip(self.key.graph.agents, self.gains, strict=True)]
        try:
            return [AgentLaw(i, g, trim, self.limits, policy, self.integral, self.lateral,
                             internal)
                    for i, g in zip(self.key.graph.agents, self.gains, strict=True)]
        except ControllersError as exc:
            raise RunError(f"{self.source}: controller: {exc}") from None

    def spectral_abscissa(self, lost: list[tuple[int, int]]) -> float:
        """Closed-loop spectral abscissa [1/s] with the links ``lost`` (NaN for a plug-in).

        The discrete design's is the equivalent ``ln(spectral radius) * control_hz``.
        """
        return _abscissa(self, tuple(tuple(e) for e in lost))

    def sampled_data(self, lost: list[tuple[int, int]]) -> dict[str, Any] | None:
        """Spectral radius and delay margins of the loop flown, on the plant's own model.

        :func:`~xrae_jsbsim.sim.evaluation.stability.flown_loop_margins` at the delay the
        plant flies, with the links ``lost``; None for a plug-in.
        """
        return _sampled_data(self, tuple(tuple(e) for e in lost))


@dataclass(frozen=True)
class Controller:
    """The controller of one run: its fresh laws and the shared design they come from."""

    laws: list[Any]
    designed: Design
    external_agents: bool = False

    def spectral_abscissa(self, lost: list[tuple[int, int]]) -> float:
        """Closed-loop spectral abscissa [1/s] of the loop flown with ``lost`` cut; NaN unknown.

        The built-in design's (:meth:`Design.spectral_abscissa`); a plug-in's from
        its ``closed_loop`` (NaN without one); NaN for external agents.
        """
        if self.external_agents:
            return math.nan
        if not self.designed.is_plugin:
            return self.designed.spectral_abscissa(lost)
        loop, _ = self._plugin_loop(lost)
        return math.nan if loop is None else loop.spectral_abscissa_rps

    def sampled_data(self, lost: list[tuple[int, int]]) -> dict[str, Any] | None:
        """The built-in loop's sampled-data certificate (:meth:`Design.sampled_data`);
        None for a plug-in or external agents (:attr:`figure_reasons` says why)."""
        if self.external_agents or self.designed.is_plugin:
            return None
        return self.designed.sampled_data(lost)

    @property
    def figure_reasons(self) -> dict[str, str]:
        """Why each design figure of the summary is null, by its summary name (empty: none).

        Keys: ``spectral_abscissa`` (also ``stable_design``), ``sampled_data`` and
        ``lateral``.
        """
        if self.external_agents:
            return {"spectral_abscissa": EXTERNAL_AGENTS_REASON,
                    "stable_design": EXTERNAL_AGENTS_REASON,
                    "sampled_data": EXTERNAL_AGENTS_REASON, "lateral": EXTERNAL_AGENTS_REASON}
        if not self.designed.is_plugin:
            return {}
        out = {"sampled_data": PLUGIN_NO_CERTIFICATE_REASON}
        loop, why = self._plugin_loop([])
        if loop is None:
            out["spectral_abscissa"] = out["stable_design"] = why
        return out

    def _plugin_loop(self, lost: list[tuple[int, int]]) -> tuple[Any, str]:
        """The first agent's ``closed_loop(lost)`` (or None) and why it is None."""
        if not self.laws:
            return None, PLUGIN_NO_CLOSED_LOOP_REASON
        try:
            loop = closed_loop_of(self.laws[0], tuple((int(a), int(b)) for a, b in lost))
        except ControllerFaultError as exc:
            return None, f"plug-in controller's closed loop is unusable: {exc}"
        return loop, PLUGIN_NO_CLOSED_LOOP_REASON

    @property
    def design(self) -> DistributedDesign | None:
        """The distributed design (None for plain LQR and plug-ins)."""
        return self.designed.distributed

    @property
    def flown(self) -> Any:
        """What the sampled-data certificates evaluate (:attr:`Design.flown`)."""
        return self.designed.flown

    @property
    def lateral(self) -> LateralRegulator | None:
        """The wings-level regulator, or None (also for external agents: not flown)."""
        return None if self.external_agents else self.designed.lateral

    @property
    def limits(self) -> ControlLimits:
        """The aircraft's control limits as the laws see them."""
        return self.designed.limits

    @property
    def Q_own(self) -> np.ndarray:  # noqa: N802 (control notation)
        """Own state weight of the measured cost."""
        return self.designed.Q_own

    @property
    def W(self) -> np.ndarray:  # noqa: N802 (control notation)
        """Pairwise state weight of the measured cost."""
        return self.designed.W

    @property
    def R(self) -> np.ndarray:  # noqa: N802 (control notation)
        """Input weight of the measured cost."""
        return self.designed.R

    @property
    def abscissa_fn(self) -> Callable[[list[tuple[int, int]]], float]:
        """Spectral abscissa [1/s] with the links lost (:meth:`spectral_abscissa`)."""
        return self.spectral_abscissa


def design(scenario: Scenario, plant: str) -> Design:
    """The design of ``scenario`` on ``plant`` (cached on :func:`design_key`).

    Raises
    ------
    RunError
        No trim, or the design failed (weights, a and b, stabilizability); the
        message says why.
    """
    return _design(design_key(scenario, plant), scenario.source)


def lateral_timing(scenario: Scenario, plant: str) -> LoopTiming:
    """The wings-level loop of ``plant``: rates, command delays and servos (if realistic)."""
    return _timing(design_key(scenario, plant))


def _timing(key: DesignKey) -> LoopTiming:
    from xrae_jsbsim.analysis.lateral_design import loop_timing

    if key.plant == "linear":
        return LoopTiming(float(key.control_hz), float(key.physics_hz))
    return loop_timing(key.plant, key.control_hz, key.physics_hz, key.actuators,
                       key.delay.loop_steps, key.surface_lag_rps)


def _weights(c: ControllerSpec, graph: Graph) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if c.Q_ii:
        q_ii, q_ij = np.diag(c.Q_ii), np.diag(c.Q_ij)
    else:
        q_ii, q_ij = paper_weights(graph.d_max)
    return q_ii, q_ij, np.diag(c.R)


@functools.lru_cache(maxsize=64)
def _design(key: DesignKey, source: str) -> Design:
    """The design of ``key``; ``source`` (the scenario file) only names it in errors."""
    c = key.controller
    op = trim_operating_point(key.plant, key.airspeed_mps, key.height_m, key.planet)
    flown_A, flown_B = longitudinal_model(key.plant, key.airspeed_mps, key.height_m, key.planet)
    A, B = (flown_A, flown_B) if c.design_model == "plant" else longitudinal_model(
        "linear", key.airspeed_mps, key.height_m, key.planet)
    lat = (None if key.plant == "linear" else
           model_linearization(key.plant, key.airspeed_mps, key.height_m, key.planet).lateral)
    timing = _timing(key)
    q_ii, q_ij, R = _weights(c, key.graph)
    q_own = q_ii + key.graph.d_max * q_ij
    base = {"key": key, "operating_point": op, "model": linear_model(A, B, STATES, INPUTS),
            "plant_model": linear_model(flown_A, flown_B, STATES, INPUTS), "timing": timing,
            "limits": aircraft_law_limits(), "Q_own": q_own, "W": -q_ij, "source": source}
    if c.kind not in CONTROLLER_KINDS:
        return Design(**base, lateral_model=None if lat is None else linear_model(
            lat.A, lat.B, lat.states, lat.inputs), gains=(), distributed=None, flown=None,
            integral=None, lateral=None, R=R)
    try:
        lateral = None
        if c.lateral and lat is not None:
            from xrae_jsbsim.analysis.lateral_design import design as design_lateral

            lateral = design_lateral(lat, timing)
        if c.kind == DISTRIBUTED_3D:
            from xrae_jsbsim.sim.design.service3d import design_3d_of

            return Design(**base, lateral_model=lat, lateral=None, R=R,
                          **design_3d_of(key))
        made = _gains(key, op, A, B, q_ii, q_ij, R)
    except ControllersError as exc:
        raise RunError(f"{source}: controller: {exc}") from None
    r_cost = c.rho * np.eye(len(INPUTS)) if c.kind == "distributed_integral" else R
    return Design(**base, lateral_model=lat, lateral=lateral, R=r_cost, **made)


def _gains(key: DesignKey, op: OperatingPoint, A: np.ndarray, B: np.ndarray,
           q_ii: np.ndarray, q_ij: np.ndarray, R: np.ndarray) -> dict[str, Any]:
    """gains, distributed, flown and integral of a built-in ``controller.kind``."""
    c, graph = key.controller, key.graph
    spec = (IntegralSpec(outputs=c.tracked_outputs, gamma=c.gamma, rho=c.rho,
                         airspeed0_mps=op.airspeed_mps, theta0_rad=op.theta_rad)
            if c.kind == "distributed_integral" else None)
    if c.design == "discrete":
        from xrae_jsbsim.sim.discrete_design import discrete_design

        if c.kind == "lqr":
            raise ControllersError("design = \"discrete\" needs kind distributed or "
                                   "distributed_integral (lqr has no neighbour terms to design)")
        flown: Any = discrete_design(float(key.control_hz), key.delay,
                                     key.actuator_time_constants_s, A, B, q_ii, q_ij, R,
                                     graph, spec, c.a, c.b)
        return {"gains": tuple(flown.local_gains(i) for i in graph.agents),
                "distributed": flown.distributed, "flown": flown, "integral": spec}
    elif c.kind == "lqr":
        K = lqr(A, B, q_ii + graph.d_max * q_ij, R).K
        return {"gains": tuple(LocalGains(i, K, np.zeros_like(K), (), STATES, INPUTS)
                               for i in graph.agents),
                "distributed": None, "flown": None, "integral": None}
    elif spec is None:
        flown = distributed = design_distributed(A, B, q_ii, q_ij, R, graph, c.a, c.b,
                                                 states=STATES, inputs=INPUTS)
    else:
        flown = design_integral(A, B, q_ii, q_ij, graph, spec, c.a, c.b)
        distributed = flown.distributed
    return {"gains": tuple(distributed.local_gains(i) for i in graph.agents),
            "distributed": distributed, "flown": flown, "integral": spec}


@functools.lru_cache(maxsize=256)
def _abscissa(d: Design, lost: tuple[tuple[int, int], ...]) -> float:
    c = d.key.controller
    if d.is_plugin:
        return math.nan
    if c.kind == "lqr":
        K = d.gains[0].own
        return float(np.max(np.linalg.eigvals(d.model.A - d.model.B @ K).real))
    if c.kind == DISTRIBUTED_3D:
        from xrae_jsbsim.sim.design.service3d import abscissa_3d

        return abscissa_3d(d.flown, lost)
    if c.design == "discrete":
        from xrae_jsbsim.sim.discrete_design import equivalent_abscissa

        return equivalent_abscissa(d.flown, list(lost))
    assert d.distributed is not None
    return spectral_abscissa(d.distributed, list(lost))


@functools.lru_cache(maxsize=256)
def _sampled_data(d: Design, lost: tuple[tuple[int, int], ...]) -> dict[str, Any] | None:
    if d.is_plugin:
        return None
    from controllers.margins import SampledLaw
    from xrae_jsbsim.sim.evaluation.stability import flown_loop_margins

    k = d.key
    if k.controller.kind == DISTRIBUTED_3D:
        from xrae_jsbsim.sim.design.service3d import sampled_data_3d

        return sampled_data_3d(k, d.flown, lost)
    A, B, taus = d.plant_model.A, d.plant_model.B, k.actuator_time_constants_s
    flown = d.flown
    if flown is None:  # plain LQR: no neighbour term
        own, actuated = d.gains[0].own, d.actuated_plant_model
        flown = SampledLaw(actuated.A, actuated.B, A.shape[0], None, own,
                           np.zeros_like(own), k.graph, None, taus)
    return flown_loop_margins(flown, k.plant, float(k.physics_hz), float(k.control_hz),
                              A, B, list(lost), taus, k.delay.loop_s)


def _plugin_laws(d: Design) -> list[Any]:
    """The laws of the plug-in factory ``controller.kind`` names (sim/laws.py)."""
    k = d.key
    c = k.controller
    options = {f.name: getattr(c, f.name) for f in dataclasses.fields(c)}
    contexts = design_contexts(k.graph, d.operating_point, d.limits, d.model, d.lateral_model,
                               float(k.control_hz), options, d.timing)
    return plugin_laws(c.kind, contexts, None if k.plugin_folder is None
                       else Path(k.plugin_folder), c.step_timeout_s, c.design_timeout_s)
