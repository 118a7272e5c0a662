"""A linear closed loop of the full-motion formation flown by :class:`controllers.law3d.SlotLaw`.

Each aircraft is the full-motion model (12 deviation states about straight
flight due north) integrated exactly (zero-order hold) at the physics rate,
with first-order actuators in front of its four inputs and the command
delay in whole physics steps; the laws run at the control rate on absolute
measurements and hand-made :class:`~controllers.interface.SlotReference`
(slots on a straight line due north at the trim airspeed), and receive
their neighbours' vectors one tick old, as the simulation loop delivers
them. A wind along east enters the aerodynamic rows as ``-A[:, v] wind``
(the aircraft feels v - wind; the slot-error rows see the ground velocity).

Used by tests/test_formation3d.py until the formation frame (wt/frame)
fills ``Tick.slot`` in the simulation loop.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from controllers.full_motion import FULL_STATES, FullMotionModel
from controllers.interface import NeighbourSample, OwnMeasurement, SlotReference, Tick, TrimPoint
from controllers.law3d import SlotLaw

__all__ = ["LinearRun", "fly_linear"]

_K = FULL_STATES.index
#: Rows of the aircraft's own dynamics that feel the air (not the kinematic ones).
_AERO_ROWS = [_K(s) for s in ("u", "w", "q", "v", "p", "r")]


@dataclass(frozen=True)
class LinearRun:
    """What :func:`fly_linear` flew: time [s] (T,), states (N, T, 12), commands (N, T, 4)."""

    t_s: np.ndarray
    x: np.ndarray
    u: np.ndarray

    def slot_error_norm_m(self) -> np.ndarray:
        """|(along, cross, up)| per agent and time [m] (N, T)."""
        return np.linalg.norm(self.x[:, :, [_K("along"), _K("cross"), _K("up")]], axis=2)


def _measure(x: np.ndarray, trim: TrimPoint, slot: SlotReference, wind_e_mps: float
             ) -> OwnMeasurement:
    return OwnMeasurement(
        u_mps=trim.u0_mps + x[0], w_mps=trim.w0_mps + x[1], q_rps=x[2],
        theta_rad=trim.theta0_rad + x[3], height_m=slot.height_m + x[_K("up")],
        airspeed_mps=trim.airspeed0_mps + np.cos(trim.theta0_rad) * x[0]
        + np.sin(trim.theta0_rad) * x[1], v_mps=x[4], p_rps=x[5], r_rps=x[6], phi_rad=x[7],
        v_air_mps=x[4] - wind_e_mps, north_m=slot.north_m + x[_K("along")],
        east_m=slot.east_m + x[_K("cross")], psi_rad=x[8])


def _slot(t_s: float, agent: int, trim: TrimPoint, spacing_m: float) -> SlotReference:
    v = trim.airspeed0_mps
    return SlotReference(v * t_s, spacing_m * (agent - 1), trim.height0_m, v, 0.0, 0.0, 0.0,
                         v, 0.0, 0.0, spacing_m * (agent - 1), 0.0)


def fly_linear(model: FullMotionModel, laws: Sequence[SlotLaw], trim: TrimPoint,
               duration_s: float, control_hz: float = 40.0, physics_hz: float = 120.0,
               delay_steps: int = 3, lags_s: Sequence[float] = (0.04, 0.04, 0.02, 0.02),
               kicks: Sequence[tuple[int, float, int, float]] = (),
               wind_e_mps: Callable[[float], float] = lambda _t: 0.0,
               spacing_m: float = 20.0) -> LinearRun:
    """Fly ``laws`` (agents 1..N) on the linear model for ``duration_s`` [s].

    ``kicks`` are (agent, time [s], state index, size) added to a state at the
    first physics step at or after the time (the paper's impulses on w).
    """
    n, h = len(laws), 1.0 / physics_hz
    steps, per = round(duration_s * physics_hz), round(physics_hz / control_hz)
    taus = np.asarray(lags_s, dtype=float)
    nx = model.A.shape[0]
    big = np.zeros((nx + 4 + 1, nx + 4 + 1))  # x, actuator positions, wind (held)
    big[:nx, :nx] = model.A
    big[:nx, nx : nx + 4] = model.B
    big[nx : nx + 4, nx : nx + 4] = -np.diag(1.0 / taus)
    big[_AERO_ROWS, -1] = -model.A[_AERO_ROWS, _K("v")]
    cmd_in = np.zeros((nx + 5, 4))
    cmd_in[nx : nx + 4] = np.diag(1.0 / taus)
    M = sla.expm(np.block([[big, cmd_in], [np.zeros((4, nx + 9))]]) * h)
    Ad, Bd = M[: nx + 5, : nx + 5], M[: nx + 5, nx + 5 :]
    s = np.zeros((n, nx + 5))
    trim_u = np.array([trim.elevator0_rad, trim.throttle0, trim.aileron0_rad, trim.rudder0_rad])
    queue = [np.zeros((n, 4)) for _ in range(delay_steps)]
    out_x, out_u, times = [], [], []
    shared: dict[int, NeighbourSample] = {}
    for k in range(steps):
        t = k * h
        for agent, t_kick, idx, size in kicks:
            if t_kick <= t < t_kick + h:
                s[agent - 1, idx] += size
        wind = wind_e_mps(t)
        if k % per == 0:
            new_shared, cmds = {}, np.zeros((n, 4))
            for i, law in enumerate(laws):
                slot = _slot(t, i + 1, trim, spacing_m)
                tick = Tick(t, _measure(s[i], trim, slot, wind), shared, None, slot)
                outp = law.step(tick)
                c = outp.command
                cmds[i] = np.array([c.elevator_rad, c.throttle, c.aileron_rad, c.rudder_rad])
                new_shared[i + 1] = NeighbourSample(t, np.asarray(outp.shared))
            shared = new_shared
            queue.append(cmds - trim_u)
            times.append(t)
            out_x.append(s[:, :nx].copy())
            out_u.append(cmds)
        else:
            queue.append(queue[-1])
        applied = queue.pop(0)
        s[:, -1] = wind
        s = s @ Ad.T + applied @ Bd.T
    return LinearRun(np.array(times), np.stack(out_x, axis=1), np.stack(out_u, axis=1))
