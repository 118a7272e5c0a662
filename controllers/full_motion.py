"""The model of one aircraft on the full motion, and Theorem 4.1 on it (issue 27).

The height formation's agent is the longitudinal model (3). An agent of a
formation in three dimensions is the whole aircraft about straight and level
flight on the formation's course, with its slot errors:

    x = (u, w, q, theta, v, p, r, phi, psi, along, cross, up)
    inputs (elevator, throttle, aileron, rudder)

``along``, ``cross``, ``up`` are the aircraft's position minus its slot's in
the formation frame (forward, right, up; :meth:`controllers.interface.
SlotReference.errors_m`), and ``psi`` the heading minus the frame's course.
On straight flight the slot moves at the trim ground speed, so the slot
errors' derivatives are the linearized ground velocity minus the slot's; at
course 0 (north, east, up) from the direction-cosine matrix at phi = psi = 0
(:func:`kinematic_rows`)::

    along' = cos(theta0) u + sin(theta0) w + (w0 cos(theta0) - u0 sin(theta0)) theta
    cross' = v - w0 phi + (u0 cos(theta0) + w0 sin(theta0)) psi
    up'    = sin(theta0) u - cos(theta0) w + (u0 cos(theta0) + w0 sin(theta0)) theta
    psi'   = r / cos(theta0)

(in level trim w0 cos(theta0) = u0 sin(theta0), so along' does not see theta,
and u0 cos(theta0) + w0 sin(theta0) = V0). The longitudinal block is the
plant's (u, w, q, theta) linearization (model (3) for the linear plant) and
the lateral one its (v, p, r, phi) linearization: in symmetric trim the two
do not couple. :func:`full_motion_model` builds the model from the blocks
and closed-form kinematics; ``xrae_jsbsim.analysis.linearize`` gives the same
model from the plant's finite differences (positions and heading included).

The distributed design (:mod:`controllers.formation3d`) couples agents only
through the *relative* slot errors (the cost rows on ``x_i - x_j`` of
along, cross and up) and integrates the three slot errors.

Examples
--------
>>> import numpy as np
>>> rows = kinematic_rows(29.89, -2.56, -0.0854)
>>> round(float(rows[2, FULL_STATES.index("psi")]), 2)  # d(cross)/d(psi) = V0
30.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.errors import DesignParameterError

__all__ = [
    "FULL_INPUTS",
    "FULL_STATES",
    "LATERAL_BLOCK",
    "LONGITUDINAL_BLOCK",
    "SLOT_ERRORS",
    "SLOT_INTEGRATORS",
    "FullMotionModel",
    "acceleration_steady_state",
    "full_motion_model",
    "kinematic_rows",
    "speed_steady_state",
]

#: States of one aircraft on the full motion, in order.
FULL_STATES: tuple[str, ...] = ("u", "w", "q", "theta", "v", "p", "r", "phi", "psi",
                                "along", "cross", "up")
#: Inputs, in order (the longitudinal pair first, as model (3) has them).
FULL_INPUTS: tuple[str, ...] = ("elevator", "throttle", "aileron", "rudder")
#: The slot errors [m] (forward, right, up in the formation frame).
SLOT_ERRORS: tuple[str, ...] = ("along", "cross", "up")
#: The law's integrators of the slot errors [m s].
SLOT_INTEGRATORS: tuple[str, ...] = ("z_along", "z_cross", "z_up")
#: States of the longitudinal block (model (3)'s) and of the lateral block.
LONGITUDINAL_BLOCK: tuple[str, ...] = ("u", "w", "q", "theta")
LATERAL_BLOCK: tuple[str, ...] = ("v", "p", "r", "phi")


def _index(names: tuple[str, ...]) -> list[int]:
    return [FULL_STATES.index(n) for n in names]


def kinematic_rows(u0_mps: float, w0_mps: float, theta0_rad: float) -> np.ndarray:
    """Rows of psi', along', cross', up' over :data:`FULL_STATES` (4, 12), module docstring.

    Linearized at straight flight with body velocities ``u0_mps``, ``w0_mps``
    [m/s] and pitch ``theta0_rad`` [rad], wings level, on the frame's course.
    """
    s, c = math.sin(theta0_rad), math.cos(theta0_rad)
    ground = u0_mps * c + w0_mps * s
    rows = np.zeros((4, len(FULL_STATES)))
    k = FULL_STATES.index
    rows[0, k("r")] = 1.0 / c
    rows[1, k("u")], rows[1, k("w")] = c, s
    rows[1, k("theta")] = w0_mps * c - u0_mps * s
    rows[2, k("v")], rows[2, k("phi")], rows[2, k("psi")] = 1.0, -w0_mps, ground
    rows[3, k("u")], rows[3, k("w")], rows[3, k("theta")] = s, -c, ground
    return rows


@dataclass(frozen=True)
class FullMotionModel:
    """``x' = A x + B u`` of one aircraft on the full motion (module docstring).

    Attributes
    ----------
    A, B
        (12, 12) and (12, 4) over :data:`FULL_STATES` and :data:`FULL_INPUTS`.
    u0_mps, w0_mps, theta0_rad
        The straight-flight trim it is taken about [m/s, m/s, rad].
    """

    A: np.ndarray
    B: np.ndarray
    u0_mps: float
    w0_mps: float
    theta0_rad: float

    def __post_init__(self) -> None:
        n, m = len(FULL_STATES), len(FULL_INPUTS)
        A = np.array(self.A, dtype=float)
        B = np.array(self.B, dtype=float)
        if A.shape != (n, n) or B.shape != (n, m):
            raise DesignParameterError(
                f"the full-motion model is {n}x{n} / {n}x{m} over {FULL_STATES} and "
                f"{FULL_INPUTS}, got {A.shape} / {B.shape}")
        if not (np.isfinite(A).all() and np.isfinite(B).all()):
            raise DesignParameterError("the full-motion model has a non-finite entry: check "
                                       "the linearization it was built from")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)

    @property
    def states(self) -> tuple[str, ...]:
        return FULL_STATES

    @property
    def inputs(self) -> tuple[str, ...]:
        return FULL_INPUTS

    @property
    def airspeed0_mps(self) -> float:
        """Trim airspeed sqrt(u0^2 + w0^2) [m/s] (still air)."""
        return math.hypot(self.u0_mps, self.w0_mps)

    @property
    def slot_rows(self) -> np.ndarray:
        """C (3, 12): the slot errors picked from x (what the law integrates)."""
        C = np.zeros((len(SLOT_ERRORS), len(FULL_STATES)))
        for k, j in enumerate(_index(SLOT_ERRORS)):
            C[k, j] = 1.0
        return C

    def block(self, states: tuple[str, ...], inputs: tuple[str, ...]
              ) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) restricted to ``states`` and ``inputs`` (copies)."""
        i = _index(states)
        j = [FULL_INPUTS.index(n) for n in inputs]
        return self.A[np.ix_(i, i)].copy(), self.B[np.ix_(i, j)].copy()


def full_motion_model(A_lon: np.ndarray, B_lon: np.ndarray, A_lat: np.ndarray,
                      B_lat: np.ndarray, u0_mps: float, w0_mps: float,
                      theta0_rad: float) -> FullMotionModel:
    """The full-motion model from the longitudinal and lateral blocks and the kinematics.

    Parameters
    ----------
    A_lon, B_lon
        (u, w, q, theta) -> (elevator, throttle), 4x4 / 4x2 (model (3) or a linearization).
    A_lat, B_lat
        (v, p, r, phi) -> (aileron, rudder), 4x4 / 4x2.
    u0_mps, w0_mps, theta0_rad
        The trim the blocks are taken about.

    Raises
    ------
    DesignParameterError
        A block of the wrong shape (the message names it).
    """
    blocks = {"A_lon": (A_lon, (4, 4)), "B_lon": (B_lon, (4, 2)),
              "A_lat": (A_lat, (4, 4)), "B_lat": (B_lat, (4, 2))}
    for name, (M, shape) in blocks.items():
        if np.shape(M) != shape:
            raise DesignParameterError(f"{name} must be {shape[0]}x{shape[1]}, got "
                                       f"{np.shape(M)}")
    n = len(FULL_STATES)
    A = np.zeros((n, n))
    B = np.zeros((n, len(FULL_INPUTS)))
    lon, lat = _index(LONGITUDINAL_BLOCK), _index(LATERAL_BLOCK)
    A[np.ix_(lon, lon)] = A_lon
    A[np.ix_(lat, lat)] = A_lat
    B[np.ix_(lon, [0, 1])] = B_lon
    B[np.ix_(lat, [2, 3])] = B_lat
    rows = kinematic_rows(u0_mps, w0_mps, theta0_rad)
    A[_index(("psi", "along", "cross", "up"))] = rows
    return FullMotionModel(A, B, float(u0_mps), float(w0_mps), float(theta0_rad))


def speed_steady_state(model: FullMotionModel) -> np.ndarray:
    """Level straight flight 1 m/s faster: (du, dw, dtheta, d_elevator, d_throttle) per m/s.

    Solves the model's u', w', q' rows with q = 0, up' = 0 and along' = 1 m/s
    (five equations, five unknowns): the slot law's feedforward for a slot
    that flies faster or slower than trim (the outer and inner slots of a turn).

    Raises
    ------
    DesignParameterError
        The model has no such steady state (singular equations).
    """
    return _level_steady_state(model, np.array([0.0, 0.0, 0.0, 0.0, 1.0]))


def acceleration_steady_state(model: FullMotionModel) -> np.ndarray:
    """Level flight gaining 1 m/s per s along its path, quasi-steadily: (du, dw, dtheta,
    d_elevator, d_throttle) per m/s^2.

    The rows of :func:`speed_steady_state` with ``u' = cos(alpha0)``, ``w' =
    sin(alpha0)`` (the velocity's direction in the body at trim) and no
    extra ``along'``: mostly the throttle that pushes the aircraft at 1 m/s^2. The
    slot law's feedforward for a slot whose speed ramps (the inner and outer slots
    while a turn rolls in and out).

    Raises
    ------
    DesignParameterError
        The model has no such steady state (singular equations).
    """
    alpha0 = math.atan2(model.w0_mps, model.u0_mps)  # = theta0 in level trim
    return _level_steady_state(model, np.array([math.cos(alpha0), math.sin(alpha0), 0.0,
                                                0.0, 0.0]))


def _level_steady_state(model: FullMotionModel, rhs: np.ndarray) -> np.ndarray:
    """(du, dw, dtheta, d_elevator, d_throttle) that give the model's u', w', q', up',
    along' rows the values ``rhs`` (five equations, five unknowns)."""
    cols_x = [FULL_STATES.index(n) for n in ("u", "w", "theta")]
    rows = [FULL_STATES.index(n) for n in ("u", "w", "q", "up", "along")]
    M = np.hstack([model.A[np.ix_(rows, cols_x)], model.B[np.ix_(rows, [0, 1])]])
    try:
        return np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError:
        raise DesignParameterError("the model has no level steady state at another airspeed "
                                   "(singular u, w, q, up, along rows)") from None
