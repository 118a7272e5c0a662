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
(``disturbances.impulses.0.delta_w_mps=3``). Typed overrides
(:func:`apply_values`, ``load_scenario(path, values=...)``) do the same with
values that are already values: the command line's flags and a campaign's
variants.

Variants: a ``[variants.NAME]`` table holds overrides (quoted dotted keys)
that turn the base scenario into a named variant, e.g. the paper's runs
without and with integral action in one file; :func:`expand_variants`
returns one scenario per variant.

The package, bottom to top (each module imports only those before it):

- :mod:`.limits`: the hard and size limits, the closed lists of names;
- :mod:`.schema`: the schema engine (declared fields, one-line errors),
  which campaign files use too;
- :mod:`.errors`: :class:`ScenarioError`;
- :mod:`.formation`: the communication graph, sized before it is built;
- :mod:`.claim_spec`: a claim a scenario declares about its runs;
- :mod:`.spec`: the dataclasses, one per table;
- :mod:`.checks`: what spans several keys;
- :mod:`.overrides`: ``--set`` text and typed overrides;
- :mod:`.loader`: the file read, overridden, checked; the variants.

Importing it loads neither pymavlink, scipy, python-control nor matplotlib
(a test holds it): the command line answers a bad file at once.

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

from xrae_jsbsim.plants.registry import PLANT_NAMES
from xrae_jsbsim.sim.scenario.checks import (
    check_controller_kind,
    check_scenario,
    registered_controllers,
)
from xrae_jsbsim.sim.scenario.claim_spec import COMPARISONS, ClaimSpec
from xrae_jsbsim.sim.scenario.errors import ScenarioError, scenario_context
from xrae_jsbsim.sim.scenario.formation import design_size_problem, formation_graph, graph_size
from xrae_jsbsim.sim.scenario.limits import (
    CONTROLLER_ENTRY_POINTS,
    CONTROLLER_KINDS,
    DESIGNS,
    LARGE_AGENT_SAMPLES,
    LARGE_AGENT_STEPS,
    LARGE_AGENTS,
    LARGE_DESIGN_AGENTS,
    LARGE_PACED_WALL_S,
    MAX_ACTUATOR_TIME_CONSTANT_S,
    MAX_AGENTS,
    MAX_CONTROL_HZ,
    MAX_DEPTH,
    MAX_DISTANCE_M,
    MAX_DURATION_S,
    MAX_EVENTS,
    MAX_FILE_BYTES,
    MAX_LINKS,
    MAX_MAVLINK_AGENTS,
    MAX_NAME_CHARS,
    MAX_PHYSICS_HZ,
    MAX_REALTIME_FACTOR,
    MAX_SEED,
    MAX_SERVO_RATE_LIMIT_RPS,
    MAX_SPEED_MPS,
    MAX_TRIM_HEIGHT_M,
    MIN_REALTIME_FACTOR,
    PLUGIN_KIND_PATTERN,
    TRANSPORT_KINDS,
)
from xrae_jsbsim.sim.scenario.loader import expand_variants, load_scenario, scenario_from_dict
from xrae_jsbsim.sim.scenario.overrides import apply_overrides, apply_values, set_path
from xrae_jsbsim.sim.scenario.schema import depth_problem, name_problem, show, suggest
from xrae_jsbsim.sim.scenario.spec import (
    AircraftSpec,
    CommsSpec,
    ControllerSpec,
    DisturbanceSpec,
    FormationEvent,
    FormationSpec,
    Gust,
    Impulse,
    LinkCut,
    LinkImpairment,
    Offset,
    ReferenceStep,
    Scenario,
    SensingSpec,
    SteadyWind,
    TransportSpec,
    Turbulence,
    Variant,
    default_design,
    design_defaults,
)

__all__ = [
    "COMPARISONS",
    "CONTROLLER_ENTRY_POINTS",
    "CONTROLLER_KINDS",
    "DESIGNS",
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
    "PLANT_NAMES",
    "PLUGIN_KIND_PATTERN",
    "TRANSPORT_KINDS",
    "AircraftSpec",
    "ClaimSpec",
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
    "ScenarioError",
    "SensingSpec",
    "SteadyWind",
    "TransportSpec",
    "Turbulence",
    "Variant",
    "apply_overrides",
    "apply_values",
    "check_controller_kind",
    "check_scenario",
    "default_design",
    "depth_problem",
    "design_defaults",
    "design_size_problem",
    "expand_variants",
    "formation_graph",
    "graph_size",
    "load_scenario",
    "name_problem",
    "registered_controllers",
    "scenario_context",
    "scenario_from_dict",
    "set_path",
    "show",
    "suggest",
]
