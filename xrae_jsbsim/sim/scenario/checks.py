"""The checks of a scenario that span several of its keys, one validator per section.

:mod:`.spec` checks each key on its own (type, sign, range) beside its
field; this module checks what needs more than one key: rates that divide
each other, agents and links that exist (one offset per agent), event times inside the run,
reference steps inside what the vehicles accept in flight, the MAVLink
system-id space, and the work of the run estimated before it starts (the
limits are in :mod:`.limits`).

Every validator raises the scenario's one error type through ``ctx.fail``:
``FILE: key.path: what is wrong (what to do)``.
"""

from __future__ import annotations

import difflib
from typing import TYPE_CHECKING

from xrae_jsbsim.errors import XraeError
from xrae_jsbsim.plants.registry import PLANT_NAMES
from xrae_jsbsim.sim.scenario.formation import formation_graph
from xrae_jsbsim.sim.scenario.limits import (
    AIRSPEED_RANGE_MPS,
    CONTROLLER_ENTRY_POINTS,
    CONTROLLER_KINDS,
    HEIGHT_RANGE_M,
    LARGE_AGENT_SAMPLES,
    LARGE_AGENT_STEPS,
    LARGE_AGENTS,
    LARGE_PACED_WALL_S,
    MAX_AGENTS,
    MAX_MAVLINK_AGENTS,
    MAX_REALTIME_FACTOR,
    MIN_REALTIME_FACTOR,
    PLUGIN_KIND_PATTERN,
)
from xrae_jsbsim.sim.scenario.schema import Context, show, suggest
from xrae_jsbsim.vehicle_limits import SPACING_RANGE_M

if TYPE_CHECKING:
    from controllers import Graph
    from xrae_jsbsim.sim.scenario.spec import Scenario

__all__ = ["check_controller_kind", "check_scenario", "registered_controllers"]


# ------------------------------------------------------- one validator per section
def _check_rates(s: Scenario, ctx: Context) -> None:
    if s.physics_hz % s.control_hz:
        raise ctx.fail(
            "physics_hz",
            f"{s.physics_hz} Hz is not a multiple of control_hz = {s.control_hz} Hz "
            f"(did you mean {s.control_hz * max(1, round(s.physics_hz / s.control_hz))}?)",
        )
    if s.record_hz and s.control_hz % s.record_hz:
        raise ctx.fail("record_hz", f"{s.record_hz} Hz does not divide control_hz = "
                       f"{s.control_hz} Hz")


def _check_plants(s: Scenario, ctx: Context) -> None:
    if not s.plants:
        raise ctx.fail("plants", "list at least one plant: " + ", ".join(PLANT_NAMES))
    for k, p in enumerate(s.plants):
        if p not in PLANT_NAMES:
            raise ctx.fail(f"plants[{k}]", f"unknown plant {show(p)} ({suggest(p, PLANT_NAMES)})")
        if p in s.plants[:k]:
            raise ctx.fail(f"plants[{k}]", f"{p!r} is listed twice")


def _check_claims(s: Scenario, ctx: Context) -> None:
    """Each claim's plants are plants, once each; a comparison of plants names two at least.

    Its metric path is checked against the summary's schema by the evaluation layer
    (:func:`xrae_jsbsim.sim.evaluation.scenario_claims.check_claims`)."""
    for k, c in enumerate(s.claims):
        for j, p in enumerate(c.plants):
            if p not in PLANT_NAMES:
                raise ctx.fail(f"claims[{k}].plants[{j}]",
                               f"unknown plant {show(p)} ({suggest(p, PLANT_NAMES)})")
            if p in c.plants[:j]:
                raise ctx.fail(f"claims[{k}].plants[{j}]", f"{p!r} is listed twice")
        flown = c.plants or s.plants
        if c.metric.startswith("plants.") and len(flown) < 2:
            raise ctx.fail(f"claims[{k}].metric", f"{c.metric} compares two plants' runs: "
                           f"list two plants at least (plants = {list(flown)})")


def _aircraft_exists(name: str) -> bool:
    from xrae_jsbsim.aircraft_data import aircraft_root

    try:
        root = aircraft_root()
    except XraeError:
        return False
    return (root / name / f"{name}.xml").is_file()


def _check_aircraft(s: Scenario, ctx: Context) -> None:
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


def _check_edges(s: Scenario, ctx: Context) -> None:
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


def _check_formation(s: Scenario, ctx: Context) -> Graph:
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
    seen: dict[int, int] = {}
    for k, off in enumerate(f.offsets):
        _agent_ok(graph, ctx, f"formation.offsets[{k}].agent", off.agent)
        if off.agent in seen:
            raise ctx.fail(f"formation.offsets[{k}].agent", f"agent {off.agent} already has "
                           f"an offset (formation.offsets[{seen[off.agent]}]): give each agent "
                           "one offset, with all its components")
        seen[off.agent] = k
    return graph


def _agent_ok(graph: Graph, ctx: Context, path: str, agent: int) -> None:
    if not 1 <= agent <= graph.n_agents:
        raise ctx.fail(path, f"agent {agent} is not in the formation (agents 1..{graph.n_agents})")


def _time_ok(s: Scenario, ctx: Context, path: str, t: float) -> None:
    if t > s.duration_s:
        raise ctx.fail(path, f"{t:g} s is after the end of the run (duration_s = "
                       f"{s.duration_s:g})")


def _check_transport(s: Scenario, graph: Graph, ctx: Context) -> None:
    t = s.transport
    if t.kind != "direct" and graph.n_agents > MAX_MAVLINK_AGENTS:
        raise ctx.fail("transport.kind", f"{graph.n_agents} agents on the {t.kind!r} MAVLink "
                       f"transport: system ids are 8-bit, so at most {MAX_MAVLINK_AGENTS} "
                       "vehicles (255 is the ground station); set transport.kind = "
                       "\"direct\" for larger formations")
    if t.gcs_port_per_vehicle and t.kind != "udp":
        raise ctx.fail("transport.gcs_port_per_vehicle",
                       f"one ground-station port per vehicle needs transport.kind = \"udp\", "
                       f"not {t.kind!r}: set the kind to udp (--transport udp) or this to false")
    if t.gcs_port_per_vehicle and t.gcs_port + graph.n_agents > 65535:
        raise ctx.fail("transport.gcs_port",
                       f"vehicle {graph.n_agents}'s ground-station port would be "
                       f"{t.gcs_port} + {graph.n_agents} = {t.gcs_port + graph.n_agents}, "
                       f"beyond 65535: choose a gcs_port of at most {65535 - graph.n_agents}")
    if 0.0 < t.realtime_factor < MIN_REALTIME_FACTOR:
        raise ctx.fail("transport.realtime_factor",
                       f"{t.realtime_factor:g} x real time is below {MIN_REALTIME_FACTOR:g}; "
                       "use 0 (as fast as possible) or a factor in "
                       f"{MIN_REALTIME_FACTOR:g}..{MAX_REALTIME_FACTOR:g}")


def _check_disturbances(s: Scenario, graph: Graph, ctx: Context) -> None:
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


def _in_range(ctx: Context, path: str, step: float, trim: float, bounds: tuple[float, float],
              what: str) -> None:
    lo, hi = bounds
    if not lo <= trim + step <= hi:
        unit = "m" if what == "height" else "m/s"
        raise ctx.fail(path, f"{step:g} {unit} puts the {what} demand at {trim + step:g} {unit}, "
                       f"outside the {lo:g}..{hi:g} {unit} the vehicles accept in flight "
                       f"(choose a step in {lo - trim:g}..{hi - trim:g} {unit})")


def _check_references(s: Scenario, graph: Graph, ctx: Context) -> None:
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


#: Keys of [formation] that describe the moving frame: set without a shape or slots, refused.
_FRAME_KEYS = ("heading_deg", "north_m", "east_m", "bank_limit_deg", "roll_rate_dps",
               "climb_rate_mps", "acceleration_mps2", "transition_s")


def _check_frame(s: Scenario, graph: Graph, ctx: Context) -> None:
    f = s.formation
    default = type(f)()
    if f.shape and f.slots:
        raise ctx.fail("formation.slots", f"both a shape ({f.shape!r}) and explicit slots: "
                       "give one of them")
    if not f.in_frame:
        for key in _FRAME_KEYS:  # set away from its default
            if getattr(f, key) != getattr(default, key):
                raise ctx.fail(f"formation.{key}", "describes the moving formation frame: "
                               "give formation.shape or formation.slots too (or remove it)")
        return
    if f.slots and len(f.slots) != graph.n_agents:
        raise ctx.fail("formation.slots", f"{len(f.slots)} slots for {graph.n_agents} agents: "
                       "give one [along, cross, up] per agent, in id order")
    if f.shape and not SPACING_RANGE_M[0] <= f.spacing_m <= SPACING_RANGE_M[1]:
        raise ctx.fail("formation.spacing_m", f"{f.spacing_m:g} m is outside the "
                       f"{SPACING_RANGE_M[0]:g}..{SPACING_RANGE_M[1]:g} m a shape's spacing "
                       "may take")


def _check_events(s: Scenario, ctx: Context) -> None:
    shaped = bool(s.formation.shape)
    for e in sorted(s.events, key=lambda e: e.time_s):
        path = f"events[{s.events.index(e)}]"
        if not s.formation.in_frame:
            raise ctx.fail(path, "a formation command needs a formation frame: give "
                           "formation.shape or formation.slots")
        _time_ok(s, ctx, f"{path}.time_s", e.time_s)
        what = (e.heading_deg, e.airspeed_mps, e.height_m, e.shape or None, e.spacing_m)
        if all(v is None for v in what):
            raise ctx.fail(path, "commands nothing: give heading_deg, airspeed_mps, "
                           "height_m, shape or spacing_m")
        if e.heading_deg is None and (e.bank_limit_deg is not None or e.turn_rate_dps
                                      is not None or e.relative or e.direction != "shortest"):
            raise ctx.fail(f"{path}.heading_deg", "direction, relative, bank_limit_deg and "
                           "turn_rate_dps shape a turn: give the heading_deg to turn to")
        if e.airspeed_mps is not None:
            _in_range(ctx, f"{path}.airspeed_mps", e.airspeed_mps, 0.0, AIRSPEED_RANGE_MPS,
                      "airspeed")
        if e.height_m is not None:
            _in_range(ctx, f"{path}.height_m", e.height_m, 0.0, HEIGHT_RANGE_M, "height")
        shaped = shaped or bool(e.shape)
        if e.spacing_m is not None and not shaped:
            raise ctx.fail(f"{path}.spacing_m", "the slots are explicit (formation.slots): a "
                           "spacing applies to a named shape; give a shape first")
        if e.spacing_m is not None and not (
                SPACING_RANGE_M[0] <= e.spacing_m <= SPACING_RANGE_M[1]):
            raise ctx.fail(f"{path}.spacing_m", f"{e.spacing_m:g} m is outside "
                           f"{SPACING_RANGE_M[0]:g}..{SPACING_RANGE_M[1]:g} m")


def _check_comms(s: Scenario, graph: Graph, ctx: Context) -> None:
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


def _check_controller(s: Scenario, graph: Graph, ctx: Context) -> None:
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


def _check_work(s: Scenario, graph: Graph, ctx: Context) -> None:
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


def check_scenario(s: Scenario, ctx: Context) -> None:
    """Every check that spans keys, section by section; the first problem raises."""
    _check_rates(s, ctx)
    _check_plants(s, ctx)
    _check_claims(s, ctx)
    _check_aircraft(s, ctx)
    graph = _check_formation(s, ctx)
    _check_transport(s, graph, ctx)
    _check_disturbances(s, graph, ctx)
    _check_references(s, graph, ctx)
    _check_frame(s, graph, ctx)
    _check_events(s, ctx)
    _check_comms(s, graph, ctx)
    _check_controller(s, graph, ctx)
    _check_work(s, graph, ctx)


def registered_controllers() -> tuple[str, ...]:
    """Names registered in the ``xrae_jsbsim.controllers`` entry-point group, sorted."""
    from importlib.metadata import entry_points

    return tuple(sorted({ep.name for ep in entry_points(group=CONTROLLER_ENTRY_POINTS)}))


def check_controller_kind(kind: str, ctx: Context) -> None:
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
