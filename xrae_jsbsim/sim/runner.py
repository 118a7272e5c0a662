"""Run a scenario: trim, design, build the plant and the MAVLink loop, apply events, record.

:func:`run_scenario` is the one entry point. For one plant of the scenario it

1. trims that plant at the scenario's condition (the linear plant flies
   model (3) about the native aircraft's trim, of which (3) is the linearization),
2. designs the controller with :mod:`controllers` on model (3) (or on the
   plant's finite-difference linearization, ``controller.design_model = "plant"``),
   both through the design service (:func:`xrae_jsbsim.sim.design.design`,
   cached per design; fresh laws per run),
3. builds N aircraft of the plant (each in its slot of the formation frame when
   ``[formation]`` has a shape or slots) and one :class:`~controllers.law.AgentLaw`
   per agent, the :class:`~xrae_jsbsim.mavlink.network.Network` with the
   scenario's link faults, and the :class:`~xrae_jsbsim.sim.loop.SimulationLoop`
   (MAVLink in-process lockstep by default; UDP with a ground-station port;
   or the law called directly, ``transport.kind = "direct"``),
4. steps the loop tick by tick, applying before each tick the events that
   fall due: impulses on w (momentum kicks on the plant), reference steps
   (COMMAND_LONG from the ground station on the MAVLink path), formation
   commands (``[[events]]``: the formation frame's heading, airspeed, height,
   shape, spacing; :mod:`~xrae_jsbsim.sim.frame_setup`), the wind of
   1-cos gusts and turbulence; link cuts are scheduled in the network,
5. returns a :class:`~xrae_jsbsim.sim.evaluation.result.RunResult`: the
   recorded series and the summary the evaluation layer built from them.

Events are applied at the first control tick at or after their time, so they
are quantized to 1 / control_hz. Turbulence is a first-order Gauss-Markov
process per agent and NED component, sampled at the control rate, starting
from calm air (it reaches its standard deviation after a few L / V).

Per-agent arrays are agent-major: ``height_m[i]`` is agent ``i + 1``'s series.
"""

from __future__ import annotations

import dataclasses
import logging
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.faults import FaultSummary
from xrae_jsbsim.formation_frame import FormationFrame
from xrae_jsbsim.mavlink.tlog import TlogRecorder
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.protocol import Plant
from xrae_jsbsim.sensing import OnboardEstimation, load_sensor_spec
from xrae_jsbsim.sim.design import (
    Controller,
    RunError,
    design,
    lateral_timing,
    trim_operating_point,
)
from xrae_jsbsim.sim.envelope import Divergence
from xrae_jsbsim.sim.environment import Environment, air_relative_start
from xrae_jsbsim.sim.evaluation.metrics import lost_links
from xrae_jsbsim.sim.evaluation.result import RunOutput, RunResult
from xrae_jsbsim.sim.evaluation.summary import summarize
from xrae_jsbsim.sim.evaluation.summary_types import SampledData
from xrae_jsbsim.sim.frame_setup import event_command, scenario_frame, start_in_slots
from xrae_jsbsim.sim.loop import LoopConfig, SimulationLoop
from xrae_jsbsim.sim.mavlink_path import MavlinkPath
from xrae_jsbsim.sim.record import RunRecord
from xrae_jsbsim.sim.runlog import RunLog, capture_records, controller_fault_report
from xrae_jsbsim.sim.scenario import ReferenceStep, Scenario

__all__ = [
    "STATUS_EVERY_S",
    "Controller",
    "RunError",
    "RunResult",
    "RunStatus",
    "build_controller",
    "lateral_timing",
    "operating_point",
    "reference_demand",
    "run_scenario",
    "signing_key",
    "summarize",
]

_log = logging.getLogger(__name__)


# ------------------------------------------------------- trim and design
def operating_point(scenario: Scenario, plant: str) -> OperatingPoint:
    """Trim of ``plant`` at the scenario's airspeed, height and planet (the design service's)."""
    a = scenario.aircraft
    return trim_operating_point(plant, a.airspeed_mps, a.height_m, a.planet)


def build_controller(scenario: Scenario, plant: str) -> Controller:
    """The scenario's design on ``plant`` (:func:`~xrae_jsbsim.sim.design.design`), fresh laws.

    Raises
    ------
    RunError
        The design failed (weights, a and b, stabilizability); the message says why.
    """
    made = design(scenario, plant)
    return Controller(made.laws(), made)


# ------------------------------------------------------------------ plant
def _initial_states(scenario: Scenario, op: OperatingPoint,
                    frame: FormationFrame | None) -> np.ndarray:
    """Trim states (N, 12): in line abreast ``spacing_m`` apart to the east (the paper's),
    or each in its slot of the formation frame on its course; then the offsets."""
    n = scenario.n_agents
    x = np.tile(op.state, (n, 1))
    if frame is None:
        x[:, st.EAST] = np.arange(n) * scenario.formation.spacing_m
    else:
        x = start_in_slots(x, frame)
    for o in scenario.formation.offsets:
        row = x[o.agent - 1]
        row[st.NORTH] += o.north_m
        row[st.EAST] += o.east_m
        row[st.HEIGHT] += o.height_m
        row[st.W] += o.delta_w_mps
    return x


def _build_plant(scenario: Scenario, plant: str, op: OperatingPoint,
                 frame: FormationFrame | None = None) -> Plant:
    from xrae_jsbsim.plants.registry import make_plant
    from xrae_jsbsim.sim.discrete_design import scenario_actuators

    x0 = _initial_states(scenario, op, frame)
    if scenario.disturbances.wind.speed_20ft_mps > 0.0:
        x0 = air_relative_start(scenario, x0, scenario.aircraft.terrain_height_m)
    lateral = None
    if plant == "linear" and scenario.formation.in_frame:  # issue 27: the three plants fly 3D
        from xrae_jsbsim.sim.design.models import model_linearization

        lat = model_linearization("native", op.airspeed_mps, op.height_m,
                                  scenario.aircraft.planet).lateral
        lateral = (np.asarray(lat.A, dtype=float), np.asarray(lat.B, dtype=float))
    return make_plant(plant, op, scenario.n_agents, float(scenario.physics_hz),
                      x0, actuators=scenario.aircraft.actuators,
                      actuator_data=scenario_actuators(scenario.aircraft),
                      planet=scenario.aircraft.planet,
                      terrain_height_m=scenario.aircraft.terrain_height_m,
                      linear_lateral=lateral)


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


def reference_demand(step: ReferenceStep, op: OperatingPoint, tracked: frozenset[str]
                     ) -> tuple[float | None, float | None]:
    """Absolute (height [m], airspeed [m/s]) a reference step asks of a law tracking ``tracked``.

    The one meaning of a step: trim plus the step, for an output the law
    integrates; None for an output it cannot track (no integral action on it)
    or that the step leaves alone.
    """
    h = (op.height_m + step.height_step_m
         if step.height_step_m is not None and "height" in tracked else None)
    v = (op.airspeed_mps + step.airspeed_step_mps
         if step.airspeed_step_mps is not None and "airspeed" in tracked else None)
    return h, v


# ------------------------------------------------------------------ loop
def _progress(done: float, label: str) -> None:
    width = 30
    filled = int(width * done)
    sys.stderr.write(f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {100 * done:5.1f}%")
    if done >= 1.0:
        sys.stderr.write("\n")
    sys.stderr.flush()


#: Default wall time between two status reports of a running scenario [s].
STATUS_EVERY_S = 10.0


@dataclasses.dataclass(frozen=True)
class RunStatus:
    """Where a running scenario is: what a periodic one-line status reports.

    Attributes
    ----------
    t_s
        Simulation time reached [s].
    duration_s
        Simulation time of the whole run [s].
    realtime_factor
        Simulation time over wall time since the loop started [x real time].
    faults
        Faults so far, by kind (``link_cut``, ``controller_fault``, ...) [counts].
    """

    t_s: float
    duration_s: float
    realtime_factor: float
    faults: dict[str, int]

    def line(self, label: str) -> str:
        """``LABEL: t = 12.0 / 60.0 s, 3.9x real time, faults: link_cut 40``.

        >>> RunStatus(12.0, 60.0, 3.94, {"link_cut": 40}).line("fig7 on linear")
        'fig7 on linear: t = 12.0 / 60.0 s, 3.9x real time, faults: link_cut 40'
        """
        faults = ", ".join(f"{k} {n}" for k, n in self.faults.items()) or "none"
        return (f"{label}: t = {self.t_s:.1f} / {self.duration_s:.1f} s, "
                f"{self.realtime_factor:.1f}x real time, faults: {faults}")


class _StatusClock:
    """Calls ``report(RunStatus)`` every ``every_s`` of wall time while a loop runs."""

    def __init__(self, report: Callable[[RunStatus], None] | None, every_s: float,
                 duration_s: float) -> None:
        self._report = report
        self._every_s = float(every_s)
        self._duration_s = float(duration_s)
        self._start = time.perf_counter()
        self._next = self._start + self._every_s

    def tick(self, loop: SimulationLoop, t_s: float) -> None:
        """Report now if the wall time for it has come."""
        if self._report is None:
            return
        now = time.perf_counter()
        if now < self._next:
            return
        self._next = now + self._every_s
        faults: dict[str, int] = {}
        for f in loop.faults():
            faults[f.kind] = faults.get(f.kind, 0) + f.count
        self._report(RunStatus(t_s, self._duration_s, t_s / max(now - self._start, 1e-9),
                               faults))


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


def _make_loop(scenario: Scenario, plant: Plant, controller: Controller, op: OperatingPoint,
               key: bytes | None, network: Any, ports: Any,
               frame: FormationFrame | None = None) -> SimulationLoop:
    from xrae_jsbsim.mavlink.ground import UdpGroundLink

    tp = scenario.transport
    per_vehicle = scenario.agents if tp.gcs_port_per_vehicle else ()
    ground = [UdpGroundLink(tp.gcs_port, per_vehicle=per_vehicle)] if tp.kind == "udp" else []
    every = scenario.control_hz // scenario.record_hz if scenario.record_hz else 1
    config = LoopConfig(
        float(scenario.control_hz),
        path="direct" if tp.kind == "direct" else "mavlink",
        signing_key=key,
        gcs_telemetry=tp.kind == "udp",
        realtime_factor=tp.realtime_factor or None,
        limits=controller.limits,
        references=(op.height_m, op.airspeed_mps),
        record_every=int(every),
        command_delay_steps=controller.designed.delay.loop_steps,
    )
    return SimulationLoop(plant, controller.laws, config, network=network, ground=ground,
                          sensing=_sensing(scenario, plant), external=ports, frame=frame)


def _sensing(scenario: Scenario, plant: Plant) -> OnboardEstimation | None:
    """The vehicles' sensors and estimators (None: the agents read the true state)."""
    s = scenario.sensing
    if s.model == "ideal":
        return None
    return OnboardEstimation(load_sensor_spec(), plant.states(), 1.0 / scenario.control_hz,
                             s.seed)


def _apply_events(scenario: Scenario, loop: SimulationLoop, op: OperatingPoint
                  ) -> Callable[[float], None]:
    """The function that applies, before the tick at ``t``, every event that falls due."""
    plant = loop.plant
    eps = 1e-9
    impulses = sorted(scenario.disturbances.impulses, key=lambda e: e.time_s)
    references = sorted(scenario.references, key=lambda e: e.time_s)
    wind = Environment(scenario, plant.states(), scenario.aircraft.terrain_height_m)
    wind.configure(plant)
    tracked = [frozenset(law.tracked) for law in loop.laws]
    events = sorted(scenario.events, key=lambda e: e.time_s)
    at = {"impulse": 0, "reference": 0, "event": 0}

    def apply(t: float) -> None:
        while at["impulse"] < len(impulses) and impulses[at["impulse"]].time_s <= t + eps:
            imp = impulses[at["impulse"]]
            plant.apply_w_impulse(imp.agent - 1, imp.delta_w_mps)
            at["impulse"] += 1
        while at["reference"] < len(references) and references[at["reference"]].time_s <= t + eps:
            r = references[at["reference"]]
            h, v = reference_demand(r, op, tracked[r.agent - 1])
            if h is not None or v is not None:
                loop.set_reference(r.agent, height_m=h, airspeed_mps=v)
            at["reference"] += 1
        while at["event"] < len(events) and events[at["event"]].time_s <= t + eps:
            loop.formation_command(event_command(events[at["event"]]))
            at["event"] += 1
        if wind.active:
            wind.apply(t, plant)

    return apply


@dataclasses.dataclass(frozen=True)
class _Watch:
    """What a caller watches a run by: the progress bar, the status reports, the tlog."""

    progress: bool = False
    status: Callable[[RunStatus], None] | None = None
    status_every_s: float = STATUS_EVERY_S
    tlog: TlogRecorder | None = None


def _simulate(
    scenario: Scenario, plant: Plant, controller: Controller, op: OperatingPoint,
    watch: _Watch, label: str, key: bytes | None = None,
    external: Any = None, announce: Callable[[str], None] | None = None,
    frame: FormationFrame | None = None,
) -> tuple[RunRecord, dict[str, Any], Divergence | None, str, tuple[FaultSummary, ...]]:
    """Drive the simulation loop, events before each tick, until the end or a divergence.

    Returns the record, the counters, the divergence (or None), the transport used
    and the faults of every endpoint (first and last of each kind and source).
    """
    key = key if key is not None else signing_key(scenario)
    network = _build_network(scenario)
    ports = None if external is None else _external_ports(
        scenario, op, network, external, key, announce)
    loop = _make_loop(scenario, plant, controller, op, key, network, ports, frame)
    if watch.tlog is not None and isinstance(loop.path, MavlinkPath):
        loop.path.attach_tlog(watch.tlog)
    tick = 1.0 / scenario.control_hz
    apply = _apply_events(scenario, loop, op)
    n_ticks = round(scenario.duration_s * scenario.control_hz) + 1
    report_every = max(1, n_ticks // 100)
    try:
        if ports is not None:
            ports.connect()
        # from here: the real-time factor is the flight's, not the agents' connection's
        clock = _StatusClock(watch.status, watch.status_every_s, scenario.duration_s)
        for k in range(n_ticks):
            apply(k * tick)
            if not loop.step():
                break
            if watch.progress and (k % report_every == 0 or k == n_ticks - 1):
                _progress((k + 1) / n_ticks, label)
            clock.tick(loop, k * tick)
        record = loop.record()
        counters = loop.counters()
        faults = loop.faults()
        counters["controller_faults"] = controller_fault_report(faults, range(1, loop.n + 1))
        if loop.sensing is not None:
            counters["estimator_nees"] = loop.sensing.nees()
        if ports is not None:
            counters["external_agents"] = ports.summary(n_ticks * tick)
    finally:
        loop.close()
        if ports is not None:
            ports.close()
    return (record, counters, loop.divergence,
            scenario.transport.kind if ports is None else "external", faults)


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


def run_scenario(scenario: Scenario, plant: str | None = None,
                 progress: bool = False, signing_key: bytes | None = None,
                 external: Any = None,
                 announce: Callable[[str], None] | None = None,
                 status: Callable[[RunStatus], None] | None = None,
                 status_every_s: float = STATUS_EVERY_S, tlog: bool = False) -> RunResult:
    """Run ``scenario`` on ``plant`` (default: its first plant) and return the result.

    ``signing_key`` (32 bytes) signs every MAVLink endpoint; None takes the
    key of ``transport.signing_key_file`` (no signing when that is empty too).
    A run whose state leaves the flight envelope ends there and returns
    normally, with ``result.divergence`` and ``result.run_summary.outcome`` saying so.
    ``external`` (:class:`~xrae_jsbsim.sim.external.ExternalSettings`): the agents
    are separate processes on UDP agent ports (``announce`` gets one line per port);
    the scenario's controller then only describes them (ids, neighbours, tracked).
    ``status`` is called with a :class:`RunStatus` every ``status_every_s`` of wall
    time while the loop runs. ``tlog``: record every MAVLink frame of the run
    (``result.tlog``, the ``.tlog`` bytes of :mod:`~xrae_jsbsim.mavlink.tlog`) when
    the scenario's ``transport.tlog`` is true too and the run talks MAVLink.

    Raises
    ------
    RunError
        The plant is not one the scenario can run on, or trim / design failed.
    """
    from xrae_jsbsim.plants.registry import PLANT_NAMES

    name = scenario.plants[0] if plant is None else plant
    if name not in PLANT_NAMES:
        raise RunError(f"unknown plant {name!r}; choose one of {', '.join(PLANT_NAMES)}")
    label = f"{scenario.label} on {name}"
    with capture_records() as captured:  # this run's records, for its run.log
        _log.info("%s: %d agents, %s controller, transport %s, %.1f s", label,
                  scenario.n_agents, scenario.controller.kind, scenario.transport.kind,
                  scenario.duration_s)
        op = operating_point(scenario, name)
        _log.debug("%s: trim at %.2f m/s, %.1f m: alpha %.5f rad, elevator %.5f rad, "
                   "throttle %.4f (residual %.1e)", label, op.airspeed_mps, op.height_m,
                   op.alpha_rad, op.elevator_rad, op.throttle, op.residual)
        controller = build_controller(scenario, name)
        if external is not None:  # the agents fly their own laws: no figure of this design
            controller = dataclasses.replace(controller, external_agents=True)
        frame = scenario_frame(scenario, op)  # fresh per run: commands change it
        sim_plant = _build_plant(scenario, name, op, frame)
        wall0 = time.perf_counter()
        recorder = TlogRecorder() if tlog and scenario.transport.tlog else None
        record, counters, divergence, transport, faults = _simulate(
            scenario, sim_plant, controller, op,
            _Watch(progress, status, status_every_s, recorder), label, signing_key,
            external, announce, frame)
        wall = time.perf_counter() - wall0
        _log.info("%s: %s after %d samples, %.2f s wall; %d kind(s) of fault by source",
                  label, "diverged" if divergence is not None else "done",
                  len(record.time_s), wall, len(faults))
    output = RunOutput(
        scenario=scenario, plant=name, transport=transport, record=record,
        operating_point=op, counters=counters, wall_time_s=wall, divergence=divergence,
        log=RunLog(label, tuple(captured.lines), faults),
        tlog=None if recorder is None or transport == "direct" else bytes(recorder.data),
    )
    margins = controller.sampled_data(lost_links(scenario))
    sampled = None if margins is None else SampledData.from_dict(margins)
    return RunResult.of(output, summarize(output, controller, sampled,
                                          controller.sampled_data))
