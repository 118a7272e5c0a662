"""What one scenario may ask for, and the checks that span several of its keys.

:mod:`xrae_jsbsim.sim.scenario` checks each key on its own (type, sign,
range) beside its field; this module holds the limits those ranges use and
one validator per scenario section for what needs more than one key: rates
that divide each other, agents and links that exist, event times inside the
run, reference steps inside what the vehicles accept in flight, the MAVLink
system-id space, and the work of the run estimated before it starts.

Two kinds of limit (docs/scenarios.md lists them all):

- hard limits (``MAX_*``): past them a run cannot be meant (a 4e7 Hz physics
  rate, a name that is a path, a table nested 3000 deep, 256 vehicles on an
  8-bit system id); always refused;
- size limits (``LARGE_*``): the estimated work of the run (agent-steps,
  recorded samples, formation size, paced wall time); refused unless the
  scenario says ``allow_large_runs = true`` (``xrae-jsbsim run
  --allow-large-runs``), because a typo there means hours of computing and
  gigabytes of memory before anything is written.

Every validator raises the scenario's one error type through ``ctx.fail``:
``FILE: key.path: what is wrong (what to do)``.
"""

from __future__ import annotations

import difflib
import functools
import math
import re
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol

from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.mavlink.protocol import GCS_SYSID
from xrae_jsbsim.mavlink.vehicle import AIRSPEED_RANGE_MPS, HEIGHT_RANGE_M
from xrae_jsbsim.plants.registry import PLANT_NAMES

if TYPE_CHECKING:
    from controllers import Graph
    from xrae_jsbsim.sim.scenario import FormationSpec, Scenario

__all__ = [
    "CONTROLLER_ENTRY_POINTS",
    "CONTROLLER_KINDS",
    "LARGE_AGENTS",
    "LARGE_AGENT_SAMPLES",
    "LARGE_AGENT_STEPS",
    "LARGE_DESIGN_AGENTS",
    "LARGE_PACED_WALL_S",
    "MAX_ACTUATOR_TIME_CONSTANT_S",
    "MAX_AGENTS",
    "MAX_CONTROL_HZ",
    "MAX_DEPTH",
    "MAX_DISTANCE_M",
    "MAX_DURATION_S",
    "MAX_EVENTS",
    "MAX_FILE_BYTES",
    "MAX_LINKS",
    "MAX_MAVLINK_AGENTS",
    "MAX_NAME_CHARS",
    "MAX_PHYSICS_HZ",
    "MAX_REALTIME_FACTOR",
    "MAX_SEED",
    "MAX_SERVO_RATE_LIMIT_RPS",
    "MAX_SPEED_MPS",
    "MAX_TRIM_HEIGHT_M",
    "MIN_REALTIME_FACTOR",
    "PLUGIN_KIND_PATTERN",
    "ScenarioError",
    "check_controller_kind",
    "check_scenario",
    "depth_problem",
    "design_size_problem",
    "formation_graph",
    "graph_size",
    "name_problem",
    "registered_controllers",
    "show",
    "suggest",
]

# ----------------------------------------------------------------- hard limits
#: Longest simulated run [s] (11.6 days).
MAX_DURATION_S = 1.0e6
#: Fastest physics (integration) rate [Hz].
MAX_PHYSICS_HZ = 10_000
#: Fastest control (and recording) rate [Hz].
MAX_CONTROL_HZ = 1_000
#: Pacing factors: 0 (as fast as possible) or within [MIN, MAX] x real time.
MIN_REALTIME_FACTOR = 0.01
MAX_REALTIME_FACTOR = 1_000.0
#: Largest formation a scenario may describe (agents) and its largest number of links.
MAX_AGENTS = 10_000
MAX_LINKS = 100_000
#: Most entries of one event list (impulses, gusts, offsets, references, cuts, impairments).
MAX_EVENTS = 10_000
#: Largest impulse, gust amplitude, turbulence sigma or trim airspeed [m/s].
MAX_SPEED_MPS = 100.0
#: Largest initial offset or turbulence length scale [m].
MAX_DISTANCE_M = 100_000.0
#: Highest trim height (top of the atmosphere model's stratosphere layer) [m].
MAX_TRIM_HEIGHT_M = 20_000.0
#: Largest servo or motor time constant a scenario may give [s] (a servo 30x the file's).
MAX_ACTUATOR_TIME_CONSTANT_S = 1.0
#: Largest servo rate limit a scenario may give [rad/s] (1e6: in effect none).
MAX_SERVO_RATE_LIMIT_RPS = 1.0e6
#: Deepest nesting of tables and arrays in a scenario file or ``--set`` value.
MAX_DEPTH = 16
#: Largest scenario file [bytes].
MAX_FILE_BYTES = 1 << 20
#: Names (scenario, variant, aircraft) become folder and file names: these characters only.
MAX_NAME_CHARS = 64
_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
#: Vehicles a MAVLink transport can address: system ids are 8-bit and 255 is the ground station.
MAX_MAVLINK_AGENTS = GCS_SYSID - 1
#: Largest seed (numpy's generators take non-negative 64-bit seeds).
MAX_SEED = 2**63 - 1

# ------------------------------------------- size limits (allow_large_runs lifts them)
#: Physics steps x agents of one run (about 10-20 min at the 26-52 us per agent-step
#: measured on the direct and MAVLink paths).
LARGE_AGENT_STEPS = 20_000_000
#: Control ticks x agents of one run: what the recorder keeps in memory (about 1 kB each).
LARGE_AGENT_SAMPLES = 2_000_000
#: Agents of one formation (the design's eigen-decomposition grows as N^3).
LARGE_AGENTS = 1_000
#: Wall time of a paced run, duration_s / transport.realtime_factor [s].
LARGE_PACED_WALL_S = 86_400.0
#: Agents of ``xrae-jsbsim design`` (its certificate solves the 4N-state centralized LQR).
LARGE_DESIGN_AGENTS = 200


class ScenarioError(XraeError):
    """A scenario file or override is wrong: ``FILE: key.path: what is wrong``."""

    def __init__(self, source: str, key_path: str, problem: str) -> None:
        self.source = source
        self.key_path = key_path
        self.problem = problem
        where = f"{source}: {key_path}: " if key_path else f"{source}: "
        super().__init__(_one_line(where + problem))


def _one_line(text: str) -> str:
    """``text`` with control characters escaped: a message is always one printable line."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class _Ctx(Protocol):
    def fail(self, path: str, problem: str) -> XraeError: ...


def show(value: Any, limit: int = 40) -> str:
    """``repr(value)``, cut to ``limit`` characters (one line, whatever the input)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def suggest(key: str, valid: Sequence[str]) -> str:
    """``did you mean 'x'?`` for the closest valid key, or the list of valid keys."""
    close = difflib.get_close_matches(key, valid, n=1, cutoff=0.5)
    if close:
        return f"did you mean {close[0]!r}?"
    return "valid keys: " + ", ".join(valid)


def name_problem(value: str) -> str | None:
    """Why ``value`` cannot name a folder or file of results (``None`` when it can).

    >>> name_problem("paper_fig7.v2") is None, name_problem("../elsewhere")
    (True, "'../elsewhere' is not a plain name: use letters, digits, '.', '_', '-', ...")
    """
    if not value:
        return "must not be empty (it names the results folder)"
    if len(value) > MAX_NAME_CHARS:
        return f"{show(value)} is longer than {MAX_NAME_CHARS} characters"
    if not _NAME_RE.fullmatch(value):
        return (f"{show(value)} is not a plain name: use letters, digits, '.', '_', '-', "
                "starting with a letter or digit (it names a folder, never a path)")
    return None


def depth_problem(data: Any) -> tuple[str, str] | None:
    """(key path, problem) of the first value nested deeper than :data:`MAX_DEPTH`, or None.

    Iterative, so a table nested 3000 deep is reported, not a RecursionError.
    """
    stack: list[tuple[Any, str, int]] = [(data, "", 0)]
    while stack:
        node, path, depth = stack.pop()
        if depth > MAX_DEPTH:
            return path, (f"nested {depth} levels deep; a scenario needs at most "
                          f"{MAX_DEPTH} (tables and arrays inside each other)")
        if isinstance(node, dict):
            stack.extend((v, f"{path}.{k}" if path else str(k), depth + 1)
                         for k, v in node.items())
        elif isinstance(node, list):
            stack.extend((v, f"{path}[{i}]", depth + 1) for i, v in enumerate(node))
    return None


# ------------------------------------------------------------------ formation
def graph_size(spec: str) -> tuple[int, int] | None:
    """(agents, links) a graph spec asks for, without building it; None when not a known form.

    ``rgg:N:RADIUS:SEED`` gives the expected number of links.

    >>> graph_size("complete:5000"), graph_size("grid:10x10"), graph_size("paper")
    ((5000, 12497500), (100, 180), (4, 4))
    """
    kind, *args = spec.strip().lower().split(":")  # as controllers.parse_graph_spec reads it
    if kind == "paper" and not args:
        return 4, 4
    families = {"ring": lambda n: n, "path": lambda n: n - 1, "star": lambda n: n - 1,
                "complete": lambda n: n * (n - 1) // 2}
    if kind in families and len(args) == 1 and (n := _count(args[0])) is not None:
        return n, max(0, families[kind](n))
    if kind == "grid" and len(args) == 1 and len(rc := args[0].split("x")) == 2:
        r, c = _count(rc[0]), _count(rc[1])
        if r is not None and c is not None:
            return r * c, r * max(0, c - 1) + c * max(0, r - 1)
    if kind == "rgg" and len(args) == 3 and (n := _count(args[0])) is not None:
        try:
            area = min(1.0, math.pi * float(args[1]) ** 2)
        except (ValueError, OverflowError):
            return None
        return n, int(n * (n - 1) / 2 * area) if math.isfinite(area) else 0
    return None


def _count(text: str) -> int | None:
    """A count as ``int()`` reads it (``+5``, ``5_000``); None when it is not one.

    Absurdly long ones stay absurd without building a 4300-digit int.
    """
    text = text.strip()
    if len(text) > 30:
        return 10**18 if text.lstrip("+-").replace("_", "").isdigit() else None
    try:
        return max(0, int(text))
    except ValueError:
        return None


def _size_problem(agents: int, links: int) -> str | None:
    if agents > MAX_AGENTS:
        return f"{agents} agents; at most {MAX_AGENTS} are supported"
    if links > MAX_LINKS:
        return f"{links} links; at most {MAX_LINKS} are supported"
    return None


def design_size_problem(spec: str, allow_large: bool) -> str | None:
    """Why ``xrae-jsbsim design --graph spec`` is refused before it starts (None when it runs)."""
    size = graph_size(spec)
    if size is None:
        return None
    problem = _size_problem(*size)
    if problem is None and size[0] > LARGE_DESIGN_AGENTS and not allow_large:
        problem = (f"{size[0]} agents: the design's certificate solves a {4 * size[0]}-state "
                   f"centralized LQR (cost grows as N^3; 100 agents take about 10 s); more "
                   f"than {LARGE_DESIGN_AGENTS} agents needs --allow-large-runs")
    return None if problem is None else f"--graph {spec!r} has {problem}"


@functools.lru_cache(maxsize=64)
def formation_graph(f: FormationSpec) -> Graph:
    """The :class:`controllers.Graph` of a formation (size checked before it is built).

    Raises
    ------
    controllers.GraphError
        A malformed graph, or one past :data:`MAX_AGENTS` / :data:`MAX_LINKS`.
    """
    from controllers import Graph, GraphSpecError, parse_graph_spec

    if f.edges:
        n = f.agents or max(max(e) for e in f.edges)
        return Graph(range(1, n + 1), f.edges, name="custom")
    size = graph_size(f.graph)
    problem = None if size is None else _size_problem(*size)
    if problem is not None:
        raise GraphSpecError(f"{f.graph!r} has {problem}")
    return parse_graph_spec(f.graph)


# ------------------------------------------------------- one validator per section
def _check_rates(s: Scenario, ctx: _Ctx) -> None:
    if s.physics_hz % s.control_hz:
        raise ctx.fail(
            "physics_hz",
            f"{s.physics_hz} Hz is not a multiple of control_hz = {s.control_hz} Hz "
            f"(did you mean {s.control_hz * max(1, round(s.physics_hz / s.control_hz))}?)",
        )
    if s.record_hz and s.control_hz % s.record_hz:
        raise ctx.fail("record_hz", f"{s.record_hz} Hz does not divide control_hz = "
                       f"{s.control_hz} Hz")


def _check_plants(s: Scenario, ctx: _Ctx) -> None:
    if not s.plants:
        raise ctx.fail("plants", "list at least one plant: " + ", ".join(PLANT_NAMES))
    for k, p in enumerate(s.plants):
        if p not in PLANT_NAMES:
            raise ctx.fail(f"plants[{k}]", f"unknown plant {show(p)} ({suggest(p, PLANT_NAMES)})")
        if p in s.plants[:k]:
            raise ctx.fail(f"plants[{k}]", f"{p!r} is listed twice")


def _aircraft_exists(name: str) -> bool:
    from xrae_jsbsim.aircraft_data import aircraft_root

    try:
        root = aircraft_root()
    except XraeError:
        return False
    return (root / name / f"{name}.xml").is_file()


def _check_aircraft(s: Scenario, ctx: _Ctx) -> None:
    name = s.aircraft.name
    if not _aircraft_exists(name):
        raise ctx.fail("aircraft.name", f"no JSBSim aircraft {name!r} "
                       f"(aircraft/{name}/{name}.xml not found; did you mean 'xrae1'?)")
    if name != "xrae1" and ("native" in s.plants or "linear" in s.plants):
        raise ctx.fail("aircraft.name", "the native and linear plants model only 'xrae1' "
                       "(did you mean 'xrae1'?)")
    for key in ("servo_time_constant_s", "motor_time_constant_s", "servo_rate_limit_rps"):
        if getattr(s.aircraft, key) is not None and s.aircraft.actuators != "realistic":
            raise ctx.fail(f"aircraft.{key}", "applies to realistic actuators only "
                           "(set aircraft.actuators = \"realistic\", or remove the key)")


def _check_edges(s: Scenario, ctx: _Ctx) -> None:
    f = s.formation
    top = f.agents or MAX_AGENTS
    for k, e in enumerate(f.edges):
        if e[0] == e[1]:
            raise ctx.fail(f"formation.edges[{k}]", f"self-loop on agent {e[0]}")
        if min(e) < 1:
            raise ctx.fail(f"formation.edges[{k}]", f"agent ids start at 1, got {list(e)}")
        if max(e) > top:
            where = f"agents = {f.agents}" if f.agents else f"at most {MAX_AGENTS} agents"
            raise ctx.fail(f"formation.edges[{k}]",
                           f"agent {max(e)} is not in the formation ({where})")


def _check_formation(s: Scenario, ctx: _Ctx) -> Graph:
    from controllers import ControllersError

    f = s.formation
    _check_edges(s, ctx)
    try:
        graph = formation_graph(f)
    except ControllersError as exc:
        raise ctx.fail("formation.edges" if f.edges else "formation.graph", str(exc)) from None
    if f.agents and not f.edges and f.agents != graph.n_agents:
        raise ctx.fail("formation.agents", f"{f.agents} agents but graph {f.graph!r} has "
                       f"{graph.n_agents} (did you mean {graph.n_agents}?)")
    if graph.n_agents > 1:
        linked = {a for e in graph.edges for a in e}
        missing = [a for a in graph.agents if a not in linked]
        if missing:
            raise ctx.fail("formation.edges", f"agents {missing[:8]} are missing from the "
                           "graph (no link names them)")
        if not graph.is_connected:
            raise ctx.fail("formation.edges", "the communication graph is disconnected: "
                           "link its components")
    for k, off in enumerate(f.offsets):
        _agent_ok(graph, ctx, f"formation.offsets[{k}].agent", off.agent)
    return graph


def _agent_ok(graph: Graph, ctx: _Ctx, path: str, agent: int) -> None:
    if not 1 <= agent <= graph.n_agents:
        raise ctx.fail(path, f"agent {agent} is not in the formation (agents 1..{graph.n_agents})")


def _time_ok(s: Scenario, ctx: _Ctx, path: str, t: float) -> None:
    if t > s.duration_s:
        raise ctx.fail(path, f"{t:g} s is after the end of the run (duration_s = "
                       f"{s.duration_s:g})")


def _check_transport(s: Scenario, graph: Graph, ctx: _Ctx) -> None:
    t = s.transport
    if t.kind != "direct" and graph.n_agents > MAX_MAVLINK_AGENTS:
        raise ctx.fail("transport.kind", f"{graph.n_agents} agents on the {t.kind!r} MAVLink "
                       f"transport: system ids are 8-bit, so at most {MAX_MAVLINK_AGENTS} "
                       "vehicles (255 is the ground station); set transport.kind = "
                       "\"direct\" for larger formations")
    if 0.0 < t.realtime_factor < MIN_REALTIME_FACTOR:
        raise ctx.fail("transport.realtime_factor",
                       f"{t.realtime_factor:g} x real time is below {MIN_REALTIME_FACTOR:g}; "
                       "use 0 (as fast as possible) or a factor in "
                       f"{MIN_REALTIME_FACTOR:g}..{MAX_REALTIME_FACTOR:g}")


def _check_disturbances(s: Scenario, graph: Graph, ctx: _Ctx) -> None:
    for k, imp in enumerate(s.disturbances.impulses):
        _agent_ok(graph, ctx, f"disturbances.impulses[{k}].agent", imp.agent)
        _time_ok(s, ctx, f"disturbances.impulses[{k}].time_s", imp.time_s)
    for k, g in enumerate(s.disturbances.gusts):
        _agent_ok(graph, ctx, f"disturbances.gusts[{k}].agent", g.agent)
        _time_ok(s, ctx, f"disturbances.gusts[{k}].start_s", g.start_s)
    model = s.disturbances.turbulence.model
    others = [p for p in s.plants if p != "jsbsim"]
    if model.startswith("jsbsim_") and others:
        raise ctx.fail("disturbances.turbulence.model",
                       f"{model!r} is JSBSim's own turbulence: only the jsbsim plant flies it, "
                       f"not {', '.join(others)} (use dryden or von_karman, or plants = "
                       "[\"jsbsim\"])")


def _in_range(ctx: _Ctx, path: str, step: float, trim: float, bounds: tuple[float, float],
              what: str) -> None:
    lo, hi = bounds
    if not lo <= trim + step <= hi:
        unit = "m" if what == "height" else "m/s"
        raise ctx.fail(path, f"{step:g} {unit} puts the {what} demand at {trim + step:g} {unit}, "
                       f"outside the {lo:g}..{hi:g} {unit} the vehicles accept in flight "
                       f"(choose a step in {lo - trim:g}..{hi - trim:g} {unit})")


def _check_references(s: Scenario, graph: Graph, ctx: _Ctx) -> None:
    tracked = s.controller.tracked_outputs
    for k, r in enumerate(s.references):
        path = f"references[{k}]"
        _agent_ok(graph, ctx, f"{path}.agent", r.agent)
        _time_ok(s, ctx, f"{path}.time_s", r.time_s)
        if r.height_step_m is not None:
            if "height" not in tracked:
                raise ctx.fail(f"{path}.height_step_m",
                               "height is not in controller.tracked_outputs")
            _in_range(ctx, f"{path}.height_step_m", r.height_step_m, s.aircraft.height_m,
                      HEIGHT_RANGE_M, "height")
        if r.airspeed_step_mps is not None:
            if "airspeed" not in tracked:
                raise ctx.fail(f"{path}.airspeed_step_mps",
                               "airspeed is not in controller.tracked_outputs")
            _in_range(ctx, f"{path}.airspeed_step_mps", r.airspeed_step_mps,
                      s.aircraft.airspeed_mps, AIRSPEED_RANGE_MPS, "airspeed")


def _check_comms(s: Scenario, graph: Graph, ctx: _Ctx) -> None:
    for k, cut in enumerate(s.comms.cuts):
        path = f"comms.cuts[{k}]"
        if not graph.has_link(*cut.link):
            raise ctx.fail(f"{path}.link", f"{list(cut.link)} is not a link of the graph "
                           f"(links: {[list(e) for e in graph.edges][:8]}...)")
        if not cut.restore_s > cut.at_s:
            raise ctx.fail(f"{path}.restore_s", f"restore time {cut.restore_s:g} s must be after "
                           f"the cut at {cut.at_s:g} s")
        _time_ok(s, ctx, f"{path}.at_s", cut.at_s)
    for k, imp in enumerate(s.comms.impairments):
        if imp.link and not graph.has_link(*imp.link):
            raise ctx.fail(f"comms.impairments[{k}].link",
                           f"{list(imp.link)} is not a link of the graph")


def _check_controller(s: Scenario, graph: Graph, ctx: _Ctx) -> None:
    ctl = s.controller
    outs = ctl.tracked_outputs
    for k, o in enumerate(outs):
        if o not in ("height", "airspeed"):
            raise ctx.fail(f"controller.tracked_outputs[{k}]",
                           f"{show(o)} cannot be tracked ({suggest(o, ('height', 'airspeed'))})")
    if ctl.kind == "distributed_integral" and (not outs or len(set(outs)) != len(outs)):
        raise ctx.fail("controller.tracked_outputs", "list distinct outputs: height, airspeed")
    if ctl.a is not None and ctl.a < ctl.b * graph.d_max:
        raise ctx.fail("controller.a", f"a = {ctl.a:g} < b d_max = {ctl.b * graph.d_max:g}: "
                       f"M = aI - bA(G) needs a - b d_max >= 0 (did you mean "
                       f"{ctl.b * graph.d_max:g}?)")
    if ctl.neighbour_policy == "hold_then_drop" and ctl.hold_s < ctl.stale_after_s:
        raise ctx.fail("controller.hold_s", f"must be >= stale_after_s = {ctl.stale_after_s:g}")
    if bool(ctl.Q_ii) != bool(ctl.Q_ij):
        raise ctx.fail("controller.Q_ii" if ctl.Q_ii else "controller.Q_ij",
                       "give both Q_ii and Q_ij, or neither")
    if any(v <= 0 for v in ctl.R):
        raise ctx.fail("controller.R", "R must be positive definite (every entry > 0)")


def _large(what: str, limit: float) -> str:
    return (f"{what}, more than the {limit:.3g} a run may take without asking; make the run "
            "smaller, or set allow_large_runs = true (xrae-jsbsim run --allow-large-runs)")


def _check_work(s: Scenario, graph: Graph, ctx: _Ctx) -> None:
    """The run's work estimated before it starts; refused past the LARGE_* limits."""
    if s.allow_large_runs:
        return
    n = graph.n_agents
    if n > LARGE_AGENTS:
        raise ctx.fail("formation.graph", _large(f"{n} agents", LARGE_AGENTS))
    steps = s.duration_s * s.physics_hz * n
    if steps > LARGE_AGENT_STEPS:
        raise ctx.fail("duration_s", _large(
            f"estimated work {s.duration_s:g} s x {s.physics_hz} Hz x {n} agents = "
            f"{steps:.3g} agent-steps (about {steps * 40e-6 / 60:.3g} min)", LARGE_AGENT_STEPS))
    samples = s.duration_s * s.control_hz * n
    if samples > LARGE_AGENT_SAMPLES:
        raise ctx.fail("duration_s", _large(
            f"{s.duration_s:g} s x {s.control_hz} Hz x {n} agents = {samples:.3g} recorded "
            f"samples (about {samples * 1e-6:.3g} GB of memory)", LARGE_AGENT_SAMPLES))
    factor = s.transport.realtime_factor
    if factor > 0 and s.duration_s / factor > LARGE_PACED_WALL_S:
        raise ctx.fail("transport.realtime_factor", _large(
            f"{s.duration_s:g} s at {factor:g} x real time takes "
            f"{s.duration_s / factor / 3600:.3g} h of wall time", LARGE_PACED_WALL_S))


def check_scenario(s: Scenario, ctx: _Ctx) -> None:
    """Every check that spans keys, section by section; the first problem raises."""
    _check_rates(s, ctx)
    _check_plants(s, ctx)
    _check_aircraft(s, ctx)
    graph = _check_formation(s, ctx)
    _check_transport(s, graph, ctx)
    _check_disturbances(s, graph, ctx)
    _check_references(s, graph, ctx)
    _check_comms(s, graph, ctx)
    _check_controller(s, graph, ctx)
    _check_work(s, graph, ctx)


#: The built-in control laws (``controller.kind``).
CONTROLLER_KINDS: tuple[str, ...] = ("lqr", "distributed", "distributed_integral")
#: ``controller.kind`` of a plug-in: ``package.module:factory`` (dotted attribute allowed).
PLUGIN_KIND_PATTERN = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*(\.[A-Za-z_]\w*)*$")
#: Entry-point group in which an installed package registers controller names.
CONTROLLER_ENTRY_POINTS = "xrae_jsbsim.controllers"


def registered_controllers() -> tuple[str, ...]:
    """Names registered in the ``xrae_jsbsim.controllers`` entry-point group, sorted."""
    from importlib.metadata import entry_points

    return tuple(sorted({ep.name for ep in entry_points(group=CONTROLLER_ENTRY_POINTS)}))


def check_controller_kind(kind: str, ctx: _Ctx) -> None:
    """``controller.kind`` names a built-in law, an entry-point name or a plug-in factory."""
    if kind in CONTROLLER_KINDS or PLUGIN_KIND_PATTERN.match(kind):
        return
    names = (*CONTROLLER_KINDS, *registered_controllers())
    if kind in names:
        return
    close = difflib.get_close_matches(kind, names, n=1, cutoff=0.4)
    hint = f"did you mean {close[0]!r}?" if close else "choose one of " + ", ".join(names)
    raise ctx.fail("controller.kind", f"{kind!r} is neither a controller name "
                   f"({', '.join(names)}) nor package.module:factory ({hint})")
