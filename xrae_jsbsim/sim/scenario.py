"""Scenario files: TOML read with :mod:`tomllib` into frozen, validated dataclasses.

A scenario describes one experiment: the trim condition, the formation and
its communication graph, the controller, the disturbances, communication
faults, reference steps, the plants to run it on, the physics and control
rates and the transport. Units are in the key names (``duration_s``,
``delta_w_mps``, ``height_step_m``); docs/scenarios.md lists every key with
its unit and default.

Every problem is reported as one :class:`ScenarioError` whose message reads
``FILE: key.path: what is wrong (did you mean ...)``: unknown keys (with the
closest valid key, by :mod:`difflib`), wrong types, negative durations,
agents missing from the graph, a disconnected graph, ``physics_hz`` not a
multiple of ``control_hz``, an aircraft that cannot be found. Nothing else
escapes :func:`load_scenario` or :func:`scenario_from_dict`.

``--set key.path=value`` overrides (:func:`apply_overrides`) edit the raw
table before validation; the value is parsed as TOML (``3``, ``"text"``,
``[1, 2]``) and falls back to a plain string (``controller.kind=distributed``).
A numeric path element indexes an array of tables
(``disturbances.impulses.0.delta_w_mps=3``).

Variants: a ``[variants.NAME]`` table holds overrides (quoted dotted keys)
that turn the base scenario into a named variant, e.g. the paper's runs
without and with integral action in one file; :func:`expand_variants`
returns one scenario per variant.

Examples
--------
>>> s = scenario_from_dict({"name": "demo", "duration_s": 10.0})
>>> s.formation.graph, s.controller.kind, s.plants
('paper', 'distributed_integral', ('linear',))
>>> s.agents
(1, 2, 3, 4)
>>> try:
...     scenario_from_dict({"name": "demo", "duration_s": 10.0, "duraton_s": 3})
... except ScenarioError as exc:
...     print(exc)
<dict>: duraton_s: unknown key (did you mean 'duration_s'?)
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import re
import tomllib
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from controllers.discrete import REALISTIC_R, REALISTIC_RHO
from controllers.paper import R_PAPER, RHO_INTEGRAL_PAPER
from xrae_jsbsim.plants.registry import PLANT_NAMES
from xrae_jsbsim.sim.overrides import apply_overrides, set_path
from xrae_jsbsim.sim.scenario_checks import (
    CONTROLLER_ENTRY_POINTS,
    CONTROLLER_KINDS,
    MAX_ACTUATOR_TIME_CONSTANT_S,
    MAX_AGENTS,
    MAX_CONTROL_HZ,
    MAX_DEPTH,
    MAX_DISTANCE_M,
    MAX_DURATION_S,
    MAX_EVENTS,
    MAX_FILE_BYTES,
    MAX_LINKS,
    MAX_PHYSICS_HZ,
    MAX_REALTIME_FACTOR,
    MAX_SEED,
    MAX_SERVO_RATE_LIMIT_RPS,
    MAX_SPEED_MPS,
    MAX_TRIM_HEIGHT_M,
    PLUGIN_KIND_PATTERN,
    ScenarioError,
    check_controller_kind,
    check_scenario,
    depth_problem,
    formation_graph,
    name_problem,
    registered_controllers,
    show,
    suggest,
)
from xrae_jsbsim.turbulence import SEVERITIES

if TYPE_CHECKING:
    from controllers import Graph

__all__ = [
    "CONTROLLER_ENTRY_POINTS",
    "CONTROLLER_KINDS",
    "DESIGNS",
    "PLANT_NAMES",
    "PLUGIN_KIND_PATTERN",
    "TRANSPORT_KINDS",
    "AircraftSpec",
    "CommsSpec",
    "ControllerSpec",
    "DisturbanceSpec",
    "FormationSpec",
    "Gust",
    "Impulse",
    "LinkCut",
    "LinkImpairment",
    "Offset",
    "ReferenceStep",
    "Scenario",
    "ScenarioError",
    "SensingSpec",
    "SteadyWind",
    "TransportSpec",
    "Turbulence",
    "Variant",
    "apply_overrides",
    "default_design",
    "design_defaults",
    "expand_variants",
    "load_scenario",
    "registered_controllers",
    "scenario_from_dict",
]

#: Controller kinds: plain single-agent LQR, distributed LQR (Theorem 4.1), with integral action.
#: Values of ``controller.design``: the paper's continuous-time design or the discrete one.
DESIGNS: tuple[str, ...] = ("paper", "discrete")
#: Transports: MAVLink in-process lockstep, MAVLink over UDP, or the law called directly.
TRANSPORT_KINDS: tuple[str, ...] = ("inprocess", "udp", "direct")
_DIRECTIONS: tuple[str, ...] = ("both", "forward", "reverse")


def _meta(
    doc: str,
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    choices: tuple[str, ...] | None = None,
    length: int | None = None,
    empty_ok: bool = False,
    allow_inf: bool = False,
    name: bool = False,
    max_items: int | None = None,
) -> dict[str, Any]:
    return {
        "doc": doc, "ge": ge, "gt": gt, "le": le, "choices": choices,
        "length": length, "empty_ok": empty_ok, "allow_inf": allow_inf,
        "name": name, "max_items": max_items,
    }


def _f(default: Any, doc: str, **kw: Any) -> Any:
    """A field with a default and its validation metadata."""
    if isinstance(default, (list, dict)):
        raise TypeError("use tuples for sequence defaults")
    return field(default=default, metadata=_meta(doc, **kw))


def _req(doc: str, **kw: Any) -> Any:
    """A required field (no default)."""
    return field(metadata=_meta(doc, **kw))


# --------------------------------------------------------------------- sections
@dataclass(frozen=True)
class AircraftSpec:
    """Aircraft and trim condition."""

    name: str = _f("xrae1", "JSBSim aircraft folder under aircraft/ (the native plant is xrae1)",
                   name=True)
    airspeed_mps: float = _f(30.0, "trim true airspeed [m/s]", gt=0.0,
                                le=MAX_SPEED_MPS)
    height_m: float = _f(300.0, "trim height above mean sea level [m]", ge=0.0,
                            le=MAX_TRIM_HEIGHT_M)
    actuators: str = _f("realistic", "realistic (the aircraft file's servo and motor lags; "
                        "rate limits on the nonlinear plants) | ideal (commands act at once, "
                        "as model (3): the paper's)", choices=("ideal", "realistic"))
    servo_time_constant_s: float | None = _f(
        None, "realistic actuators: time constant of the elevator, aileron and rudder servos "
        "[s]; omitted = the aircraft file's (1 / xrae1/actuators/surface-lag-rps)",
        gt=0.0, le=MAX_ACTUATOR_TIME_CONSTANT_S)
    motor_time_constant_s: float | None = _f(
        None, "realistic actuators: time constant of the motor's thrust response to the "
        "throttle [s]; omitted = the aircraft file's (1 / xrae1/actuators/motor-lag-rps)",
        gt=0.0, le=MAX_ACTUATOR_TIME_CONSTANT_S)
    servo_rate_limit_rps: float | None = _f(
        None, "realistic actuators: rate limit of the servos [rad/s]; omitted = the aircraft "
        "file's (xrae1/actuators/surface-rate-limit-rps, 300 deg/s)", gt=0.0,
        le=MAX_SERVO_RATE_LIMIT_RPS)
    planet: str = _f("test_sphere", "test_sphere (non-rotating sphere, the native plant's gravity) "
                     "| wgs84 (JSBSim's rotating WGS84 Earth; jsbsim plant only)",
                     choices=("test_sphere", "wgs84"))
    terrain_height_m: float = _f(0.0, "flat terrain height above mean sea level [m]; an "
                                 "aircraft that reaches it has crashed",
                                 ge=-MAX_DISTANCE_M, le=MAX_TRIM_HEIGHT_M)


@dataclass(frozen=True)
class Offset:
    """Initial offset of one agent from the trim state."""

    agent: int = _req("agent id")
    north_m: float = _f(0.0, "north offset [m]", ge=-MAX_DISTANCE_M, le=MAX_DISTANCE_M)
    east_m: float = _f(0.0, "east offset [m]", ge=-MAX_DISTANCE_M, le=MAX_DISTANCE_M)
    height_m: float = _f(0.0, "height offset [m] (up)", ge=-MAX_DISTANCE_M, le=MAX_DISTANCE_M)
    delta_w_mps: float = _f(0.0, "initial body w deviation [m/s]", ge=-MAX_SPEED_MPS,
                            le=MAX_SPEED_MPS)


@dataclass(frozen=True)
class FormationSpec:
    """Agents and communication graph."""

    graph: str = _f("paper", "graph family: paper, ring:N, path:N, grid:RxC, complete:N, star:N, "
                    "rgg:N:RADIUS:SEED; ignored when edges are given")
    agents: int = _f(0, "number of agents (ids 1..N); 0 = as many as the graph has", ge=0,
                    le=MAX_AGENTS)
    edges: tuple[tuple[int, int], ...] = _f((), "explicit undirected links [[i, j], ...]",
                                              max_items=MAX_LINKS)
    spacing_m: float = _f(30.0, "east spacing of agents in the initial line-abreast [m]", ge=0.0,
                          le=MAX_DISTANCE_M)
    offsets: tuple[Offset, ...] = _f((), "per-agent initial offsets", max_items=MAX_EVENTS)


@dataclass(frozen=True)
class ControllerSpec:
    """Control law and its design weights.

    Defaults (docs/scenarios.md, "Defaults"): the discrete design for the
    distributed kinds, with its input weights R = 50 I, rho = 50; the paper's
    Section V weights R = 10 I, rho = 10 with ``design = "paper"``; Q~ the
    paper's for both. ``design``, ``R`` and ``rho`` left out (None) are filled
    in at construction, so a scenario always holds concrete values.
    """

    kind: str = _f("distributed_integral", "lqr | distributed | distributed_integral | "
                   "package.module:factory (a plug-in) | a name registered in the "
                   "xrae_jsbsim.controllers entry-point group")
    Q_ii: tuple[float, ...] = _f((), "diagonal of Q~_ii over (u, w, q, theta); "
                                 "empty = paper weights for the graph's d_max", length=4,
                                 empty_ok=True)
    Q_ij: tuple[float, ...] = _f((), "diagonal of Q~_ij (i != j); empty = paper", length=4,
                                 empty_ok=True)
    R: tuple[float, ...] = _f(None, "diagonal of R over (elevator, throttle); omitted = "
                              "the design's (paper: [10, 10], discrete: [50, 50])", length=2)
    a: float | None = _f(None, "a of M = aI - bA(G); omitted = b d_max (paper: 2)", ge=0.0)
    b: float = _f(1.0, "b of M = aI - bA(G)", ge=0.0)
    gamma: float = _f(1.0, "integral action: weight on each integrator", gt=0.0)
    rho: float = _f(None, "integral action: input weight R~_I = rho I (replaces R); "
                    "omitted = the design's (paper: 10, discrete: 50)", gt=0.0)
    tracked_outputs: tuple[str, ...] = _f(("height", "airspeed"),
                                          "integrated outputs, subset of height, airspeed")
    design_model: str = _f("paper", "paper = model (3); plant = FD linearization of the plant",
                           choices=("paper", "plant"))
    neighbour_policy: str = _f("drop", "drop | hold_then_drop (missing neighbour data)",
                               choices=("drop", "hold_then_drop"))
    stale_after_s: float = _f(0.25, "neighbour sample older than this is stale [s]", ge=0.0,
                               le=MAX_DURATION_S)
    hold_s: float = _f(0.25, "hold_then_drop: use the last sample up to this age [s]", ge=0.0,
                       le=MAX_DURATION_S)
    lateral: bool = _f(True, "wings-level lateral LQR on the nonlinear plants")
    design: str = _f(None, "paper = Theorem 4.1 in continuous time (the paper's) | discrete = "
                     "Theorem 4.1 in discrete time on the agent with its actuators and command "
                     "delay (distributed kinds only); omitted = discrete for the distributed "
                     "kinds, paper for lqr and plug-ins", choices=DESIGNS)
    design_delay_s: float | None = _f(None, "discrete design: command delay designed for [s]; "
                                      "omitted = the plant's own plus command_delay_s",
                                      ge=0.0, le=1.0)
    command_delay_s: float = _f(0.0, "delay between the state a command is computed from and "
                                "the plant receiving it (autopilot, servo bus) [s]; flown in "
                                "whole physics steps (rounded to the nearest)", ge=0.0, le=1.0)
    params: dict[str, Any] = field(default_factory=dict, hash=False, metadata=_meta(
        "a plug-in controller's own parameters (any keys; passed to its factory)"))

    def __post_init__(self) -> None:
        """Fill ``design``, ``R`` and ``rho`` when omitted (None): see :func:`design_defaults`."""
        design = self.design or default_design(self.kind)
        R, rho = design_defaults(design)
        object.__setattr__(self, "design", design)
        if self.R is None:
            object.__setattr__(self, "R", R)
        if self.rho is None:
            object.__setattr__(self, "rho", rho)


def default_design(kind: str) -> str:
    """``controller.design`` when a scenario names none: the discrete design for the
    distributed kinds, the paper's (continuous-time) one for ``lqr`` and plug-ins.

    ``lqr`` has no neighbour terms, so no discrete Theorem 4.1 design; a
    plug-in designs itself (its ``design`` only picks the summary's input
    weight, :func:`design_defaults`).

    >>> default_design("distributed_integral"), default_design("lqr")
    ('discrete', 'paper')
    """
    return "discrete" if kind in ("distributed", "distributed_integral") else "paper"


def design_defaults(design: str) -> tuple[tuple[float, ...], float]:
    """(R diagonal, rho) of ``design`` for a scenario that names no input weights.

    ``paper``: Section V's R = 10 I, rho = 10. ``discrete``: the realistic
    aircraft's R = 50 I, rho = 50 (:data:`controllers.discrete.REALISTIC_R`,
    ``REALISTIC_RHO``), with which the discrete design keeps a delay margin of
    more than one control tick (docs/controllers.md). Q~_ii and Q~_ij default
    to the paper's for both (the realistic weights keep them).

    >>> design_defaults("paper"), design_defaults("discrete")
    (((10.0, 10.0), 10.0), ((50.0, 50.0), 50.0))
    """
    if design == "discrete":
        return tuple(float(r) for r in REALISTIC_R), float(REALISTIC_RHO)
    return (tuple(float(r) for r in np.diag(R_PAPER)), float(RHO_INTEGRAL_PAPER))


@dataclass(frozen=True)
class Impulse:
    """A momentum kick on one agent's body w (the paper's impulse disturbance)."""

    agent: int = _req("agent id")
    time_s: float = _req("time of the kick [s]", ge=0.0, le=MAX_DURATION_S)
    delta_w_mps: float = _req("change of body w [m/s] (positive down)", ge=-MAX_SPEED_MPS,
                              le=MAX_SPEED_MPS)


@dataclass(frozen=True)
class Gust:
    """A 1-cos discrete gust at one agent: wind = A (1 - cos(2 pi (t - start) / duration)) / 2."""

    agent: int = _req("agent id")
    start_s: float = _req("gust start [s]", ge=0.0, le=MAX_DURATION_S)
    duration_s: float = _req("gust length [s]", gt=0.0, le=MAX_DURATION_S)
    amplitude_ned_mps: tuple[float, ...] = _req("peak wind (north, east, down) [m/s]", length=3,
                                                ge=-MAX_SPEED_MPS, le=MAX_SPEED_MPS)


@dataclass(frozen=True)
class Turbulence:
    """MIL-F-8785C turbulence (one frozen field) or a first-order process per aircraft."""

    model: str = _f("gauss_markov", "dryden | von_karman | gauss_markov | jsbsim_milspec | "
                    "jsbsim_tustin", choices=("gauss_markov", "dryden", "von_karman",
                                              "jsbsim_milspec", "jsbsim_tustin"))
    severity: str = _f("light", "light | moderate | severe", choices=tuple(SEVERITIES))
    wind_20ft_mps: float = _f(0.0, "wind at 20 ft setting the intensity [m/s]; 0 = severity's",
                              ge=0.0, le=MAX_SPEED_MPS)
    sigma_mps: float = _f(0.0, "gauss_markov: sigma of each component [m/s]; 0 = off", ge=0.0,
                          le=MAX_SPEED_MPS)
    length_scale_m: float = _f(200.0, "gauss_markov: correlation length L [m]", gt=0.0,
                               le=MAX_DISTANCE_M)
    seed: int = _f(0, "random seed", ge=0, le=MAX_SEED)

    @property
    def active(self) -> bool:
        """Whether any turbulence blows."""
        return self.model != "gauss_markov" or self.sigma_mps > 0.0


@dataclass(frozen=True)
class SteadyWind:
    """Mean wind and its shear with height (MIL-F-8785C log profile, a power law, uniform)."""

    speed_20ft_mps: float = _f(0.0, "mean wind at 20 ft above the terrain [m/s]", ge=0.0,
                               le=MAX_SPEED_MPS)
    from_deg: float = _f(0.0, "blows from [deg from north]", ge=-360.0, le=360.0)
    profile: str = _f("log", "log | power | uniform", choices=("log", "power", "uniform"))
    roughness_m: float = _f(0.0457, "log profile: roughness z0 [m]", gt=0.0, le=10.0)
    power_exponent: float = _f(1.0 / 7.0, "power profile: exponent n", gt=0.0, le=1.0)


@dataclass(frozen=True)
class SensingSpec:
    """What the agents read: the true state, or an onboard estimate from noisy sensors."""

    model: str = _f("ideal", "ideal | realistic (sensors and onboard EKF)",
                    choices=("ideal", "realistic"))
    seed: int = _f(0, "random seed of the sensors", ge=0, le=MAX_SEED)


@dataclass(frozen=True)
class DisturbanceSpec:
    """Impulses, gusts and turbulence."""

    impulses: tuple[Impulse, ...] = _f((), "impulses on w", max_items=MAX_EVENTS)
    gusts: tuple[Gust, ...] = _f((), "1-cos gusts", max_items=MAX_EVENTS)
    turbulence: Turbulence = field(default_factory=Turbulence, metadata=_meta("turbulence"))
    wind: SteadyWind = field(default_factory=SteadyWind, metadata=_meta("steady wind and shear"))


@dataclass(frozen=True)
class LinkCut:
    """A neighbour link cut at a time and optionally restored."""

    link: tuple[int, ...] = _req("the link [i, j]", length=2)
    at_s: float = _req("cut time [s]", ge=0.0, le=MAX_DURATION_S)
    restore_s: float = _f(math.inf, "restore time [s]; omitted = never", ge=0.0, allow_inf=True)
    direction: str = _f("both", "both | forward (i -> j) | reverse (j -> i)", choices=_DIRECTIONS)


@dataclass(frozen=True)
class LinkImpairment:
    """Loss, latency and jitter on neighbour links for the whole run."""

    link: tuple[int, ...] = _f((), "the link [i, j]; empty = every neighbour link", length=2,
                               empty_ok=True)
    loss_probability: float = _f(0.0, "frame loss probability [0..1]", ge=0.0, le=1.0)
    latency_s: float = _f(0.0, "fixed delay [s]", ge=0.0, le=MAX_DURATION_S)
    jitter_s: float = _f(0.0, "extra uniform delay in [0, jitter_s] [s]", ge=0.0,
                         le=MAX_DURATION_S)
    direction: str = _f("both", "both | forward | reverse", choices=_DIRECTIONS)


@dataclass(frozen=True)
class CommsSpec:
    """Communication faults on the neighbour links."""

    seed: int = _f(0, "seed of the loss and jitter generators", ge=0, le=MAX_SEED)
    cuts: tuple[LinkCut, ...] = _f((), "link cuts", max_items=MAX_EVENTS)
    impairments: tuple[LinkImpairment, ...] = _f((), "link impairments", max_items=MAX_EVENTS)


@dataclass(frozen=True)
class ReferenceStep:
    """From ``time_s`` on, an agent's references are trim + step (absolute from trim)."""

    agent: int = _req("agent id")
    time_s: float = _req("time of the step [s]", ge=0.0, le=MAX_DURATION_S)
    height_step_m: float | None = _f(None, "height reference minus trim height [m]; the demand "
                                     "must lie in the vehicles' DO_CHANGE_ALTITUDE range")
    airspeed_step_mps: float | None = _f(None, "airspeed reference minus trim airspeed [m/s]; "
                                         "the demand must lie in the DO_CHANGE_SPEED range")


@dataclass(frozen=True)
class TransportSpec:
    """How the agents talk to the vehicles."""

    kind: str = _f("inprocess", "inprocess (MAVLink lockstep) | udp (MAVLink on loopback) | "
                   "direct (law called without MAVLink)", choices=TRANSPORT_KINDS)
    gcs_port: int = _f(14550, "udp: ground-station port on 127.0.0.1", ge=1, le=65535)
    realtime_factor: float = _f(0.0, "pace simulated time at this multiple of wall time; "
                                "0 = as fast as possible", ge=0.0,
                                le=MAX_REALTIME_FACTOR)
    signing_key_file: str = _f("", "MAVLink 2 signing: file whose first line is the passphrase "
                               "(key = SHA-256, as MAVProxy's signing setup); relative to the "
                               "scenario file; \"\" = no signing")


@dataclass(frozen=True)
class Variant:
    """Named overrides ``(key.path, value)`` applied to the base scenario."""

    name: str
    overrides: tuple[tuple[str, Any], ...]


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; see the module docstring and docs/scenarios.md."""

    name: str = _req("scenario name (file stem when omitted in a file)", name=True)
    duration_s: float = _req("simulated time [s]", gt=0.0, le=MAX_DURATION_S)
    description: str = _f("", "free text")
    physics_hz: int = _f(120, "physics (integration) rate [Hz]", gt=0, le=MAX_PHYSICS_HZ)
    control_hz: int = _f(40, "control rate [Hz]; physics_hz % control_hz == 0", gt=0,
                         le=MAX_CONTROL_HZ)
    record_hz: int = _f(0, "recording rate [Hz]; 0 = control_hz; must divide control_hz", ge=0,
                        le=MAX_CONTROL_HZ)
    seed: int = _f(0, "master seed (recorded in the manifest)", ge=0, le=MAX_SEED)
    allow_large_runs: bool = _f(False, "run past the size limits of docs/scenarios.md "
                                "(agent-steps, samples, agents, paced wall time)")
    plants: tuple[str, ...] = _f(("linear",), "plants to run on: linear, native, jsbsim")
    aircraft: AircraftSpec = field(default_factory=AircraftSpec, metadata=_meta("trim"))
    formation: FormationSpec = field(default_factory=FormationSpec, metadata=_meta("formation"))
    controller: ControllerSpec = field(default_factory=ControllerSpec, metadata=_meta("controller"))
    disturbances: DisturbanceSpec = field(
        default_factory=DisturbanceSpec, metadata=_meta("disturbances")
    )
    comms: CommsSpec = field(default_factory=CommsSpec, metadata=_meta("communication faults"))
    sensing: SensingSpec = field(default_factory=SensingSpec, metadata=_meta("sensing"))
    references: tuple[ReferenceStep, ...] = _f((), "reference steps", max_items=MAX_EVENTS)
    transport: TransportSpec = field(default_factory=TransportSpec, metadata=_meta("transport"))
    variants: tuple[Variant, ...] = _f((), "named override sets")
    variant: str = _f("", "name of the variant this scenario is (set by expand_variants)",
                      name=True, empty_ok=True)
    source: str = field(default="<dict>", compare=False, metadata=_meta("", ))
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False,
                                   metadata=_meta(""))

    @property
    def agents(self) -> tuple[int, ...]:
        """Agent ids 1..N."""
        return tuple(range(1, self.n_agents + 1))

    @property
    def n_agents(self) -> int:
        return _graph_of(self).n_agents

    @property
    def edges(self) -> tuple[tuple[int, int], ...]:
        """Undirected links of the communication graph."""
        return _graph_of(self).edges

    @property
    def label(self) -> str:
        """``name`` or ``name/variant``."""
        return f"{self.name}/{self.variant}" if self.variant else self.name

    def graph(self) -> Graph:
        """The :class:`controllers.Graph` of the formation."""
        return _graph_of(self)


_INTERNAL = {"source", "raw"}


# ---------------------------------------------------------------- conversion
class _Ctx:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, problem: str) -> ScenarioError:
        return ScenarioError(self.source, path, problem)


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]{1,64}")


def _join(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    if not _BARE_KEY.fullmatch(key):
        key = show(key)  # a key with dots, spaces, control characters: quoted, one line
    return f"{path}.{key}" if path else key


def _type_name(value: Any) -> str:
    return {
        bool: "boolean", int: "integer", float: "number", str: "string",
        list: "array", dict: "table",
    }.get(type(value), type(value).__name__)


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


#: Integers past this are refused before any arithmetic (TOML's own 64-bit range).
_INT_LIMIT = 2**63


def _check_number(value: float, meta: Mapping[str, Any], path: str, ctx: _Ctx) -> None:
    if isinstance(value, int) and not -_INT_LIMIT <= value < _INT_LIMIT:
        raise ctx.fail(path, f"{show(value, 24)} is out of range")
    if isinstance(value, float) and math.isnan(value):
        raise ctx.fail(path, "must be a number, got nan")
    if isinstance(value, float) and math.isinf(value) and not meta.get("allow_inf"):
        raise ctx.fail(path, f"must be finite, got {value}")
    if meta.get("gt") is not None and not value > meta["gt"]:
        raise ctx.fail(path, f"must be greater than {meta['gt']:g}, got {value:g}")
    if meta.get("ge") is not None and not value >= meta["ge"]:
        what = "negative" if meta["ge"] == 0 else f"below {meta['ge']:g}"
        raise ctx.fail(path, f"must not be {what}, got {value:g}")
    if meta.get("le") is not None and not value <= meta["le"]:
        raise ctx.fail(path, f"must be at most {meta['le']:g}, got {value:g}")


def _convert(tp: Any, value: Any, path: str, meta: Mapping[str, Any], ctx: _Ctx) -> Any:
    """``value`` of a scenario file as the field type ``tp``, checked against ``meta``."""
    origin = typing.get_origin(tp)
    if origin in (types.UnionType, typing.Union):
        inner = [a for a in typing.get_args(tp) if a is not type(None)]
        return _convert(inner[0], value, path, meta, ctx)
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, path, ctx)  # type: ignore[arg-type]
    if origin is tuple:
        return _convert_tuple(typing.get_args(tp), value, path, meta, ctx)
    if tp is dict or origin is dict:
        if not isinstance(value, Mapping):
            raise ctx.fail(path, f"expected a table, got {_type_name(value)} {value!r}")
        return copy.deepcopy(dict(value))
    if tp is bool:
        if not isinstance(value, bool):
            raise ctx.fail(path, f"expected true or false, got {_type_name(value)} {show(value)}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ctx.fail(path, f"expected an integer, got {_type_name(value)} {show(value)}")
        _check_number(value, meta, path, ctx)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ctx.fail(path, f"expected a number, got {_type_name(value)} {show(value)}")
        if isinstance(value, int) and not -_INT_LIMIT <= value < _INT_LIMIT:
            raise ctx.fail(path, f"{show(value, 24)} is out of range")
        number = float(value)
        _check_number(number, meta, path, ctx)
        return number
    if tp is str:
        return _convert_str(value, path, meta, ctx)
    raise ctx.fail(path, f"unsupported field type {tp!r}")  # pragma: no cover


def _convert_tuple(args: tuple[Any, ...], value: Any, path: str, meta: Mapping[str, Any],
                   ctx: _Ctx) -> tuple[Any, ...]:
    if not isinstance(value, list):
        raise ctx.fail(path, f"expected an array, got {_type_name(value)} {show(value)}")
    most = meta.get("max_items")
    if most is not None and len(value) > most:
        raise ctx.fail(path, f"{len(value)} entries; at most {most} are supported")
    if args[-1] is Ellipsis:
        items = [
            _convert(args[0], v, _join(path, k), {**meta, "length": None}, ctx)
            for k, v in enumerate(value)
        ]
        length = meta.get("length")
        if length is not None and len(items) != length and (items or not meta.get("empty_ok")):
            raise ctx.fail(path, f"expected {length} values, got {len(items)}")
        return tuple(items)
    if len(value) != len(args):
        raise ctx.fail(path, f"expected {len(args)} values, got {len(value)}")
    return tuple(
        _convert(a, v, _join(path, k), {}, ctx)
        for k, (a, v) in enumerate(zip(args, value, strict=True))
    )


def _convert_str(value: Any, path: str, meta: Mapping[str, Any], ctx: _Ctx) -> str:
    if not isinstance(value, str):
        raise ctx.fail(path, f"expected a string, got {_type_name(value)} {show(value)}")
    if meta.get("name") and (value or not meta.get("empty_ok")):
        problem = name_problem(value)
        if problem is not None:
            raise ctx.fail(path, problem)
    choices = meta.get("choices")
    if choices and value not in choices:
        close = difflib.get_close_matches(value, choices, n=1, cutoff=0.4)
        hint = f"did you mean {close[0]!r}?" if close else "choose one of " + ", ".join(choices)
        raise ctx.fail(path, f"{show(value)} is not one of {', '.join(choices)} ({hint})")
    return value


def _build(cls: type, data: Any, path: str, ctx: _Ctx) -> Any:
    if not isinstance(data, Mapping):
        raise ctx.fail(path, f"expected a table, got {_type_name(data)} {show(data)}")
    fields = [f for f in dataclasses.fields(cls) if f.name not in _INTERNAL]
    names = [f.name for f in fields]
    for key in data:
        if key not in names:
            raise ctx.fail(_join(path, str(key)), f"unknown key ({suggest(str(key), names)})")
    hints = _hints(cls)
    kwargs: dict[str, Any] = {}
    for f in fields:
        sub = _join(path, f.name)
        if f.name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ctx.fail(sub, f"missing required key ({f.metadata.get('doc', '')})")
            continue
        if cls is Scenario and f.name == "variants":
            kwargs[f.name] = _variants(data[f.name], sub, ctx)
            continue
        kwargs[f.name] = _convert(hints[f.name], data[f.name], sub, f.metadata, ctx)
    return cls(**kwargs)


def _variants(data: Any, path: str, ctx: _Ctx) -> tuple[Variant, ...]:
    if not isinstance(data, Mapping):
        raise ctx.fail(path, f"expected a table of variants, got {_type_name(data)}")
    out = []
    for name, body in data.items():
        problem = name_problem(str(name))
        if problem is not None:
            raise ctx.fail(_join(path, str(name)), f"variant name {problem}")
        if not isinstance(body, Mapping):
            raise ctx.fail(
                _join(path, name),
                f"expected a table of overrides like \"controller.kind\" = \"distributed\", "
                f"got {_type_name(body)}",
            )
        out.append(Variant(str(name), tuple((str(k), copy.deepcopy(v)) for k, v in body.items())))
    return tuple(out)


# ------------------------------------------------------------ cross-checks
def _graph_of(s: Scenario) -> Graph:
    return formation_graph(s.formation)


# ------------------------------------------------------------------ public API
def _finalize(data: Mapping[str, Any], ctx: _Ctx) -> Scenario:
    scenario = _build(Scenario, data, "", ctx)
    check_controller_kind(scenario.controller.kind, ctx)
    check_scenario(scenario, ctx)
    check_controller_kind(scenario.controller.kind, ctx)
    return dataclasses.replace(scenario, source=ctx.source, raw=copy.deepcopy(dict(data)))


def scenario_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> Scenario:
    """Validate a raw table (as :func:`tomllib.load` returns it) into a :class:`Scenario`.

    Every variant is validated too.

    Raises
    ------
    ScenarioError
        The first problem found, as ``SOURCE: key.path: what is wrong``.
    """
    ctx = _Ctx(source)
    _check_depth(data, ctx)
    scenario = _finalize(data, ctx)
    for v in scenario.variants:
        try:
            _variant(scenario, v)
        except ScenarioError as exc:
            raise ctx.fail(f"variants.{v.name} -> {exc.key_path}", exc.problem) from None
    return scenario


def _check_depth(data: Any, ctx: _Ctx) -> None:
    deep = depth_problem(data)
    if deep is not None:
        raise ctx.fail(*deep)


def _variant(base: Scenario, v: Variant) -> Scenario:
    data = copy.deepcopy(dict(base.raw))
    data.pop("variants", None)
    for path, value in v.overrides:
        set_path(data, path, value, f"variants.{v.name}")
    data["variant"] = v.name
    return _finalize(data, _Ctx(base.source))


def expand_variants(scenario: Scenario) -> list[Scenario]:
    """One scenario per ``[variants.NAME]`` (in file order), or ``[scenario]`` without variants."""
    if not scenario.variants:
        return [scenario]
    return [_variant(scenario, v) for v in scenario.variants]


def _read_text(path: Path, source: str) -> str:
    """The file's text: UTF-8, at most :data:`MAX_FILE_BYTES`."""
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise ScenarioError(source, "", "no such scenario file") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the path
        raise ScenarioError(source, "", f"cannot read the file ({exc})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(source, "", f"larger than {MAX_FILE_BYTES // 1024} KiB: not a "
                            "scenario file")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(source, "", f"not UTF-8 text (byte {exc.start}: "
                            f"{raw[exc.start:exc.start + 1]!r})") from None


def load_scenario(path: Path, overrides: Sequence[str] = ()) -> Scenario:
    """Read a TOML scenario file, apply ``--set`` overrides and validate.

    ``name`` defaults to the file's stem.

    Raises
    ------
    ScenarioError
        Unreadable file, TOML syntax error, or any validation problem.
    """
    path = Path(path)
    source = str(path)
    text = _read_text(path, source)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, "", f"not valid TOML ({exc})") from None
    except RecursionError:
        raise ScenarioError(source, "", f"not a scenario: arrays or inline tables nested "
                            f"more than {MAX_DEPTH} levels deep") from None
    _check_depth(data, _Ctx(source))
    if "name" not in data and name_problem(path.stem) is not None:
        raise ScenarioError(source, "name", f"the file's stem {show(path.stem)} is not a plain "
                            "name (letters, digits, '.', '_', '-'): set name = \"...\" in the "
                            "file or rename it")
    data.setdefault("name", path.stem)
    data = apply_overrides(data, overrides)
    return scenario_from_dict(data, source)
