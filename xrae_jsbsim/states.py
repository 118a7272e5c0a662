"""Named states and controls shared by every plant.

An aircraft's full state is a row of 12 numbers whose order is fixed by
:data:`STATE_NAMES`; N aircraft form an array of shape (N, 12). Controls are
rows of 4 numbers ordered by :data:`CONTROL_NAMES`. Index constants
(``U``, ``W``, ``THETA``, ...) name the columns so no code indexes by a bare
integer.

Conventions (written once, here):

- Earth frame: flat north-east-down for position; ``height`` is up
  (= -down) [m] above mean sea level.
- Body axes: x forward, y right, z down. ``u, v, w`` are the body components
  of the velocity relative to the Earth [m/s]; positive ``w`` is downward.
- Euler angles: 3-2-1 (yaw ``psi``, pitch ``theta``, roll ``phi``) [rad].
- Elevator positive trailing edge down (pitches the nose down); aileron
  positive rolls right (right aileron trailing edge up); rudder positive
  trailing edge left (yaws the nose left). Throttle is a fraction 0..1.
"""

from __future__ import annotations

__all__ = [
    "AILERON",
    "CONTROL_NAMES",
    "CONTROL_UNITS",
    "EAST",
    "ELEVATOR",
    "HEIGHT",
    "NORTH",
    "N_CONTROLS",
    "N_STATES",
    "PHI",
    "PSI",
    "RUDDER",
    "STATE_NAMES",
    "STATE_UNITS",
    "THETA",
    "THROTTLE",
    "P",
    "Q",
    "R",
    "U",
    "V",
    "W",
]

#: Names of the 12 columns of a full aircraft state.
STATE_NAMES: tuple[str, ...] = (
    "north", "east", "height", "u", "v", "w", "p", "q", "r", "phi", "theta", "psi",
)
#: Units of :data:`STATE_NAMES`.
STATE_UNITS: tuple[str, ...] = (
    "m", "m", "m", "m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s", "rad", "rad", "rad",
)
NORTH, EAST, HEIGHT, U, V, W, P, Q, R, PHI, THETA, PSI = range(12)
N_STATES = 12

#: Names of the 4 columns of a control row.
CONTROL_NAMES: tuple[str, ...] = ("elevator", "aileron", "rudder", "throttle")
#: Units of :data:`CONTROL_NAMES`.
CONTROL_UNITS: tuple[str, ...] = ("rad", "rad", "rad", "1")
ELEVATOR, AILERON, RUDDER, THROTTLE = range(4)
N_CONTROLS = 4
