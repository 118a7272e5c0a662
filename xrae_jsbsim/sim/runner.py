"""Run a scenario: trim, design, build the plant and the MAVLink loop, apply events, record.

:func:`run_scenario` is the one entry point. For one plant of the scenario it

1. trims that plant at the scenario's condition (the linear plant flies
   model (3) about the native aircraft's trim, of which (3) is the linearization),
2. designs the controller with :mod:`controllers` on model (3) (or on the
   plant's finite-difference linearization, ``controller.design_model = "plant"``),
3. builds N aircraft of the plant and one :class:`~controllers.law.AgentLaw`
   per agent, the :class:`~xrae_jsbsim.mavlink.network.Network` with the
   scenario's link faults, and the :class:`~xrae_jsbsim.sim.loop.SimulationLoop`
   (MAVLink in-process lockstep by default; UDP with a ground-station port;
   or the law called directly, ``transport.kind = "direct"``),
4. steps the loop tick by tick, applying before each tick the events that
   fall due: impulses on w (momentum kicks on the plant), reference steps
   (COMMAND_LONG from the ground station on the MAVLink path), the wind of
   1-cos gusts and turbulence; link cuts are scheduled in the network,
5. returns a :class:`RunResult` with the recorded series and a summary.

Events are applied at the first control tick at or after their time, so they
are quantized to 1 / control_hz. Turbulence is a first-order Gauss-Markov
process per agent and NED component, sampled at the control rate, starting
from calm air (it reaches its standard deviation after a few L / V).

Per-agent arrays are agent-major: ``height_m[i]`` is agent ``i + 1``'s series.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from controllers import (
    AgentLaw,
    ControllersError,
    ControlLimits,
    DistributedDesign,
    Graph,
    IntegralDesign,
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
from controllers.paper import A_PAPER, B_PAPER, INPUTS, STATES
from xrae_jsbsim import states as st
from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.protocol import Plant
from xrae_jsbsim.sim.laws import (
    aircraft_law_limits,
    design_contexts,
    linear_model,
    plugin_laws,
    trim_point,
)
from xrae_jsbsim.sim.scenario import CONTROLLER_KINDS, Scenario

__all__ = [
    "RunError",
    "RunResult",
    "build_controller",
    "lateral_timing",
    "operating_point",
    "run_scenario",
    "signing_key",
    "summarize",
]

#: Settling band of the settling time: 2 % of the peak excursion after the last event.
SETTLING_FRACTION = 0.02
#: Window at the end of a run over which "settled" is judged [s].
SETTLED_WINDOW_S = 2.0
#: Largest |height rate| over that window for a settled formation [m/s].
SETTLED_RATE_MPS = 0.01


class RunError(XraeError):
    """The scenario could not be run on this plant (no trim, design failed, bad plant)."""


@dataclass(frozen=True)
class RunResult:
    """What one run recorded. Shapes: T samples, N agents.

    Attributes
    ----------
    scenario
        The scenario that ran.
    plant
        Plant name.
    transport
        Control path actually used: "inprocess", "udp" (MAVLink) or "direct".
    agent_ids
        Agent ids 1..N (row order of every per-agent array).
    time_s
        Sample times (T,) [s].
    height_m, airspeed_mps
        Height above MSL [m] and true airspeed [m/s] (N, T).
    u_mps, w_mps, q_rps, theta_rad
        Body velocities [m/s], pitch rate [rad/s], pitch [rad] (N, T).
    controls
        Applied controls (N, T, 4) in :data:`~xrae_jsbsim.states.CONTROL_NAMES` order
        [rad, rad, rad, 0..1].
    saturated
        Which applied controls sit at a limit of the law (N, T, 4).
    height_ref_m, airspeed_ref_mps
        Demanded height [m] and airspeed [m/s] (N, T) (trim plus the scenario's steps).
    operating_point
        The trim the run started from.
    summary
        JSON-ready metrics (:func:`summarize`).
    counters
        MAVLink counters of vehicles, agents and links (empty in direct mode).
    wall_time_s
        Wall time of the simulation loop [s].
    """

    scenario: Scenario
    plant: str
    transport: str
    agent_ids: tuple[int, ...]
    time_s: np.ndarray
    height_m: np.ndarray
    airspeed_mps: np.ndarray
    u_mps: np.ndarray
    w_mps: np.ndarray
    q_rps: np.ndarray
    theta_rad: np.ndarray
    controls: np.ndarray
    saturated: np.ndarray
    height_ref_m: np.ndarray
    airspeed_ref_mps: np.ndarray
    operating_point: OperatingPoint
    summary: dict[str, Any] = field(repr=False)
    counters: dict[str, Any] = field(repr=False)
    wall_time_s: float = 0.0

    @property
    def height_deviation_m(self) -> np.ndarray:
        """Height minus trim height (N, T) [m]."""
        return self.height_m - self.operating_point.height_m


# -------------------------------------------------------------------- trim
@functools.lru_cache(maxsize=32)
def _trim_cached(plant: str, airspeed_mps: float, height_m: float) -> OperatingPoint:
    from xrae_jsbsim.analysis.trim import trim
    from xrae_jsbsim.plants.registry import derivative_model

    if plant == "linear":
        if not math.isclose(airspeed_mps, 30.0):
            raise RunError(f"the linear plant is model (3) at 30 m/s; aircraft.airspeed_mps = "
                           f"{airspeed_mps:g} needs a nonlinear plant (native, jsbsim)")
        # Model (3) is the X-RAE1 linearized about its trim: the linear plant
        # flies about that same trim (alpha, elevator, throttle of the
        # identified aircraft), so absolute controls and limits agree.
        return dataclasses.replace(trim(derivative_model("native"), airspeed_mps, height_m),
                                   plant="linear")
    return trim(derivative_model(plant), airspeed_mps, height_m)


def operating_point(scenario: Scenario, plant: str) -> OperatingPoint:
    """Trim of ``plant`` at the scenario's airspeed and height (cached per condition)."""
    return _trim_cached(plant, scenario.aircraft.airspeed_mps, scenario.aircraft.height_m)


@functools.lru_cache(maxsize=32)
def _linearization(plant: str, op: OperatingPoint) -> Any:
    from xrae_jsbsim.analysis.linearize import linearize
    from xrae_jsbsim.plants.registry import derivative_model

    return linearize(derivative_model(plant), op)


# ----------------------------------------------------------------- controller
@dataclass(frozen=True)
class Controller:
    """The designed controller of a run.

    Attributes
    ----------
    laws
        One controller per agent, agents 1..N (any :class:`~controllers.interface.AgentControl`).
    design
        The distributed design (augmented with integrators for integral action);
        None for plain LQR.
    abscissa_fn
        Spectral abscissa [1/s] of the closed loop with the given links lost.
    Q_own, W, R
        Weights of the measured cost: own and pairwise weights on the plant
        states u, w, q, theta, and the input weight (rho I with integral action).
    flown
        What :func:`~xrae_jsbsim.sim.stability.flown_loop_margins` evaluates:
        the integral design (with its integrator split) or the design; None
        for plain LQR (its own gain is read from the laws).
    """

    laws: list[Any]
    design: DistributedDesign | None
    abscissa_fn: Callable[[list[tuple[int, int]]], float]
    Q_own: np.ndarray
    W: np.ndarray
    R: np.ndarray
    lateral: LateralRegulator | None = None
    limits: ControlLimits | None = None
    flown: Any = None


def _design_lateral(lat: Any, timing: LoopTiming) -> LateralRegulator:
    from xrae_jsbsim.analysis.lateral_design import design

    return design(lat, timing)


def lateral_timing(scenario: Scenario, plant: str) -> LoopTiming:
    """The wings-level loop of ``plant``: rates, command delay and servos (if realistic)."""
    from xrae_jsbsim.analysis.lateral_design import loop_timing

    return loop_timing(plant, scenario.control_hz, scenario.physics_hz,
                       scenario.aircraft.actuators)


def _weights(scenario: Scenario, graph: Graph) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    c = scenario.controller
    if c.Q_ii:
        q_ii, q_ij = np.diag(c.Q_ii), np.diag(c.Q_ij)
    else:
        q_ii, q_ij = paper_weights(graph.d_max)
    return q_ii, q_ij, np.diag(c.R)


def build_controller(scenario: Scenario, plant: str, op: OperatingPoint) -> Controller:
    """Design the scenario's controller about ``op`` and build one law per agent.

    Raises
    ------
    RunError
        The design failed (weights, a and b, stabilizability); the message says why.
    """
    c = scenario.controller
    graph = scenario.graph()
    if c.design_model == "plant" and plant != "linear":
        lon = _linearization(plant, op).longitudinal
        A, B = lon.A, lon.B
    else:
        A, B = A_PAPER, B_PAPER
    q_ii, q_ij, R = _weights(scenario, graph)
    n_min = graph.d_max + 1
    q_own = q_ii + (n_min - 1) * q_ij
    limits = aircraft_law_limits()
    if c.kind not in CONTROLLER_KINDS:
        return _plugin_controller(scenario, plant, op, A, B, limits, (q_own, -q_ij, R))
    policy = (NeighbourPolicy.drop(c.stale_after_s) if c.neighbour_policy == "drop"
              else NeighbourPolicy.hold_then_drop(c.hold_s, c.stale_after_s))
    trim = trim_point(op)
    try:
        lateral = None
        if c.lateral and plant != "linear":
            lat = _linearization(plant, op).lateral
            lateral = _design_lateral(lat, lateral_timing(scenario, plant))
        spec = None
        design: DistributedDesign | None = None
        flown: Any = None
        internal = None
        if c.design == "discrete":
            flown, abscissa_fn, spec = _discrete(scenario, plant, op, A, B, q_ii, q_ij, R, graph)
            design, internal = flown.distributed, flown.internal
            gains = [flown.local_gains(i) for i in graph.agents]
        elif c.kind == "lqr":
            K = lqr(A, B, q_own, R).K
            gains = [LocalGains(i, K, np.zeros_like(K), (), STATES, INPUTS)
                     for i in graph.agents]
            abscissa = float(np.max(np.linalg.eigvals(A - B @ K).real))

            def abscissa_fn(lost: list[tuple[int, int]]) -> float:
                return abscissa
        else:
            if c.kind == "distributed":
                design = design_distributed(A, B, q_ii, q_ij, R, graph, c.a, c.b,
                                            states=STATES, inputs=INPUTS)
            else:
                spec = IntegralSpec(outputs=c.tracked_outputs, gamma=c.gamma, rho=c.rho,
                                    airspeed0_mps=op.airspeed_mps, theta0_rad=op.theta_rad)
                idesign: IntegralDesign = design_integral(A, B, q_ii, q_ij, graph, spec,
                                                          c.a, c.b)
                design = idesign.distributed
                flown = idesign
            gains = [design.local_gains(i) for i in graph.agents]
            d = design
            flown = flown or design

            def abscissa_fn(lost: list[tuple[int, int]]) -> float:
                return spectral_abscissa(d, lost)
        laws = [AgentLaw(i, g, trim, limits, policy, spec, lateral, internal)
                for i, g in zip(graph.agents, gains, strict=True)]
    except ControllersError as exc:
        raise RunError(f"{scenario.source}: controller: {exc}") from None
    r_cost = c.rho * np.eye(len(INPUTS)) if c.kind == "distributed_integral" else R
    return Controller(laws, design, abscissa_fn, q_own, -q_ij, r_cost, lateral, limits, flown)


def _discrete(scenario: Scenario, plant: str, op: OperatingPoint, A: np.ndarray, B: np.ndarray,
              q_ii: np.ndarray, q_ij: np.ndarray, R: np.ndarray, graph: Graph) -> Any:
    """(discrete design, its abscissa function, integral spec) for ``controller.design``."""
    from xrae_jsbsim.sim.discrete_design import discrete_design, equivalent_abscissa

    c = scenario.controller
    if c.kind == "lqr":
        raise ControllersError("design = \"discrete\" needs kind distributed or "
                               "distributed_integral (lqr has no neighbour terms to design)")
    spec = (IntegralSpec(outputs=c.tracked_outputs, gamma=c.gamma, rho=c.rho,
                         airspeed0_mps=op.airspeed_mps, theta0_rad=op.theta_rad)
            if c.kind == "distributed_integral" else None)
    flown = discrete_design(scenario, plant, A, B, q_ii, q_ij, R, graph, spec)
    return flown, functools.partial(equivalent_abscissa, flown), spec


def _plugin_controller(
    scenario: Scenario, plant: str, op: OperatingPoint, A: np.ndarray, B: np.ndarray,
    limits: ControlLimits, weights: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> Controller:
    """Controllers built by the plug-in factory ``controller.kind`` names (sim/laws.py).

    The summary's cost uses the scenario's design weights; the spectral
    abscissa of a plug-in is unknown (NaN, reported as null).
    """
    c = scenario.controller
    lateral = None
    if plant != "linear":
        lat = _linearization(plant, op).lateral
        lateral = linear_model(lat.A, lat.B, lat.states, lat.inputs)
    options = {f.name: getattr(c, f.name) for f in dataclasses.fields(c)}
    timing = (lateral_timing(scenario, plant) if plant != "linear"
              else LoopTiming(float(scenario.control_hz), float(scenario.physics_hz)))
    contexts = design_contexts(scenario.graph(), op, limits,
                               linear_model(A, B, STATES, INPUTS), lateral,
                               float(scenario.control_hz), options, timing)
    source = Path(scenario.source)
    laws = plugin_laws(c.kind, contexts, source.parent if source.is_file() else None)
    return Controller(laws, None, lambda lost: math.nan, *weights, limits=limits)


# ------------------------------------------------------------------ plant
def _initial_states(scenario: Scenario, op: OperatingPoint) -> np.ndarray:
    n = scenario.n_agents
    x = np.tile(op.state, (n, 1))
    x[:, st.EAST] = np.arange(n) * scenario.formation.spacing_m
    for o in scenario.formation.offsets:
        row = x[o.agent - 1]
        row[st.NORTH] += o.north_m
        row[st.EAST] += o.east_m
        row[st.HEIGHT] += o.height_m
        row[st.W] += o.delta_w_mps
    return x


def _build_plant(scenario: Scenario, plant: str, op: OperatingPoint) -> Plant:
    from xrae_jsbsim.plants.registry import make_plant

    return make_plant(plant, op, scenario.n_agents, float(scenario.physics_hz),
                      _initial_states(scenario, op), actuators=scenario.aircraft.actuators)


def _build_network(scenario: Scenario) -> Any:
    from xrae_jsbsim.mavlink.network import Network

    net = Network(scenario.n_agents, scenario.edges, seed=scenario.comms.seed, with_gcs=True)
    for imp in scenario.comms.impairments:
        links = [tuple(imp.link)] if imp.link else list(scenario.edges)
        for i, j in links:
            a, b = (j, i) if imp.direction == "reverse" else (i, j)
            net.impair(a, b, imp.loss_probability, imp.latency_s, imp.jitter_s,
                       both=imp.direction == "both")
    for cut in scenario.comms.cuts:
        i, j = cut.link
        a, b = (j, i) if cut.direction == "reverse" else (i, j)
        net.cut(a, b, cut.at_s, cut.restore_s, both=cut.direction == "both")
    return net


# ------------------------------------------------------------------ wind
class _Wind:
    """Gusts and turbulence at each agent, NED [m/s]."""

    def __init__(self, scenario: Scenario, dt_s: float) -> None:
        self.n = scenario.n_agents
        self.gusts = scenario.disturbances.gusts
        turb = scenario.disturbances.turbulence
        self.sigma = turb.sigma_mps
        tau = turb.length_scale_m / scenario.aircraft.airspeed_mps
        self.phi = math.exp(-dt_s / tau)
        self.rng = np.random.default_rng(turb.seed)
        self.state = np.zeros((self.n, 3))  # calm at t = 0: the trim is still exact
        self.active = bool(self.gusts) or self.sigma > 0

    def at(self, t_s: float) -> np.ndarray:
        wind = self.state.copy()
        for g in self.gusts:
            tau = (t_s - g.start_s) / g.duration_s
            if 0.0 <= tau <= 1.0:
                wind[g.agent - 1] += 0.5 * (1.0 - math.cos(2.0 * math.pi * tau)) * np.asarray(
                    g.amplitude_ned_mps)
        if self.sigma:
            noise = self.rng.standard_normal((self.n, 3))
            self.state = self.phi * self.state + self.sigma * math.sqrt(1 - self.phi**2) * noise
        return wind


def _reference_series(scenario: Scenario, op: OperatingPoint, t: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    n = scenario.n_agents
    h = np.full((n, t.size), op.height_m)
    v = np.full((n, t.size), op.airspeed_mps)
    tick = 1.0 / scenario.control_hz
    for r in sorted(scenario.references, key=lambda r: r.time_s):
        on = t >= r.time_s - 1e-9 * tick
        if r.height_step_m is not None:
            h[r.agent - 1, on] = op.height_m + r.height_step_m
        if r.airspeed_step_mps is not None:
            v[r.agent - 1, on] = op.airspeed_mps + r.airspeed_step_mps
    return h, v


# ------------------------------------------------------------------ loop
def _progress(done: float, label: str) -> None:
    width = 30
    filled = int(width * done)
    sys.stderr.write(f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {100 * done:5.1f}%")
    if done >= 1.0:
        sys.stderr.write("\n")
    sys.stderr.flush()


def signing_key(scenario: Scenario) -> bytes | None:
    """The MAVLink signing key of ``transport.signing_key_file`` (None when not set).

    A relative path is taken from the scenario file's folder.
    """
    from xrae_jsbsim.mavlink.signing import key_from_file

    name = scenario.transport.signing_key_file
    if not name:
        return None
    path = Path(name).expanduser()
    source = Path(scenario.source)
    if not path.is_absolute() and source.is_file():
        path = source.parent / path
    return key_from_file(path)


def _simulate(
    scenario: Scenario, plant: Plant, controller: Controller, op: OperatingPoint,
    progress: bool, label: str, key: bytes | None = None,
    external: Any = None, announce: Callable[[str], None] | None = None,
) -> tuple[Any, dict[str, Any], str]:
    """Drive the MAVLink simulation loop (the seam between runner and mavlink/)."""
    from xrae_jsbsim.mavlink.ground import UdpGroundLink
    from xrae_jsbsim.sim.loop import SimulationLoop

    tp = scenario.transport
    key = key if key is not None else signing_key(scenario)
    ground = [UdpGroundLink(tp.gcs_port)] if tp.kind == "udp" else []
    network = _build_network(scenario)
    ports = None if external is None else _external_ports(
        scenario, op, network, external, key, announce)
    loop = SimulationLoop(
        plant, controller.laws, float(scenario.control_hz),
        path="direct" if tp.kind == "direct" else "mavlink",
        network=network,
        signing_key=key,
        gcs_telemetry=tp.kind == "udp",
        ground=ground,
        realtime_factor=tp.realtime_factor or None,
        limits=controller.limits,
        references=(op.height_m, op.airspeed_mps),
        agent_side=None if ports is None else ports.factory,
    )
    tick = 1.0 / scenario.control_hz
    eps = 1e-9
    impulses = sorted(scenario.disturbances.impulses, key=lambda e: e.time_s)
    references = sorted(scenario.references, key=lambda e: e.time_s)
    wind = _Wind(scenario, tick)
    n_ticks = round(scenario.duration_s * scenario.control_hz) + 1
    tracked = set().union(*(law.tracked for law in controller.laws))
    ii = ir = 0
    report_every = max(1, n_ticks // 100)
    try:
        if ports is not None:
            ports.connect()
        for k in range(n_ticks):
            t = k * tick
            while ii < len(impulses) and impulses[ii].time_s <= t + eps:
                imp = impulses[ii]
                plant.apply_w_impulse(imp.agent - 1, imp.delta_w_mps)
                ii += 1
            while ir < len(references) and references[ir].time_s <= t + eps:
                r = references[ir]
                h = (op.height_m + r.height_step_m
                     if r.height_step_m is not None and "height" in tracked else None)
                v = (op.airspeed_mps + r.airspeed_step_mps
                     if r.airspeed_step_mps is not None and "airspeed" in tracked else None)
                if h is not None or v is not None:
                    loop.set_reference(r.agent, height_m=h, airspeed_mps=v)
                ir += 1
            if wind.active:
                plant.set_wind_ned(wind.at(t))
            loop.step()
            if progress and (k % report_every == 0 or k == n_ticks - 1):
                _progress((k + 1) / n_ticks, label)
        records = loop.records()
        counters = loop.counters() if loop.path == "mavlink" else {
            "links": loop.network.counters()}
        counters["controller_faults"] = _fault_report(loop)
        if ports is not None:
            counters["external_agents"] = ports.summary(n_ticks * tick)
    finally:
        loop.close()
        if ports is not None:
            ports.close()
    return records, counters, tp.kind if ports is None else "external"


def _external_ports(scenario: Scenario, op: OperatingPoint, network: Any, settings: Any,
                    key: bytes | None, announce: Callable[[str], None] | None) -> Any:
    """The agent ports of ``--agents external`` (sim/external.py)."""
    from xrae_jsbsim.mavlink.failsafe import FailsafeSettings
    from xrae_jsbsim.sim.external import ExternalAgents

    if scenario.transport.kind == "direct":
        raise RunError("external agents talk MAVLink: use transport inprocess or udp, "
                       "not direct")
    fs = FailsafeSettings()
    return ExternalAgents(settings, network, scenario.n_agents, float(scenario.control_hz),
                          (fs.timeout_s, fs.staleness_s),
                          (op.elevator_rad, op.throttle, op.theta_rad), key, announce=announce)


def _fault_report(loop: Any) -> dict[str, Any]:
    """Controller faults of the run: total, per agent, and the last one-line message of each."""
    if loop.path == "mavlink":  # external agent ports have no controller: 0
        counts = [getattr(a.stats, "controller_faults", 0) for a in loop.agents]
        lines = [getattr(a, "last_fault", None) for a in loop.agents]
    else:
        counts, lines = list(loop.direct_faults), list(loop.direct_last_fault)
    return {"total": int(sum(counts)),
            "by_agent": {str(i): int(c) for i, c in enumerate(counts, start=1) if c},
            "last": [line for line in lines if line]}


def run_scenario(scenario: Scenario, plant: str | None = None,
                 progress: bool = False, signing_key: bytes | None = None,
                 external: Any = None,
                 announce: Callable[[str], None] | None = None) -> RunResult:
    """Run ``scenario`` on ``plant`` (default: its first plant) and return the result.

    ``signing_key`` (32 bytes) signs every MAVLink endpoint; None takes the
    key of ``transport.signing_key_file`` (no signing when that is empty too).
    ``external`` (:class:`~xrae_jsbsim.sim.external.ExternalSettings`): the agents
    are separate processes on UDP agent ports (``announce`` gets one line per port);
    the scenario's controller then only describes them (ids, neighbours, tracked).

    Raises
    ------
    RunError
        The plant is not one the scenario can run on, or trim / design failed.
    """
    name = scenario.plants[0] if plant is None else plant
    if name not in ("linear", "native", "jsbsim"):
        raise RunError(f"unknown plant {name!r}; choose one of linear, native, jsbsim")
    op = operating_point(scenario, name)
    controller = build_controller(scenario, name, op)
    sim_plant = _build_plant(scenario, name, op)
    wall0 = time.perf_counter()
    records, counters, transport = _simulate(
        scenario, sim_plant, controller, op, progress, f"{scenario.label} on {name}",
        signing_key, external, announce)
    wall = time.perf_counter() - wall0
    every = scenario.control_hz // scenario.record_hz if scenario.record_hz else 1
    sl = slice(None, None, every)
    t = records.t_s[sl]
    x = np.transpose(records.states[sl], (1, 0, 2))  # (N, T, 12)
    h_ref, v_ref = _reference_series(scenario, op, t)
    result = RunResult(
        scenario=scenario, plant=name, transport=transport, agent_ids=scenario.agents,
        time_s=t, height_m=x[:, :, st.HEIGHT].copy(),
        airspeed_mps=records.airspeed_mps[sl].T.copy(),
        u_mps=x[:, :, st.U].copy(), w_mps=x[:, :, st.W].copy(), q_rps=x[:, :, st.Q].copy(),
        theta_rad=x[:, :, st.THETA].copy(),
        controls=np.transpose(records.controls[sl], (1, 0, 2)).copy(),
        saturated=_at_limits(np.transpose(records.controls[sl], (1, 0, 2)),
                             controller.limits or aircraft_law_limits()),
        height_ref_m=h_ref, airspeed_ref_mps=v_ref, operating_point=op,
        summary={}, counters=counters, wall_time_s=wall,
    )
    result.summary.update(summarize(result, controller))
    return result


# ------------------------------------------------------------------ metrics
#: A control within this of a limit counts as saturated [rad or throttle fraction].
AT_LIMIT_TOL = 1e-6


def _at_limits(controls: np.ndarray, limits: ControlLimits) -> np.ndarray:
    """Which applied controls (N, T, 4) sit at a limit of the law (same shape, bool).

    Measured on the applied controls against the law's limits, so every plant
    reports saturation the same way.
    """
    lo = np.array([limits.elevator_min_rad, limits.aileron_min_rad, limits.rudder_min_rad,
                   limits.throttle_min])
    hi = np.array([limits.elevator_max_rad, limits.aileron_max_rad, limits.rudder_max_rad,
                   limits.throttle_max])
    return (controls <= lo + AT_LIMIT_TOL) | (controls >= hi - AT_LIMIT_TOL)

def _last_event_s(scenario: Scenario) -> float:
    d = scenario.disturbances
    times = [0.0]
    times += [e.time_s for e in d.impulses]
    times += [g.start_s + g.duration_s for g in d.gusts]
    times += [r.time_s for r in scenario.references]
    times += [c.at_s for c in scenario.comms.cuts]
    times += [c.restore_s for c in scenario.comms.cuts if math.isfinite(c.restore_s)]
    return min(max(times), scenario.duration_s)


def _settling_time(t: np.ndarray, y: np.ndarray, t0: float) -> float:
    after = t >= t0 - 1e-9
    e = np.abs(y[after] - y[-1])
    peak = float(e.max()) if e.size else 0.0
    if peak == 0.0:
        return 0.0
    outside = np.nonzero(e > SETTLING_FRACTION * peak)[0]
    return float(t[after][outside[-1]] - t0) if outside.size else 0.0


def _none_if_nan(x: float) -> float | None:
    return None if not math.isfinite(x) else float(x)


def summarize(result: RunResult, controller: Controller) -> dict[str, Any]:
    """Per-agent and formation metrics of ``result`` (JSON-ready).

    Per agent: final height error [m] (height minus demand at the end),
    2 % settling time of height after the last event [s], overshoot beyond a
    height-step demand [m and %], peak height and airspeed deviation from
    the demand [m, m/s], final airspeed error [m/s], control effort
    (integral of squared elevator [rad^2 s] and throttle [s] deviations from
    trim, and their sum), time with any longitudinal control saturated [s].
    Formation: spectral abscissa before and after the link faults [1/s], the
    measured quadratic cost of the design weights (eqs. (5)/(6)) over the run,
    final height spread [m], whether the formation settled, link counters.
    Lateral: the wings-level loop's timing, gain and sampled-data poles
    (spectral radius, ln|z| control_hz) and the fraction of samples with a
    surface at a limit.
    """
    s = result.scenario
    op = result.operating_point
    t = result.time_s
    dt = 1.0 / (s.record_hz or s.control_hz)
    t_event = _last_event_s(s)
    h, href = result.height_m, result.height_ref_m
    v, vref = result.airspeed_mps, result.airspeed_ref_mps
    d_el = result.controls[:, :, st.ELEVATOR] - op.elevator_rad
    d_thr = result.controls[:, :, st.THROTTLE] - op.throttle
    sat: np.ndarray = np.asarray(result.saturated[:, :, [st.ELEVATOR, st.THROTTLE]].any(axis=2))
    agents: dict[str, Any] = {}
    for k, a in enumerate(result.agent_ids):
        steps = [r for r in s.references if r.agent == a and r.height_step_m is not None]
        overshoot_m = overshoot_pct = None
        if steps:
            r = max(steps, key=lambda r: r.time_s)
            before = op.height_m
            earlier = [q for q in steps if q.time_s < r.time_s]
            if earlier:
                before += max(earlier, key=lambda q: q.time_s).height_step_m or 0.0
            target = op.height_m + (r.height_step_m or 0.0)
            delta = target - before
            if delta != 0.0:
                after = t >= r.time_s
                over = float(np.max(np.sign(delta) * (h[k, after] - target), initial=0.0))
                overshoot_m = max(0.0, over)
                overshoot_pct = 100.0 * overshoot_m / abs(delta)
        effort_el = float(np.sum(d_el[k] ** 2) * dt)
        effort_thr = float(np.sum(d_thr[k] ** 2) * dt)
        agents[str(a)] = {
            "final_height_m": float(h[k, -1]),
            "final_height_deviation_m": float(h[k, -1] - op.height_m),
            "final_height_error_m": float(h[k, -1] - href[k, -1]),
            "settling_time_2pct_s": _settling_time(t, h[k], t_event),
            "overshoot_m": overshoot_m,
            "overshoot_pct": overshoot_pct,
            "peak_height_deviation_m": float(np.max(np.abs(h[k] - href[k]))),
            "peak_airspeed_deviation_mps": float(np.max(np.abs(v[k] - vref[k]))),
            "final_airspeed_error_mps": float(v[k, -1] - vref[k, -1]),
            "control_effort_elevator_rad2s": effort_el,
            "control_effort_throttle_s": effort_thr,
            "control_effort": effort_el + effort_thr,
            "saturation_time_s": float(np.sum(sat[k]) * dt),
        }
    lost = sorted({tuple(sorted(c.link)) for c in s.comms.cuts})
    sa_before = controller.abscissa_fn([])
    sa_after = (controller.abscissa_fn([(int(i), int(j)) for i, j in lost]) if lost
                else sa_before)
    window = t >= t[-1] - SETTLED_WINDOW_S
    rate = np.abs(np.gradient(h[:, window], t[window], axis=1)) if window.sum() > 1 else (
        np.zeros((1, 1)))
    links = _link_totals(result.counters)
    final_dev = h[:, -1] - op.height_m
    formation = {
        "n_agents": len(result.agent_ids),
        "spectral_abscissa": _none_if_nan(sa_before),
        "spectral_abscissa_before_faults": _none_if_nan(sa_before),
        "spectral_abscissa_after_faults": _none_if_nan(sa_after),
        "lost_links": [list(e) for e in lost],
        "stable": bool(sa_before < 0.0 and sa_after < 0.0) if math.isfinite(sa_before) else None,
        "cost": _none_if_nan(_measured_cost(result, controller, dt)),
        "final_height_spread_m": float(final_dev.max() - final_dev.min()),
        "max_abs_final_height_error_m": float(np.max(np.abs(h[:, -1] - href[:, -1]))),
        "max_abs_final_airspeed_error_mps": float(np.max(np.abs(v[:, -1] - vref[:, -1]))),
        "max_final_height_rate_mps": float(rate.max()),
        "settled": bool(rate.max() < SETTLED_RATE_MPS),
        "saturation_time_s": float(np.sum(sat.any(axis=0)) * dt),
        "links": links,
        "controller_faults": result.counters.get("controller_faults", {"total": 0}),
        "external_agents": result.counters.get("external_agents"),
        "sampled_data": _sampled_data(result, controller, [(int(i), int(j)) for i, j in lost]),
    }
    return {
        "scenario": s.name,
        "variant": s.variant,
        "plant": result.plant,
        "transport": result.transport,
        "duration_s": float(s.duration_s),
        "control_hz": s.control_hz,
        "physics_hz": s.physics_hz,
        "trim": op.as_dict(),
        "wall_time_s": result.wall_time_s,
        "sim_to_wall_ratio": float(s.duration_s / result.wall_time_s)
        if result.wall_time_s > 0 else None,
        "agents": agents,
        "formation": formation,
        "lateral": _lateral_summary(result, controller),
    }


def _lateral_summary(result: RunResult, controller: Controller) -> dict[str, Any] | None:
    """The wings-level loop's sampled-data design and how long a surface sat at a limit."""
    if controller.lateral is None:
        return None
    out = controller.lateral.summary()
    sat = result.saturated[:, :, [st.ELEVATOR, st.AILERON, st.RUDDER]]
    out["surface_at_limit_fraction"] = float(np.mean(sat.any(axis=(0, 2))))
    return out


def _sampled_data(result: RunResult, controller: Controller,
                  lost: list[tuple[int, int]]) -> dict[str, Any] | None:
    """Spectral radius and delay margins of the loop flown, on the plant's linearization.

    None for a plug-in controller (its gains are not known here).
    """
    if controller.flown is None and not isinstance(controller.laws[0], AgentLaw):
        return None
    from controllers.margins import SampledLaw
    from controllers.sampled import with_actuators
    from xrae_jsbsim.sim.discrete_design import actuator_time_constants_s
    from xrae_jsbsim.sim.stability import flown_loop_margins

    s = result.scenario
    if result.plant == "linear":
        A, B = A_PAPER, B_PAPER
    else:
        lon = _linearization(result.plant, result.operating_point).longitudinal
        A, B = np.asarray(lon.A, dtype=float), np.asarray(lon.B, dtype=float)
    flown, taus = controller.flown, actuator_time_constants_s(s.aircraft.actuators)
    if flown is None:  # plain LQR: no neighbour term
        own = controller.laws[0].gains.own
        flown = SampledLaw(*with_actuators(A, B, taus), A.shape[0], None, own,
                           np.zeros_like(own), s.graph(), None, taus)
    return flown_loop_margins(flown, result.plant, float(s.physics_hz), float(s.control_hz),
                              A, B, lost, taus)


def _measured_cost(result: RunResult, controller: Controller, dt: float) -> float:
    """sum_i x_i' Q_own x_i + sum_edges (x_i - x_j)' W (x_i - x_j) + sum_i du_i' R du_i, dt."""
    op = result.operating_point
    x = np.stack([result.u_mps - op.u_mps, result.w_mps - op.w_mps, result.q_rps,
                  result.theta_rad - op.theta_rad], axis=-1)  # (N, T, 4)
    du = np.stack([result.controls[:, :, st.ELEVATOR] - op.elevator_rad,
                   result.controls[:, :, st.THROTTLE] - op.throttle], axis=-1)
    J = np.einsum("ntk,kl,ntl->", x, controller.Q_own, x)
    J += np.einsum("ntk,kl,ntl->", du, controller.R, du)
    edges = np.array(result.scenario.edges, dtype=int).reshape(-1, 2) - 1
    if edges.size:
        diff = x[edges[:, 0]] - x[edges[:, 1]]
        J += np.einsum("etk,kl,etl->", diff, controller.W, diff)
    return float(J * dt)


def _link_totals(counters: dict[str, Any]) -> dict[str, Any]:
    links = counters.get("links", {})
    total = {"sent": 0, "delivered": 0, "dropped": 0, "dropped_cut": 0, "dropped_loss": 0}
    faulted: dict[str, Any] = {}
    for name, c in links.items():
        if not name.startswith("agent") or "->agent" not in name:
            continue
        for key in total:
            total[key] += int(c.get(key, 0))
        if c.get("dropped", 0):
            faulted[name] = c
    return {"neighbour": total, "with_drops": faulted}
