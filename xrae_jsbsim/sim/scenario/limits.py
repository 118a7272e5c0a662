"""What one scenario may ask for: the hard and size limits, and the closed lists of names.

Two kinds of limit (docs/scenarios.md lists them all):

- hard limits (``MAX_*``): past them a run cannot be meant (a 4e7 Hz physics
  rate, a name that is a path, a table nested 3000 deep, 256 vehicles on an
  8-bit system id); always refused;
- size limits (``LARGE_*``): the estimated work of the run (agent-steps,
  recorded samples, formation size, paced wall time); refused unless the
  scenario says ``allow_large_runs = true`` (``xrae-jsbsim run
  --allow-large-runs``), because a typo there means hours of computing and
  gigabytes of memory before anything is written.

This module imports nothing heavy (no numpy, no pymavlink, no python-control):
the command line and the fields of :mod:`.spec` read it.
"""

from __future__ import annotations

import re

from xrae_jsbsim.vehicle_limits import AIRSPEED_RANGE_MPS, GCS_SYSID, HEIGHT_RANGE_M

__all__ = [
    "AIRSPEED_RANGE_MPS",
    "CONTROLLER_ENTRY_POINTS",
    "CONTROLLER_KINDS",
    "DESIGNS",
    "DESIGN_WEIGHTS",
    "DIRECTIONS",
    "HEIGHT_RANGE_M",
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
    "TRANSPORT_KINDS",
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
#: Names (scenario, variant, aircraft) become folder and file names: at most this long.
MAX_NAME_CHARS = 64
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

# ----------------------------------------------------------------- closed lists
#: The built-in control laws (``controller.kind``): plain single-agent LQR, distributed
#: LQR (Theorem 4.1), distributed LQR with integral action, and the full-motion distributed
#: LQR that flies a slot of a moving formation frame (issue 27, ``controllers.formation3d``).
CONTROLLER_KINDS: tuple[str, ...] = ("lqr", "distributed", "distributed_integral",
                                     "distributed_3d")
#: ``controller.kind`` of a plug-in: ``package.module:factory`` (dotted attribute allowed).
PLUGIN_KIND_PATTERN = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*(\.[A-Za-z_]\w*)*$")
#: Entry-point group in which an installed package registers controller names.
CONTROLLER_ENTRY_POINTS = "xrae_jsbsim.controllers"
#: Values of ``controller.design``: the paper's continuous-time design or the discrete one.
DESIGNS: tuple[str, ...] = ("paper", "discrete")
#: Transports: MAVLink in-process lockstep, MAVLink over UDP, or the law called directly.
TRANSPORT_KINDS: tuple[str, ...] = ("inprocess", "udp", "direct")
#: Directions of a link cut or impairment: both ways, i -> j, or j -> i.
DIRECTIONS: tuple[str, ...] = ("both", "forward", "reverse")

#: (R diagonal, rho) of each design, for a scenario that names no input weights:
#: Section V's R = 10 I, rho = 10 (``controllers.paper.R_PAPER``, ``RHO_INTEGRAL_PAPER``)
#: and the realistic aircraft's R = 50 I, rho = 50 (``controllers.discrete.REALISTIC_R``,
#: ``REALISTIC_RHO``). Written here as numbers so that reading a scenario needs no
#: python-control; tests/test_scenario_schema.py checks that they are the controllers'.
DESIGN_WEIGHTS: dict[str, tuple[tuple[float, ...], float]] = {
    "paper": ((10.0, 10.0), 10.0),
    "discrete": ((50.0, 50.0), 50.0),
}
