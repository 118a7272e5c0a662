"""The paper's numbers: linear model (3), the weights of Section V and graph (20).

This module is the single home of the published longitudinal model of the
X-RAE1 at straight level flight, VT0 = 30 m/s, and of the design parameters of
the paper's Section V. Everything that is checked "against the paper" reads
its reference from here.

State  x = [u, w, q, theta]: deviations from trim of forward body velocity
[m/s], downward body velocity [m/s], pitch rate [rad/s], pitch angle [rad].
Input  u = [eta, dT]: elevator [rad] (positive trailing edge down) and
throttle [fraction, 0..1].

``B[2][0]`` (the elevator's pitch effectiveness M_eta + M_wdot Z_eta) was lost
in the extracted text of the paper. The project's documented assumption
(PAPER-NOTES.md section 3) is ``B_ETA_PITCH_ASSUMED = -110.26`` rad/s^2 per
rad, obtained from the tail-arm relation M_eta / Z_eta = M_q / Z_q.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "AIRSPEED_TRIM_MPS",
    "A_PAPER",
    "A_WEIGHT",
    "B_ETA_PITCH_ASSUMED",
    "B_PAPER",
    "B_WEIGHT",
    "GAMMA_INTEGRAL_PAPER",
    "INPUTS",
    "INPUT_UNITS",
    "PAPER_EDGES",
    "Q_II_PAPER",
    "Q_IJ_PAPER",
    "RHO_INTEGRAL_PAPER",
    "R_PAPER",
    "STATES",
    "STATE_UNITS",
    "paper_model",
]

#: Trim airspeed of model (3) [m/s].
AIRSPEED_TRIM_MPS: float = 30.0

#: Names of the longitudinal states of (3), in order.
STATES: tuple[str, ...] = ("u", "w", "q", "theta")
#: Units of :data:`STATES`.
STATE_UNITS: tuple[str, ...] = ("m/s", "m/s", "rad/s", "rad")
#: Names of the longitudinal inputs of (3), in order.
INPUTS: tuple[str, ...] = ("elevator", "throttle")
#: Units of :data:`INPUTS`.
INPUT_UNITS: tuple[str, ...] = ("rad", "1")

#: Assumed B[2][0] of (3) [rad/s^2 per rad]: not published (PAPER-NOTES.md section 3).
B_ETA_PITCH_ASSUMED: float = -110.26

#: System matrix of (3), published.
A_PAPER: np.ndarray = np.array(
    [
        [-0.142, -0.227, 2.493, -9.771],
        [-1.033, -4.476, 28.639, 0.837],
        [-0.042, -2.744, -15.351, -0.134],
        [0.0, 0.0, 1.0, 0.0],
    ]
)
A_PAPER.setflags(write=False)

#: Input matrix of (3): published except B[2][0], the project's assumption.
B_PAPER: np.ndarray = np.array(
    [
        [-1.136, 1.444],
        [-13.060, 0.0],
        [B_ETA_PITCH_ASSUMED, 0.0],
        [0.0, 0.0],
    ]
)
B_PAPER.setflags(write=False)

#: Section V weights: Q~_ii (own state) and Q~_ij (i != j), R, a and b of M = aI - bA(G).
Q_II_PAPER: np.ndarray = np.diag([0.3, 3.0, 0.15, 3.0])
Q_IJ_PAPER: np.ndarray = np.diag([-0.1, -1.0, -0.05, -1.0])
R_PAPER: np.ndarray = 10.0 * np.eye(2)
A_WEIGHT: float = 2.0
B_WEIGHT: float = 1.0
#: Integral action of Section V: Q~_I = blockdiag(Q~, gamma I), R~_I = rho I.
GAMMA_INTEGRAL_PAPER: float = 1.0
RHO_INTEGRAL_PAPER: float = 10.0
for _m in (Q_II_PAPER, Q_IJ_PAPER, R_PAPER):
    _m.setflags(write=False)

#: Communication graph of Fig. 2 / eq. (20): agents 1..4, edges 1-2, 1-3, 2-4, 3-4.
PAPER_EDGES: tuple[tuple[int, int], ...] = ((1, 2), (1, 3), (2, 4), (3, 4))


def paper_model() -> tuple[np.ndarray, np.ndarray]:
    """Return writable copies of (A, B) of model (3).

    Examples
    --------
    >>> A, B = paper_model()
    >>> A.shape, B.shape
    ((4, 4), (4, 2))
    >>> float(B[2, 0])
    -110.26
    """
    return A_PAPER.copy(), B_PAPER.copy()
