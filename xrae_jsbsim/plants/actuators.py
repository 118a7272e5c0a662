"""Servo and motor dynamics of the native plant, step for step as JSBSim's ``<actuator>``.

The aircraft file gives every control an ``<actuator>`` (aircraft/xrae1/xrae1.xml,
numbers in :class:`~xrae_jsbsim.aircraft_data.ActuatorData`); JSBSim runs it
once per physics step (``FGActuator::Run``) as

1. lag: ``y = ca (u + u_prev) + cb y_prev`` with ``ca = h w / (2 + h w)``,
   ``cb = (2 - h w) / (2 + h w)`` (Tustin discretisation of w / (s + w) at the
   step h), its state the unlimited lag output;
2. rate limit: the output moves at most ``rate h`` from the previous
   rate-limited output;
3. clip at the surface limits (the state is not clipped).

:class:`Actuators` does exactly this for N aircraft and 4 controls. The
native plant updates the actuators and then integrates the step with the
new positions. JSBSim integrates first (``FGPropagate`` runs before the
flight controls), so a command first enters its state derivative one step
later; its third-order Adams-Bashforth integrator (weights 23/12, -16/12,
5/12 on the newest three derivatives) extrapolates that derivative half a
step forward, so the response lags a continuous one by half a physics step
on average. :data:`COMMAND_DELAY_STEPS` is that effective delay, the one
value every model of the loop uses (the sampled-data margins of
``xrae_jsbsim.sim.evaluation.stability``, the wings-level design of
``xrae_jsbsim.analysis.lateral_design``, the discrete design's default
delay). Measured (JSBSim's response to a surface step against the native
plant integrated at 2400 Hz with the step delayed, best fit over 0.5 s):
pitch rate after an elevator step 0.40 step at 120 and 80 Hz, roll rate
after an aileron step 0.55 step at 120 Hz and 0.57 at 80 Hz. The misfit
(RMS of the difference over RMS of the response) at half a step is within
0.1 % of the best fit's for both (pitch at 120 Hz: 2.5 % against 2.4 %); at
one step, the integrator's order of operations alone, it is 4.3 %.

The first update starts the filters at the command, as JSBSim's first run
does; a plant starts them at its trim controls.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from xrae_jsbsim.aircraft_data import ActuatorData
from xrae_jsbsim.errors import XraeError

__all__ = ["ACTUATOR_MODES", "COMMAND_DELAY_STEPS", "Actuators", "check_mode"]

#: Values of the scenario key ``aircraft.actuators``.
ACTUATOR_MODES: tuple[str, ...] = ("ideal", "realistic")
#: Effective delay between a command written to a plant and its effect on the
#: motion [physics steps] (module docstring): native and linear none, JSBSim half a step.
COMMAND_DELAY_STEPS: dict[str, float] = {"native": 0.0, "jsbsim": 0.5, "linear": 0.0}


def check_mode(actuators: str) -> str:
    """Return ``actuators`` if it is one of :data:`ACTUATOR_MODES`, else raise XraeError."""
    if actuators not in ACTUATOR_MODES:
        raise XraeError(f"unknown actuators {actuators!r}; choose one of "
                        f"{', '.join(ACTUATOR_MODES)}")
    return actuators


class Actuators:
    """First-order lag, rate limit and clip of N x 4 controls, JSBSim's discretisation.

    Parameters
    ----------
    data
        Lags [1/s] and rate limits [rad/s] per control.
    dt_s
        Physics step [s].
    initial
        Controls (N, 4) the filters start at (their steady state).
    lo, hi
        Clip bounds (4,) [rad, rad, rad, 1].
    """

    def __init__(self, data: ActuatorData, dt_s: float, initial: np.ndarray,
                 lo: np.ndarray, hi: np.ndarray) -> None:
        lags = np.array(data.lags_rps())
        if not np.all(np.isfinite(lags) & (lags > 0)):
            raise XraeError(f"actuator lags must be positive and finite [1/s], got {lags}")
        denom = 2.0 + dt_s * lags
        self._ca = dt_s * lags / denom
        self._cb = (2.0 - dt_s * lags) / denom
        self._step = np.array([r * dt_s if math.isfinite(r) else np.inf
                               for r in data.rate_limits()])
        self._lo, self._hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        u0 = np.asarray(initial, dtype=float)
        self._lag_in = u0.copy()
        self._lag_out = u0.copy()
        self._rate_out = u0.copy()
        self.positions = np.clip(u0, self._lo, self._hi)

    def update(self, command: np.ndarray) -> np.ndarray:
        """One physics step with ``command`` (N, 4) at the input; return the positions (N, 4)."""
        _update(np.ascontiguousarray(command, dtype=float), self._ca, self._cb, self._step,
                self._lo, self._hi, self._lag_in, self._lag_out, self._rate_out, self.positions)
        return self.positions


@njit(cache=True, fastmath=False)
def _update(command: np.ndarray, ca: np.ndarray, cb: np.ndarray, step: np.ndarray,
            lo: np.ndarray, hi: np.ndarray, lag_in: np.ndarray, lag_out: np.ndarray,
            rate_out: np.ndarray, positions: np.ndarray) -> None:  # pragma: no cover - compiled
    """:meth:`Actuators.update` in place: lag, rate limit, clip (module docstring, 1-3).

    Compiled because it runs every physics step: as ten numpy operations it
    cost 2.4x the native plant's own step for 4 aircraft
    (benchmarks/bench_actuators_delay.py).
    """
    for i in range(command.shape[0]):
        for j in range(command.shape[1]):
            y = ca[j] * (command[i, j] + lag_in[i, j]) + cb[j] * lag_out[i, j]
            lag_in[i, j] = command[i, j]
            lag_out[i, j] = y
            prev = rate_out[i, j]
            delta = y - prev
            if delta > step[j]:
                r = prev + step[j]
            elif delta < -step[j]:
                r = prev - step[j]
            else:
                r = y
            rate_out[i, j] = r
            positions[i, j] = min(max(r, lo[j]), hi[j])
