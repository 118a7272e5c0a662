"""Finite-difference linearization about an operating point, for any plant.

Central differences of :meth:`~xrae_jsbsim.plants.protocol.DerivativeModel.derivatives`
with a step chosen per variable (:data:`FD_STEPS`) give the full 12-state,
4-input Jacobians; from them come the longitudinal model in the paper's
variables (x = u, w, q, theta; inputs elevator, throttle), the lateral model
(v, p, r, phi; aileron, rudder) and the height row
h_dot = C_h [u, w, q, theta]; and the model of one aircraft on the full motion
(:func:`full_motion`: both blocks with the heading and the slot errors, whose
rows are the finite differences of the position derivatives at course 0:
along = north, cross = east, up = height).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers import interface
from controllers.full_motion import FULL_INPUTS, FULL_STATES, FullMotionModel
from xrae_jsbsim import states as st
from xrae_jsbsim.operating_point import OperatingPoint
from xrae_jsbsim.plants.protocol import DerivativeModel

__all__ = [
    "FD_STEPS",
    "LATERAL_INPUTS",
    "LATERAL_STATES",
    "LONGITUDINAL_INPUTS",
    "LONGITUDINAL_STATES",
    "LinearModel",
    "Linearization",
    "full_motion",
    "jacobians",
    "linearize",
]

#: Central-difference step per state and control, in each variable's unit.
FD_STEPS: dict[str, float] = {
    "north": 1.0, "east": 1.0, "height": 1.0,
    "u": 1e-2, "v": 1e-2, "w": 1e-2,
    "p": 1e-3, "q": 1e-3, "r": 1e-3,
    "phi": 1e-3, "theta": 1e-3, "psi": 1e-3,
    "elevator": 1e-3, "aileron": 1e-3, "rudder": 1e-3, "throttle": 1e-3,
}

LONGITUDINAL_STATES: tuple[str, ...] = ("u", "w", "q", "theta")
LONGITUDINAL_INPUTS: tuple[str, ...] = ("elevator", "throttle")
LATERAL_STATES: tuple[str, ...] = ("v", "p", "r", "phi")
LATERAL_INPUTS: tuple[str, ...] = ("aileron", "rudder")

_UNITS = dict(zip(st.STATE_NAMES + st.CONTROL_NAMES, st.STATE_UNITS + st.CONTROL_UNITS,
                  strict=True))


@dataclass(frozen=True)
class LinearModel(interface.LinearModel):
    """x_dot = A x + B u with named states and inputs (deviations from trim).

    The controllers' :class:`controllers.interface.LinearModel` (what a
    controller factory is given) with the units of its variables, its
    eigenvalues and a JSON form: one model type, so a linearization can be
    handed to a controller as it is.
    """

    @property
    def state_units(self) -> tuple[str, ...]:
        """Units of :attr:`states`."""
        return tuple(_UNITS[s] for s in self.states)

    @property
    def input_units(self) -> tuple[str, ...]:
        """Units of :attr:`inputs`."""
        return tuple(_UNITS[u] for u in self.inputs)

    def eigenvalues(self) -> np.ndarray:
        """Open-loop eigenvalues of A [1/s], sorted by real part then imaginary part."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.lexsort((ev.imag, ev.real))]

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return {
            "states": list(self.states),
            "state_units": list(self.state_units),
            "inputs": list(self.inputs),
            "input_units": list(self.input_units),
            "A": self.A.tolist(),
            "B": self.B.tolist(),
        }


@dataclass(frozen=True)
class Linearization:
    """Everything the finite differences gave about one operating point."""

    operating_point: OperatingPoint
    A_full: np.ndarray
    B_full: np.ndarray
    longitudinal: LinearModel
    lateral: LinearModel
    #: h_dot as a row over (u, w, q, theta) [m/s per unit state].
    height_row: np.ndarray

    def as_dict(self) -> dict[str, object]:
        """The ``linearize --json`` document."""
        out: dict[str, object] = dict(self.longitudinal.as_dict())
        out["height_row"] = {"states": list(LONGITUDINAL_STATES), "C": self.height_row.tolist()}
        out["lateral"] = self.lateral.as_dict()
        out["operating_point"] = self.operating_point.as_dict()
        out["eigenvalues"] = [[float(e.real), float(e.imag)]
                              for e in self.longitudinal.eigenvalues()]
        return out


def _central_columns(f, z0: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    """Columns (f(z0 + h e_j) - f(z0 - h e_j)) / 2h, with h = FD_STEPS[names[j]]."""
    cols = []
    for j, name in enumerate(names):
        h = FD_STEPS[name]
        zp, zm = z0.copy(), z0.copy()
        zp[j] += h
        zm[j] -= h
        cols.append((f(zp) - f(zm)) / (2.0 * h))
    return np.column_stack(cols)


def jacobians(model: DerivativeModel, state: np.ndarray,
              controls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Central-difference Jacobians d(x_dot)/dx (12, 12) and d(x_dot)/du (12, 4)."""
    x0 = np.asarray(state, dtype=float)
    u0 = np.asarray(controls, dtype=float)
    A = _central_columns(lambda x: model.derivatives(x, u0), x0, st.STATE_NAMES)
    B = _central_columns(lambda u: model.derivatives(x0, u), u0, st.CONTROL_NAMES)
    return A, B


def _sub(A: np.ndarray, B: np.ndarray, states: tuple[str, ...],
         inputs: tuple[str, ...]) -> LinearModel:
    i = [st.STATE_NAMES.index(s) for s in states]
    k = [st.CONTROL_NAMES.index(c) for c in inputs]
    return LinearModel(A=A[np.ix_(i, i)], B=B[np.ix_(i, k)], states=states, inputs=inputs)


#: The plant's state behind each state of :data:`controllers.full_motion.FULL_STATES` at
#: course 0: the slot errors' derivatives are those of north, east and height.
FULL_MOTION_PLANT_STATES: dict[str, str] = {"along": "north", "cross": "east", "up": "height"}


def full_motion(lin: Linearization) -> FullMotionModel:
    """The full-motion model of one aircraft from its finite-difference Jacobians.

    States :data:`~controllers.full_motion.FULL_STATES` (the slot errors are
    the position deviations at course 0, :data:`FULL_MOTION_PLANT_STATES`),
    inputs (elevator, throttle, aileron, rudder); about the linearization's trim.
    """
    names = tuple(FULL_MOTION_PLANT_STATES.get(s, s) for s in FULL_STATES)
    sub = _sub(lin.A_full, lin.B_full, names, FULL_INPUTS)
    x = lin.operating_point.state
    return FullMotionModel(sub.A, sub.B, float(x[st.U]), float(x[st.W]), float(x[st.THETA]))


def linearize(model: DerivativeModel, op: OperatingPoint) -> Linearization:
    """Linearize ``model`` about ``op`` by central differences.

    Examples
    --------
    >>> from xrae_jsbsim.plants.native_model import NativeModel
    >>> from xrae_jsbsim.analysis.trim import trim
    >>> model = NativeModel()
    >>> lin = linearize(model, trim(model))
    >>> lin.longitudinal.states
    ('u', 'w', 'q', 'theta')
    """
    A, B = jacobians(model, op.state, op.controls)
    lon = _sub(A, B, LONGITUDINAL_STATES, LONGITUDINAL_INPUTS)
    lat = _sub(A, B, LATERAL_STATES, LATERAL_INPUTS)
    lon_idx = [st.STATE_NAMES.index(s) for s in LONGITUDINAL_STATES]
    height_row = A[st.HEIGHT, lon_idx].copy()
    return Linearization(operating_point=op, A_full=A, B_full=B, longitudinal=lon,
                         lateral=lat, height_row=height_row)
