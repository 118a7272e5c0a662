"""The scenario's schema: one frozen dataclass per table of a scenario file.

Each field declares its type, default, documentation (unit in brackets, as
in the key's name) and what it accepts (:mod:`.schema`); docs/scenarios.md
lists the same keys with the same defaults (a test holds the two together).
What spans several keys (rates that divide each other, agents that exist,
event times inside the run) is checked in :mod:`.checks`; a scenario is read
and checked by :mod:`.loader`.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from xrae_jsbsim.sim.scenario.claim_spec import ClaimSpec
from xrae_jsbsim.sim.scenario.formation import formation_graph
from xrae_jsbsim.sim.scenario.limits import (
    DESIGN_WEIGHTS,
    DESIGNS,
    DIRECTIONS,
    MAX_ACTUATOR_TIME_CONSTANT_S,
    MAX_AGENTS,
    MAX_CONTROL_HZ,
    MAX_DISTANCE_M,
    MAX_DURATION_S,
    MAX_EVENTS,
    MAX_LINKS,
    MAX_PHYSICS_HZ,
    MAX_REALTIME_FACTOR,
    MAX_SEED,
    MAX_SERVO_RATE_LIMIT_RPS,
    MAX_SPEED_MPS,
    MAX_TRIM_HEIGHT_M,
    TRANSPORT_KINDS,
)
from xrae_jsbsim.sim.scenario.schema import (
    Context,
    described,
    join,
    name_problem,
    required,
    setting,
    type_name,
)
from xrae_jsbsim.turbulence import SEVERITIES
from xrae_jsbsim.vehicle_limits import BANK_LIMIT_RANGE_DEG, FORMATION_SHAPES

if TYPE_CHECKING:
    from controllers import Graph

__all__ = [
    "AircraftSpec",
    "CommsSpec",
    "ControllerSpec",
    "DisturbanceSpec",
    "FormationEvent",
    "FormationSpec",
    "Gust",
    "Impulse",
    "LinkCut",
    "LinkImpairment",
    "Offset",
    "ReferenceStep",
    "Scenario",
    "SensingSpec",
    "SteadyWind",
    "TransportSpec",
    "Turbulence",
    "Variant",
    "default_design",
    "design_defaults",
]


@dataclass(frozen=True)
class AircraftSpec:
    """Aircraft and trim condition."""

    name: str = setting(
        "xrae1", "JSBSim aircraft folder under aircraft/ (the native plant is xrae1)", name=True
    )
    airspeed_mps: float = setting(30.0, "trim true airspeed [m/s]", gt=0.0, le=MAX_SPEED_MPS)
    height_m: float = setting(
        300.0, "trim height above mean sea level [m]", ge=0.0, le=MAX_TRIM_HEIGHT_M
    )
    actuators: str = setting(
        "realistic",
        "realistic (the aircraft file's servo and motor lags; "
        "rate limits on the nonlinear plants) | ideal (commands act at once, "
        "as model (3): the paper's)",
        choices=("ideal", "realistic"),
    )
    servo_time_constant_s: float | None = setting(
        None,
        "realistic actuators: time constant of the elevator, aileron and rudder servos "
        "[s]; omitted = the aircraft file's (1 / xrae1/actuators/surface-lag-rps)",
        gt=0.0,
        le=MAX_ACTUATOR_TIME_CONSTANT_S,
    )
    motor_time_constant_s: float | None = setting(
        None,
        "realistic actuators: time constant of the motor's thrust response to the "
        "throttle [s]; omitted = the aircraft file's (1 / xrae1/actuators/motor-lag-rps)",
        gt=0.0,
        le=MAX_ACTUATOR_TIME_CONSTANT_S,
    )
    servo_rate_limit_rps: float | None = setting(
        None,
        "realistic actuators: rate limit of the servos [rad/s]; omitted = the aircraft "
        "file's (xrae1/actuators/surface-rate-limit-rps, 300 deg/s)",
        gt=0.0,
        le=MAX_SERVO_RATE_LIMIT_RPS,
    )
    planet: str = setting(
        "test_sphere",
        "test_sphere (non-rotating sphere, the native plant's gravity) "
        "| wgs84 (JSBSim's rotating WGS84 Earth; jsbsim plant only)",
        choices=("test_sphere", "wgs84"),
    )
    terrain_height_m: float = setting(
        0.0,
        "flat terrain height above mean sea level [m]; an aircraft that reaches it has crashed",
        ge=-MAX_DISTANCE_M,
        le=MAX_TRIM_HEIGHT_M,
    )


@dataclass(frozen=True)
class Offset:
    """Initial offset of one agent from the trim state."""

    agent: int = required("agent id")
    north_m: float = setting(0.0, "north offset [m]", ge=-MAX_DISTANCE_M, le=MAX_DISTANCE_M)
    east_m: float = setting(0.0, "east offset [m]", ge=-MAX_DISTANCE_M, le=MAX_DISTANCE_M)
    height_m: float = setting(0.0, "height offset [m] (up)", ge=-MAX_DISTANCE_M, le=MAX_DISTANCE_M)
    delta_w_mps: float = setting(
        0.0, "initial body w deviation [m/s]", ge=-MAX_SPEED_MPS, le=MAX_SPEED_MPS
    )


@dataclass(frozen=True)
class FormationSpec:
    """Agents and communication graph."""

    graph: str = setting(
        "paper",
        "graph family: paper, ring:N, path:N, grid:RxC, complete:N, star:N, "
        "rgg:N:RADIUS:SEED; ignored when edges are given",
    )
    agents: int = setting(
        0, "number of agents (ids 1..N); 0 = as many as the graph has", ge=0, le=MAX_AGENTS
    )
    edges: tuple[tuple[int, int], ...] = setting(
        (), "explicit undirected links [[i, j], ...]", max_items=MAX_LINKS
    )
    spacing_m: float = setting(
        30.0,
        "east spacing of agents in the initial line-abreast [m]; with a shape, the "
        "shape's spacing",
        ge=0.0,
        le=MAX_DISTANCE_M,
    )
    offsets: tuple[Offset, ...] = setting((), "per-agent initial offsets", max_items=MAX_EVENTS)
    shape: str = setting(
        "",
        "slots in a moving formation frame: " + " | ".join(FORMATION_SHAPES)
        + '; "" (and no slots) = the paper\'s height formation, every aircraft on its own '
        "line due north",
        choices=("", *FORMATION_SHAPES),
        empty_ok=True,
    )
    slots: tuple[tuple[float, float, float], ...] = setting(
        (),
        "explicit slot offsets [[along, cross, up], ...] [m], one per agent in id order "
        "(forward, right, up of the reference point); in place of a shape",
        max_items=MAX_AGENTS,
        unit="m",
    )
    heading_deg: float = setting(
        0.0, "formation frame: initial course [deg from north, clockwise]", ge=-360.0, le=360.0
    )
    north_m: float = setting(
        0.0, "formation frame: initial reference point, north [m]", ge=-MAX_DISTANCE_M,
        le=MAX_DISTANCE_M,
    )
    east_m: float = setting(
        0.0, "formation frame: initial reference point, east [m]", ge=-MAX_DISTANCE_M,
        le=MAX_DISTANCE_M,
    )
    bank_limit_deg: float = setting(
        20.0, "formation frame: bank of its turns [deg]", ge=BANK_LIMIT_RANGE_DEG[0],
        le=BANK_LIMIT_RANGE_DEG[1],
    )
    roll_rate_dps: float = setting(
        10.0, "formation frame: roll-in and roll-out rate of its turns [deg/s]", gt=0.0,
        le=180.0, unit="deg/s",
    )
    climb_rate_mps: float = setting(
        2.0, "formation frame: rate of its height changes [m/s]", gt=0.0, le=MAX_SPEED_MPS
    )
    acceleration_mps2: float = setting(
        0.5, "formation frame: rate of its airspeed changes [m/s^2]", gt=0.0, le=10.0,
        unit="m/s^2",
    )
    transition_s: float = setting(
        10.0, "formation frame: time a change of shape or spacing takes [s]", gt=0.0,
        le=MAX_DURATION_S,
    )

    @property
    def in_frame(self) -> bool:
        """Whether the formation flies slots in a moving frame (a shape or slots given)."""
        return bool(self.shape or self.slots)


@dataclass(frozen=True)
class ControllerSpec:
    """Control law and its design weights.

    Defaults (docs/scenarios.md, "Defaults"): the discrete design for the
    distributed kinds, with its input weights R = 50 I, rho = 50; the paper's
    Section V weights R = 10 I, rho = 10 with ``design = "paper"``; Q~ the
    paper's for both. ``design``, ``R`` and ``rho`` left out (None) are filled
    in at construction, so a scenario always holds concrete values.
    """

    kind: str = setting(
        "distributed_integral",
        "lqr | distributed | distributed_integral | distributed_3d | "
        "package.module:factory (a plug-in) | a name registered in the "
        "xrae_jsbsim.controllers entry-point group",
    )
    Q_ii: tuple[float, ...] = setting(
        (),
        "diagonal of Q~_ii over (u, w, q, theta); empty = paper weights for the graph's d_max",
        length=4,
        empty_ok=True,
    )
    Q_ij: tuple[float, ...] = setting(
        (), "diagonal of Q~_ij (i != j); empty = paper", length=4, empty_ok=True
    )
    R: tuple[float, ...] = setting(
        None,
        "diagonal of R over (elevator, throttle); omitted = "
        "the design's (paper: [10, 10], discrete: [50, 50])",
        length=2,
    )
    a: float | None = setting(None, "a of M = aI - bA(G); omitted = b d_max (paper: 2)", ge=0.0)
    b: float = setting(1.0, "b of M = aI - bA(G)", ge=0.0)
    gamma: float = setting(1.0, "integral action: weight on each integrator", gt=0.0)
    rho: float = setting(
        None,
        "integral action: input weight R~_I = rho I (replaces R); "
        "omitted = the design's (paper: 10, discrete: 50)",
        gt=0.0,
    )
    tracked_outputs: tuple[str, ...] = setting(
        ("height", "airspeed"), "integrated outputs, subset of height, airspeed"
    )
    design_model: str = setting(
        "paper",
        "paper = model (3); plant = FD linearization of the plant",
        choices=("paper", "plant"),
    )
    neighbour_policy: str = setting(
        "drop", "drop | hold_then_drop (missing neighbour data)", choices=("drop", "hold_then_drop")
    )
    stale_after_s: float = setting(
        0.25, "neighbour sample older than this is stale [s]", ge=0.0, le=MAX_DURATION_S
    )
    hold_s: float = setting(
        0.25, "hold_then_drop: use the last sample up to this age [s]", ge=0.0, le=MAX_DURATION_S
    )
    lateral: bool = setting(True, "wings-level lateral LQR on the nonlinear plants")
    design: str = setting(
        None,
        "paper = Theorem 4.1 in continuous time (the paper's) | discrete = "
        "Theorem 4.1 in discrete time on the agent with its actuators and command "
        "delay (distributed kinds only); omitted = discrete for the distributed "
        "kinds, paper for lqr and plug-ins",
        choices=DESIGNS,
    )
    design_delay_s: float | None = setting(
        None,
        "discrete design: command delay designed for [s]; "
        "omitted = the plant's own plus command_delay_s",
        ge=0.0,
        le=1.0,
    )
    command_delay_s: float = setting(
        0.0,
        "delay between the state a command is computed from and "
        "the plant receiving it (autopilot, servo bus) [s]; flown in "
        "whole physics steps (rounded to the nearest)",
        ge=0.0,
        le=1.0,
    )
    step_timeout_s: float = setting(
        2.0,
        "plug-in controllers: deadline of one step (wall time) [s]; a step that misses "
        "it is a controller fault and the vehicle's failsafe applies",
        gt=0.0,
        le=3600.0,
    )
    design_timeout_s: float = setting(
        30.0,
        "plug-in controllers: deadline of the import, of each factory call and of "
        "closed_loop (wall time) [s]; missed: one line, exit 2",
        gt=0.0,
        le=3600.0,
    )
    params: dict[str, Any] = field(
        default_factory=dict,
        hash=False,
        metadata=described(
            "a plug-in controller's own parameters (any keys; passed to its factory)"
        ),
    )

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
    return "discrete" if kind in ("distributed", "distributed_integral",
                                  "distributed_3d") else "paper"


def design_defaults(design: str) -> tuple[tuple[float, ...], float]:
    """(R diagonal, rho) of ``design`` for a scenario that names no input weights.

    ``paper``: Section V's R = 10 I, rho = 10. ``discrete``: the realistic
    aircraft's R = 50 I, rho = 50 (:data:`controllers.discrete.REALISTIC_R`,
    ``REALISTIC_RHO``), with which the discrete design keeps a delay margin of
    more than one control tick (docs/controllers.md). Q~_ii and Q~_ij default
    to the paper's for both (the realistic weights keep them). The numbers are
    :data:`~.limits.DESIGN_WEIGHTS` (a test holds them to the controllers').

    >>> design_defaults("paper"), design_defaults("discrete")
    (((10.0, 10.0), 10.0), ((50.0, 50.0), 50.0))
    """
    return DESIGN_WEIGHTS["discrete" if design == "discrete" else "paper"]


@dataclass(frozen=True)
class Impulse:
    """A momentum kick on one agent's body w (the paper's impulse disturbance)."""

    agent: int = required("agent id")
    time_s: float = required("time of the kick [s]", ge=0.0, le=MAX_DURATION_S)
    delta_w_mps: float = required(
        "change of body w [m/s] (positive down)", ge=-MAX_SPEED_MPS, le=MAX_SPEED_MPS
    )


@dataclass(frozen=True)
class Gust:
    """A 1-cos discrete gust at one agent: wind = A (1 - cos(2 pi (t - start) / duration)) / 2."""

    agent: int = required("agent id")
    start_s: float = required("gust start [s]", ge=0.0, le=MAX_DURATION_S)
    duration_s: float = required("gust length [s]", gt=0.0, le=MAX_DURATION_S)
    amplitude_ned_mps: tuple[float, ...] = required(
        "peak wind (north, east, down) [m/s]", length=3, ge=-MAX_SPEED_MPS, le=MAX_SPEED_MPS
    )


@dataclass(frozen=True)
class Turbulence:
    """MIL-F-8785C turbulence (one frozen field) or a first-order process per aircraft."""

    model: str = setting(
        "gauss_markov",
        "dryden | von_karman | gauss_markov | jsbsim_milspec | jsbsim_tustin",
        choices=("gauss_markov", "dryden", "von_karman", "jsbsim_milspec", "jsbsim_tustin"),
    )
    severity: str = setting("light", "light | moderate | severe", choices=tuple(SEVERITIES))
    wind_20ft_mps: float = setting(
        0.0, "wind at 20 ft setting the intensity [m/s]; 0 = severity's", ge=0.0, le=MAX_SPEED_MPS
    )
    sigma_mps: float = setting(
        0.0, "gauss_markov: sigma of each component [m/s]; 0 = off", ge=0.0, le=MAX_SPEED_MPS
    )
    length_scale_m: float = setting(
        200.0, "gauss_markov: correlation length L [m]", gt=0.0, le=MAX_DISTANCE_M
    )
    seed: int = setting(0, "random seed", ge=0, le=MAX_SEED)

    @property
    def active(self) -> bool:
        """Whether any turbulence blows."""
        return self.model != "gauss_markov" or self.sigma_mps > 0.0


@dataclass(frozen=True)
class SteadyWind:
    """Mean wind and its shear with height (MIL-F-8785C log profile, a power law, uniform)."""

    speed_20ft_mps: float = setting(
        0.0, "mean wind at 20 ft above the terrain [m/s]", ge=0.0, le=MAX_SPEED_MPS
    )
    from_deg: float = setting(0.0, "blows from [deg from north]", ge=-360.0, le=360.0)
    profile: str = setting("log", "log | power | uniform", choices=("log", "power", "uniform"))
    roughness_m: float = setting(0.0457, "log profile: roughness z0 [m]", gt=0.0, le=10.0)
    power_exponent: float = setting(1.0 / 7.0, "power profile: exponent n", gt=0.0, le=1.0)


@dataclass(frozen=True)
class SensingSpec:
    """What the agents read: the true state, or an onboard estimate from noisy sensors."""

    model: str = setting(
        "ideal", "ideal | realistic (sensors and onboard EKF)", choices=("ideal", "realistic")
    )
    seed: int = setting(0, "random seed of the sensors", ge=0, le=MAX_SEED)


@dataclass(frozen=True)
class DisturbanceSpec:
    """Impulses, gusts and turbulence."""

    impulses: tuple[Impulse, ...] = setting((), "impulses on w", max_items=MAX_EVENTS)
    gusts: tuple[Gust, ...] = setting((), "1-cos gusts", max_items=MAX_EVENTS)
    turbulence: Turbulence = field(default_factory=Turbulence, metadata=described("turbulence"))
    wind: SteadyWind = field(
        default_factory=SteadyWind, metadata=described("steady wind and shear")
    )


@dataclass(frozen=True)
class LinkCut:
    """A neighbour link cut at a time and optionally restored."""

    link: tuple[int, ...] = required("the link [i, j]", length=2)
    at_s: float = required("cut time [s]", ge=0.0, le=MAX_DURATION_S)
    restore_s: float = setting(
        math.inf, "restore time [s]; omitted = never", ge=0.0, allow_inf=True
    )
    direction: str = setting(
        "both", "both | forward (i -> j) | reverse (j -> i)", choices=DIRECTIONS
    )


@dataclass(frozen=True)
class LinkImpairment:
    """Loss, latency and jitter on neighbour links for the whole run."""

    link: tuple[int, ...] = setting(
        (), "the link [i, j]; empty = every neighbour link", length=2, empty_ok=True
    )
    loss_probability: float = setting(0.0, "frame loss probability [0..1]", ge=0.0, le=1.0)
    latency_s: float = setting(0.0, "fixed delay [s]", ge=0.0, le=MAX_DURATION_S)
    jitter_s: float = setting(
        0.0, "extra uniform delay in [0, jitter_s] [s]", ge=0.0, le=MAX_DURATION_S
    )
    direction: str = setting("both", "both | forward | reverse", choices=DIRECTIONS)


@dataclass(frozen=True)
class CommsSpec:
    """Communication faults on the neighbour links."""

    seed: int = setting(0, "seed of the loss and jitter generators", ge=0, le=MAX_SEED)
    cuts: tuple[LinkCut, ...] = setting((), "link cuts", max_items=MAX_EVENTS)
    impairments: tuple[LinkImpairment, ...] = setting((), "link impairments", max_items=MAX_EVENTS)


@dataclass(frozen=True)
class ReferenceStep:
    """From ``time_s`` on, an agent's references are trim + step (absolute from trim)."""

    agent: int = required("agent id")
    time_s: float = required("time of the step [s]", ge=0.0, le=MAX_DURATION_S)
    height_step_m: float | None = setting(
        None,
        "height reference minus trim height [m]; the demand "
        "must lie in the vehicles' DO_CHANGE_ALTITUDE range",
    )
    airspeed_step_mps: float | None = setting(
        None,
        "airspeed reference minus trim airspeed [m/s]; "
        "the demand must lie in the DO_CHANGE_SPEED range",
    )


@dataclass(frozen=True)
class FormationEvent:
    """From ``time_s`` on, the formation frame flies a new heading, airspeed, height, shape or
    spacing (each omitted: unchanged); a formation in a moving frame only."""

    time_s: float = required("time of the command [s]", ge=0.0, le=MAX_DURATION_S)
    heading_deg: float | None = setting(
        None, "turn to this course [deg from north, clockwise] (relative: by this much)",
        ge=-360.0, le=360.0,
    )
    direction: str = setting(
        "shortest", "way of the turn: shortest | left | right",
        choices=("shortest", "left", "right"),
    )
    relative: bool = setting(False, "heading_deg is a change of the course, not a course")
    bank_limit_deg: float | None = setting(
        None, "bank limit from now on [deg]; omitted = unchanged",
        ge=BANK_LIMIT_RANGE_DEG[0], le=BANK_LIMIT_RANGE_DEG[1],
    )
    turn_rate_dps: float | None = setting(
        None, "cap of this turn's rate below the bank limit's [deg/s]; omitted = none",
        gt=0.0, le=90.0, unit="deg/s",
    )
    airspeed_mps: float | None = setting(
        None, "fly at this airspeed [m/s], within the DO_CHANGE_SPEED range"
    )
    height_m: float | None = setting(
        None, "fly at this height [m], within the DO_CHANGE_ALTITUDE range"
    )
    shape: str = setting(
        "", "change to this shape; empty = unchanged", choices=("", *FORMATION_SHAPES),
        empty_ok=True,
    )
    spacing_m: float | None = setting(
        None, "change the shape's spacing [m]", ge=0.0, le=MAX_DISTANCE_M
    )


@dataclass(frozen=True)
class TransportSpec:
    """How the agents talk to the vehicles."""

    kind: str = setting(
        "inprocess",
        "inprocess (MAVLink lockstep) | udp (MAVLink on loopback) | "
        "direct (law called without MAVLink)",
        choices=TRANSPORT_KINDS,
    )
    gcs_port: int = setting(14550, "udp: ground-station port on 127.0.0.1", ge=1, le=65535)
    gcs_port_per_vehicle: bool = setting(
        False,
        "udp: one ground-station port per vehicle, gcs_port + i for vehicle i "
        "(one ground station per vehicle, as with SITL)",
    )
    tlog: bool = setting(
        True,
        "xrae-jsbsim run: write every MAVLink frame of the run to the results folder's "
        "telemetry.tlog (false: none, e.g. for long runs)",
    )
    realtime_factor: float = setting(
        0.0,
        "pace simulated time at this multiple of wall time; 0 = as fast as possible",
        ge=0.0,
        le=MAX_REALTIME_FACTOR,
        unit="x real time",
    )
    signing_key_file: str = setting(
        "",
        "MAVLink 2 signing: file whose first line is the passphrase "
        "(key = SHA-256, as MAVProxy's signing setup); relative to the "
        'scenario file; "" = no signing',
    )


@dataclass(frozen=True)
class Variant:
    """Named overrides ``(key.path, value)`` applied to the base scenario."""

    name: str
    overrides: tuple[tuple[str, Any], ...]


def _variants(data: Any, path: str, ctx: Context) -> tuple[Variant, ...]:
    """``[variants.NAME]`` tables: each a table of overrides ``"key.path" = value``."""
    if not isinstance(data, Mapping):
        raise ctx.fail(path, f"expected a table of variants, got {type_name(data)}")
    out = []
    for name, body in data.items():
        problem = name_problem(str(name))
        if problem is not None:
            raise ctx.fail(join(path, str(name)), f"variant name {problem}")
        if not isinstance(body, Mapping):
            raise ctx.fail(
                join(path, name),
                f'expected a table of overrides like "controller.kind" = "distributed", '
                f"got {type_name(body)}",
            )
        out.append(Variant(str(name), tuple((str(k), copy.deepcopy(v)) for k, v in body.items())))
    return tuple(out)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; see the module docstring and docs/scenarios.md."""

    name: str = required("scenario name (file stem when omitted in a file)", name=True)
    duration_s: float = required("simulated time [s]", gt=0.0, le=MAX_DURATION_S)
    description: str = setting("", "free text")
    physics_hz: int = setting(120, "physics (integration) rate [Hz]", gt=0, le=MAX_PHYSICS_HZ)
    control_hz: int = setting(
        40, "control rate [Hz]; physics_hz % control_hz == 0", gt=0, le=MAX_CONTROL_HZ
    )
    record_hz: int = setting(
        0, "recording rate [Hz]; 0 = control_hz; must divide control_hz", ge=0, le=MAX_CONTROL_HZ
    )
    seed: int = setting(0, "master seed (recorded in the manifest)", ge=0, le=MAX_SEED)
    allow_large_runs: bool = setting(
        False,
        "run past the size limits of docs/scenarios.md "
        "(agent-steps, samples, agents, paced wall time)",
    )
    plants: tuple[str, ...] = setting(("linear",), "plants to run on: linear, native, jsbsim")
    aircraft: AircraftSpec = field(default_factory=AircraftSpec, metadata=described("trim"))
    formation: FormationSpec = field(default_factory=FormationSpec, metadata=described("formation"))
    controller: ControllerSpec = field(
        default_factory=ControllerSpec, metadata=described("controller")
    )
    disturbances: DisturbanceSpec = field(
        default_factory=DisturbanceSpec, metadata=described("disturbances")
    )
    comms: CommsSpec = field(default_factory=CommsSpec, metadata=described("communication faults"))
    sensing: SensingSpec = field(default_factory=SensingSpec, metadata=described("sensing"))
    references: tuple[ReferenceStep, ...] = setting((), "reference steps", max_items=MAX_EVENTS)
    events: tuple[FormationEvent, ...] = setting(
        (), "formation commands (heading, airspeed, height, shape, spacing)",
        max_items=MAX_EVENTS,
    )
    transport: TransportSpec = field(default_factory=TransportSpec, metadata=described("transport"))
    claims: tuple[ClaimSpec, ...] = setting(
        (), "claims judged on each run's summary", max_items=MAX_EVENTS)
    variants: tuple[Variant, ...] = setting((), "named override sets", parse=_variants)
    variant: str = setting(
        "",
        "name of the variant this scenario is (set by expand_variants)",
        name=True,
        empty_ok=True,
    )
    #: The file it was read from (for messages); set by the loader, not by the file.
    source: str = field(default="<dict>", compare=False, metadata={"internal": True})
    #: The table it was validated from (after overrides); set by the loader.
    raw: Mapping[str, Any] = field(
        default_factory=dict, compare=False, repr=False, metadata={"internal": True}
    )
    #: Its variants, each validated once when the file was loaded (see expand_variants).
    expanded: tuple[Scenario, ...] = field(default=(), init=False, compare=False, repr=False)

    @property
    def agents(self) -> tuple[int, ...]:
        """Agent ids 1..N."""
        return tuple(range(1, self.n_agents + 1))

    @property
    def n_agents(self) -> int:
        """Number of agents of the formation."""
        return formation_graph(self.formation).n_agents

    @property
    def edges(self) -> tuple[tuple[int, int], ...]:
        """Undirected links of the communication graph."""
        return formation_graph(self.formation).edges

    @property
    def label(self) -> str:
        """``name`` or ``name/variant``."""
        return f"{self.name}/{self.variant}" if self.variant else self.name

    def graph(self) -> Graph:
        """The :class:`controllers.Graph` of the formation."""
        return formation_graph(self.formation)
