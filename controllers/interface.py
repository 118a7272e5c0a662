"""The public per-agent controller interface: what any controller of one aircraft sees and returns.

A formation controller is one object per agent. The testbed builds them
through a *factory* from a :class:`DesignContext` (design time), then calls
:meth:`AgentControl.step` once per control tick with a :class:`Tick`
(run time); the controller returns a :class:`ControlOutput`: the
:class:`ControlCommand` for its aircraft and the vector it shares with its
neighbours. That is the whole contract; the built-in laws
(:class:`controllers.law.AgentLaw`) implement it like any other controller,
and the simulation loop, the MAVLink agent and the external-agent runtime
only ever call this interface.

Run time, at the tick of time ``t_s`` [s] (k / control_hz)::

    tick.t_s          time of the state in tick.own [s]
    tick.own          the agent's own absolute state (OwnMeasurement, SI units)
    tick.neighbours   {neighbour id: NeighbourSample(stamp_s, vector)}: the newest
                      vector received from each neighbour so far, with the time of
                      the state it carries; a neighbour that never got through is
                      absent; age = t_s - stamp_s (a lost link shows as a growing age)
    tick.references   References(height_m, airspeed_mps), absolute demands
    tick.slot         SlotReference: the agent's slot in the formation's moving frame
                      (position, velocity, course, turn rate, feedforward airspeed and
                      bank), or None when the scenario flies heights only (the paper)

The controller returns ``ControlOutput(command, shared)``: absolute controls
[rad, 0..1, rad, rad] and a float vector of ``shared_size`` entries that its
neighbours receive, one control tick later, as their ``tick.neighbours[i]``.
Over MAVLink it travels as float32 (DEBUG_FLOAT_ARRAY, at most
:data:`MAX_SHARED_SIZE` entries).

Faults. The runtime checks every output with :func:`check_output`: a command
or shared vector with a NaN, an infinity or the wrong shape, or a step that
raises, is a *controller fault*: it is counted, no command is sent that tick
and the vehicle's failsafe applies (it keeps the last good command, then holds
trim). A finite command beyond a limit is clipped to the limit and counted as
saturated; no surface ever goes past its limit.

Design time, a factory is any callable ``factory(context) -> AgentControl``
called once per agent; the :class:`DesignContext` holds the agent id, its
neighbour ids, the trim point, the actuator limits, the plant's linear model
at trim (longitudinal, and lateral when the plant has one), the graph, the
control rate and the scenario's ``[controller]`` table (``options``; a
plug-in's own keys are in ``options["params"]``).

Design figures, optionally. The testbed reports a design's figures (the
spectral abscissa, ``stable_design``) only of a loop it knows. A plug-in
controller may supply its formation's linear closed loop with the optional
method ``closed_loop(lost_links) -> ClosedLoop | None`` (:class:`CertifiedControl`):
the testbed asks the first agent's controller once per link state, and a
controller without the method (or returning None) gets null figures with the
reason in the summary. :func:`closed_loop_of` is how the testbed asks.

Batch form, optionally. A controller class may also run the controllers of many
agents at once: a static or class method ``batch_form(controllers) -> BatchControl
| None`` (:class:`BatchControl`) that takes the formation's controllers of that
class and returns one object stepping them all (or None: call them one by one).
The built-in law's batch form is :class:`controllers.batch.BatchLaw`;
:func:`controllers.batch.batch_groups` is how the testbed asks.

This module depends on numpy only; docs/controllers.md is the tutorial.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from controllers.errors import ControllersError, LawError
from controllers.lateral import LoopTiming

if TYPE_CHECKING:
    from controllers.graph import Graph

__all__ = [
    "FLOAT32_MAX",
    "MAX_SHARED_SIZE",
    "AgentControl",
    "BatchControl",
    "CertifiedControl",
    "ClosedLoop",
    "ControlCommand",
    "ControlLimits",
    "ControlOutput",
    "ControllerEscapeError",
    "ControllerFactory",
    "ControllerFaultError",
    "ControllerHungError",
    "ControllerTimeoutError",
    "DesignContext",
    "LinearModel",
    "NeighbourSample",
    "OwnMeasurement",
    "References",
    "SlotReference",
    "Tick",
    "TrimPoint",
    "check_controller",
    "check_output",
    "closed_loop_of",
    "fault_line",
    "fault_text",
    "plain_output",
]

#: Most entries a shared vector may have (DEBUG_FLOAT_ARRAY carries 58 floats).
MAX_SHARED_SIZE: int = 58
#: Largest finite float32 (3.4028235e38): a shared entry beyond it cannot travel.
FLOAT32_MAX: float = float(np.finfo(np.float32).max)


class ControllerFaultError(ControllersError):
    """A controller broke the interface (bad object, NaN command, wrong shape, raised).

    Attributes
    ----------
    kind
        The kind of fault the runtime counts it as (the fault log's kind,
        ``xrae_jsbsim.faults``): ``"controller_fault"`` here, another for the
        subclasses.
    traceback_text
        The controller's own traceback, formatted where it was raised (a
        plug-in's worker thread), or None: the fault log keeps it instead of
        this exception's.
    """

    kind: str = "controller_fault"

    def __init__(self, message: str, traceback_text: str | None = None) -> None:
        super().__init__(message)
        self.traceback_text = traceback_text


class ControllerTimeoutError(ControllerFaultError):
    """A plug-in's step (or factory) did not return within its deadline."""

    kind = "controller_timeout"


class ControllerHungError(ControllerFaultError):
    """A plug-in is still running an earlier call that missed its deadline: not called."""

    kind = "controller_hung"


class ControllerEscapeError(ControllerFaultError):
    """A plug-in raised a BaseException that is not an Exception (SystemExit,
    KeyboardInterrupt, GeneratorExit, a subclass of BaseException): the plug-in's
    fault, never the user's signal."""

    kind = "controller_base_exception"


@dataclass(frozen=True)
class TrimPoint:
    """Absolute trim values the law's deviations are taken from.

    Attributes
    ----------
    u0_mps, w0_mps
        Body velocities [m/s] (paper trim: 29.89, -2.56).
    theta0_rad
        Pitch [rad].
    height0_m
        Height [m] (also the default height reference).
    airspeed0_mps
        Airspeed [m/s] (also the default airspeed reference).
    elevator0_rad, throttle0
        Trim elevator [rad] and throttle [0..1].
    aileron0_rad, rudder0_rad
        Trim aileron and rudder [rad] (0 for a symmetric aircraft).
    """

    u0_mps: float
    w0_mps: float
    theta0_rad: float
    height0_m: float
    airspeed0_mps: float
    elevator0_rad: float
    throttle0: float
    aileron0_rad: float = 0.0
    rudder0_rad: float = 0.0


@dataclass(frozen=True)
class ControlLimits:
    """Actuator limits (absolute). Aileron/rudder defaults of +-0.35 rad are assumptions."""

    elevator_min_rad: float
    elevator_max_rad: float
    throttle_min: float = 0.0
    throttle_max: float = 1.0
    aileron_min_rad: float = -0.35
    aileron_max_rad: float = 0.35
    rudder_min_rad: float = -0.35
    rudder_max_rad: float = 0.35

    def __post_init__(self) -> None:
        for name in ("elevator", "throttle", "aileron", "rudder"):
            unit = "" if name == "throttle" else "_rad"
            low = getattr(self, f"{name}_min{unit}")
            high = getattr(self, f"{name}_max{unit}")
            if not low < high:
                raise LawError(f"{name} limits must satisfy min < max, got {low} .. {high}")


@dataclass(frozen=True)
class OwnMeasurement:
    """The agent's own absolute state at the call.

    Attributes
    ----------
    u_mps, w_mps
        Body velocities [m/s] (w positive down).
    q_rps
        Pitch rate [rad/s].
    theta_rad
        Pitch [rad].
    height_m
        Height [m] (up).
    airspeed_mps
        True airspeed [m/s].
    v_mps, p_rps, r_rps, phi_rad
        Lateral state [m/s, rad/s, rad/s, rad] (v over ground, as u and w).
    v_air_mps
        Air-relative lateral body velocity, V sin(beta) [m/s] (the autopilot's
        sideslip: body v minus the wind's body-y component); None when not
        measured. :attr:`lateral_v_mps` is what a wings-level loop regulates.
    north_m, east_m
        Position over flat ground [m] (north-east-down origin of the run; with
        ``height_m`` the aircraft's position).
    psi_rad
        Heading (3-2-1 yaw) [rad], from north, clockwise positive.
    """

    u_mps: float
    w_mps: float
    q_rps: float
    theta_rad: float
    height_m: float
    airspeed_mps: float
    v_mps: float = 0.0
    p_rps: float = 0.0
    r_rps: float = 0.0
    phi_rad: float = 0.0
    v_air_mps: float | None = None
    north_m: float = 0.0
    east_m: float = 0.0
    psi_rad: float = 0.0

    @property
    def lateral_v_mps(self) -> float:
        """The sideslip velocity a wings-level loop holds at zero [m/s].

        Air-relative (:attr:`v_air_mps`) when measured, so that in a steady
        crosswind the aircraft crabs into the wind instead of fighting it;
        else the body v over ground (the same in still air).
        """
        return self.v_mps if self.v_air_mps is None else self.v_air_mps


@dataclass(frozen=True)
class NeighbourSample:
    """A neighbour's shared vector and the time [s] of the state it carries."""

    stamp_s: float
    vector: np.ndarray


class References(NamedTuple):
    """Absolute demands of one agent: height [m] and true airspeed [m/s]."""

    height_m: float
    airspeed_mps: float


@dataclass(frozen=True, slots=True)
class SlotReference:
    """Where the agent's slot in a moving formation is at the tick, and how it moves.

    The formation's frame moves at the commanded airspeed along its course
    and turns at ``turn_rate_rps``; the slot is fixed in that frame at
    (``along_m`` forward, ``cross_m`` right, ``up_m`` up) from the frame's
    reference point, so in a turn it moves as a point of a rigid body: its
    ground velocity is ``(V - turn_rate * cross) along + turn_rate * along cross``.

    Attributes
    ----------
    north_m, east_m, height_m
        The slot's position now [m] (height up).
    velocity_north_mps, velocity_east_mps
        The slot's ground velocity [m/s].
    course_rad
        The formation frame's course: the along-track axis, from north,
        clockwise positive [rad].
    turn_rate_rps
        The frame's turn rate [rad/s], positive turning right (clockwise seen
        from above).
    airspeed_mps
        The slot's feedforward airspeed [m/s] (the frame's airspeed scaled by
        the slot's turn radius over the frame's in a turn).
    bank_rad
        The slot's feedforward bank [rad]: ``atan(speed * turn_rate / g)``.
    along_m, cross_m, up_m
        The slot's offset in the formation frame [m] (forward, right, up).
    """

    north_m: float
    east_m: float
    height_m: float
    velocity_north_mps: float
    velocity_east_mps: float
    course_rad: float
    turn_rate_rps: float
    airspeed_mps: float
    bank_rad: float
    along_m: float
    cross_m: float
    up_m: float

    def errors_m(self, north_m: float, east_m: float, height_m: float,
                 course_rad: float | None = None) -> tuple[float, float, float]:
        """An aircraft's slot errors (along-track, cross-track, height) [m]: its position
        minus the slot's, along the frame's course (or ``course_rad`` when given), to its
        right, and up.

        >>> s = SlotReference(100.0, 0.0, 50.0, 30.0, 0.0, 0.0, 0.0, 30.0, 0.0, 0.0, 0.0, 0.0)
        >>> s.errors_m(101.0, -2.0, 50.5)
        (1.0, -2.0, 0.5)
        """
        dn, de = north_m - self.north_m, east_m - self.east_m
        course = self.course_rad if course_rad is None else course_rad
        c, s = math.cos(course), math.sin(course)
        return (dn * c + de * s, -dn * s + de * c, height_m - self.height_m)


@dataclass(frozen=True, slots=True)
class Tick:
    """What an agent receives at one control tick (module docstring).

    ``slot`` is the agent's slot in the formation's moving frame
    (:class:`SlotReference`) when the scenario flies a formation in three
    dimensions (``[formation]`` with a shape or offsets), else None (the
    paper's height formation: every aircraft on its own line due north).
    """

    t_s: float
    own: OwnMeasurement
    neighbours: Mapping[int, NeighbourSample]
    references: References
    slot: SlotReference | None = None


@dataclass(frozen=True, slots=True)
class ControlCommand:
    """Absolute controls for the aircraft: elevator [rad], throttle [0..1], aileron, rudder [rad].

    Positive elevator is trailing edge down (nose down).
    """

    elevator_rad: float
    throttle: float
    aileron_rad: float
    rudder_rad: float


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """What :meth:`AgentControl.step` returns.

    Attributes
    ----------
    command
        Controls to apply from this tick on.
    shared
        Vector (shared_size,) for the neighbours (float; float32 over MAVLink).
    detail
        Anything the controller wants the caller to see (the built-in law puts its
        :class:`~controllers.law.Command` with saturation and neighbour use here).
    """

    command: ControlCommand
    shared: np.ndarray
    detail: Any = None


@dataclass(frozen=True)
class LinearModel:
    """Linear model ``x_dot = A x + B u`` of deviations from trim, states and inputs named."""

    A: np.ndarray
    B: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]


@dataclass(frozen=True)
class DesignContext:
    """What a controller factory gets for one agent (module docstring).

    Attributes
    ----------
    agent_id
        This agent's id (also its MAVLink system id), 1..N.
    neighbours
        Ids of the agents it exchanges shared vectors with (graph order).
    graph
        The formation's :class:`~controllers.graph.Graph`.
    trim
        Absolute trim values.
    limits
        Actuator limits the aircraft applies.
    model
        Longitudinal model at trim: states (u, w, q, theta), inputs (elevator, throttle).
    lateral_model
        Lateral model at trim (v, p, r, phi; aileron, rudder), or None (linear plant).
    control_hz
        Control rate [Hz]: ``step`` is called every 1 / control_hz s.
    timing
        The loop the controller runs in (:class:`~controllers.lateral.LoopTiming`:
        control and physics rates, command delay, servo lags), for a design in
        discrete time; None when not known.
    options
        The scenario's ``[controller]`` table (every key, defaults filled in); a
        plug-in's own parameters are the table ``options["params"]``.
    """

    agent_id: int
    neighbours: tuple[int, ...]
    graph: Graph
    trim: TrimPoint
    limits: ControlLimits
    model: LinearModel
    lateral_model: LinearModel | None = None
    control_hz: float = 40.0
    options: Mapping[str, Any] = field(default_factory=dict)
    timing: LoopTiming | None = None

    @property
    def params(self) -> Mapping[str, Any]:
        """The plug-in's own parameters (``[controller.params]``), empty when none."""
        params = self.options.get("params", {})
        return params if isinstance(params, Mapping) else {}


@runtime_checkable
class AgentControl(Protocol):
    """One agent's controller (module docstring).

    Attributes
    ----------
    agent_id
        The agent it flies.
    neighbours
        Ids whose shared vectors it uses (usually ``context.neighbours``).
    shared_size
        Length of the vector it shares (1..MAX_SHARED_SIZE).
    tracked
        References it follows ("height", "airspeed"); the vehicle refuses a
        demand for any other.
    """

    agent_id: int
    neighbours: tuple[int, ...]
    shared_size: int
    tracked: frozenset[str]

    def step(self, tick: Tick) -> ControlOutput:
        """Command and shared vector at this tick."""
        ...


@runtime_checkable
class BatchControl(Protocol):
    """The controllers of many agents stepped at once (module docstring: batch form).

    Arrays at one tick (:class:`controllers.batch.BatchLaw` documents them):
    ``own`` (N, len(controllers.batch.OWN_COLUMNS)), the inbox as one row per directed
    edge (vectors (E, shared_size), stamps (E,) [s], NaN where nothing came yet),
    references (N, 2), the air-relative v (N,) or None. ``step`` returns an object with
    the attributes of :class:`controllers.batch.BatchOutput` (commands (N, 4) in
    :class:`ControlCommand` order, shared (N, shared_size), ran (N,), unsaturated,
    saturated, neighbours).

    Attributes
    ----------
    agent_ids
        The agents it flies (N,), in its order.
    edge_receiver, edge_sender
        Per directed edge (E,): the receiver's position in ``agent_ids``, the sender's id.
    shared_size
        Length of the vectors it shares.
    """

    agent_ids: np.ndarray
    shared_size: int

    @property
    def edge_receiver(self) -> np.ndarray: ...

    @property
    def edge_sender(self) -> np.ndarray: ...

    def step(self, t_s: float, own: np.ndarray, inbox_vectors: np.ndarray,
             inbox_stamps: np.ndarray, references: np.ndarray,
             v_air_mps: np.ndarray | None = None, active: np.ndarray | None = None) -> Any:
        """Commands and shared vectors of every agent at this tick."""
        ...


@dataclass(frozen=True)
class ClosedLoop:
    """A formation's linear closed loop, as a plug-in controller certifies it.

    Attributes
    ----------
    A
        Closed-loop state matrix (n, n) of the whole formation about trim:
        ``x_dot = A x`` when :attr:`dt_s` is None, ``x[k+1] = A x[k]`` otherwise.
    dt_s
        Sample time of a discrete closed loop [s]; None for a continuous one.
    """

    A: np.ndarray
    dt_s: float | None = None

    def __post_init__(self) -> None:
        A = np.asarray(self.A, dtype=float)
        if A.ndim != 2 or A.shape[0] != A.shape[1] or A.size == 0 or not np.isfinite(A).all():
            raise ControllerFaultError(
                f"closed_loop: A must be a finite square matrix, got shape {A.shape}")
        if self.dt_s is not None and not (math.isfinite(self.dt_s) and self.dt_s > 0.0):
            raise ControllerFaultError(f"closed_loop: dt_s must be > 0 s or None, got "
                                       f"{self.dt_s!r}")
        object.__setattr__(self, "A", A)

    @property
    def spectral_abscissa_rps(self) -> float:
        """Largest real part of the poles [1/s]; ``ln(spectral radius) / dt_s`` if discrete.

        >>> ClosedLoop(np.diag([-1.0, -2.0])).spectral_abscissa_rps
        -1.0
        >>> round(ClosedLoop(np.diag([0.5]), dt_s=0.1).spectral_abscissa_rps, 3)  # ln(0.5)/0.1
        -6.931
        """
        poles = np.linalg.eigvals(self.A)
        if self.dt_s is None:
            return float(np.max(poles.real))
        radius = float(np.max(np.abs(poles)))
        return -math.inf if radius == 0.0 else math.log(radius) / self.dt_s


@runtime_checkable
class CertifiedControl(AgentControl, Protocol):
    """A controller that also supplies its formation's linear closed loop (optional)."""

    def closed_loop(self, lost_links: tuple[tuple[int, int], ...]) -> ClosedLoop | None:
        """The formation's closed loop with the links ``lost_links`` cut (lower agent first);
        None when the controller cannot say."""
        ...


def closed_loop_of(controller: object,
                   lost_links: tuple[tuple[int, int], ...]) -> ClosedLoop | None:
    """``controller.closed_loop(lost_links)`` if it has the method, else None.

    Raises
    ------
    ControllerFaultError
        The method raised or returned something other than a ClosedLoop or None.
    """
    method = getattr(controller, "closed_loop", None)
    if method is None or not callable(method):
        return None
    try:
        out = method(tuple((int(a), int(b)) for a, b in lost_links))
    except ControllerFaultError:
        raise
    except Exception as exc:
        raise ControllerFaultError(
            f"closed_loop raised {type(exc).__name__}: {exc}") from None
    if out is not None and not isinstance(out, ClosedLoop):
        raise ControllerFaultError(f"closed_loop returned {type(out).__name__}, not a "
                                   "ClosedLoop or None")
    return out


#: A factory: one controller per agent from its design context.
ControllerFactory = Callable[[DesignContext], AgentControl]


_Fault = ControllerFaultError


def check_controller(obj: object, context: DesignContext, name: str) -> AgentControl:
    """``obj`` if it is a valid controller for ``context``'s agent, else ControllerFaultError.

    ``name`` names the controller in the message (e.g. ``"mypkg.law:factory"``).
    ``agent_id`` must be an integer equal to the context's, ``neighbours`` an
    iterable of the context's neighbour ids, ``tracked`` an iterable of
    ``"height"`` / ``"airspeed"`` (None, an array or a number is refused with
    the attribute named).
    """
    missing = [a for a in ("agent_id", "neighbours", "shared_size", "tracked", "step")
               if not hasattr(obj, a)]
    if missing:
        raise _Fault(f"controller {name!r}: the factory returned {type(obj).__name__}, "
                           f"which lacks {', '.join(missing)} (see controllers.interface."
                           "AgentControl)")
    ctrl: Any = obj
    if not callable(ctrl.step):
        raise _Fault(f"controller {name!r}: step is not callable")
    agent_id = ctrl.agent_id
    if not _is_int(agent_id):
        raise _Fault(f"controller {name!r}: agent_id must be an integer, got "
                     f"{type(agent_id).__name__} {_short(agent_id)}")
    if agent_id != context.agent_id:
        raise _Fault(f"controller {name!r}: built for agent {agent_id}, "
                           f"asked for agent {context.agent_id}")
    size = ctrl.shared_size
    if not _is_int(size) or not 1 <= size <= MAX_SHARED_SIZE:
        raise _Fault(f"controller {name!r}: shared_size must be an integer in "
                           f"1..{MAX_SHARED_SIZE}, got {_short(size)}")
    neighbours = _ids(ctrl.neighbours, f"controller {name!r}: neighbours")
    unknown = set(neighbours) - set(context.neighbours)
    if unknown:
        raise _Fault(f"controller {name!r}: agent {context.agent_id} has no link to "
                           f"{sorted(unknown)} (its neighbours are {list(context.neighbours)})")
    tracked = ctrl.tracked
    if isinstance(tracked, str | bytes) or not isinstance(tracked, Iterable) or not all(
            isinstance(t, str) for t in tracked):
        raise _Fault(f"controller {name!r}: tracked must be a set of 'height' and "
                     f"'airspeed', got {type(tracked).__name__} {_short(tracked)}")
    bad = set(tracked) - {"height", "airspeed"}
    if bad:
        raise _Fault(f"controller {name!r}: tracked may hold 'height' and 'airspeed' "
                           f"only, got {sorted(bad)}")
    return ctrl


def _is_int(value: object) -> bool:
    """An integer, not a bool (numpy integers included)."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def _short(value: object) -> str:
    """``repr(value)`` cut to 60 characters, on one line."""
    try:
        text = repr(value)
    except Exception:
        text = f"<{type(value).__name__}>"
    return " ".join(text.split())[:60]


def _ids(value: object, what: str) -> tuple[int, ...]:
    """``value`` as a tuple of agent ids, or ControllerFaultError naming ``what``."""
    if isinstance(value, str | bytes | np.ndarray) or not isinstance(value, Iterable):
        raise _Fault(f"{what} must be a tuple of agent ids, got {type(value).__name__} "
                     f"{_short(value)}")
    ids = tuple(value)
    if not all(_is_int(i) for i in ids):
        raise _Fault(f"{what} must be a tuple of agent ids (integers), got {_short(ids)}")
    return tuple(int(i) for i in ids)


_COMMAND_FIELDS = tuple(f.name for f in fields(ControlCommand))


def _floats(cmd: ControlCommand) -> tuple[float, float, float, float]:
    """The command's four fields as plain floats, each converted once, all finite."""
    values: list[Any] = [cmd.elevator_rad, cmd.throttle, cmd.aileron_rad, cmd.rudder_rad]
    try:
        out = (float(values[0]), float(values[1]), float(values[2]), float(values[3]))
        finite = all(map(math.isfinite, out))
    except (TypeError, ValueError, OverflowError):
        out, finite = (0.0, 0.0, 0.0, 0.0), False
    if not finite:
        named = {f: (_short(v) if not isinstance(v, float) else v)
                 for f, v in zip(_COMMAND_FIELDS, values, strict=True)}
        raise _Fault(f"non-finite command {named}")
    return out


def plain_output(output: object, shared_size: int) -> ControlOutput:
    """``output`` rebuilt of plain values: a command of Python floats, a float64 copy of
    the shared vector (read-only), the same detail; nothing of it can change afterwards.

    Raises
    ------
    ControllerFaultError
        Not a ControlOutput, a non-finite command, or a shared vector of the wrong
        shape, with a non-finite entry or one beyond float32's range
        (:data:`FLOAT32_MAX`: it travels as float32). The message says which.
    """
    if not isinstance(output, ControlOutput) or not isinstance(output.command, ControlCommand):
        raise _Fault(f"step returned {type(output).__name__}, not a ControlOutput("
                           "command=ControlCommand(...), shared=...)")
    command = ControlCommand(*_floats(output.command))
    try:
        shared = np.array(output.shared, dtype=float)  # a copy: neighbours keep it
    except (TypeError, ValueError, OverflowError):
        raise _Fault(f"shared vector is not numeric: {_short(output.shared)}") from None
    if shared.shape != (shared_size,):
        raise _Fault(f"shared vector has shape {shared.shape}, expected ({shared_size},)")
    if shared.size and not np.abs(shared).max() <= FLOAT32_MAX:  # NaN compares False too
        if not np.isfinite(shared).all():
            raise _Fault("shared vector has a non-finite entry")
        worst = float(shared[np.argmax(np.abs(shared))])
        raise _Fault(f"shared vector entry {worst:.6g} is beyond float32's range "
                     f"(+-{FLOAT32_MAX:.8g}): it travels as float32")
    shared.flags.writeable = False
    return ControlOutput(command, shared, output.detail)


def check_output(
    output: object, shared_size: int, limits: ControlLimits
) -> tuple[ControlCommand, np.ndarray, bool]:
    """Validate one step's output: (command clipped to ``limits``, shared vector, clipped?).

    The command returned is always a new one of plain floats and the vector a
    read-only copy (:func:`plain_output`): what the caller applies and sends
    is what was checked.

    Raises
    ------
    ControllerFaultError
        :func:`plain_output`'s refusals. The message says which.
    """
    plain = plain_output(output, shared_size)
    cmd = plain.command
    lim = limits
    e = min(max(cmd.elevator_rad, lim.elevator_min_rad), lim.elevator_max_rad)
    t = min(max(cmd.throttle, lim.throttle_min), lim.throttle_max)
    a = min(max(cmd.aileron_rad, lim.aileron_min_rad), lim.aileron_max_rad)
    r = min(max(cmd.rudder_rad, lim.rudder_min_rad), lim.rudder_max_rad)
    clipped = (e, t, a, r) != (cmd.elevator_rad, cmd.throttle, cmd.aileron_rad, cmd.rudder_rad)
    return (ControlCommand(e, t, a, r) if clipped else cmd), plain.shared, clipped


def fault_text(exc: BaseException) -> str:
    """What a controller fault was, in a few words on one line (no agent, no time, no
    traceback)."""
    if isinstance(exc, ControllerFaultError):
        return _one_line(exc)
    return f"step raised {type(exc).__name__}: {_one_line(exc)}"


def _one_line(exc: BaseException) -> str:
    """``str(exc)`` on one line, at most 300 characters (an exception whose ``__str__``
    fails is named by its type)."""
    try:
        text = str(exc)
    except Exception:
        text = f"<{type(exc).__name__} whose str() raised>"
    return " ".join(text.split())[:300]


def fault_line(agent_id: int, t_s: float, exc: Exception) -> str:
    """One line naming a controller fault of agent ``agent_id`` at ``t_s`` [s] (no traceback)."""
    return f"agent {agent_id} at t = {t_s:.3f} s: {fault_text(exc)}"
