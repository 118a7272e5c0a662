"""A bare closed loop for the rival formation plug-ins (tests/test_rivals.py,
benchmarks/compare_formation.py): the native plant, a formation frame in closed
form, ticks with slots, neighbours one control tick late, optional link cuts.

Not the testbed's loop (sim.loop): no MAVLink, no sensing, no command delay, no
envelope. It flies a plug-in's per-agent controllers against the public
interface only, so the rules' closed-form behaviour can be checked in flight.
The frame flies straight at ``airspeed_mps`` on ``course0_rad``, then (when
``turn_at_s`` is set) turns at ``turn_rate_rps`` through ``turn_rad`` and flies
straight again: position in closed form (arcs), slots as points of a rigid body.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controllers.graph import Graph
from controllers.interface import (
    DesignContext,
    NeighbourSample,
    OwnMeasurement,
    References,
    SlotReference,
    Tick,
)
from xrae_jsbsim import states as st
from xrae_jsbsim.plants.registry import make_plant
from xrae_jsbsim.sim.design import design
from xrae_jsbsim.sim.laws import design_contexts
from xrae_jsbsim.sim.scenario import load_scenario

G_MPS2 = 9.80665


@dataclass(frozen=True)
class Frame:
    """A formation frame in closed form (module docstring)."""

    airspeed_mps: float
    height_m: float
    course0_rad: float = 0.0
    turn_at_s: float | None = None
    turn_rate_rps: float = 0.0
    turn_rad: float = 0.0

    def state(self, t_s: float) -> tuple[float, float, float, float]:
        """(north, east, course, turn rate) of the reference point at ``t_s``."""
        v, c0 = self.airspeed_mps, self.course0_rad
        if self.turn_at_s is None or t_s <= self.turn_at_s or self.turn_rate_rps == 0.0:
            return v * t_s * math.cos(c0), v * t_s * math.sin(c0), c0, 0.0
        t0, w = self.turn_at_s, self.turn_rate_rps
        n0, e0 = v * t0 * math.cos(c0), v * t0 * math.sin(c0)
        t_arc = min(t_s - t0, self.turn_rad / abs(w))
        c1 = c0 + w * t_arc
        n1 = n0 + v / w * (math.sin(c1) - math.sin(c0))
        e1 = e0 - v / w * (math.cos(c1) - math.cos(c0))
        rest = t_s - t0 - t_arc
        rate = w if rest <= 0.0 else 0.0
        return n1 + v * rest * math.cos(c1), e1 + v * rest * math.sin(c1), c1, rate

    def slot(self, t_s: float, along_m: float, cross_m: float, up_m: float) -> SlotReference:
        """The slot at (along, cross, up) as a point of the rigid frame."""
        n, e, c, w = self.state(t_s)
        a, x = (math.cos(c), math.sin(c)), (-math.sin(c), math.cos(c))
        vel_a, vel_x = self.airspeed_mps - w * cross_m, w * along_m
        vn, ve = vel_a * a[0] + vel_x * x[0], vel_a * a[1] + vel_x * x[1]
        speed = math.hypot(vn, ve)
        return SlotReference(n + along_m * a[0] + cross_m * x[0],
                             e + along_m * a[1] + cross_m * x[1], self.height_m + up_m,
                             vn, ve, c, w, speed, math.atan(speed * w / G_MPS2),
                             along_m, cross_m, up_m)


@dataclass
class Flight:
    """What :func:`fly` recorded: times (T,), states (N, T, 12), slot errors (N, T, 3),
    controls (N, T, 4: elevator, aileron, rudder, throttle, as xrae_jsbsim.states), and
    the trim controls and the limits (4,) in the same order."""

    t_s: np.ndarray
    states: np.ndarray
    slot_errors_m: np.ndarray
    controls: np.ndarray
    trim: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


#: The scenario whose native design the contexts come from (trim, models, limits, timing).
SCENARIO = Path(__file__).resolve().parent.parent / "examples" / "consensus_pi.toml"

__all__ = ["SCENARIO", "Flight", "Frame", "fly", "native_contexts"]


@functools.cache
def _design() -> Any:
    """The native design of :data:`SCENARIO` (one per test process)."""
    return design(load_scenario(SCENARIO), "native")


def native_contexts(graph: Graph, params: dict[str, float], control_hz: float = 40.0
                    ) -> list[DesignContext]:
    """Design contexts of the native plant as a run builds them (the design service's trim,
    models and limits for examples/consensus_pi.toml), on ``graph`` with ``params``."""
    d = _design()
    return design_contexts(graph, d.operating_point, d.limits, d.model, d.lateral_model,
                           control_hz, {"params": params}, d.timing)


def fly(factory: Callable[[DesignContext], object], contexts: Sequence[DesignContext],
        offsets: Sequence[tuple[float, float, float]], frame: Frame, duration_s: float,
        cuts: Sequence[tuple[int, int, float, float]] = (), physics_hz: float = 120.0,
        control_hz: float = 40.0) -> Flight:
    """Fly the controllers ``factory`` builds on the native plant, each aircraft starting
    at its slot at trim; ``cuts`` are (i, j, from_s, to_s) link outages."""
    op = _design().operating_point
    n = len(contexts)
    x0 = np.tile(op.state, (n, 1))
    for i, (a, c, u) in enumerate(offsets):
        s = frame.slot(0.0, a, c, u)
        x0[i, st.NORTH], x0[i, st.EAST], x0[i, st.HEIGHT] = s.north_m, s.east_m, s.height_m
        x0[i, st.PSI] = frame.course0_rad
    plant = make_plant("native", op, n, physics_hz, x0)
    laws = [factory(c) for c in contexts]
    shared: dict[int, NeighbourSample] = {}
    steps = round(duration_s * control_hz)
    rows, errs, ctrls = [], [], []
    for k in range(steps):
        t = k / control_hz
        x = plant.states()
        airspeeds = plant.airspeeds_mps()
        outs, new_shared = [], {}
        for i, law in enumerate(laws):
            agent = i + 1
            slot = frame.slot(t, *offsets[i])
            own = _own(x[i], float(airspeeds[i]))
            heard = {j: shared[j] for j in contexts[i].neighbours if j in shared
                     and not _cut(cuts, agent, j, t)}
            out = law.step(Tick(t, own, heard, References(slot.height_m, frame.airspeed_mps),
                                slot))  # type: ignore[attr-defined]
            c = out.command
            outs.append([c.elevator_rad, c.aileron_rad, c.rudder_rad, c.throttle])
            new_shared[agent] = NeighbourSample(t, np.asarray(out.shared, dtype=float))
            errs.append(slot.errors_m(own.north_m, own.east_m, own.height_m))
        shared = new_shared
        rows.append(x.copy())
        ctrls.append(outs)
        plant.set_controls(np.array(outs))
        plant.step(round(physics_hz / control_hz))
    t_s = np.arange(steps) / control_hz
    lim, tr = contexts[0].limits, contexts[0].trim
    return Flight(t_s, np.stack(rows, axis=1), np.array(errs).reshape(steps, n, 3)
                  .transpose(1, 0, 2), np.array(ctrls).transpose(1, 0, 2),
                  np.array([tr.elevator0_rad, tr.aileron0_rad, tr.rudder0_rad, tr.throttle0]),
                  np.array([lim.elevator_min_rad, lim.aileron_min_rad, lim.rudder_min_rad,
                            lim.throttle_min]),
                  np.array([lim.elevator_max_rad, lim.aileron_max_rad, lim.rudder_max_rad,
                            lim.throttle_max]))


def _cut(cuts: Sequence[tuple[int, int, float, float]], i: int, j: int, t_s: float) -> bool:
    return any({i, j} == {a, b} and t0 <= t_s < t1 for a, b, t0, t1 in cuts)


def _own(x: np.ndarray, airspeed_mps: float) -> OwnMeasurement:
    return OwnMeasurement(
        u_mps=float(x[st.U]), w_mps=float(x[st.W]), q_rps=float(x[st.Q]),
        theta_rad=float(x[st.THETA]), height_m=float(x[st.HEIGHT]),
        airspeed_mps=airspeed_mps, v_mps=float(x[st.V]), p_rps=float(x[st.P]),
        r_rps=float(x[st.R]), phi_rad=float(x[st.PHI]), north_m=float(x[st.NORTH]),
        east_m=float(x[st.EAST]), psi_rad=float(x[st.PSI]))
