"""A linear model with its actuator states: surfaces and throttle as first-order lags.

:func:`~xrae_jsbsim.analysis.linearize.linearize` reports the rigid-body
models (the longitudinal one is the paper's (3)), whose inputs act at once.
:func:`with_actuators` appends one state per input, the position that lags
the command by the aircraft file's servo or motor lag w [1/s]
(:class:`~xrae_jsbsim.aircraft_data.ActuatorData`):

    x_dot     = A x + B delta
    delta_dot = W (c - delta),   W = diag(w)

so the states are ``(*states, *inputs)`` (the positions, named as the
inputs) and the inputs the commands. The rate limits are not in a linear
model; the plants discretise the lag as JSBSim does (Tustin at the physics
step), which this continuous model approximates for w h << 1.

Examples
--------
>>> import numpy as np
>>> from xrae_jsbsim.aircraft_data import ActuatorData
>>> from xrae_jsbsim.analysis.linearize import LinearModel
>>> m = LinearModel(np.zeros((1, 1)), np.ones((1, 1)), ("v",), ("rudder",))
>>> with_actuators(m, ActuatorData(30.0, 5.0, 10.0)).A.tolist()
[[0.0, 1.0], [0.0, -30.0]]
"""

from __future__ import annotations

import numpy as np

from xrae_jsbsim import states as st
from xrae_jsbsim.aircraft_data import ActuatorData
from xrae_jsbsim.analysis.linearize import LinearModel

__all__ = ["with_actuators"]


def with_actuators(model: LinearModel, actuators: ActuatorData) -> LinearModel:
    """``model`` with one lag state per input (module docstring)."""
    lags = actuators.lags_rps()
    w = np.diag([lags[st.CONTROL_NAMES.index(u)] for u in model.inputs])
    n, m = model.B.shape
    A = np.block([[model.A, model.B], [np.zeros((m, n)), -w]])
    B = np.vstack([np.zeros((n, m)), w])
    return LinearModel(A=A, B=B, states=(*model.states, *model.inputs), inputs=model.inputs)
